#!/usr/bin/env bash
# Benchmark: all-pairs Hamming matching with `lbssd bench match` (release build) next to
# faiss.IndexBinaryFlat (faiss-cpu from PyPI) on the very same codes, in the same run. Prints a
# Markdown table and writes docs/bench/match.csv.
#
# Usage: scripts/bench_match.sh [lbssd bench match options, e.g. --sizes 10000 --threads 1]
# Environment:
#   BENCH_VENV   Python venv to create/reuse (default: target/bench-venv); faiss-cpu and numpy
#                are installed into it when missing. Nothing else (no Rust test) uses it.
#   BENCH_CSV    CSV output (default: docs/bench/match.csv)
set -euo pipefail

root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
venv="${BENCH_VENV:-$root/target/bench-venv}"
csv="${BENCH_CSV:-$root/docs/bench/match.csv}"

cargo build --release -q -p lbssd-trainer --bin lbssd
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv"
fi
if ! "$venv/bin/python" -c "import numpy, faiss" 2>/dev/null; then
  "$venv/bin/pip" install -q numpy faiss-cpu
fi

echo "load before: $(cut -d' ' -f1-3 /proc/loadavg)"
"$root/target/release/lbssd" bench match --python "$venv/bin/python" \
  --script "$root/scripts/bench_match.py" --csv "$csv" "$@"
