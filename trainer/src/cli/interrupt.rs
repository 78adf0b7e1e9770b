//! SIGINT (Ctrl-C): the first asks the running job to stop ([`crate::geometry::interrupt`]'s flag,
//! polled by the eigensolver, training and evaluation loops, so the job unwinds without writing
//! its outputs); the second exits at once after removing the temporary files of writes in
//! progress ([`crate::formats::atomic::remove_pending`]).

use super::error::EXIT_INTERRUPTED;

/// Installs the handler (a warning on stderr if the platform refuses it: Ctrl-C then stops the
/// process at once, as without a handler).
pub fn install_sigint_handler() {
    let installed = ctrlc::set_handler(|| {
        if crate::geometry::interrupt::requested() {
            crate::formats::atomic::remove_pending();
            std::process::exit(i32::from(EXIT_INTERRUPTED));
        }
        crate::geometry::interrupt::request();
        eprintln!("lbssd: interrupted, stopping (Ctrl-C again quits at once)");
    });
    if let Err(e) = installed {
        eprintln!("lbssd: warning: no SIGINT handler ({e}); Ctrl-C stops the process at once");
    }
}
