#!/usr/bin/env bash
# The web test command: installs what is missing (rustup target, Debian chromium, npm packages),
# builds both modules (core size budget checked) and the demo pack, checks both export crates
# (fmt, clippy, unit tests), writes native-core fixtures and runs the native CLI on the meshes
# the browser test uploads, then runs the Node tests (API, pack, geometry, npm package) and the
# headless-Chromium page tests. About 4–5 minutes once packages are installed and the trainer
# is built (the demo pack's training is about 1 minute of it; the geometry module's first
# build about 2).
set -euo pipefail
cd "$(dirname "$0")"
# The export crate is its own cargo workspace; pin its target directory so that a CARGO_TARGET_DIR
# meant for the main workspace does not move the artefacts this script reads.
WASM_DIR=$(cd ../core/wasm && pwd)
export_cargo() { (cd "$WASM_DIR" && CARGO_TARGET_DIR="$WASM_DIR/target" cargo "$@"); }
step() { printf '\n==> %s\n' "$*"; }

step "Debian chromium (/usr/bin/chromium)"
if [[ ! -x /usr/bin/chromium ]]; then
    if [[ $(id -u) -ne 0 ]]; then
        echo "error: /usr/bin/chromium is missing and installing it needs root (apt-get install chromium)" >&2
        exit 1
    fi
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium
fi
/usr/bin/chromium --version 2>/dev/null

./build.sh

step "export crate: fmt, clippy (wasm32 and host), unit tests"
export_cargo fmt -p lbssd-wasm -p lbssd-wasm-native -- --check
export_cargo clippy --locked --target wasm32-unknown-unknown -p lbssd-wasm -- -D warnings
export_cargo clippy --locked --workspace --all-targets -- -D warnings
export_cargo test --locked -p lbssd-wasm --quiet
export_cargo build --locked --profile native -p lbssd-wasm-native

step "geometry export crate: fmt, clippy (host; wasm32 in build.sh), unit tests"
GEO_DIR=$(cd ../trainer/geometry/wasm && pwd)
# The main workspace's target directory (where `lbssd` and tests/run.sh's builds are).
main_target="${CARGO_TARGET_DIR:-$(cd .. && pwd)/target}"
geo_cargo() { (cd "$GEO_DIR" && CARGO_TARGET_DIR="$GEO_DIR/target" cargo "$@"); }
geo_cargo fmt -- --check
# Its wasm32 clippy ran inside ./build.sh's release build of the module (-D warnings).
# The host build goes to the main workspace's target directory with tests/run.sh's settings for
# its sequential-path tests (the crate's Cargo.toml has the same dev profile, and
# ../tests/sequential-path.toml is passed to both): lbssd-geometry's dependencies without default
# features are already built there, so this compiles only lbssd-core, lbssd-geometry and the
# export crate. clippy-driver lints the export crate (lib and unit tests) in that build
# (-D warnings from the same file): no separate check build of every dependency.
geo_host_cargo() { (cd "$GEO_DIR" && CARGO_TARGET_DIR="$main_target" cargo "$@"); }
RUSTC_WORKSPACE_WRAPPER="$(rustc --print sysroot)/bin/clippy-driver" \
    geo_host_cargo test --locked --quiet --config "$(cd .. && pwd)/tests/sequential-path.toml"

step "native-core fixtures (web/out/fixtures)"
rm -rf out/fixtures
"$WASM_DIR"/target/native/lbssd-wasm-native fixture out/fixtures

step "the meshes the browser uploads, and the native CLI on them (web/out/upload)"
# The same files and the demo's model through lbssd spectrum / encode / match: what the page
# must reproduce. The CLI's error on a broken file is what the page must show.
lbssd_bin="$main_target/debug/lbssd"
rm -rf out/upload
(cd .. && cargo run --quiet -p lbssd-trainer --example web_fixtures -- web/out/upload)
s_model=$(node -e 'console.log(JSON.parse(require("fs").readFileSync("demo/expected.json","utf8")).eigenpairs)')
# The page computes the eigenpairs `lbssd correspond` needs: max(its --k-end 120, the model's).
k=$((s_model > 120 ? s_model : 120))
(
    cd out/upload
    model=../../demo/model.lbssd
    for m in worm_a.obj worm_b.ply; do
        s=${m%.*}
        "$lbssd_bin" spectrum "$m" -k "$k" -o "$s.spec" > /dev/null
        "$lbssd_bin" encode --model "$model" "$m" --spectrum "$s.spec" -o "$s.codes" \
            --pre-activations "${s}_pre.npy" > /dev/null
    done
    "$lbssd_bin" match worm_a.obj worm_b.ply --model "$model" --spectrum-a worm_a.spec \
        --spectrum-b worm_b.spec -o corr.txt
    if "$lbssd_bin" spectrum broken.off -k "$k" -o broken.spec 2> broken.stderr; then
        echo "error: lbssd spectrum accepted broken.off" >&2
        exit 1
    fi
    cat broken.stderr
    # The refined map the page must reproduce (the CLI's defaults with the page's 2,000-vertex
    # sample, spectra computed by it), and the CLI's refusal of a mesh with inconsistently
    # oriented faces.
    "$lbssd_bin" correspond worm_a.obj worm_b.ply --model "$model" --samples 2000 -o map.txt | tee correspond.stdout
    if "$lbssd_bin" correspond worm_flip.obj worm_b.ply --model "$model" -o flip.txt 2> flip.stderr; then
        echo "error: lbssd correspond accepted worm_flip.obj" >&2
        exit 1
    fi
    cat flip.stderr
)

step "node --test (JS API, pack, geometry module, npm package; the demo page in headless Chromium)"
node --test test/

echo
echo "web/run-tests.sh: all checks passed"
