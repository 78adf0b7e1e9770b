//! lbssd firmware for a Cortex-M4F with 512 KiB flash and 64 KiB RAM, run under QEMU
//! (`qemu-system-arm -machine mps2-an386 -cpu cortex-m4 -semihosting-config enable=on,...`).
//!
//! It runs [`lbssd_firmware_sim::app::run`] on the model, database and query rows embedded in
//! flash by `build.rs`, prints the results, the memory budget (static RAM, the stack high-water
//! mark from the painted stack, flash per component) and the instruction counts, and exits
//! through semihosting: status 0 only when every descriptor and match equals the host's; 1 on any
//! mismatch, error, panic or hard fault.
//!
//! This crate is the thin device layer: the clock, the output channel, the fault handlers and the
//! few `unsafe` reads of linker symbols and painted RAM. The loop itself is safe, shared code.
#![no_std]
#![no_main]
#![deny(missing_docs)]

use core::fmt::Write;
use core::ptr::addr_of;
use core::sync::atomic::{AtomicU32, Ordering};

use cortex_m::peripheral::syst::SystClkSource;
use cortex_m::peripheral::{DWT, SYST};
use cortex_m_rt::{entry, exception, ExceptionFrame};
use cortex_m_semihosting::{debug, hio};
use lbssd_firmware_sim::app::{self, Clock, Expected, Inputs, Workspace, WORKSPACE_BYTES};
use lbssd_firmware_sim::limits::{FLASH_BYTES, RAM_BYTES};
use lbssd_firmware_sim::line::LineBuffer;

/// The test data generated on the host by `build.rs` (`lbssd_firmware_sim::testdata`).
mod data {
    use lbssd_core::Match;
    include!(concat!(env!("OUT_DIR"), "/data.rs"));
}

/// The loop's working memory: in `.bss`, so it counts as static RAM, not stack.
static mut WORKSPACE: Workspace = Workspace::new();

/// SysTick wrap-arounds since the clock started (the counter is 24 bits wide).
static SYSTICK_WRAPS: AtomicU32 = AtomicU32::new(0);

/// SysTick reload: the full 24-bit range.
const SYSTICK_RELOAD: u32 = 0x00ff_ffff;
/// QEMU clocks the mps2-an386 CPU (and SysTick on the processor clock) at 25 MHz: 40 ns a tick.
/// Under `-icount shift=0` an instruction takes 1 ns of virtual time, so a tick is 40
/// instructions. The calibration loop in `main` checks this.
const INSTRUCTIONS_PER_TICK: u64 = 40;

#[exception]
fn SysTick() {
    SYSTICK_WRAPS.fetch_add(1, Ordering::Relaxed);
}

/// An instruction counter built on SysTick (QEMU does not model the DWT cycle counter).
struct SysTickClock;

impl SysTickClock {
    fn start(mut syst: SYST) -> Self {
        syst.set_clock_source(SystClkSource::Core);
        syst.set_reload(SYSTICK_RELOAD);
        syst.clear_current();
        syst.enable_interrupt();
        syst.enable_counter();
        // Clearing leaves the counter at 0 until its first reload (one tick later), which raises
        // no wrap exception: start counting once the reload value is in.
        while SYST::get_current() == 0 {}
        SysTickClock
    }

    fn ticks(&self) -> u64 {
        loop {
            let before = SYSTICK_WRAPS.load(Ordering::Relaxed);
            let current = SYST::get_current();
            let after = SYSTICK_WRAPS.load(Ordering::Relaxed);
            if before == after {
                let elapsed = u64::from(SYSTICK_RELOAD - current);
                return u64::from(before) * (u64::from(SYSTICK_RELOAD) + 1) + elapsed;
            }
        }
    }
}

impl Clock for SysTickClock {
    fn instructions(&mut self) -> Option<u64> {
        Some(self.ticks() * INSTRUCTIONS_PER_TICK)
    }
}

/// Runs exactly `2 · n` instructions (`subs` + `bne` per iteration) plus a few.
#[inline(never)]
fn spin(n: u32) {
    // SAFETY: a register-only countdown loop; touches no memory and no stack.
    unsafe {
        core::arch::asm!(
            "2:",
            "subs {0}, #1",
            "bne 2b",
            inout(reg) n.max(1) => _,
            options(nomem, nostack),
        );
    }
}

fn stdout_line(bytes: &[u8]) {
    if let Ok(mut out) = hio::hstdout() {
        let _ = out.write_all(bytes);
    }
}

fn exit(pass: bool) -> ! {
    debug::exit(if pass {
        debug::EXIT_SUCCESS
    } else {
        debug::EXIT_FAILURE
    });
    // Only reached when no debugger answers the exit call: stop here.
    loop {
        cortex_m::asm::wfi();
    }
}

extern "C" {
    static __sdata: u32;
    static __edata: u32;
    static __sbss: u32;
    static __ebss: u32;
    static __stext: u32;
    static __etext: u32;
    static __srodata: u32;
    static __erodata: u32;
    static _stack_start: u32;
    static _stack_end: u32;
}

/// Address of a linker symbol.
macro_rules! sym {
    ($s:ident) => {
        // Taking the address of an extern static reads nothing (and needs no `unsafe`).
        addr_of!($s) as usize
    };
}

/// Bytes of the stack that were ever written since reset: cortex-m-rt (feature `paint-stack`)
/// fills `_stack_end .. _stack_start` with `STACK_PAINT_VALUE` before `main`; the lowest word
/// that no longer holds it marks the deepest the stack went.
fn stack_high_water() -> usize {
    let (bottom, top) = (sym!(_stack_end), sym!(_stack_start));
    let mut addr = bottom;
    while addr < top {
        // SAFETY: `addr` is a word-aligned address inside the stack region (RAM), below the
        // current stack pointer's frames or within them; reading it has no side effect.
        let word = unsafe { core::ptr::read_volatile(addr as *const u32) };
        if word != cortex_m_rt::STACK_PAINT_VALUE {
            break;
        }
        addr += 4;
    }
    top - addr
}

#[entry]
fn main() -> ! {
    let mut out = LineBuffer::new(stdout_line);
    let Some(mut cp) = cortex_m::Peripherals::take() else {
        let _ = writeln!(out, "error: core peripherals already taken");
        exit(false);
    };

    // QEMU models no DWT cycle counter on this machine: check, and say so.
    cp.DCB.enable_trace();
    cp.DWT.enable_cycle_counter();
    let c0 = DWT::cycle_count();
    spin(1000);
    let c1 = DWT::cycle_count();
    let _ = writeln!(
        out,
        "clock: DWT CYCCNT {} ({} -> {} over a 2000-instruction loop); using SysTick",
        if c1 != c0 { "counts" } else { "does not count" },
        c0,
        c1
    );

    let mut clock = SysTickClock::start(cp.SYST);
    let spins: u32 = 1_000_000;
    let t0 = clock.ticks();
    spin(spins);
    let t1 = clock.ticks();
    let measured = (t1 - t0) * INSTRUCTIONS_PER_TICK;
    let _ = writeln!(
        out,
        "clock check: a {}-instruction loop measured {} SysTick ticks = {} instructions \
         (valid under -icount shift=0)",
        2 * u64::from(spins),
        t1 - t0,
        measured
    );

    let inputs = Inputs {
        model: &data::MODEL,
        model_int8: &data::MODEL_INT8,
        eigenvalues: &data::EIGENVALUES,
        rows: &data::ROWS,
        db: &data::DB,
        db_int8: &data::DB_INT8,
        db_sliced: &data::DB_SLICED,
        targets: &data::TARGETS,
        expected: Expected {
            codes: &data::EXPECTED_CODES,
            top1: &data::EXPECTED_TOP1,
            topk: &data::EXPECTED_TOPK,
            int8_codes: &data::EXPECTED_INT8_CODES,
            int8_top1: &data::EXPECTED_INT8_TOP1,
            int8_topk: &data::EXPECTED_INT8_TOPK,
        },
    };
    // SAFETY: the only reference to WORKSPACE ever made; `main` never returns and no interrupt
    // handler touches it.
    let ws = unsafe { &mut *core::ptr::addr_of_mut!(WORKSPACE) };
    let result = app::run(&inputs, ws, &mut out, &mut clock);

    let data_bytes = sym!(__edata) - sym!(__sdata);
    let bss_bytes = sym!(__ebss) - sym!(__sbss);
    let stack_room = sym!(_stack_start) - sym!(_stack_end);
    let _ = writeln!(
        out,
        "memory RAM: {} B budget; static {} B (.data {} + .bss {}, of which workspace {}); \
         stack room {} B; stack high-water {} B",
        RAM_BYTES,
        data_bytes + bss_bytes,
        data_bytes,
        bss_bytes,
        WORKSPACE_BYTES,
        stack_room,
        stack_high_water()
    );
    let text = sym!(__etext) - sym!(__stext);
    let rodata = sym!(__erodata) - sym!(__srodata);
    let vectors = sym!(__stext);
    let model = core::mem::size_of_val(&data::MODEL);
    let model_int8 = core::mem::size_of_val(&data::MODEL_INT8);
    let db = core::mem::size_of_val(&data::DB);
    let db_int8 = core::mem::size_of_val(&data::DB_INT8);
    let db_sliced = core::mem::size_of_val(&data::DB_SLICED);
    let vectors_data = core::mem::size_of_val(&data::EIGENVALUES)
        + core::mem::size_of_val(&data::ROWS)
        + core::mem::size_of_val(&data::TARGETS)
        + core::mem::size_of_val(&data::EXPECTED_CODES)
        + core::mem::size_of_val(&data::EXPECTED_TOP1)
        + core::mem::size_of_val(&data::EXPECTED_TOPK)
        + core::mem::size_of_val(&data::EXPECTED_INT8_CODES)
        + core::mem::size_of_val(&data::EXPECTED_INT8_TOP1)
        + core::mem::size_of_val(&data::EXPECTED_INT8_TOPK);
    let _ = writeln!(
        out,
        "memory flash: {} B budget; used {} B = vector table {} + code {} + model {} + \
         int8 model {} + database {} + int8 database {} + bit-sliced database {} + \
         test vectors {} + other rodata {} + .data image {}",
        FLASH_BYTES,
        vectors + text + rodata + data_bytes,
        vectors,
        text,
        model,
        model_int8,
        db,
        db_int8,
        db_sliced,
        vectors_data,
        rodata.saturating_sub(model + model_int8 + db + db_int8 + db_sliced + vectors_data),
        data_bytes
    );

    match result {
        Ok(outcome) => {
            out.flush();
            exit(outcome.passed())
        }
        Err(e) => {
            let _ = writeln!(out, "error: {e}");
            out.flush();
            exit(false)
        }
    }
}

#[exception]
unsafe fn HardFault(frame: &ExceptionFrame) -> ! {
    let mut out = LineBuffer::new(stdout_line);
    let _ = writeln!(out, "HardFault at pc {:#010x}", frame.pc());
    exit(false)
}

#[panic_handler]
fn panic(info: &core::panic::PanicInfo<'_>) -> ! {
    let mut out = LineBuffer::new(stdout_line);
    let _ = writeln!(out, "panic: {info}");
    exit(false)
}
