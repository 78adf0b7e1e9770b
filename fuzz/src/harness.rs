//! The stable harness: replay a corpus, and run fixed-seed mutations of it, catching panics.

use crate::mutate::Mutator;
use crate::Target;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// An input that made a target panic.
#[derive(Clone, Debug)]
pub struct Crash {
    /// The target.
    pub target: &'static str,
    /// The input.
    pub input: Vec<u8>,
    /// The panic message.
    pub message: String,
}

/// What a run did.
#[derive(Clone, Debug, Default)]
pub struct Outcome {
    /// Inputs executed.
    pub executions: u64,
    /// Inputs that panicked (at most the first 10 are kept).
    pub crashes: Vec<Crash>,
    /// Wall time.
    pub elapsed: Duration,
}

/// The files of a corpus folder, sorted by name so replays are deterministic; a missing folder
/// is an empty corpus.
///
/// # Errors
/// The I/O error of listing or reading the folder.
pub fn load_dir(dir: &Path) -> std::io::Result<Vec<(PathBuf, Vec<u8>)>> {
    let mut out = Vec::new();
    let entries = match std::fs::read_dir(dir) {
        Ok(e) => e,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(out),
        Err(e) => return Err(e),
    };
    for e in entries {
        let p = e?.path();
        if p.is_file() {
            let bytes = std::fs::read(&p)?;
            out.push((p, bytes));
        }
    }
    out.sort_by(|a, b| a.0.cmp(&b.0));
    Ok(out)
}

/// Runs `target` on `input`; the panic message if it panicked.
pub fn run_one(target: &Target, input: &[u8]) -> Option<String> {
    catch_unwind(AssertUnwindSafe(|| (target.run)(input)))
        .err()
        .map(|p| {
            p.downcast_ref::<String>()
                .cloned()
                .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_else(|| "non-string panic".into())
        })
}

fn record(out: &mut Outcome, target: &Target, input: &[u8], message: Option<String>) {
    out.executions += 1;
    if let Some(message) = message {
        if out.crashes.len() < 10 {
            out.crashes.push(Crash {
                target: target.name,
                input: input.to_vec(),
                message,
            });
        }
    }
}

/// Runs every input of `corpus` once.
pub fn replay(target: &Target, corpus: &[Vec<u8>]) -> Outcome {
    let t = Instant::now();
    let mut out = Outcome::default();
    for input in corpus {
        let m = run_one(target, input);
        record(&mut out, target, input, m);
    }
    out.elapsed = t.elapsed();
    out
}

/// Runs `iterations` mutants of `corpus` (each a corpus entry mutated one to four times) with
/// the mutator seeded by `seed`, stopping early after `budget` if one is given. Without a budget
/// the run is fully deterministic.
pub fn mutate(
    target: &Target,
    corpus: &[Vec<u8>],
    seed: u64,
    iterations: u64,
    budget: Option<Duration>,
) -> Outcome {
    let t = Instant::now();
    let mut out = Outcome::default();
    let mut m = Mutator::new(seed);
    let empty = [Vec::new()];
    let corpus = if corpus.is_empty() {
        &empty[..]
    } else {
        corpus
    };
    for i in 0..iterations {
        if i % 256 == 0 && budget.is_some_and(|b| t.elapsed() >= b) {
            break;
        }
        let mut input = corpus[m.below(corpus.len())].clone();
        m.mutate(&mut input, corpus, target.text, target.max_len);
        let msg = run_one(target, &input);
        record(&mut out, target, &input, msg);
    }
    out.elapsed = t.elapsed();
    out
}

/// The `fuzz/` folder of this crate (corpus and regression inputs live under it).
pub fn fuzz_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The seed corpus of `target` plus its pinned crash inputs (`fuzz/regressions/<target>/`).
///
/// # Errors
/// As [`load_dir`].
pub fn corpus_of(target: &Target) -> std::io::Result<Vec<Vec<u8>>> {
    let root = fuzz_dir();
    let mut all = load_dir(&root.join("corpus").join(target.name))?;
    all.extend(load_dir(&root.join("regressions").join(target.name))?);
    Ok(all.into_iter().map(|(_, b)| b).collect())
}
