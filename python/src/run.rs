//! Long calls without the GIL, on a bounded rayon pool, stoppable with Ctrl-C.
//!
//! [`detached`] runs a job on a pool of exactly `threads` workers (pools are kept per size and
//! reused), in a helper thread, while the calling thread waits **without the GIL** and wakes
//! every 50 ms to let Python check for signals. On Ctrl-C it sets the process-wide interrupt
//! flag of `lbssd_geometry::interrupt` (polled by the eigensolver, geodesics and training
//! loops), waits for the job to unwind, clears the flag and raises `KeyboardInterrupt`; no
//! output is written by an interrupted job. The flag is process-wide: every lbssd call running
//! in another Python thread at that moment is interrupted too.

use crate::errors::{Error, Kind};
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use std::collections::HashMap;
use std::sync::mpsc::{channel, RecvTimeoutError};
use std::sync::{Arc, Mutex, OnceLock};
use std::time::Duration;

static POOLS: OnceLock<Mutex<HashMap<usize, Arc<rayon::ThreadPool>>>> = OnceLock::new();

/// The thread count a `threads=` argument asks for: `None` = every core.
pub(crate) fn thread_count(threads: Option<usize>) -> Result<usize, Error> {
    match threads {
        Some(0) => Err(Error::new(
            Kind::Array,
            "threads must be at least 1 (or None for every core)",
        )),
        Some(t) => Ok(t),
        None => Ok(std::thread::available_parallelism().map_or(1, |n| n.get())),
    }
}

fn pool(threads: usize) -> PyResult<Arc<rayon::ThreadPool>> {
    let pools = POOLS.get_or_init(|| Mutex::new(HashMap::new()));
    let mut pools = pools.lock().unwrap_or_else(|e| e.into_inner());
    if let Some(p) = pools.get(&threads) {
        return Ok(Arc::clone(p));
    }
    let p = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .thread_name(|i| format!("lbssd-{i}"))
        .build()
        .map_err(|e| PyRuntimeError::new_err(format!("cannot start {threads} threads: {e}")))?;
    let p = Arc::new(p);
    pools.insert(threads, Arc::clone(&p));
    Ok(p)
}

/// Runs `job` on a pool of `threads` workers with the GIL released (see the module docs).
///
/// # Errors
/// `KeyboardInterrupt` (or whatever a signal handler raised) when interrupted; a
/// `RuntimeError` if the job panicked (a bug: please report it).
pub(crate) fn detached<T: Send>(
    py: Python<'_>,
    threads: usize,
    job: impl FnOnce() -> T + Send,
) -> PyResult<T> {
    let pool = pool(threads)?;
    let (tx, rx) = channel();
    std::thread::scope(|s| {
        s.spawn(move || {
            let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| pool.install(job)));
            let _ = tx.send(r);
        });
        let mut rx = rx;
        loop {
            let (back, got) = py.detach(move || {
                let got = rx.recv_timeout(Duration::from_millis(50));
                (rx, got)
            });
            rx = back;
            match got {
                Ok(Ok(value)) => return Ok(value),
                Ok(Err(panic)) => {
                    let what = panic
                        .downcast_ref::<String>()
                        .cloned()
                        .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
                        .unwrap_or_default();
                    return Err(PyRuntimeError::new_err(format!(
                        "internal error in lbssd (a bug, please report it): {what}"
                    )));
                }
                Err(RecvTimeoutError::Disconnected) => {
                    return Err(PyRuntimeError::new_err(
                        "internal error in lbssd: the job vanished",
                    ))
                }
                Err(RecvTimeoutError::Timeout) => {
                    if let Err(signal) = py.check_signals() {
                        lbssd_geometry::interrupt::request();
                        let (_rx, _) = py.detach(move || {
                            let got = rx.recv();
                            (rx, got.is_ok())
                        });
                        lbssd_geometry::interrupt::reset();
                        return Err(signal);
                    }
                }
            }
        }
    })
}

/// [`detached`] for calls of milliseconds (matching, encoding): the job runs on the pool with
/// the GIL released, but without the helper thread and the signal polling, whose thread
/// switches would be a visible share of such a call on a busy machine. Ctrl-C is seen when it
/// returns.
///
/// # Errors
/// A `RuntimeError` if the job panicked (a bug).
pub(crate) fn detached_short<T: Send>(
    py: Python<'_>,
    threads: usize,
    job: impl FnOnce() -> T + Send,
) -> PyResult<T> {
    let pool = pool(threads)?;
    py.detach(|| std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| pool.install(job))))
        .map_err(|_| PyRuntimeError::new_err("internal error in lbssd (a bug, please report it)"))
}
