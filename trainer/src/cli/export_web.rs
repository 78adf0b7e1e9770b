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

/// The pack's file name in the output folder.
const PACK: &str = "demo.lbssdweb";
/// The native results' file name.
const EXPECTED: &str = "expected.json";
/// The packed model's file name.
const MODEL: &str = "model.lbssd";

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
    // The outputs are checked before the minute of training: a folder where a file goes (or a
    // file where the folder goes) is refused now, naming it, with nothing written.
    for (path, want_dir) in [
        (dir.to_path_buf(), true),
        (dir.join(PACK), false),
        (dir.join(EXPECTED), false),
        (dir.join(MODEL), false),
    ] {
        if let Ok(m) = std::fs::metadata(&path) {
            if m.is_dir() != want_dir {
                let what = if want_dir { "not a folder" } else { "a folder" };
                return Err(io(&path)(std::io::Error::other(format!(
                    "is {what}; export-web writes {PACK}, {EXPECTED} and {MODEL} into a folder"
                ))));
            }
        }
    }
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
    let pack = dir.join(PACK);
    tx.write_bytes(&pack, &bytes).map_err(io(&pack))?;
    let expected = dir.join(EXPECTED);
    tx.write_bytes(&expected, d.expected_json().as_bytes())
        .map_err(io(&expected))?;
    // The packed model on its own, for the CLI (`lbssd match --model web/demo/model.lbssd`).
    let model = dir.join(MODEL);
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
