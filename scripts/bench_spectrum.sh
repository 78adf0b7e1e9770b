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
#   BENCH_REPEATS    runs of each side per mesh and thread count (default 3), alternating lbssd
#                    and scipy so that a slow phase of the machine hits both; the table shows
#                    the median time of each side (and the lbssd range), the ratio of the
#                    medians, the largest peak RSS; operators, λ diff and residual are the last
#                    run's.
#   BENCH_ISA        native (default) or avx2: both sides without AVX-512 on an AVX-512 CPU —
#                    lbssd with LBSSD_ISA=avx2 (encoding/isa.rs), scipy with
#                    OPENBLAS_CORETYPE=Haswell (OpenBLAS's AVX2 kernels).
# scipy runs with OPENBLAS_CORETYPE and OPENBLAS_L2_SIZE unset, unless BENCH_ISA=avx2.
set -euo pipefail

root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
data="${LBSSD_DATA:-$root/../shared/data}"
venv="${BENCH_VENV:-$root/target/bench-venv}"
k="${BENCH_K:-300}"
threads="${BENCH_THREADS:-1 2}"
repeats="${BENCH_REPEATS:-3}"
read -r -a extra <<<"${BENCH_ARGS:-}"
isa="${BENCH_ISA:-native}"
case "$isa" in
  native) lbssd_env=(env -u LBSSD_ISA); blas_env=(env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE) ;;
  avx2) lbssd_env=(env LBSSD_ISA=avx2); blas_env=(env -u OPENBLAS_L2_SIZE OPENBLAS_CORETYPE=Haswell) ;;
  *) echo "bench_spectrum: BENCH_ISA=$isa: native or avx2" >&2; exit 2 ;;
esac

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

# Median of the numbers on standard input.
median() { sort -g | awk '{ v[NR] = $1 } END { if (NR % 2) print v[(NR + 1) / 2]; else printf "%.3f\n", (v[NR / 2] + v[NR / 2 + 1]) / 2 }'; }

echo "| mesh | #V | threads | operators (s) | lbssd $k pairs (s), median [range] | slices × operator | scipy eigsh (s), median | ratio | max rel. λ diff | lbssd max residual | lbssd peak RSS (MiB) | load before |"
echo "|---|---|---|---|---|---|---|---|---|---|---|---|"
for m in "${meshes[@]}"; do
  name="$(basename "$m" .off)"
  for t in $threads; do
    load="$(cut -d' ' -f1 /proc/loadavg)"
    : >"$tmp/eig"
    : >"$tmp/scipy"
    rss=0
    for _ in $(seq "$repeats"); do
      out="$(/usr/bin/time -f "%M" -o "$tmp/rss" "${lbssd_env[@]}" "$bin" spectrum "$m" -k "$k" --threads "$t" "${extra[@]}" -o "$tmp/$name.spec" --npz "$tmp/$name.npz" 2>/dev/null)"
      rss="$(awk -v a="$rss" '{ r = $1 / 1024; printf "%.0f", (r > a ? r : a) }' "$tmp/rss")"
      nv="$(sed -n 's/^mesh: .* (\([0-9]*\) vertices.*/\1/p' <<<"$out")"
      ops="$(sed -n 's/^operators: \([0-9.]*\) s$/\1/p' <<<"$out")"
      sed -n 's/^eigenpairs: [0-9]* in \([0-9.]*\) s .*/\1/p' <<<"$out" >>"$tmp/eig"
      res="$(sed -n 's/^eigenpairs: .*max residual \([0-9.e+-]*\),.*/\1/p' <<<"$out")"
      sl="$(sed -n 's/^eigenpairs: .*slices \([0-9]*\), power \([0-9]*\),.*/\1 × T^\2/p' <<<"$out")"
      sp="$("${blas_env[@]}" OPENBLAS_NUM_THREADS="$t" "$venv/bin/python" "$root/scripts/bench_spectrum.py" "$tmp/$name.npz" "$k")"
      sed -n 's/.*scipy_seconds=\([0-9.]*\).*/\1/p' <<<"$sp" >>"$tmp/scipy"
      rel="$(sed -n 's/.*max_rel_diff=\([0-9.e+-]*\).*/\1/p' <<<"$sp")"
      rm -f "$tmp/$name.npz" "$tmp/$name.spec"
    done
    eig="$(median <"$tmp/eig")"
    range="$(sort -g "$tmp/eig" | awk 'NR == 1 { lo = $1 } { hi = $1 } END { printf "%s–%s", lo, hi }')"
    st="$(median <"$tmp/scipy")"
    ratio="$(awk -v a="$eig" -v b="$st" 'BEGIN { printf "%.2f", a / b }')"
    # With slices, the power is the bottom run's (the others run on T).
    case "$sl" in 1\ *) ;; *) sl="$sl (bottom)" ;; esac
    echo "| $name | $nv | $t | $ops | $eig [$range] | $sl | $st | $ratio | $rel | $res | $rss | $load |"
  done
done
echo
echo "load average during the run: $(cut -d' ' -f1-3 /proc/loadavg); $(nproc) cores; BENCH_ISA=$isa"
