//! `lbssd demo`: the whole job on procedurally generated shapes — generate near-isometric poses,
//! compute spectra, train LBSSD, fit the baselines, evaluate held-out pairs, and write a report.

use super::error::ExperimentError;
use super::methods::{Fitted, MethodKind};
use super::pair::PairResult;
use super::prepare::prepare;
use super::runner::{run_benchmark, Plan};
use crate::geometry::shapes::worm::{worm, worm_vertex_count, WormParams};
use crate::geometry::spectrum::PreparedShape;
use crate::learning::recipe::TrainConfig;
use rayon::prelude::*;

/// Settings of the demo.
#[derive(Clone, Debug)]
pub struct DemoConfig {
    /// Worm family parameters.
    pub worm: WormParams,
    /// Training poses (pose ids `0..train`).
    pub train: u32,
    /// Test poses (pose ids `train..train + test`); every pair among them is evaluated.
    pub test: u32,
    /// Eigenpairs per shape.
    pub eigenpairs: usize,
    /// Bit counts to evaluate.
    pub bits: Vec<usize>,
    /// Methods to evaluate.
    pub methods: Vec<MethodKind>,
    /// Training configuration (the bit count is overridden per run).
    pub train_config: TrainConfig,
    /// Evaluation samples per test shape (the first 100 give the Figure-5 count).
    pub samples: usize,
    /// Seed of the shapes.
    pub seed: u64,
}

impl DemoConfig {
    /// The default demo: 8 training and 4 test poses of a 1,682-vertex worm, 100 eigenpairs,
    /// 16/32/64 bits, every method.
    pub fn standard() -> Self {
        let eigenpairs = 100;
        DemoConfig {
            worm: WormParams::default(),
            train: 8,
            test: 4,
            eigenpairs,
            bits: vec![16, 32, 64],
            methods: MethodKind::ALL.to_vec(),
            train_config: TrainConfig {
                eigenpairs,
                bases: 50,
                references: 300,
                pairs: 300_000,
                epochs: 6,
                ..TrainConfig::default_recipe(32)
            },
            samples: 300,
            seed: 2026,
        }
    }
}

/// The demo's results.
#[derive(Clone, Debug)]
pub struct DemoResults {
    /// One entry per (method, bits, test pair).
    pub pairs: Vec<PairResult>,
    /// The fitted methods with their widths, in the order run.
    pub fitted: Vec<(Fitted, usize)>,
    /// The prepared test shapes.
    pub test: Vec<PreparedShape>,
}

/// Generates, prepares, trains, evaluates. `log` receives progress lines.
///
/// # Errors
/// Any pipeline error, naming the shape.
pub fn run(cfg: &DemoConfig, log: &mut dyn FnMut(&str)) -> Result<DemoResults, ExperimentError> {
    let poses: Vec<u32> = (0..cfg.train + cfg.test).collect();
    log(&format!(
        "generating {} worm poses ({} vertices each) and their {} eigenpairs",
        poses.len(),
        worm_vertex_count(&cfg.worm),
        cfg.eigenpairs
    ));
    let shapes: Vec<PreparedShape> = poses
        .par_iter()
        .map(|&p| {
            prepare(
                &format!("worm{p}"),
                "worm",
                worm(&cfg.worm, p, cfg.seed),
                cfg.eigenpairs,
                None,
                1,
            )
        })
        .collect::<Result<_, _>>()?;
    let (train, test) = shapes.split_at(cfg.train as usize);
    let pairs: Vec<(usize, usize)> = (0..test.len())
        .flat_map(|i| {
            (0..test.len())
                .filter(move |&j| j != i)
                .map(move |j| (i, j))
        })
        .collect();
    let plan = Plan {
        train,
        test,
        pairs: &pairs,
        methods: &cfg.methods,
        bits: &cfg.bits,
        cfg: &cfg.train_config,
        seeds: 1,
        samples: cfg.samples,
        maps: None,
    };
    let bench = run_benchmark(&plan, log, &mut |_| {})?;
    Ok(DemoResults {
        pairs: bench.results,
        fitted: bench.fitted,
        test: test.to_vec(),
    })
}
