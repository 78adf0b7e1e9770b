#!/usr/bin/env bash
# Benchmark: operator build and 300 eigenpairs with `lbssd spectrum` (release build) next to
# scipy.sparse.linalg.eigsh(L, 300, M, sigma=-0.01) on the very same L and M (exported with
# --npz), in the same run. Prints a Markdown table.
#
# Usage: scripts/bench_spectrum.sh [MESH...]
#   default meshes: SCAPE mesh018, TOSCA horse5, TOSCA michael0 from $LBSSD_DATA or ../shared/data
# Environment:
#   LBSSD_DATA       data folder (default: ../shared/data next to the workspace)
#   BENCH_VENV       Python venv to create/reuse (default: target/bench-venv)
#   BENCH_K          eigenpairs (default 300)
# Needs /usr/bin/time (GNU time) for the peak resident memory of `lbssd spectrum`, which
# includes writing the .spec and .npz files.
#   BENCH_THREADS    thread counts to compare, space separated (default "1 2"). For each count t,
#                    lbssd runs with --threads t and scipy with OPENBLAS_NUM_THREADS=t (its
#                    default on this 2-core machine is 2), so both sides get the same cores.
#   BENCH_ARGS       extra arguments for `lbssd spectrum` (e.g. "--power 1" or "--slices 1"), to
#                    compare solver settings against scipy in the same run.
# scipy runs with OPENBLAS_CORETYPE and OPENBLAS_L2_SIZE unset.
set -euo pipefail

root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
data="${LBSSD_DATA:-$root/../shared/data}"
venv="${BENCH_VENV:-$root/target/bench-venv}"
k="${BENCH_K:-300}"
threads="${BENCH_THREADS:-1 2}"
read -r -a extra <<<"${BENCH_ARGS:-}"

if [ "$#" -gt 0 ]; then
  meshes=("$@")
else
  meshes=("$data/scape/Meshes/mesh018.off" "$data/tosca/Meshes/horse5.off" "$data/tosca/Meshes/michael0.off")
fi
for m in "${meshes[@]}"; do
  [ -f "$m" ] || { echo "bench_spectrum: mesh not found: $m (set LBSSD_DATA)" >&2; exit 1; }
done

cargo build --release -q -p lbssd-trainer --bin lbssd
bin="$root/target/release/lbssd"

if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv"
fi
if ! "$venv/bin/python" -c "import numpy, scipy" 2>/dev/null; then
  "$venv/bin/pip" install -q numpy scipy
fi

tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT

echo "| mesh | #V | threads | operators (s) | lbssd $k pairs (s) | slices × operator | scipy eigsh (s) | ratio | max rel. λ diff | lbssd max residual | lbssd peak RSS (MiB) | load before |"
echo "|---|---|---|---|---|---|---|---|---|---|---|---|"
for m in "${meshes[@]}"; do
  name="$(basename "$m" .off)"
  for t in $threads; do
    load="$(cut -d' ' -f1 /proc/loadavg)"
    out="$(/usr/bin/time -f "%M" -o "$tmp/rss" "$bin" spectrum "$m" -k "$k" --threads "$t" "${extra[@]}" -o "$tmp/$name.spec" --npz "$tmp/$name.npz" 2>/dev/null)"
    rss="$(awk '{ printf "%.0f", $1 / 1024 }' "$tmp/rss")"
    nv="$(sed -n 's/^mesh: .* (\([0-9]*\) vertices.*/\1/p' <<<"$out")"
    ops="$(sed -n 's/^operators: \([0-9.]*\) s$/\1/p' <<<"$out")"
    eig="$(sed -n 's/^eigenpairs: [0-9]* in \([0-9.]*\) s .*/\1/p' <<<"$out")"
    res="$(sed -n 's/^eigenpairs: .*max residual \([0-9.e+-]*\),.*/\1/p' <<<"$out")"
    sl="$(sed -n 's/^eigenpairs: .*slices \([0-9]*\), power \([0-9]*\),.*/\1 × T^\2/p' <<<"$out")"
    sp="$(env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE OPENBLAS_NUM_THREADS="$t" "$venv/bin/python" "$root/scripts/bench_spectrum.py" "$tmp/$name.npz" "$k")"
    st="$(sed -n 's/.*scipy_seconds=\([0-9.]*\).*/\1/p' <<<"$sp")"
    rel="$(sed -n 's/.*max_rel_diff=\([0-9.e+-]*\).*/\1/p' <<<"$sp")"
    ratio="$(awk -v a="$eig" -v b="$st" 'BEGIN { printf "%.2f", a / b }')"
    echo "| $name | $nv | $t | $ops | $eig | $sl | $st | $ratio | $rel | $res | $rss | $load |"
    rm -f "$tmp/$name.npz" "$tmp/$name.spec"
  done
done
echo
echo "load average during the run: $(cut -d' ' -f1-3 /proc/loadavg); $(nproc) cores"
