//! `lbssd train`: train an LBSSD model on a protocol's (or a user collection's) training shapes
//! with its recipe and stage the `.lbssd` file. Also [`DataSource`], what `train` and `eval`
//! read.

use super::error::{JobError, UsageError};
use super::eval::check_bits;
use crate::evaluation::dataset::Dataset;
use crate::evaluation::manifest::UserCollection;
use crate::evaluation::protocol::Protocol;
use crate::formats::atomic::Transaction;
use crate::learning::data::training_data_with;
use crate::learning::fit::{train_lbssd, TrainSummary};
use crate::learning::recipe::Recipe;
use crate::learning::train::Progress;
use std::path::PathBuf;

/// The data `lbssd train` and `lbssd eval` use.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum DataSource {
    /// A real-data protocol (`--data DIR --dataset NAME`): its split and recipe.
    Protocol {
        /// The data root.
        data: PathBuf,
        /// The protocol.
        dataset: Protocol,
    },
    /// A user's collection (`--manifest FILE`, [`UserCollection`]): trains with
    /// [`crate::learning::recipe::TrainConfig::transfer_recipe`] by default.
    UserCollection {
        /// The manifest.
        manifest: PathBuf,
    },
}

impl DataSource {
    /// The source the flags name: `--manifest FILE`, else `--data DIR` with `--dataset`.
    ///
    /// # Errors
    /// [`UsageError`] when neither `--data` nor `--manifest` is given.
    pub fn from_args(
        data: Option<PathBuf>,
        dataset: Protocol,
        manifest: Option<PathBuf>,
    ) -> Result<DataSource, UsageError> {
        match (manifest, data) {
            (Some(manifest), _) => Ok(DataSource::UserCollection { manifest }),
            (None, Some(data)) => Ok(DataSource::Protocol { data, dataset }),
            (None, None) => Err(UsageError(
                "give --data DIR (with --dataset) or --manifest FILE".into(),
            )),
        }
    }
}

/// Options of `lbssd train`.
#[derive(Clone, Debug)]
pub struct TrainOptions {
    /// The protocol or collection whose training shapes and recipe are used.
    pub source: DataSource,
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
    let (train, templates, mut cfg) = match &opts.source {
        DataSource::Protocol { data, dataset } => {
            let ds = Dataset::open(data)?;
            log("preparing spectra");
            let split = dataset.split(&ds, opts.cache.as_deref())?;
            let templates = vec![None; split.train.len()];
            (
                split.train,
                templates,
                dataset.recipe(opts.recipe, opts.bits),
            )
        }
        DataSource::UserCollection { manifest } => {
            let collection = UserCollection::load(manifest)?;
            let cfg = UserCollection::recipe(opts.recipe, opts.bits);
            log(&format!("preparing spectra of {}", collection.describe()));
            let c = UserCollection {
                test_pairs: Vec::new(),
                ..collection
            };
            let split = c.split(cfg.eigenpairs, opts.cache.as_deref())?;
            (split.split.train, split.train_templates, cfg)
        }
    };
    if let Some(p) = opts.pairs {
        cfg.pairs = p;
    }
    if let Some(e) = opts.epochs {
        cfg.epochs = e;
    }
    log("building training data");
    let data = training_data_with(&train, &templates, &cfg)?;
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
