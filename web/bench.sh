#!/usr/bin/env bash
# The WASM benchmark: native core and WASM-in-Node on the same inputs, in one run.
# Prints matching throughput (10k × 10k, 64-bit, top-1) and encode vertices/s for both.
set -euo pipefail
cd "$(dirname "$0")"
# The export crate is its own cargo workspace; pin its target directory so that a CARGO_TARGET_DIR
# meant for the main workspace does not move the artefacts this script reads.
WASM_DIR=$(cd ../core/wasm && pwd)
export_cargo() { (cd "$WASM_DIR" && CARGO_TARGET_DIR="$WASM_DIR/target" cargo "$@"); }
rustup target list --installed | grep -qx wasm32-unknown-unknown || rustup target add wasm32-unknown-unknown
export_cargo build --locked --release --target wasm32-unknown-unknown -p lbssd-wasm
export_cargo build --locked --profile native -p lbssd-wasm-native
cp "$WASM_DIR"/target/wasm32-unknown-unknown/release/lbssd_wasm.wasm lbssd.wasm
mkdir -p out/bench
"$WASM_DIR"/target/native/lbssd-wasm-native bench out/bench
node bench.mjs out/bench
