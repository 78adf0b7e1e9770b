//! `lbssd train`: train an LBSSD model on a protocol's training shapes with its recipe and stage
//! the `.lbssd` file.

use super::error::JobError;
use super::eval::check_bits;
use crate::evaluation::dataset::Dataset;
use crate::evaluation::protocol::Protocol;
use crate::formats::atomic::Transaction;
use crate::learning::data::training_data;
use crate::learning::fit::{train_lbssd, TrainSummary};
use crate::learning::recipe::Recipe;
use crate::learning::train::Progress;
use std::path::PathBuf;

/// Options of `lbssd train`.
#[derive(Clone, Debug)]
pub struct TrainOptions {
    /// The data root.
    pub data: PathBuf,
    /// The protocol whose training shapes and recipe are used.
    pub dataset: Protocol,
    /// Descriptor bits.
    pub bits: usize,
    /// The recipe.
    pub recipe: Recipe,
    /// Override the number of training pairs.
    pub pairs: Option<usize>,
    /// Override the number of epochs.
    pub epochs: Option<usize>,
    /// Where the model goes.
    pub output: PathBuf,
    /// Spectrum cache folder.
    pub cache: Option<PathBuf>,
    /// Write int8 weights ([`crate::formats::model::quantize_bytes`]) instead of `f32`.
    pub int8: bool,
}

/// `lbssd train`: trains an LBSSD model on the protocol's training shapes and stages it in
/// `outputs` (it appears when the caller commits).
///
/// # Errors
/// Any [`JobError`]; [`JobError::Usage`] for an unsupported dataset or width.
pub fn train(
    opts: &TrainOptions,
    outputs: &mut Transaction,
    log: &mut dyn FnMut(&str),
    progress: &mut dyn FnMut(&Progress),
) -> Result<TrainSummary, JobError> {
    check_bits(opts.bits)?;
    let dataset = opts.dataset;
    let ds = Dataset::open(&opts.data)?;
    log("preparing spectra");
    let split = dataset.split(&ds, opts.cache.as_deref())?;
    let mut cfg = dataset.recipe(opts.recipe, opts.bits);
    if let Some(p) = opts.pairs {
        cfg.pairs = p;
    }
    if let Some(e) = opts.epochs {
        cfg.epochs = e;
    }
    log("building training data");
    let data = training_data(&split.train, &cfg)?;
    let (model, summary) = train_lbssd(&data, &cfg, progress);
    // Training stops early when interrupted: never save that model.
    crate::geometry::interrupt::check()?;
    if opts.int8 {
        model.stage_int8(outputs, &opts.output)?;
    } else {
        model.stage(outputs, &opts.output)?;
    }
    log(&format!(
        "trained {}{} ({} pairs, {:.1} s)",
        opts.output.display(),
        if opts.int8 { ", int8 weights" } else { "" },
        summary.pairs,
        summary.seconds
    ));
    Ok(summary)
}
