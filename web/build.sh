#!/usr/bin/env bash
# Builds what the demo page, the npm package and the web tests need, installing what is missing:
#   web/lbssd.wasm          the core module (core/wasm, release, wasm32-unknown-unknown), size-checked
#   web/geometry.wasm       the geometry module (trainer/geometry/wasm: mesh parsing, operators,
#                           eigenpairs; simd128, release)
#   web/node_modules/       npm ci (three, playwright-core, binaryen for wasm-opt, typescript for
#                           the declarations' check; versions in package-lock.json)
#   web/vendor/             three.js copied from node_modules, so the page works offline
#   web/demo/               the demo pack (`lbssd export-web`: LBSSD-32 trained by the procedural
#                           protocol of `lbssd demo`, two of its test poses) and the native results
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
# by about 17 % (72,570 -> 60,030 bytes on format v2 with the WKS path). -Oz keeps IEEE float semantics, so the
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

step "build the geometry module (trainer/geometry/wasm: lbssd-geometry without threads, simd128)"
GEO_DIR=$(cd ../trainer/geometry/wasm && pwd)
# Clippy runs inside this build: clippy-driver compiles the workspace's one member, the export
# crate (RUSTC_WORKSPACE_WRAPPER), and `-D warnings` fails it on any lint. The flag is appended
# to the target's rustflags (cargo joins the arrays, so .cargo/config.toml's simd128 stays). The
# flag changes the crates' metadata hashes, so the module differs slightly from a plain build's
# (936 functions against 938, both with simd128; 2026-12-24), but every build.sh run makes this
# one and the web tests check it. A separate `cargo clippy` for wasm32 was a check build of every
# dependency, about 1.5 minutes of web/run-tests.sh.
rustup component list --installed | grep -q '^clippy' || rustup component add clippy
(cd "$GEO_DIR" && CARGO_TARGET_DIR="$GEO_DIR/target" \
    RUSTC_WORKSPACE_WRAPPER="$(rustc --print sysroot)/bin/clippy-driver" \
    cargo build --locked --release --target wasm32-unknown-unknown \
    --config 'target.wasm32-unknown-unknown.rustflags = ["-D", "warnings"]')
cp "$GEO_DIR"/target/wasm32-unknown-unknown/release/lbssd_geometry_wasm.wasm geometry.wasm
# No wasm-opt pass here: measured, -O3 shrinks the module by 9 % (714 kB -> 652 kB) but does
# not make the eigensolver faster (medians within noise), and it costs build time.
echo "geometry.wasm: $(stat -c %s geometry.wasm) bytes"

step "demo pack: lbssd export-web (LBSSD-32 trained by the procedural protocol, two test poses)"
# Rebuilt only when the lbssd binary is newer than the pack (the pack is deterministic).
(cd .. && cargo build --quiet -p lbssd-trainer --bin lbssd)
lbssd_bin="${CARGO_TARGET_DIR:-$(cd .. && pwd)/target}/debug/lbssd"
if [[ ! -f demo/demo.lbssdweb || ! -f demo/expected.json || "$lbssd_bin" -nt demo/demo.lbssdweb ]]; then
    (cd .. && "$lbssd_bin" export-web -o web/demo --quiet)
else
    echo "web/demo is up to date"
fi
