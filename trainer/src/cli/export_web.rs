//! `lbssd export-web`: the browser demo's pack (`demo.lbssdweb`: a trained model, two test
//! shapes of its protocol, their spectra and ground truth) and the native results the browser
//! test checks the page against (`expected.json`), and the packed model alone (`model.lbssd`),
//! written together.

use super::error::{io, JobError};
use super::eval::check_bits;
use crate::evaluation::web_demo::{build, DemoError, WebDemoSource};
use crate::formats::atomic::Transaction;
use crate::learning::train::Progress;
use std::path::Path;

/// Builds the demo pack into `dir`: without `data` from `lbssd demo`'s procedural protocol,
/// with it from the SCAPE protocol (never to be redistributed); LBSSD at `bits` bits.
///
/// # Errors
/// [`super::error::UsageError`] for an unsupported width; the protocol's errors;
/// [`JobError::Io`] naming the file that could not be written.
pub fn run(
    dir: &Path,
    data: Option<&Path>,
    bits: usize,
    log: &mut dyn FnMut(&str),
    progress: &mut dyn FnMut(&Progress),
) -> Result<(), JobError> {
    check_bits(bits)?;
    let source = match data {
        None => WebDemoSource::Procedural,
        Some(root) => WebDemoSource::Scape {
            data: root.to_path_buf(),
            cache: Path::new("out").join("cache"),
        },
    };
    let d = build(&source, bits, log, progress)?;
    let bytes = d.pack.to_bytes().map_err(DemoError::from)?;
    crate::geometry::interrupt::check()?;
    // Both files or neither: the page and its browser test read them as a pair.
    let mut tx = Transaction::new();
    tx.create_dir_all(dir).map_err(io(dir))?;
    let pack = dir.join("demo.lbssdweb");
    tx.write_bytes(&pack, &bytes).map_err(io(&pack))?;
    let expected = dir.join("expected.json");
    tx.write_bytes(&expected, d.expected_json().as_bytes())
        .map_err(io(&expected))?;
    // The packed model on its own, for the CLI (`lbssd match --model web/demo/model.lbssd`).
    let model = dir.join("model.lbssd");
    tx.write_bytes(&model, &d.pack.model).map_err(io(&model))?;
    tx.commit()?;
    let o = &d.outcome;
    println!(
        "{}: {} bytes, {} + {} vertices; this pair: hit@1% {:.1}%, top-1 {:.1}%, {} mutual; the protocol's {} test pairs: hit@1% {:.1}%, Fig5 {:.1}",
        pack.display(),
        bytes.len(),
        o.codes[0].len(),
        o.codes[1].len(),
        100.0 * o.hit1,
        100.0 * o.top1,
        o.mutual,
        d.expected.pairs,
        100.0 * d.expected.hit1,
        d.expected.fig5
    );
    Ok(())
}
