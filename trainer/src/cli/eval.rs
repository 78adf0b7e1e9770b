//! `lbssd eval`: fit the methods on a protocol's (or a user collection's) training shapes and
//! evaluate every test pair; the report, plots, models and one correspondence are staged for the
//! caller to commit.

use super::error::{io, JobError, UsageError};
use super::outputs::{save_outputs, DemoOutputs, RunOutputs};
use super::train::DataSource;
use crate::evaluation::dataset::Dataset;
use crate::evaluation::manifest::UserCollection;
use crate::evaluation::methods::MethodKind;
use crate::evaluation::runner::{run_benchmark_with, Plan};
use crate::formats::atomic::Transaction;
use crate::learning::recipe::Recipe;
use crate::learning::train::Progress;
use std::path::PathBuf;

/// `Ok` for a width the core supports (16, 32, 64, 128, 192, 256).
///
/// # Errors
/// [`UsageError`] naming `--bits`.
pub fn check_bits(bits: usize) -> Result<(), UsageError> {
    if u16::try_from(bits).is_ok_and(|b| lbssd_core::SUPPORTED_BITS.contains(&b)) {
        Ok(())
    } else {
        Err(UsageError(format!(
            "--bits {bits}: must be 16, 32, 64, 128, 192 or 256"
        )))
    }
}

/// Parses `--methods` names.
///
/// # Errors
/// [`UsageError`] naming the unknown method.
pub fn parse_methods(names: &[String]) -> Result<Vec<MethodKind>, UsageError> {
    names
        .iter()
        .map(|n| {
            MethodKind::parse(n.trim()).ok_or_else(|| {
                UsageError(format!(
                    "--methods: unknown method {n:?} (lbssd, ossd-lsh, hks-lsh, wks-lsh, hks, wks)"
                ))
            })
        })
        .collect()
}

/// Options of `lbssd eval`.
#[derive(Clone, Debug)]
pub struct EvalOptions {
    /// The protocol or collection.
    pub source: DataSource,
    /// Methods to compare.
    pub methods: Vec<MethodKind>,
    /// Bit counts for the binary methods.
    pub bits: Vec<usize>,
    /// Output folder (report, plots, models; spectra cached in `out/cache`).
    pub out: PathBuf,
    /// The LBSSD recipe.
    pub recipe: Recipe,
    /// Override the number of training pairs.
    pub pairs: Option<usize>,
    /// Override the number of epochs.
    pub epochs: Option<usize>,
    /// Seeds per randomised method (≥ 1): each is fitted with seeds `s₀ … s₀ + seeds − 1`,
    /// `s₀` the recipe's [`crate::learning::recipe::TrainConfig::seed`]; the report gives means over seeds and their
    /// min–max ([`crate::evaluation::runner::run_benchmark`], [`crate::evaluation::report::write_report`]).
    pub seeds: usize,
    /// The command line to quote in the report.
    pub command: String,
    /// The map rows (raw, refined and oriented LBSSD maps, refined WKS maps); `None`:
    /// descriptors only (`--no-maps`).
    pub maps: Option<crate::evaluation::runner::MapPlan>,
}

/// `lbssd eval`: fits the methods on the protocol's training shapes and evaluates every test
/// pair; stages the report, plots, models and one correspondence for `opts.out` in `outputs`
/// (nothing appears until the caller commits it). The spectrum cache (`opts.out/cache`) is not
/// an output: it is written as it fills.
///
/// # Errors
/// Any [`JobError`]; [`JobError::Usage`] for an unsupported dataset or width, or
/// `opts.seeds = 0`.
pub fn eval(
    opts: &EvalOptions,
    outputs: &mut Transaction,
    log: &mut dyn FnMut(&str),
    progress: &mut dyn FnMut(&Progress),
) -> Result<DemoOutputs, JobError> {
    if opts.seeds == 0 {
        return Err(UsageError(
            "--seeds 0: must be at least 1 (each randomised method is fitted once per seed)".into(),
        )
        .into());
    }
    for &b in &opts.bits {
        check_bits(b)?;
    }
    let collection = match &opts.source {
        DataSource::UserCollection { manifest } => Some(UserCollection::load(manifest)?),
        DataSource::Protocol { .. } => None,
    };
    outputs.create_dir_all(&opts.out).map_err(io(&opts.out))?;
    let cache = opts.out.join("cache");
    let (split, templates, mut cfg, describe, title, stem) = match (&opts.source, collection) {
        (DataSource::Protocol { data, dataset }, _) => {
            let ds = Dataset::open(data)?;
            log(&format!(
                "preparing {} spectra (cached under <out>/cache)",
                dataset.title()
            ));
            let split = dataset.split(&ds, Some(&cache))?;
            let templates = (vec![None; split.train.len()], vec![None; split.test.len()]);
            let describe = dataset.describe(&split);
            let cfg = dataset.recipe(opts.recipe, 32);
            (
                split,
                templates,
                cfg,
                describe,
                dataset.title().to_string(),
                dataset.stem().to_string(),
            )
        }
        (DataSource::UserCollection { .. }, Some(c)) => {
            log(&format!(
                "preparing spectra of {} (cached under <out>/cache)",
                c.describe()
            ));
            let cfg = UserCollection::recipe(opts.recipe, 32);
            let s = c.split(cfg.eigenpairs, Some(&cache))?;
            let title = format!("Collection {}", c.name);
            (
                s.split,
                (s.train_templates, s.test_templates),
                cfg,
                c.describe(),
                title,
                c.name,
            )
        }
        (DataSource::UserCollection { .. }, None) => unreachable!("loaded above"),
    };
    if let Some(p) = opts.pairs {
        cfg.pairs = p;
    }
    if let Some(e) = opts.epochs {
        cfg.epochs = e;
    }
    let plan = Plan {
        train: &split.train,
        test: &split.test,
        pairs: &split.pairs,
        methods: &opts.methods,
        bits: &opts.bits,
        cfg: &cfg,
        seeds: opts.seeds,
        samples: 1000,
        maps: opts.maps,
    };
    let bench = run_benchmark_with(&plan, (&templates.0, &templates.1), log, progress)?;
    let seeds = if opts.seeds > 1 {
        format!(
            "; every randomised method fitted with seeds {}–{}, the real-valued ones once; \
             models and the correspondence are seed {}'s",
            cfg.seed,
            cfg.seed + opts.seeds as u64 - 1,
            cfg.seed
        )
    } else {
        String::new()
    };
    let preamble = format!(
        "Produced by `{}` ({}; {:?} recipe, {} training pairs, {} epochs{seeds}).",
        opts.command, describe, opts.recipe, cfg.pairs, cfg.epochs
    );
    save_outputs(
        outputs,
        (&opts.out, &stem),
        &RunOutputs {
            title: &title,
            preamble: &preamble,
            results: &bench.results,
            maps: &bench.maps,
            fitted: &bench.fitted,
            pair: (&split.test[split.pairs[0].0], &split.test[split.pairs[0].1]),
        },
    )
}
