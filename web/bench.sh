#!/usr/bin/env bash
# The WASM benchmark: native core and WASM-in-Node on the same inputs, in one run.
# Prints matching throughput (10k × 10k, 64-bit, top-1) and encode vertices/s for both.
set -euo pipefail
cd "$(dirname "$0")"
rustup target list --installed | grep -qx wasm32-unknown-unknown || rustup target add wasm32-unknown-unknown
(
    cd ../core/wasm
    cargo build --locked --release --target wasm32-unknown-unknown -p lbssd-wasm
    cargo build --locked --profile native -p lbssd-wasm-native
)
cp ../core/wasm/target/wasm32-unknown-unknown/release/lbssd_wasm.wasm lbssd.wasm
mkdir -p out/bench
../core/wasm/target/native/lbssd-wasm-native bench out/bench
node bench.mjs out/bench
