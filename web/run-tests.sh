#!/usr/bin/env bash
# The web test command: installs what is missing (rustup target, Debian chromium, npm packages),
# builds the module (size budget checked), checks the export crate (fmt, clippy, unit tests),
# writes native-core fixtures, then runs the Node API tests and the headless-Chromium page test.
# About 1–2 minutes once packages are installed and the trainer is built.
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

step "native-core fixtures (web/out/fixtures)"
rm -rf out/fixtures
"$WASM_DIR"/target/native/lbssd-wasm-native fixture out/fixtures

step "node --test (JS API bit-identity and errors; the demo page in headless Chromium)"
node --test test/

echo
echo "web/run-tests.sh: all checks passed"
