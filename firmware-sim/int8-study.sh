#!/usr/bin/env bash
# The int8-weight trade-off on a trained model (firmware-sim README, "Int8 weights"):
#
#   firmware-sim/int8-study.sh DATA CACHE [OUT [PAIRS EPOCHS | MODEL.lbssd]]
#
# 1. trains a 64-bit default-recipe model on the SCAPE training poses under DATA (spectra cached
#    in CACHE; PAIRS/EPOCHS default to the recipe's 1,000,000 and 8; or takes the f32 model
#    MODEL.lbssd, e.g. OUT/scape64.lbssd of an earlier run), quantises it with
#    `lbssd quantize`'s quantiser, and prints the bits that differ from f32, top-1 and hit@1% on
#    the SCAPE test pairs (lbssd-core's encoder, as on the device) and both model sizes
#    (`cargo run --example int8_study`); the models go to OUT (default out/int8-study);
# 2. builds the firmware with that model and its int8 twin (LBSSD_FW_MODEL) and runs it under
#    QEMU with -icount shift=0 (bench.sh): instructions per encoded vertex, f32 and int8, and the
#    streamed WKS part of both.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/.." && pwd)"
data="${1:?usage: int8-study.sh DATA CACHE [OUT [PAIRS EPOCHS]]}"
cache="${2:?usage: int8-study.sh DATA CACHE [OUT [PAIRS EPOCHS]]}"
out="$(mkdir -p "${3:-$root/out/int8-study}" && cd "${3:-$root/out/int8-study}" && pwd)"
shift $(($# < 3 ? $# : 3))

(cd "$root" && cargo run --quiet --release -p lbssd-trainer --example int8_study -- \
    "$data" "$cache" "$out" "$@")
LBSSD_FW_MODEL="$out/scape64.lbssd" "$here/bench.sh" >"$out/bench.txt"
cost() { sed -n "s/^cost *\([0-9]*\) instructions: $1\$/\1/p" "$out/bench.txt"; }
f32=$(cost 'encode, per vertex (f32 weights)')
int8=$(cost 'encode, per vertex (int8 weights)')
wks=$(cost 'of which streamed WKS, per vertex (WksStream::vector)')
[[ -n $f32 && -n $int8 ]] || { cat "$out/bench.txt" >&2; echo "int8-study.sh: no encode cost" >&2; exit 1; }
wks=${wks:-0}
pct() { awk -v a="$1" -v b="$2" 'BEGIN { printf "%+.1f %%", 100 * (b / a - 1) }'; }
echo "| instructions per encoded vertex (Cortex-M4, QEMU -icount shift=0) | $f32 | $int8 ($(pct "$f32" "$int8")) |"
if ((wks > 0)); then
    echo "| — of which the streamed WKS block (same in both) | $wks | $wks |"
    echo "| — the rest (geometry vector, network, signs) | $((f32 - wks)) | $((int8 - wks)) ($(pct $((f32 - wks)) $((int8 - wks)))) |"
fi
grep -E '^(result|int8|memory)' "$here/mcu/target/firmware-output.txt"
