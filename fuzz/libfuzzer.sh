#!/usr/bin/env bash
# Coverage-guided fuzzing of one target with libFuzzer through `cargo fuzz`, on the stable
# toolchain (`--sanitizer none`, so no nightly is needed; debug assertions and overflow checks
# on). New inputs go to fuzz/work/TARGET (not committed); the committed seeds in
# fuzz/corpus/TARGET are read only. Crashes land in fuzz/libfuzzer/artifacts/TARGET/.
#
#   fuzz/libfuzzer.sh TARGET [SECONDS]      (default 600)
#
# Needs `cargo install cargo-fuzz` (0.13) and a C++ compiler (libfuzzer-sys builds libFuzzer).
set -euo pipefail
cd "$(dirname "$0")/.."
target=${1:?usage: fuzz/libfuzzer.sh TARGET [SECONDS]}
seconds=${2:-600}
command -v cargo-fuzz >/dev/null || cargo install cargo-fuzz --locked
max_len=$(case "$target" in model) echo 65536 ;; encode|matching) echo 8192 ;; *) echo 16384 ;; esac)
mkdir -p "fuzz/work/$target"
exec nice -n 10 cargo fuzz run --fuzz-dir fuzz/libfuzzer -s none -a "$target" \
    "fuzz/work/$target" "fuzz/corpus/$target" -- \
    -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -max_len="$max_len" \
    -print_final_stats=1
