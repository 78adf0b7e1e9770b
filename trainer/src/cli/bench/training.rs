//! `lbssd bench train`: pairs/s and wall time of the training recipes through the library's own
//! training functions ([`crate::learning::data::training_data`] + [`crate::learning::fit::train_lbssd`]),
//! on the SCAPE protocol's 12 training poses when the data is there, else on the procedural worm
//! demo's 8 training poses.
//!
//! "Pairs/s" counts pair-epochs: pairs × epochs / optimisation seconds. The paper reports 4.5 min
//! in Matlab for about 100k pairs.

use super::{si, BenchError, Record, Table};
use crate::cli::error::JobError;
use crate::evaluation::prepare::prepare;
use crate::geometry::spectrum::PreparedShape;
use crate::learning::data::training_data;
use crate::learning::fit::train_lbssd;
use crate::learning::recipe::{Recipe, TrainConfig};
use rayon::prelude::*;
use std::path::PathBuf;
use std::time::Instant;

/// What `lbssd bench train` runs.
#[derive(Clone, Debug, PartialEq)]
pub struct TrainBenchOptions {
    /// Use the worm demo even when SCAPE is there.
    pub demo: bool,
    /// The recipes to time.
    pub recipes: Vec<Recipe>,
    /// Descriptor bits.
    pub bits: usize,
    /// Override the recipes' pair count.
    pub pairs: Option<usize>,
    /// Override the recipes' epochs.
    pub epochs: Option<usize>,
    /// Spectrum cache for the SCAPE shapes.
    pub cache: PathBuf,
}

impl Default for TrainBenchOptions {
    fn default() -> Self {
        TrainBenchOptions {
            demo: false,
            recipes: vec![Recipe::Default, Recipe::Paper],
            bits: 32,
            pairs: None,
            epochs: None,
            cache: PathBuf::from("out/cache"),
        }
    }
}

/// Runs the benchmark; returns the Markdown report and the records.
///
/// # Errors
/// [`BenchError`] for data, spectrum or training failures.
pub fn run(
    opts: &TrainBenchOptions,
    log: &mut dyn FnMut(&str),
) -> Result<(String, Vec<Record>), BenchError> {
    let root = if opts.demo { None } else { super::data_root() };
    let mut md = String::new();
    let t0 = Instant::now();
    let (dataset, train, base): (&str, Vec<PreparedShape>, TrainConfig) = match &root {
        Some(root) => {
            log("train: preparing the SCAPE training spectra");
            let ds = crate::evaluation::dataset::Dataset::open(root).map_err(JobError::from)?;
            let split = crate::evaluation::protocol::scape(&ds, 300, Some(&opts.cache))
                .map_err(JobError::from)?;
            (
                "SCAPE (12 poses, 12,500 vertices)",
                split.train,
                TrainConfig::default_recipe(opts.bits),
            )
        }
        None => {
            md.push_str(
                "No SCAPE data (set LBSSD_DATA or put it under ../shared/data): timing the \
                 procedural worm demo instead.\n\n",
            );
            log("train: generating the worm demo's training poses");
            let demo = crate::evaluation::demo::DemoConfig::standard();
            let shapes = (0..demo.train)
                .into_par_iter()
                .map(|p| {
                    prepare(
                        &format!("worm{p}"),
                        "worm",
                        crate::geometry::shapes::worm::worm(&demo.worm, p, demo.seed),
                        demo.eigenpairs,
                        None,
                        1,
                    )
                })
                .collect::<Result<Vec<_>, _>>()
                .map_err(JobError::from)?;
            let cfg = TrainConfig {
                bits: opts.bits,
                ..demo.train_config
            };
            ("worm demo (8 poses, 1,682 vertices)", shapes, cfg)
        }
    };
    let spectra_secs = t0.elapsed().as_secs_f64();
    let mut table = Table::new(&[
        "data",
        "recipe",
        "bits",
        "pairs",
        "epochs",
        "pair sampling (s)",
        "optimisation (s)",
        "wall (s)",
        "pair-epochs/s",
    ]);
    let mut records = Vec::new();
    for &recipe in &opts.recipes {
        crate::geometry::interrupt::check()?;
        let mut cfg = match recipe {
            Recipe::Default => base.clone(),
            Recipe::Paper => TrainConfig {
                eigenpairs: base.eigenpairs,
                bases: base.bases,
                references: base.references,
                ..TrainConfig::paper_recipe(opts.bits)
            },
        };
        if let Some(p) = opts.pairs {
            cfg.pairs = p;
        }
        if let Some(e) = opts.epochs {
            cfg.epochs = e;
        }
        let name = match recipe {
            Recipe::Default => "default",
            Recipe::Paper => "paper",
        };
        log(&format!(
            "train: {name} recipe, {} pairs x {} epochs",
            cfg.pairs, cfg.epochs
        ));
        let load = super::load_average()[0];
        let t = Instant::now();
        let data = training_data(&train, &cfg).map_err(JobError::from)?;
        let sampling = t.elapsed().as_secs_f64();
        let (_model, summary) = train_lbssd(&data, &cfg, &mut |_| {});
        let wall = t.elapsed().as_secs_f64();
        let rate = (summary.pairs * cfg.epochs) as f64 / summary.seconds.max(1e-9);
        table.row(vec![
            dataset.to_string(),
            name.to_string(),
            cfg.bits.to_string(),
            summary.pairs.to_string(),
            cfg.epochs.to_string(),
            format!("{sampling:.1}"),
            format!("{:.1}", summary.seconds),
            format!("{wall:.1}"),
            si(rate),
        ]);
        records.push(Record {
            section: "train",
            case: format!("{dataset} {name} recipe {} bits", cfg.bits),
            implementation: "lbssd".into(),
            threads: super::num_cores(),
            seconds: wall,
            rate,
            unit: "pair-epochs/s",
            note: format!(
                "{} pairs x {} epochs; sampling {sampling:.2} s, optimisation {:.2} s",
                summary.pairs, cfg.epochs, summary.seconds
            ),
            load,
        });
    }
    md.push_str(&format!(
        "Training through the library's training functions, all cores (spectra: {spectra_secs:.1} s, \
         from the cache when present). Paper: 4.5 min in Matlab for about 100k pairs.\n\n"
    ));
    md.push_str(&table.markdown());
    md.push_str(&format!("{}.\n", super::load_line()));
    Ok((md, records))
}
