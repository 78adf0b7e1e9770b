//! The crate's one clock: wall seconds for diagnostics (timings in results), never inputs to a
//! computation. On `wasm32-unknown-unknown`, where `std::time::Instant::now` panics, it reads 0.

/// Seconds since [`Stopwatch::start`], or 0 where the platform has no clock.
pub(crate) struct Stopwatch(
    #[cfg(not(all(target_arch = "wasm32", target_os = "unknown")))] std::time::Instant,
);

impl Stopwatch {
    /// A stopwatch started now.
    pub(crate) fn start() -> Self {
        Stopwatch(
            #[cfg(not(all(target_arch = "wasm32", target_os = "unknown")))]
            std::time::Instant::now(),
        )
    }

    /// Seconds since the start (0 without a clock).
    pub(crate) fn seconds(&self) -> f64 {
        #[cfg(not(all(target_arch = "wasm32", target_os = "unknown")))]
        return self.0.elapsed().as_secs_f64();
        #[cfg(all(target_arch = "wasm32", target_os = "unknown"))]
        return 0.0;
    }
}
