#!/usr/bin/env bash
# The browser refinement's benchmark: the geometry module's correspond() in Node and headless
# Chromium next to the same library function natively (release, 1 and 2 threads) on the pair the
# browser test uploads (web/out/upload: worm_a.obj → worm_b.ply, 1,682 vertices each, the demo
# pack's model), alternating, medians of RUNS (default 5) runs (web/bench-correspond.mjs). Needs
# web/build.sh's outputs and web/run-tests.sh's web/out/upload (the native .spec files with
# max(120, s) eigenpairs). Run it under `flock /tmp/lbssd-bench.lock web/bench-correspond.sh`.
set -euo pipefail
cd "$(dirname "$0")"
[[ -f geometry.wasm && -f lbssd.wasm && -d node_modules && -f demo/model.lbssd ]] || ./build.sh
[[ -f out/upload/worm_a.spec && -f out/upload/worm_b.spec ]] || { echo "error: run web/run-tests.sh first (web/out/upload)" >&2; exit 1; }
(cd .. && cargo build --quiet --release -p lbssd-trainer --example web_correspond_bench)
bench_bin="${CARGO_TARGET_DIR:-$(cd .. && pwd)/target}/release/examples/web_correspond_bench"
echo "load average before: $(cut -d' ' -f1-3 /proc/loadavg)"
node bench-correspond.mjs out/upload "$bench_bin" demo/model.lbssd "${RUNS:-5}"
echo "load average after: $(cut -d' ' -f1-3 /proc/loadavg)"
