//! The core clock, measured: a chain of dependent register-to-register 64-bit additions retires
//! one addition per cycle on x86-64 cores (register operands, because recent cores fold
//! additions of immediates in the renamer and run such chains faster than one per cycle), so
//! additions per second is cycles per second. This is the clock the benchmark thread actually gets (turbo included, minus any time
//! other processes take from it); the kernel's nominal `cpu MHz` is reported next to it.

use std::time::Instant;

/// Additions per timed run.
#[cfg(target_arch = "x86_64")]
const ADDS: u64 = 200_000_000;

/// The measured clock in Hz (the best of `runs` timings of a fixed number of dependent additions), or
/// `None` on targets without the timing loop (then the nominal clock is the only figure).
pub fn measured_hz(runs: usize) -> Option<f64> {
    #[cfg(target_arch = "x86_64")]
    {
        let mut best = f64::INFINITY;
        for _ in 0..runs.max(1) {
            let t = Instant::now();
            let x = dependent_adds(ADDS / 10);
            let s = t.elapsed().as_secs_f64();
            std::hint::black_box(x);
            best = best.min(s);
        }
        Some(ADDS as f64 / best)
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        let _ = (runs, Instant::now());
        None
    }
}

/// `10 · iterations` additions, each depending on the previous one (the loop counter runs on
/// another port in parallel).
#[cfg(target_arch = "x86_64")]
fn dependent_adds(iterations: u64) -> u64 {
    let mut x = 0u64;
    let one = std::hint::black_box(1u64);
    let mut n = iterations;
    // SAFETY: pure register arithmetic on the two operands; no memory, no stack, flags only.
    unsafe {
        std::arch::asm!(
            "2:",
            "add {x}, {one}", "add {x}, {one}", "add {x}, {one}", "add {x}, {one}",
            "add {x}, {one}", "add {x}, {one}", "add {x}, {one}", "add {x}, {one}",
            "add {x}, {one}", "add {x}, {one}",
            "dec {n}",
            "jnz 2b",
            x = inout(reg) x,
            n = inout(reg) n,
            one = in(reg) one,
            options(nomem, nostack),
        );
    }
    std::hint::black_box(n);
    x
}

/// The kernel's nominal clock of CPU 0 in Hz (`cpu MHz` in `/proc/cpuinfo`), if readable.
pub fn nominal_hz() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/cpuinfo").ok()?;
    text.lines()
        .find(|l| l.starts_with("cpu MHz"))
        .and_then(|l| l.split(':').nth(1))
        .and_then(|v| v.trim().parse::<f64>().ok())
        .map(|mhz| mhz * 1e6)
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_measured_clock_is_plausible() {
        // Between 100 MHz and 10 GHz whatever the load: the loop cannot run faster than one
        // addition per cycle, and even a heavily shared core gets some share of a run.
        if let Some(hz) = super::measured_hz(2) {
            assert!((1e8..1e10).contains(&hz), "{hz}");
        }
    }
}
