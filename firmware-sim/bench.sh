#!/usr/bin/env bash
# Prints the firmware's instruction counts on the Cortex-M4 (QEMU mps2-an386, -icount shift=0).
#
# How they are counted: under -icount shift=0 every guest instruction advances QEMU's virtual
# clock by exactly 1 ns. SysTick runs on the 25 MHz processor clock of the machine, i.e. one tick
# per 40 ns of virtual time = 40 instructions; the firmware reads it (plus a wrap counter) around
# each phase and divides by the number of vertices or queries (32 each), so the resolution is
# 40/32 instructions. The firmware checks the conversion on a loop of exactly 2,000,000
# instructions, and this script checks that check and that two runs give identical counts.
# (QEMU does not model the DWT cycle counter: the firmware reports that it stays at 0.)
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
out="$here/mcu/target/firmware-output.txt"

FIRMWARE_SKIP_LINT=1 "$here/run.sh" >/dev/null
first="$(grep '^cost' "$out")"
grep -q '^clock check: a 2000000-instruction loop measured 50000 SysTick ticks = 2000000 instructions' "$out" \
    || { grep '^clock' "$out" >&2; echo "bench.sh: the SysTick instruction clock is off" >&2; exit 1; }
# Run the same ELF again: icount makes the counts deterministic.
elf="$here/mcu/target/thumbv7em-none-eabihf/release/lbssd-firmware"
second="$(timeout 120 qemu-system-arm -machine mps2-an386 -cpu cortex-m4 -nographic \
    -semihosting-config enable=on,target=native -icount shift=0 -kernel "$elf" | grep '^cost')"
[[ $first == "$second" ]] || { echo "bench.sh: counts differ between two runs" >&2; exit 1; }

echo "lbssd on Cortex-M4 (QEMU mps2-an386, -icount shift=0; deterministic: two runs agree)"
grep '^clock' "$out"
echo "$first"
naive=$(sed -n 's/^cost *\([0-9]*\) instructions: top-1 per 1000 matches, naive count_ones$/\1/p' <<<"$first")
core=$(sed -n 's/^cost *\([0-9]*\) instructions: top-1 per 1000 matches, lbssd_core::nearest$/\1/p' <<<"$first")
sliced=$(sed -n 's/^cost *\([0-9]*\) instructions: top-1 per 1000 matches, bit-sliced.*/\1/p' <<<"$first")
printf 'per database entry: naive count_ones %d.%03d, lbssd_core::nearest %d.%03d, bit-sliced %d.%03d instructions\n' \
    $((naive / 1000)) $((naive % 1000)) $((core / 1000)) $((core % 1000)) $((sliced / 1000)) $((sliced % 1000))
