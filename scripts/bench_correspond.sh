#!/usr/bin/env bash
# Benchmark: `lbssd correspond` (spectra included) next to pyFM's full pipeline (WKS, functional
# map fit with its orientation term, ZoomOut; scripts/bench_correspond.py) on a protocol's test
# pairs, the same meshes (TOSCA's decimated ones written out), the same geodesic metric, wall
# time per pair on the same 2 cores, the two sides alternating pair by pair. Prints a Markdown
# table and writes docs/results/<protocol>/<protocol>_correspond_bench.csv.
#
# Usage: scripts/bench_correspond.sh PROTOCOL MODEL [MODEL...]
#   PROTOCOL   scape, tosca or scape-humans
#   MODEL      .lbssd files (e.g. the eval run's <out>/<protocol>-lbssd-32.lbssd)
# Environment:
#   LBSSD_DATA     data folder (default: ../shared/data next to the workspace)
#   BENCH_VENV     Python venv to create/reuse (default: target/pyfm-venv; pip package pyfmaps)
#   BENCH_CACHE    spectrum cache of the protocol's shapes (default: out/cache)
#   BENCH_PAIRS    at most this many test pairs (default: all)
#   BENCH_OUT      scratch folder for meshes and maps (default: target/bench-correspond)
# Run it under `flock /tmp/lbssd-bench.lock` so two benchmarks never overlap.
set -euo pipefail

root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
[ "$#" -ge 2 ] || { echo "usage: $0 PROTOCOL MODEL [MODEL...]" >&2; exit 2; }
protocol="$1"; shift
data="${LBSSD_DATA:-$root/../shared/data}"
venv="${BENCH_VENV:-$root/target/pyfm-venv}"
cache="${BENCH_CACHE:-$root/out/cache}"
out="${BENCH_OUT:-$root/target/bench-correspond}"

cargo build --release -q -p lbssd-trainer --bin lbssd
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv"
fi
if ! "$venv/bin/python" -c "import pyFM" 2>/dev/null; then
  "$venv/bin/pip" install -q pyfmaps
fi
models=()
for m in "$@"; do models+=(--model "$m"); done
pairs=()
[ -n "${BENCH_PAIRS:-}" ] && pairs=(--pairs "$BENCH_PAIRS")
mkdir -p "docs/results/$protocol"
"$root/target/release/lbssd" bench correspond --data "$data" --dataset "$protocol" \
  "${models[@]}" "${pairs[@]}" --cache "$cache" --out "$out" \
  --python "$venv/bin/python" --script "$root/scripts/bench_correspond.py" \
  --csv "docs/results/$protocol/${protocol}_correspond_bench.csv"
