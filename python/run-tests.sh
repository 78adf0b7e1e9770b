#!/usr/bin/env bash
# The Python package's tests (called by tests/run.sh; docs/python.md): a venv under target/
# with the package's build and test dependencies from PyPI, `pip install ./python` (maturin
# builds the PyO3 extension from source, release profile), then pytest on python/tests,
# which starts real Dask clusters of 2 worker processes on 127.0.0.1.
#   LBSSD_PY_VENV   the venv (default target/py-venv; created if missing)
#   LBSSD_BIN       the lbssd binary for the CLI-shard test (default target/debug/lbssd)
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD
venv=${LBSSD_PY_VENV:-$root/target/py-venv}
python=${PYTHON:-python3}
if [[ ! -x $venv/bin/python ]]; then
    "$python" -m venv "$venv"
fi
# maturin's build backend runs the `maturin` of PATH.
export PATH="$venv/bin:$PATH"
"$venv/bin/python" -m pip install -q --disable-pip-version-check --upgrade pip
# Pinned lower bounds only: what pyproject.toml's [test] extra lists, plus the build backend.
"$venv/bin/python" -m pip install -q --disable-pip-version-check \
    "maturin>=1.9,<2" "numpy>=1.21" "scipy>=1.8" "faiss-cpu>=1.7" "dask[distributed]>=2023.1" \
    "pytest>=7" "pyfmaps>=1.3"
# The extension's own workspace gets the main one's checks: rustfmt, and clippy with -D warnings.
# Clippy runs inside maturin's release build: clippy-driver compiles the workspace's one member,
# lbssd-python, and fails the build on any lint (RUSTC_WORKSPACE_WRAPPER), with the features the
# wheel is built with. A separate `cargo clippy` was a check build of every dependency of its own
# (pyo3's syn features differ from the main workspace's), about 1.7 minutes. `-D warnings` goes in
# the host target's rustflags, which cargo joins with .cargo/config.toml's (+popcnt); RUSTFLAGS
# would replace them.
cargo fmt --manifest-path python/Cargo.toml --check
# One target directory for both workspaces (the release artifacts of shared crates are reused).
export CARGO_TARGET_DIR=${CARGO_TARGET_DIR:-$root/target}
host=$(rustc -vV | sed -n 's/^host: //p')
host_rustflags="CARGO_TARGET_$(tr 'a-z-' 'A-Z_' <<< "$host")_RUSTFLAGS"
env RUSTC_WORKSPACE_WRAPPER="$(rustc --print sysroot)/bin/clippy-driver" "$host_rustflags=-D warnings" \
    "$venv/bin/python" -m pip install -q --disable-pip-version-check --no-build-isolation \
    --force-reinstall --no-deps ./python
export LBSSD_BIN=${LBSSD_BIN:-$root/target/debug/lbssd}
cd python/tests
"$venv/bin/python" -m pytest -q -p no:cacheprovider "$@"
