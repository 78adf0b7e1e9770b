//! What a person sees while a job runs: the progress bar (loss, pairs/s), log lines on stderr,
//! and the `--log FILE.jsonl` training log ([`JsonlLog`]), committed with the job's outputs.

use super::args::Ui;
use super::error::{io, JobError};
use crate::formats::atomic::{AtomicFile, Transaction};
use crate::learning::train::Progress;
use indicatif::{ProgressBar, ProgressStyle};
use std::io::Write;
use std::path::{Path, PathBuf};

/// A JSON-lines training log: one object per step with the loss terms, learning rate and speed
/// (keys in this order: `model`, `epoch`, `step`, `total_steps`, `loss`, `positive`,
/// `negative`, `quantization`, `decay`, `decorrelation`, `lr`, `pairs_per_second`; a non-finite
/// number is `null`). Written like every other output: to a temporary file that is renamed into
/// place with the job's other outputs, so a failed or interrupted run leaves no partial log.
/// A write error is kept and fails the job when the log is staged: the log is never committed
/// as complete when a line is missing.
pub struct JsonlLog {
    out: AtomicFile,
    path: PathBuf,
    error: Option<std::io::Error>,
}

/// One line of the log.
#[derive(serde::Serialize)]
struct Line<'a> {
    model: &'a str,
    epoch: usize,
    step: usize,
    total_steps: usize,
    loss: f64,
    positive: f64,
    negative: f64,
    quantization: f64,
    decay: f64,
    decorrelation: f64,
    lr: f64,
    pairs_per_second: f64,
}

impl JsonlLog {
    /// Starts the log (its temporary file next to `path`).
    ///
    /// # Errors
    /// [`JobError::Io`].
    pub fn create(path: &Path) -> Result<Self, JobError> {
        let out = AtomicFile::create(path).map_err(io(path))?;
        Ok(JsonlLog {
            out,
            path: path.to_path_buf(),
            error: None,
        })
    }

    /// Appends one step. The first write error stops the log and is reported by
    /// [`JsonlLog::stage`] (training goes on; its outputs are then not committed).
    pub fn record(&mut self, label: &str, p: &Progress) {
        if self.error.is_some() {
            return;
        }
        let line = Line {
            model: label,
            epoch: p.epoch,
            step: p.step,
            total_steps: p.total_steps,
            loss: p.loss.total(),
            positive: p.loss.positive,
            negative: p.loss.negative,
            quantization: p.loss.quantization,
            decay: p.loss.decay,
            decorrelation: p.loss.decorrelation,
            lr: p.lr,
            pairs_per_second: p.pairs_per_second,
        };
        let w = self.out.writer();
        let written = serde_json::to_writer(&mut *w, &line)
            .map_err(std::io::Error::from)
            .and_then(|()| w.write_all(b"\n"));
        if let Err(e) = written {
            self.error = Some(e);
        }
    }

    /// Hands the complete log to `tx`, to be moved into place with the job's other outputs.
    ///
    /// # Errors
    /// [`JobError::Io`]: a line could not be written, or the file could not be synced.
    pub fn stage(self, tx: &mut Transaction) -> Result<(), JobError> {
        let path = self.path;
        if let Some(e) = self.error {
            return Err(io(&path)(e));
        }
        tx.adopt(self.out).map_err(io(&path))
    }
}

/// Runs `job` with a progress bar (loss, pairs/s) and log lines on stderr, unless quiet; the
/// job stages its outputs in the transaction it is given, and they are committed together with
/// the `--log` file once it succeeds (all or nothing).
///
/// # Errors
/// The job's error, the log's, or the commit's.
pub fn with_ui<T>(
    ui: &Ui,
    job: impl FnOnce(
        &mut Transaction,
        &mut dyn FnMut(&str),
        &mut dyn FnMut(&Progress),
    ) -> Result<T, JobError>,
) -> Result<T, JobError> {
    let mut jsonl = match &ui.log {
        Some(p) => Some(JsonlLog::create(p)?),
        None => None,
    };
    let bar = if ui.quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(0)
    };
    bar.set_style(
        ProgressStyle::with_template("{bar:30} {pos}/{len} steps  {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let quiet = ui.quiet;
    let log_bar = bar.clone();
    let mut log = move |s: &str| {
        if quiet {
            return;
        }
        if log_bar.is_hidden() {
            // Not a terminal (CI, a pipe): indicatif drops println, so print plainly.
            eprintln!("{s}");
        } else {
            log_bar.println(s);
        }
    };
    let mut progress = |p: &Progress| {
        if bar.length() != Some(p.total_steps as u64) {
            bar.set_length(p.total_steps as u64);
            bar.reset();
        }
        bar.set_position(p.step as u64);
        bar.set_message(format!(
            "loss {:.4}  {:.0} pairs/s",
            p.loss.total(),
            p.pairs_per_second
        ));
        if let Some(j) = jsonl.as_mut() {
            j.record("lbssd", p);
        }
    };
    let mut outputs = Transaction::new();
    let out = job(&mut outputs, &mut log, &mut progress);
    bar.finish_and_clear();
    let out = out?;
    if let Some(j) = jsonl {
        j.stage(&mut outputs)?;
    }
    outputs.commit()?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::learning::loss::LossTerms;

    fn progress(step: usize, loss: f64) -> Progress {
        Progress {
            epoch: 1,
            step,
            total_steps: 10,
            loss: LossTerms {
                positive: loss,
                ..LossTerms::default()
            },
            lr: 1e-3,
            pairs_per_second: 1234.5,
        }
    }

    /// Regression: the log was built with `format!` (no escaping) and dropped write errors.
    #[test]
    fn log_lines_are_escaped_json_and_a_write_error_fails_the_job() {
        let dir = std::env::temp_dir().join(format!("lbssd-jsonl-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("train.jsonl");
        let mut log = JsonlLog::create(&path).unwrap();
        log.record("a \"quoted\"\nlabel", &progress(1, 0.5));
        log.record("lbssd", &progress(2, f64::NAN));
        let mut tx = Transaction::new();
        log.stage(&mut tx).unwrap();
        tx.commit().unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        let lines: Vec<serde_json::Value> = text
            .lines()
            .map(|l| serde_json::from_str(l).unwrap())
            .collect();
        assert_eq!(lines.len(), 2);
        assert_eq!(lines[0]["model"], "a \"quoted\"\nlabel");
        assert_eq!(lines[0]["positive"], 0.5);
        assert_eq!(lines[1]["loss"], serde_json::Value::Null);
        assert!(text.starts_with("{\"model\":"), "{text}");

        let mut broken = JsonlLog::create(&dir.join("broken.jsonl")).unwrap();
        broken.error = Some(std::io::Error::other("disk full"));
        broken.record("lbssd", &progress(1, 0.5));
        let mut tx = Transaction::new();
        let err = broken.stage(&mut tx).unwrap_err().to_string();
        assert!(
            err.contains("broken.jsonl") && err.contains("disk full"),
            "{err}"
        );
        assert!(!dir.join("broken.jsonl").exists());
        std::fs::remove_dir_all(&dir).ok();
    }
}
