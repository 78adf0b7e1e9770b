#!/usr/bin/env bash
# The web test command: installs what is missing (rustup target, Debian chromium, npm packages),
# builds the module (size budget checked), checks the export crate (fmt, clippy, unit tests),
# writes native-core fixtures, then runs the Node API tests and the headless-Chromium page test.
# About 1–2 minutes once packages are installed and the trainer is built.
set -euo pipefail
cd "$(dirname "$0")"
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
/usr/bin/chromium --version

./build.sh

step "export crate: fmt, clippy (wasm32 and host), unit tests"
(
    cd ../core/wasm
    cargo fmt -p lbssd-wasm -p lbssd-wasm-native -- --check
    cargo clippy --locked --target wasm32-unknown-unknown -p lbssd-wasm -- -D warnings
    cargo clippy --locked --workspace --all-targets -- -D warnings
    cargo test --locked -p lbssd-wasm --quiet
    cargo build --locked --profile native -p lbssd-wasm-native
)

step "native-core fixtures (web/out/fixtures)"
rm -rf out/fixtures
../core/wasm/target/native/lbssd-wasm-native fixture out/fixtures

step "node --test (JS API bit-identity and errors; the demo page in headless Chromium)"
node --test test/

echo
echo "web/run-tests.sh: all checks passed"
