#!/usr/bin/env bash
# Builds what the demo page and the web tests need, installing what is missing:
#   web/lbssd.wasm          the module (core/wasm, release, wasm32-unknown-unknown), size-checked
#   web/node_modules/       npm ci (three, playwright-core, binaryen for wasm-opt; versions in package-lock.json)
#   web/vendor/             three.js copied from node_modules, so the page works offline
#   web/demo/               the demo pack and the native core's expected results
# Then serve web/ with any static server, e.g. `python3 -m http.server -d web 8000`.
set -euo pipefail
cd "$(dirname "$0")"
# The export crate is its own cargo workspace; pin its target directory so that a CARGO_TARGET_DIR
# meant for the main workspace does not move the artefacts this script reads.
WASM_DIR=$(cd ../core/wasm && pwd)
export_cargo() { (cd "$WASM_DIR" && CARGO_TARGET_DIR="$WASM_DIR/target" cargo "$@"); }
step() { printf '\n==> %s\n' "$*"; }

# The module's size budget (bytes): the issue's 64 KiB.
WASM_BUDGET=65536

step "rustup target wasm32-unknown-unknown"
rustup target list --installed | grep -qx wasm32-unknown-unknown || rustup target add wasm32-unknown-unknown

step "npm packages (web/package-lock.json)"
if [[ ! -f node_modules/.package-lock.json || package-lock.json -nt node_modules/.package-lock.json ]]; then
    npm ci --no-audit --no-fund
fi

step "build the WASM module (core/wasm, release profile: opt-level s, fat LTO, panic abort)"
export_cargo build --locked --release --target wasm32-unknown-unknown -p lbssd-wasm
raw="$WASM_DIR"/target/wasm32-unknown-unknown/release/lbssd_wasm.wasm
# Binaryen's wasm-opt (npm package `binaryen`, pinned in package-lock.json) shrinks rustc's output
# by about 17 % (71,624 -> 59,174 bytes on format v2 with the WKS path). -Oz keeps IEEE float semantics, so the
# module's results stay bit-identical to the native core (checked by the tests).
node_modules/.bin/wasm-opt -Oz --enable-bulk-memory --enable-sign-ext --enable-mutable-globals \
    --enable-nontrapping-float-to-int "$raw" -o lbssd.wasm.tmp
mv lbssd.wasm.tmp lbssd.wasm
echo "rustc output: $(stat -c %s "$raw") bytes; after wasm-opt -Oz:"
size=$(stat -c %s lbssd.wasm)
echo "lbssd.wasm: $size bytes (budget $WASM_BUDGET)"
if ((size > WASM_BUDGET)); then
    echo "error: lbssd.wasm is $size bytes, over the $WASM_BUDGET-byte budget" >&2
    exit 1
fi


step "vendor three.js into web/vendor"
mkdir -p vendor/addons/controls
cp node_modules/three/build/three.module.js node_modules/three/build/three.core.js vendor/
cp node_modules/three/examples/jsm/controls/OrbitControls.js vendor/addons/controls/
cp node_modules/three/LICENSE vendor/THREE-LICENSE

step "demo pack (procedural pair, untrained model) and native expectations"
(cd .. && cargo run --quiet -p lbssd-trainer --example web_demo_pack -- web/demo)
