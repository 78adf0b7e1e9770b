#!/usr/bin/env bash
# Builds the lbssd Cortex-M4 firmware (release), checks that it fits the device (512 KiB flash,
# 64 KiB RAM), runs it under QEMU (mps2-an386, -icount shift=0) with a timeout, checks its exit
# status and that its descriptors and matches are the host core's (line by line against
# `fw-expect`), and prints the memory report. Installs what it needs when missing (as root).
#
#   firmware-sim/run.sh            build, lint, run, check, report
#   FIRMWARE_SKIP_LINT=1 run.sh    skip rustfmt/clippy of the firmware crate
#
# Output of the firmware run: firmware-sim/mcu/target/firmware-output.txt
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/.." && pwd)"
target=thumbv7em-none-eabihf
mcu="$here/mcu"
elf="$mcu/target/$target/release/lbssd-firmware"
output="$mcu/target/firmware-output.txt"
flash_budget=$((512 * 1024))
ram_budget=$((64 * 1024))

say() { printf '==> firmware-sim: %s\n' "$*"; }
die() { printf 'firmware-sim: error: %s\n' "$*" >&2; exit 1; }

# --- tools -------------------------------------------------------------------------------------
rustup target list --installed | grep -qx "$target" || rustup target add "$target"
need_apt=()
command -v qemu-system-arm >/dev/null || need_apt+=(qemu-system-arm)
command -v readelf >/dev/null || need_apt+=(binutils)
if ((${#need_apt[@]})); then
    [[ $(id -u) -eq 0 ]] || die "missing ${need_apt[*]}: install them (apt-get install ${need_apt[*]}) or run as root"
    say "installing ${need_apt[*]}"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq >/dev/null
    apt-get install -y -qq --no-install-recommends "${need_apt[@]}" >/dev/null
fi

# --- build -------------------------------------------------------------------------------------
say "building the firmware (release, $target)"
(cd "$mcu" && cargo build --quiet --release --target "$target")
if [[ -z "${FIRMWARE_SKIP_LINT:-}" ]]; then
    (cd "$mcu" && cargo fmt --check && cargo clippy --quiet --release --target "$target" -- -D warnings)
fi
say "computing the expected results on the host (fw-expect)"
expected="$(cd "$root" && cargo run --quiet -p lbssd-firmware-sim --bin fw-expect)"

# --- fit (the linker already refuses to overflow; this is the report) ---------------------------
# Allocated sections: those below 0x2000_0000 are flash, those at or above are RAM; .data takes
# both (its initial image is in flash).
sections() { # name address size, for every allocated section of the ELF (sizes in bytes)
    readelf -W -S "$elf" | sed -n 's/^ *\[ *[0-9]*\] *//p' | while read -r name _type addr _off size _es flags _rest; do
        if [[ $flags == *A* ]]; then printf '%s %d %d\n' "$name" "$((16#$addr))" "$((16#$size))"; fi
    done
}
flash=0 ram=0
while read -r name addr size; do
    if ((addr < 0x20000000)); then
        flash=$((flash + size))
    else
        ram=$((ram + size))
        [[ $name == .data ]] && flash=$((flash + size))
    fi
done < <(sections)
((flash <= flash_budget)) || die "flash: $flash B > $flash_budget B"
((ram <= ram_budget)) || die "static RAM: $ram B > $ram_budget B"

# --- run -----------------------------------------------------------------------------------------
say "running under QEMU (mps2-an386, cortex-m4, -icount shift=0, timeout 120 s)"
status=0
timeout 120 qemu-system-arm -machine mps2-an386 -cpu cortex-m4 -nographic \
    -semihosting-config enable=on,target=native -icount shift=0 \
    -kernel "$elf" >"$output" 2>&1 || status=$?
if ((status != 0)); then
    cat "$output" >&2
    ((status == 124)) && die "QEMU timed out"
    die "firmware exited with status $status"
fi
grep -q '^result .*: PASS$' "$output" || { cat "$output" >&2; die "firmware did not report PASS"; }
if ! diff -u <(printf '%s\n' "$expected") <(grep '^q ' "$output") >"$output.diff"; then
    cat "$output.diff" >&2
    die "firmware results differ from the host core's (fw-expect)"
fi
queries=$(grep -c '^q ' "$output")
((queries > 0)) || die "firmware printed no results"

# --- report --------------------------------------------------------------------------------------
say "firmware agrees with the host core on all $queries queries (descriptors, top-1, top-5)"
grep -E '^(clock|result|int8|memory)' "$output"
say "ELF: $flash B of $flash_budget B flash, $ram B of $ram_budget B static RAM ($(basename "$elf"))"
sections | while read -r name addr size; do printf '    %-14s %8d B at 0x%08x\n' "$name" "$size" "$addr"; done
say "OK"
