//! Progress reports of the eigensolver: a process-wide reporter that a host installs (the
//! browser's geometry module forwards each report to its Web Worker, which posts it to the page)
//! and that [`crate::eigen::solve`] calls as its Lanczos runs grow their bases, and
//! [`crate::refine::zoomout()`] after each refinement step.
//!
//! Reports are observations only: nothing the solver computes depends on whether a reporter is
//! installed or what it does, so results are bit-identical with and without one (checked by
//! `tests/progress.rs`). Without a reporter a report costs one uncontended read lock per Lanczos
//! block (16 operator columns by default), nothing next to the block's work.
//!
//! A reporter is a plain `fn` (no captured state, so it can be stored process-wide); it runs on
//! the thread doing the work, which with spectrum slicing (the `parallel` feature, two or more
//! threads) is a rayon worker, so it must not block.

use std::sync::RwLock;

/// What the solver is doing when it reports.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stage {
    /// Factoring `L − σM` (sparse Cholesky) for a Lanczos run; `done = 0`, `total = 1`.
    Factor,
    /// A Lanczos run grows its Krylov basis: `done` columns of at most `total` before a thick
    /// restart; [`Progress::converged`] of [`Progress::wanted`] pairs had converged at the last
    /// convergence test.
    Lanczos,
    /// The wanted pairs converged: the final refinement and Rayleigh–Ritz step with `(L, M)`
    /// runs (`done = 0`, `total = 1`).
    Refine,
    /// ZoomOut map refinement ([`crate::refine::zoomout()`]): `done` of `total` steps finished
    /// (the schedule's basis sizes, plus the final map of every vertex when the iterations ran
    /// on a sample); `converged` / `wanted`: the current / last basis size.
    ZoomOut,
}

impl Stage {
    /// A stable small integer for hosts that pass reports across an FFI boundary: 0 factor,
    /// 1 Lanczos, 2 refine, 3 ZoomOut.
    pub fn code(self) -> u32 {
        match self {
            Stage::Factor => 0,
            Stage::Lanczos => 1,
            Stage::Refine => 2,
            Stage::ZoomOut => 3,
        }
    }
}

/// One progress report.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Progress {
    /// What is running.
    pub stage: Stage,
    /// Work done in this stage (Lanczos: basis columns built since the start or the last restart).
    pub done: usize,
    /// The stage's bound on `done` (Lanczos: the basis size at which the run restarts).
    pub total: usize,
    /// Wanted pairs converged at the last convergence test of this run (0 before the first).
    pub converged: usize,
    /// Pairs this run must converge (`k` for the plain solve, a slice's share with slicing).
    pub wanted: usize,
    /// Thick restarts so far in this run.
    pub restarts: usize,
}

static REPORTER: RwLock<Option<fn(&Progress)>> = RwLock::new(None);

/// Installs `reporter` (or removes it with `None`); it receives every later report of every
/// thread until replaced.
pub fn set_reporter(reporter: Option<fn(&Progress)>) {
    // A poisoned lock only means a reporter panicked earlier; the slot itself is still valid.
    let mut slot = REPORTER.write().unwrap_or_else(|e| e.into_inner());
    *slot = reporter;
}

/// Sends `p` to the installed reporter, if any.
pub(crate) fn report(p: Progress) {
    let reporter = *REPORTER.read().unwrap_or_else(|e| e.into_inner());
    if let Some(f) = reporter {
        f(&p);
    }
}
