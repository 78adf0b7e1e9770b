#!/usr/bin/env bash
# Benchmark of the Python package against the CLI and its Python peers, same run (docs/python.md
# has the last figures):
#   1. lbssd.spectrum from Python vs `lbssd spectrum` (release binary) on the same mesh, and vs
#      scipy.sparse.linalg.eigsh(L, 300, M, sigma=-0.01) on the very same L, M;
#   2. lbssd.match vs faiss.IndexBinaryFlat, top-1 and top-10, one thread, same distances;
#   3. lbssd.batch throughput (meshes/min, 12,500-vertex meshes, spectrum + codes of a
#      300-eigenpair 64-bit model, then also the map from a 12,500-vertex template) on local
#      Dask clusters of 1 and 2 workers, with the workers' CPU seconds per mesh.
# Every comparison alternates the two sides BENCH_REPEATS times (default 3) and reports medians.
# Run it alone: `flock /tmp/lbssd-bench.lock scripts/bench_python.sh`.
# Environment: LBSSD_DATA (SCAPE mesh018 is the spectrum mesh when present, else a generated
# 12,500-vertex torus), LBSSD_PY_VENV (default target/py-venv), BENCH_REPEATS, BENCH_MESHES
# (collection size per run, default 8).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
venv=${LBSSD_PY_VENV:-$root/target/py-venv}
if [[ ! -x $venv/bin/python ]]; then python3 -m venv "$venv"; fi
export PATH="$venv/bin:$PATH"  # maturin's build backend runs the `maturin` of PATH
"$venv/bin/python" -m pip install -q --disable-pip-version-check \
    "maturin>=1.9,<2" numpy scipy faiss-cpu "dask[distributed]" pytest  # pytest: the generated meshes come from python/tests/conftest.py
# The CLI binary is needed only by the spectrum comparison.
case " $* " in
    *" --only collection "* | *" --only match "* | *" --only=collection "* | *" --only=match "*) ;;
    *) cargo build --release -q -p lbssd-trainer --bin lbssd ;;
esac
CARGO_TARGET_DIR=${CARGO_TARGET_DIR:-$root/target} "$venv/bin/python" -m pip install -q \
    --disable-pip-version-check --no-build-isolation --force-reinstall --no-deps ./python
exec "$venv/bin/python" scripts/bench_python.py --lbssd "$root/target/release/lbssd" "$@"
