#!/usr/bin/env bash
# The browser eigensolver's benchmark: operators + eigenpairs of a 4,898- and a 12,542-vertex
# procedural worm (k = 100 and 300) in the geometry module under Node and headless Chromium, next
# to native `lbssd spectrum --threads 1` (release build) on the same files, alternating, medians
# of 3 runs (web/bench-eigen.mjs). Needs web/build.sh's outputs. Run it under
# `flock /tmp/lbssd-bench.lock web/bench-eigen.sh` on a shared machine.
set -euo pipefail
cd "$(dirname "$0")"
[[ -f geometry.wasm && -d node_modules ]] || ./build.sh
(cd .. && cargo build --quiet --release -p lbssd-trainer --bin lbssd)
lbssd_bin="${CARGO_TARGET_DIR:-$(cd .. && pwd)/target}/release/lbssd"
mkdir -p out/bench-eigen
(cd .. && cargo run --quiet -p lbssd-trainer --example web_fixtures -- --bench web/out/bench-eigen)
echo "load average before: $(cut -d' ' -f1-3 /proc/loadavg)"
node bench-eigen.mjs out/bench-eigen "$lbssd_bin" "${RUNS:-3}"
echo "load average after: $(cut -d' ' -f1-3 /proc/loadavg)"
