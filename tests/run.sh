#!/usr/bin/env bash
# The lbssd test command (docs/testing.md; CI's .ci/run calls exactly this).
# Installs what a fresh machine with only the Rust toolchain lacks, then runs every check.
set -euo pipefail
cd "$(dirname "$0")/.."

step() { printf '\n==> %s\n' "$*"; }

# What git sees in the source tree before any check runs; the last step checks that no test wrote
# into it (outputs belong in target/, a temporary folder or an ignored path).
tree_status() { git status --porcelain=v1 --untracked-files=all 2>/dev/null || true; }
tree_before=$(tree_status)

step "toolchain components and targets"
need_targets=()
for t in thumbv7em-none-eabihf wasm32-unknown-unknown; do
    rustup target list --installed | grep -qx "$t" || need_targets+=("$t")
done
if ((${#need_targets[@]})); then rustup target add "${need_targets[@]}"; fi
for c in rustfmt clippy; do
    rustup component list --installed | grep -q "^$c" || rustup component add "$c"
done

step "cargo fmt --check"
cargo fmt --all --check

step "cargo clippy (workspace, all targets, -D warnings)"
cargo clippy --workspace --all-targets -- -D warnings

step "cargo doc (lbssd-core, lbssd-geometry, lbssd-fastmatch, lbssd-trainer; -D warnings)"
RUSTDOCFLAGS="-D warnings" cargo doc -p lbssd-core -p lbssd-geometry -p lbssd-fastmatch -p lbssd-trainer --no-deps --quiet

step "lbssd-core for bare metal and WASM"
cargo build -p lbssd-core --release --target thumbv7em-none-eabihf
cargo build -p lbssd-core --release --target wasm32-unknown-unknown
cargo clippy -p lbssd-core --target thumbv7em-none-eabihf -- -D warnings
# No dependency of lbssd-core may switch on a std or alloc feature.
if cargo tree -p lbssd-core -e normal,features --target thumbv7em-none-eabihf \
    | grep -E 'feature "(std|alloc|use-std)"'; then
    echo "error: a dependency of lbssd-core enables std or alloc" >&2
    exit 1
fi

step "lbssd-geometry on its own: wasm32 without threads, and its sequential code paths"
# The browser's eigensolver and the Python package build on this crate: it must build for
# wasm32-unknown-unknown without rayon, clap, indicatif or plotters. Clippy's check build proves
# that it compiles; the release build for wasm32 is web/run-tests.sh's (the geometry module).
cargo clippy -p lbssd-geometry --no-default-features --target wasm32-unknown-unknown -- -D warnings
if cargo tree -p lbssd-geometry --no-default-features -e normal --target wasm32-unknown-unknown \
    | grep -E '^[^a-z]*(rayon|clap|indicatif|plotters|ctrlc) '; then
    echo "error: lbssd-geometry without default features depends on a CLI or threading crate" >&2
    exit 1
fi
# Without `parallel` every parallel loop runs sequentially: its unit tests on that path, linted
# by clippy-driver in the same build, with the dependencies unoptimised (tests/sequential-path.toml).
clippy_driver="$(rustc --print sysroot)/bin/clippy-driver"
RUSTC_WORKSPACE_WRAPPER="$clippy_driver" \
    cargo test -p lbssd-geometry --no-default-features --lib --tests --quiet \
    --config "$PWD/tests/sequential-path.toml"

step "aarch64: NEON matching built for aarch64-unknown-linux-gnu, checked against lbssd_core under qemu-user"
# Issue 21: lbssd-fastmatch's tests (every backend, NEON included, equal to lbssd_core with ties)
# run as aarch64 code under user-mode QEMU. Needs Debian's cross gcc (linker, arm64 libc) and
# qemu-user; the runner and linker are set in .cargo/config.toml. The crate depends only on
# lbssd-core and rayon, so the cross build takes about 1.5 minutes on 2 cores from a clean clone
# (the trainer's dependencies, faer above all, took 9; docs/testing.md).
rustup target list --installed | grep -qx aarch64-unknown-linux-gnu \
    || rustup target add aarch64-unknown-linux-gnu
need_apt=()
command -v aarch64-linux-gnu-gcc >/dev/null || need_apt+=(gcc-aarch64-linux-gnu libc6-dev-arm64-cross)
command -v qemu-aarch64 >/dev/null || need_apt+=(qemu-user)
if ((${#need_apt[@]})); then
    if [[ $(id -u) -ne 0 ]]; then
        echo "error: missing ${need_apt[*]}: apt-get install them, or run as root" >&2
        exit 1
    fi
    apt-get update -qq >/dev/null
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${need_apt[@]}" >/dev/null
fi
# The workspace clippy above never sees the aarch64-only code (neon.rs). Instead of a separate
# `cargo clippy` (a check build for aarch64), clippy-driver compiles the crate in the test build
# itself and fails it on any lint (-D warnings).
RUSTC_WORKSPACE_WRAPPER="$clippy_driver" RUSTFLAGS="-D warnings" \
    cargo test -p lbssd-fastmatch --target aarch64-unknown-linux-gnu

step "cargo test --workspace"
# The cross-crate tests run the real `lbssd` binary: build it first.
cargo build --workspace --bins
cargo test --workspace

step "Python package (python/run-tests.sh: venv, pip install ./python, pytest with 2-worker Dask clusters)"
# Builds the PyO3 extension in release (its own workspace, python/Cargo.toml) and runs
# python/tests: API, bad input, SciPy/FAISS/pyFM interoperation, lbssd.batch on local clusters.
./python/run-tests.sh

step "fuzz regression run (lbssd-fuzz check: corpus replay + fixed-seed mutations, about 20 s)"
cargo run -q -p lbssd-fuzz -- check

step "firmware under QEMU (firmware-sim/run.sh)"
./firmware-sim/run.sh

step "WASM module, JS API and the demo page in headless Chromium (web/run-tests.sh)"
./web/run-tests.sh

step "the tests left the source tree as they found it (git status)"
tree_after=$(tree_status)
if [[ "$tree_after" != "$tree_before" ]]; then
    echo "tests/run.sh: the checks changed the source tree (before vs after, git status --porcelain):" >&2
    diff <(printf '%s\n' "$tree_before") <(printf '%s\n' "$tree_after") >&2 || true
    exit 1
fi

echo
echo "tests/run.sh: all checks passed"
