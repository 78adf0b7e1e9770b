//! The experiment runner behind `lbssd eval` and `lbssd demo`: fit every method on a protocol's
//! training shapes, describe the test shapes once per fit, and evaluate every test pair
//! ([`run_benchmark`] with a [`Plan`]; [`run_benchmark_with`] for template ground truth).

use super::error::ExperimentError;
use super::geodesics::eval_geodesics_with;
use super::map_eval::{queries_of, score_map, MapKind, MapResult};
use super::mapping::{correspond, CorrespondParams, MapShape, OrientationCue, RefineStart, Start};
use super::methods::Descriptors;
use super::methods::{describe_all, fit_method, Fitted, MethodKind};
use super::pair::{evaluate_pair, PairResult, PairTruth};
use crate::geometry::refine::ZoomOutParams;
use crate::geometry::spectrum::PreparedShape;
use crate::learning::data::{training_data_with, Templates};
use crate::learning::recipe::TrainConfig;
use crate::learning::train::Progress;
use std::time::Instant;

/// What [`run_benchmark`] runs: the split, the methods and widths, the training configuration
/// and how many seeds and evaluation samples.
#[derive(Clone, Copy, Debug)]
pub struct Plan<'a> {
    /// Training shapes (every method is fitted on them).
    pub train: &'a [PreparedShape],
    /// Test shapes.
    pub test: &'a [PreparedShape],
    /// Ordered test pairs, indices into `test`: A queries, B candidates.
    pub pairs: &'a [(usize, usize)],
    /// Methods to fit and evaluate, in report order.
    pub methods: &'a [MethodKind],
    /// Bit counts of the binary methods.
    pub bits: &'a [usize],
    /// The training configuration (its `bits` is set per width).
    pub cfg: &'a TrainConfig,
    /// Seeds per randomised method (≥ 1): seeds `cfg.seed … cfg.seed + seeds − 1`.
    pub seeds: usize,
    /// Geodesic farthest-point samples per test class for the error curves and Fig5.
    pub samples: usize,
    /// Dense maps to evaluate as well ([`MapPlan`]); `None`: descriptors only.
    pub maps: Option<MapPlan>,
}

/// The map rows of [`run_benchmark`]: for every LBSSD fit (each width and seed) its raw map,
/// its refined map and its refined map with the orientation cue; for real-valued WKS its
/// refined map with and without the cue ([`MapKind`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MapPlan {
    /// The refinement schedule.
    pub refine: ZoomOutParams,
    /// The orientation cue of the oriented rows.
    pub cue: OrientationCue,
    /// Where the refined rows' refinement starts.
    pub start: RefineStart,
}

impl Default for MapPlan {
    /// The defaults of `lbssd correspond`.
    fn default() -> Self {
        MapPlan {
            refine: ZoomOutParams::default(),
            cue: OrientationCue::default(),
            start: RefineStart::default(),
        }
    }
}

/// The map kinds run from one method's descriptors, with their settings.
fn map_kinds(method: MethodKind, plan: &MapPlan) -> Vec<(MapKind, CorrespondParams)> {
    let refined = CorrespondParams {
        refine: Some(plan.refine),
        cue: None,
        start: plan.start,
    };
    let oriented = CorrespondParams {
        refine: Some(plan.refine),
        cue: Some(plan.cue),
        start: plan.start,
    };
    match method {
        MethodKind::Lbssd => vec![
            (
                MapKind::LbssdRaw,
                CorrespondParams {
                    refine: None,
                    cue: None,
                    start: plan.start,
                },
            ),
            (MapKind::LbssdRefined, refined),
            (MapKind::LbssdOriented, oriented),
        ],
        MethodKind::Wks => vec![
            (MapKind::WksRefined, refined),
            (MapKind::WksOriented, oriented),
        ],
        _ => Vec::new(),
    }
}

/// The map rows of one fitted method on every pair (see [`MapPlan`]).
#[allow(clippy::too_many_arguments)]
fn evaluate_maps(
    method: MethodKind,
    bits: usize,
    seed: Option<u64>,
    plan: &MapPlan,
    (test, shapes): (&[PreparedShape], &[MapShape<'_>]),
    descs: &[Descriptors],
    pairs: &[(usize, usize)],
    truths: &[PairTruth],
    geo: &[super::geodesics::EvalGeodesics],
) -> Result<Vec<MapResult>, ExperimentError> {
    let kinds = map_kinds(method, plan);
    if kinds.is_empty() {
        return Ok(Vec::new());
    }
    let real: Vec<Option<faer::Mat<f64>>> = descs
        .iter()
        .map(|d| match d {
            Descriptors::Real(m) => Some(faer::Mat::from_fn(m.ncols(), m.nrows(), |i, k| {
                f64::from(m[(k, i)])
            })),
            Descriptors::Binary(_) => None,
        })
        .collect();
    let start = |i: usize| match (&descs[i], &real[i]) {
        (Descriptors::Binary(c), _) => Start::Codes(c),
        (_, Some(m)) => Start::Real(m.as_ref()),
        _ => unreachable!("real descriptors were converted"),
    };
    let mut out = Vec::new();
    for (&(i, j), truth) in pairs.iter().zip(truths) {
        let queries = queries_of(&geo[j], truth);
        for &(kind, params) in &kinds {
            crate::geometry::interrupt::check()?;
            let t = Instant::now();
            let c =
                correspond(&shapes[i], &shapes[j], start(i), start(j), &params).map_err(|e| {
                    ExperimentError::Config(format!("{} → {}: {e}", test[i].name, test[j].name))
                })?;
            out.push(MapResult {
                kind,
                bits: if kind.is_lbssd() { bits } else { 0 },
                pair: (test[i].name.clone(), test[j].name.clone()),
                seed,
                scores: score_map(&c.map, &geo[j], &queries),
                mirrored: c.orientation.is_mirrored(),
                seconds: t.elapsed().as_secs_f64(),
            });
        }
    }
    Ok(out)
}

/// Fits every method of `plan` on its training shapes and evaluates it on the ordered test
/// pairs with identity ground truth. Evaluation samples are [`Plan::samples`] geodesic
/// farthest points of the first test shape of each class (its shapes share vertex ids, so the
/// same ids serve every test shape). Returns the per-pair results and the fitted methods in the
/// order run. `log` receives one summary line per method, width and seed.
///
/// Every randomised method (the binary ones: LBSSD's training, OSSD's training and LSH
/// hyperplanes, HKS-/WKS-LSH's hyperplanes) is fitted [`Plan::seeds`] times, with
/// [`TrainConfig::seed`] = `cfg.seed`, `cfg.seed + 1`, …, `cfg.seed + seeds − 1`, on the same
/// training data, test pairs and evaluation samples; each result carries its seed
/// ([`PairResult::seed`]). The real-valued HKS and WKS are deterministic and run once (seed
/// `None`). `seeds = 1` is the single-seed evaluation (the results of seed `cfg.seed` do not
/// depend on `seeds`). [`Benchmark::fitted`] keeps the fits of the first seed only.
///
/// # Errors
/// [`ExperimentError::Config`] for `seeds = 0` or no test shapes; any pipeline error, naming
/// the shape.
pub fn run_benchmark(
    plan: &Plan<'_>,
    log: &mut dyn FnMut(&str),
    progress: &mut dyn FnMut(&Progress),
) -> Result<Benchmark, ExperimentError> {
    let (train, test) = (vec![None; plan.train.len()], vec![None; plan.test.len()]);
    run_benchmark_with(plan, (&train, &test), log, progress)
}

/// [`run_benchmark`] with the ground truth given per shape as template correspondences
/// (`templates = (train, test)`, one entry per shape of [`Plan::train`] and [`Plan::test`];
/// see [`crate::learning::data::Templates`]): training references and evaluation samples are
/// template points, and each test pair's queries are A's vertices at the template points
/// ([`PairTruth::between`]). All-`None` entries are [`run_benchmark`], bit for bit.
///
/// # Errors
/// As [`run_benchmark`]; [`ExperimentError::Config`] for a test pair without ground truth.
pub fn run_benchmark_with(
    plan: &Plan<'_>,
    templates: (&Templates, &Templates),
    log: &mut dyn FnMut(&str),
    progress: &mut dyn FnMut(&Progress),
) -> Result<Benchmark, ExperimentError> {
    let Plan {
        train,
        test,
        pairs,
        methods,
        bits,
        cfg,
        seeds,
        samples,
        maps,
    } = *plan;
    if test.is_empty() {
        return Err(ExperimentError::Config("no test shapes".into()));
    }
    if seeds == 0 {
        return Err(ExperimentError::Config(
            "seeds: must be at least 1 (the number of seeds each randomised method is fitted with)"
                .into(),
        ));
    }
    if templates.1.len() != test.len() {
        return Err(ExperimentError::Config(format!(
            "{} template correspondences for {} test shapes",
            templates.1.len(),
            test.len()
        )));
    }
    let truths: Vec<PairTruth> = pairs
        .iter()
        .map(|&(i, j)| {
            PairTruth::between(
                (&test[i], templates.1[i].as_deref()),
                (&test[j], templates.1[j].as_deref()),
            )
        })
        .collect::<Result<_, _>>()?;
    let t = Instant::now();
    let data = training_data_with(train, templates.0, cfg)?;
    log(&format!(
        "training data: {} vertices, {} references, mean diameter {:.3} ({:.1} s)",
        data.features.ncols(),
        data.balls.refs.iter().map(Vec::len).sum::<usize>(),
        data.mean_diameter,
        t.elapsed().as_secs_f64()
    ));
    crate::geometry::interrupt::check()?;
    let geo = eval_geodesics_with(test, templates.1, samples)?;
    crate::geometry::interrupt::check()?;
    let map_shapes: Vec<MapShape<'_>> = match maps {
        Some(_) => test
            .iter()
            .map(|p| {
                MapShape::new(&p.mesh, &p.values, p.vectors.as_ref())
                    .map_err(|e| ExperimentError::Config(format!("{}: {e}", p.name)))
            })
            .collect::<Result<_, _>>()?,
        None => Vec::new(),
    };
    let mut results = Vec::new();
    let mut map_results = Vec::new();
    let mut fitted_all = Vec::new();
    for &method in methods {
        let widths: Vec<usize> = if method.is_binary() {
            bits.to_vec()
        } else {
            vec![0]
        };
        // The seeds this method is fitted with (None: deterministic, fitted once).
        let method_seeds: Vec<Option<u64>> = if method.is_binary() {
            (0..seeds as u64).map(|k| Some(cfg.seed + k)).collect()
        } else {
            vec![None]
        };
        for w in widths {
            for (k, &seed) in method_seeds.iter().enumerate() {
                let cfg = TrainConfig {
                    seed: seed.unwrap_or(cfg.seed),
                    ..cfg.clone()
                };
                let t = Instant::now();
                let fitted = fit_method(method, w.max(16), train, &data, &cfg, progress);
                // Training stops early when interrupted: never evaluate (or save) such a model.
                crate::geometry::interrupt::check()?;
                let fit_seconds = t.elapsed().as_secs_f64();
                let start = results.len();
                let descs = describe_all(&fitted, test)?;
                for (&(i, j), truth) in pairs.iter().zip(&truths) {
                    crate::geometry::interrupt::check()?;
                    let mut r = evaluate_pair(
                        method,
                        w,
                        (&test[i], &descs[i]),
                        (&test[j], &descs[j]),
                        &geo[j],
                        truth,
                    )?;
                    r.seed = seed;
                    results.push(r);
                }
                if let Some(mp) = &maps {
                    let m0 = map_results.len();
                    map_results.extend(evaluate_maps(
                        method,
                        w,
                        seed,
                        mp,
                        (test, &map_shapes),
                        &descs,
                        pairs,
                        &truths,
                        &geo,
                    )?);
                    for kind in MapKind::ALL {
                        let rows: Vec<&MapResult> = map_results[m0..]
                            .iter()
                            .filter(|r| r.kind == kind)
                            .collect();
                        if rows.is_empty() {
                            continue;
                        }
                        let n = rows.len() as f64;
                        log(&format!(
                            "{:>9} {:>3} bits{}: map {}: mean error {:.4} of the diameter, {} of {} pairs failed",
                            method.name(),
                            w,
                            seed.filter(|_| seeds > 1).map_or(String::new(), |s| format!(" seed {s}")),
                            kind.name(),
                            rows.iter().map(|r| r.scores.mean_error).sum::<f64>() / n,
                            rows.iter().filter(|r| r.scores.failed()).count(),
                            rows.len()
                        ));
                    }
                }
                let rows = &results[start..];
                let mean = |f: &dyn Fn(&PairResult) -> f64| {
                    rows.iter().map(f).sum::<f64>() / rows.len().max(1) as f64
                };
                let seed_note = match seed {
                    Some(s) if seeds > 1 => format!(" seed {s}"),
                    _ => String::new(),
                };
                log(&format!(
                    "{:>9} {:>3} bits{seed_note}: top-1 {:5.1}%  hit@1% {:5.1}%  hit@5% {:5.1}%  Fig5 {:5.1}  (fit {:.1} s)",
                    method.name(),
                    w,
                    100.0 * mean(&|r| r.cmc[0]),
                    100.0 * mean(&|r| r.cmc[2]),
                    100.0 * mean(&|r| r.cmc[3]),
                    mean(&|r| r.fig5),
                    fit_seconds
                ));
                if k == 0 {
                    fitted_all.push((fitted, w));
                }
            }
        }
    }
    Ok(Benchmark {
        results,
        fitted: fitted_all,
        maps: map_results,
    })
}

/// What [`run_benchmark`] returns.
#[derive(Clone, Debug)]
pub struct Benchmark {
    /// One entry per (method, width, seed, test pair), in that order.
    pub results: Vec<PairResult>,
    /// The fitted methods with their widths, in the order run; of several seeds, the first's.
    pub fitted: Vec<(Fitted, usize)>,
    /// The map rows ([`Plan::maps`]): one per (method, width, seed, pair, map kind).
    pub maps: Vec<MapResult>,
}
