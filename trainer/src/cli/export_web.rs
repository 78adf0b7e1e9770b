//! `lbssd export-web`: the browser demo's pack (`demo.lbssdweb`) and the native results the
//! browser test checks the page against (`expected.json`), written together.

use super::error::{io, JobError};
use crate::evaluation::web_demo::{demo, DemoParams};
use crate::formats::atomic::Transaction;
use std::path::Path;

/// Builds the demo pack (icosphere `subdivisions`, `k` eigenpairs) into `dir`.
///
/// # Errors
/// The demo's errors; [`JobError::Io`] naming the file that could not be written.
pub fn run(dir: &Path, subdivisions: u32, k: usize) -> Result<(), JobError> {
    let d = demo(&DemoParams {
        subdivisions,
        eigenpairs: k,
        ..DemoParams::default()
    })?;
    let bytes = d
        .pack
        .to_bytes()
        .map_err(crate::evaluation::web_demo::DemoError::from)?;
    // Both files or neither: the page and its browser test read them as a pair.
    let mut tx = Transaction::new();
    tx.create_dir_all(dir).map_err(io(dir))?;
    let pack = dir.join("demo.lbssdweb");
    tx.write_bytes(&pack, &bytes).map_err(io(&pack))?;
    let expected = dir.join("expected.json");
    tx.write_bytes(&expected, d.expected_json().as_bytes())
        .map_err(io(&expected))?;
    tx.commit()?;
    println!(
        "{}: {} bytes, {} + {} vertices, {} of {} top-1 matches correct, {} mutual",
        pack.display(),
        bytes.len(),
        d.codes_a.len(),
        d.codes_b.len(),
        d.correct,
        d.codes_a.len(),
        d.mutual
    );
    Ok(())
}
