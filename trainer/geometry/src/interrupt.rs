//! Cooperative interruption: a process-wide flag that a host (the `lbssd` binary on SIGINT, a
//! Python caller on `KeyboardInterrupt`) sets and that the long loops poll (eigensolver
//! iterations and heat-method batches here; training batches and evaluation pairs in the
//! trainer).
//!
//! A loop that sees the flag stops and returns its own `Interrupted` error (for example
//! [`crate::eigen::EigenError::Interrupted`]), which unwinds like any other error: no output is
//! renamed into place, and the temporary files of writes in progress are removed by the
//! trainer's atomic writer (`lbssd_trainer::formats::atomic`). Library users who never call
//! [`request`] are unaffected (one relaxed atomic load per poll).

use std::sync::atomic::{AtomicBool, Ordering};

static REQUESTED: AtomicBool = AtomicBool::new(false);

/// The error of an interrupted job.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[error("interrupted")]
pub struct Interrupted;

/// Asks every polling loop to stop (called from the SIGINT handler; async-signal-safe work only:
/// one atomic store).
pub fn request() {
    REQUESTED.store(true, Ordering::SeqCst);
}

/// Whether [`request`] has been called.
pub fn requested() -> bool {
    REQUESTED.load(Ordering::Relaxed)
}

/// `Err(Interrupted)` once [`request`] has been called.
///
/// # Errors
/// [`Interrupted`].
pub fn check() -> Result<(), Interrupted> {
    if requested() {
        Err(Interrupted)
    } else {
        Ok(())
    }
}

/// Clears the flag (tests that run several jobs in one process).
pub fn reset() {
    REQUESTED.store(false, Ordering::SeqCst);
}
