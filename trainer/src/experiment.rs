//! The experiment pipeline behind `lbssd train`, `lbssd eval` and `lbssd demo`: prepare shapes
//! (unit-area spectra, cached), build training data (geometry vectors, geodesic balls, pairs),
//! fit every method, and evaluate test pairs as the paper does.

use crate::descriptors::{fit_spline, geometry_vectors, Lsh};
use crate::eigen::EigenParams;
use crate::eval::{expected_error_curve, fraction_below, ranks_real, tied_minima_real, Ranks};
use crate::export::TrainedModel;
use crate::features::InputSpec;
use crate::geodesic::HeatGeodesics;
use crate::mesh::Mesh;
use crate::methods::{spectral_descriptor, Descriptors, Fitted, MethodKind};
use crate::nn::{Act, LossParams, Mlp, NegativeLoss};
use crate::pairs::{sample_pairs, Balls, PairMix};
use crate::spectrum_file::{mesh_checksum, Precision, SpectrumRecord};
use crate::train::{fit, zscore_stats, Optimizer, Pair, Progress, TrainParams};
use faer::Mat;
use nalgebra::DMatrix;
use rayon::prelude::*;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Errors of the experiment pipeline, each naming the shape it concerns.
#[derive(Debug, thiserror::Error)]
pub enum ExperimentError {
    /// Computing a spectrum failed.
    #[error("{shape}: {source}")]
    Spectrum {
        /// The shape.
        shape: String,
        /// Why.
        source: crate::spectrum_file::ComputeError,
    },
    /// Reading or writing a cached spectrum failed.
    #[error("{shape}: spectrum cache: {source}")]
    Cache {
        /// The shape.
        shape: String,
        /// Why.
        source: crate::spectrum_file::SpectrumFileError,
    },
    /// Geodesic distances failed.
    #[error("{shape}: geodesics: {source}")]
    Geodesic {
        /// The shape.
        shape: String,
        /// Why.
        source: crate::geodesic::GeodesicError,
    },
    /// Encoding failed.
    #[error("{shape}: {source}")]
    Codes {
        /// The shape.
        shape: String,
        /// Why.
        source: crate::codes::CodesError,
    },
    /// The configuration cannot work (for example fewer than two training shapes).
    #[error("{0}")]
    Config(String),
    /// Interrupted by [`crate::interrupt::request`] (SIGINT in `lbssd`).
    #[error(transparent)]
    Interrupted(#[from] crate::interrupt::Interrupted),
}

/// A shape ready for the experiments: its mesh and its unit-area spectrum.
#[derive(Clone, Debug)]
pub struct PreparedShape {
    /// Name (file stem or generated name).
    pub name: String,
    /// Correspondence class (shapes of one class share vertex ids).
    pub class: String,
    /// The mesh in its own units.
    pub mesh: Mesh,
    /// Unit-area eigenvalues, ascending.
    pub values: Vec<f64>,
    /// `#V × k` M-orthonormal eigenvectors of the unit-area shape.
    pub vectors: Mat<f64>,
    /// Factor `s` with `x_unit = s·x` (so unit-area lengths are `s` times mesh lengths).
    pub area_scale: f64,
}

/// Computes (or loads from `cache`) the `k`-eigenpair unit-area spectrum of `mesh`. The cache
/// file is `<cache>/<name>-<mesh checksum>-k<k>.spec`, so a changed mesh is never served a stale
/// spectrum.
///
/// # Errors
/// [`ExperimentError::Spectrum`] or [`ExperimentError::Cache`].
pub fn prepare(
    name: &str,
    class: &str,
    mesh: Mesh,
    k: usize,
    cache: Option<&Path>,
    threads: usize,
) -> Result<PreparedShape, ExperimentError> {
    let checksum = mesh_checksum(&mesh);
    let path: Option<PathBuf> =
        cache.map(|dir| dir.join(format!("{name}-{checksum:016x}-k{k}.spec")));
    if let Some(p) = path.as_ref().filter(|p| p.exists()) {
        let rec = SpectrumRecord::read(p).map_err(|source| ExperimentError::Cache {
            shape: name.into(),
            source,
        })?;
        if rec.mesh_checksum == checksum && rec.k() == k && rec.n() == mesh.vertices.len() {
            return Ok(PreparedShape {
                name: name.into(),
                class: class.into(),
                mesh,
                values: rec.values,
                vectors: rec.vectors,
                area_scale: rec.area_scale,
            });
        }
    }
    let params = EigenParams {
        k,
        threads,
        ..EigenParams::default()
    };
    let computed = crate::spectrum_file::compute(&mesh, &params).map_err(|source| {
        ExperimentError::Spectrum {
            shape: name.into(),
            source,
        }
    })?;
    if let Some(p) = &path {
        if let Some(dir) = p.parent() {
            let _ = std::fs::create_dir_all(dir);
        }
        computed
            .record
            .write(p, Precision::F64)
            .map_err(|source| ExperimentError::Cache {
                shape: name.into(),
                source,
            })?;
    }
    let rec = computed.record;
    Ok(PreparedShape {
        name: name.into(),
        class: class.into(),
        mesh,
        values: rec.values,
        vectors: rec.vectors,
        area_scale: rec.area_scale,
    })
}

/// Which loss and optimiser to train with.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Recipe {
    /// What works: hinge on negatives (margin 1.4·√r), z-scored inputs (geometry vector and
    /// WKS), Adam with cosine decay from lr 3e-3 (chosen on a validation split of SCAPE
    /// training poses, `examples/tune`).
    Default,
    /// The paper's Eq. 9 as written (unbounded negative term), raw inputs, plain gradient descent.
    Paper,
}

/// Training configuration (defaults: the working recipe of the learning issue).
#[derive(Clone, Debug, PartialEq)]
pub struct TrainConfig {
    /// Descriptor bits `r`.
    pub bits: usize,
    /// The recipe.
    pub recipe: Recipe,
    /// Eigenpairs `s` per shape fed to the model.
    pub eigenpairs: usize,
    /// Spline bases `m`.
    pub bases: u16,
    /// Hidden layer widths (paper: 100, 80).
    pub hidden: Vec<usize>,
    /// Reference points per class (geodesic FPS on the first training shape).
    pub references: usize,
    /// Ball radius as a fraction of the mean geodesic diameter (paper: 0.02).
    pub radius_fraction: f64,
    /// Training pairs to draw.
    pub pairs: usize,
    /// Epochs.
    pub epochs: usize,
    /// Pairs per batch.
    pub batch: usize,
    /// Initial learning rate.
    pub lr: f64,
    /// Output decorrelation weight below 64 bits (0 = off).
    pub decorrelation: f64,
    /// The decorrelation weight used instead of `decorrelation` at 64 bits and more (the default
    /// recipe: 0.05, which helped SCAPE at 64 bits; TOSCA's: 8; the paper's: 0). A separate
    /// field, like [`TrainConfig::wide_margin_scale`], so that one configuration serves every
    /// bit count.
    pub wide_decorrelation: f64,
    /// The hinge margin on negatives is `margin_scale · √r` (default recipe only; 1 gives m² = r,
    /// the prototype; the default is 1.4).
    pub margin_scale: f64,
    /// The margin scale used instead of `margin_scale` at 64 bits and more (the default recipe:
    /// the same value; TOSCA's: 1.2). A separate field so that one configuration serves every
    /// bit count of an evaluation.
    pub wide_margin_scale: f64,
    /// WKS energies `E` appended to the geometry vector as extra inputs (format version 2;
    /// 0 = geometry vector only, as in the paper).
    pub wks_energies: u16,
    /// Of the 25 negatives per side of each draw, how many come from the annulus between the
    /// ball and `near_factor ×` its radius ("near negatives", [`PairMix::near_negatives`]);
    /// 0 = all uniform over the rest of the shape, as in the paper.
    pub near_negatives: usize,
    /// Outer radius of the near-negative annulus, in ball radii (≥ 1).
    pub near_factor: f64,
    /// Of the 25 negatives per side, how many (after the near ones) are "hard negatives":
    /// drawn from the `hard_pool` vertices outside the near annulus whose z-scored inputs are
    /// closest to the reference's own on that shape ([`crate::pairs::hard_pool`]), the places
    /// an input-space nearest neighbour would wrongly match (the mirror side, a twin limb).
    /// 0 = none.
    pub hard_negatives: usize,
    /// Size of each reference's hard-negative pool (per shape).
    pub hard_pool: usize,
    /// Scale the geometry-vector block and the WKS block by one pooled σ each instead of one σ
    /// per dimension ([`crate::train::pool_scales`]; default recipe only).
    pub pooled_zscore: bool,
    /// Seed of initialisation, pair sampling and shuffling.
    pub seed: u64,
}

impl TrainConfig {
    /// The default recipe at `bits` bits.
    pub fn default_recipe(bits: usize) -> Self {
        TrainConfig {
            bits,
            recipe: Recipe::Default,
            eigenpairs: 300,
            bases: 150,
            hidden: vec![100, 80],
            references: 1000,
            radius_fraction: 0.02,
            pairs: 1_000_000,
            epochs: 8,
            batch: 2048,
            lr: 3e-3,
            decorrelation: 0.0,
            wide_decorrelation: 0.05,
            margin_scale: 1.4,
            wide_margin_scale: 1.4,
            wks_energies: crate::features::DEFAULT_WKS_ENERGIES,
            near_negatives: 0,
            near_factor: 5.0,
            hard_negatives: 0,
            hard_pool: 32,
            pooled_zscore: false,
            seed: 1,
        }
    }

    /// The default recipe adapted to TOSCA at `bits` bits (what `lbssd train|eval --dataset
    /// tosca` use): 4 spline bases instead of 150, 10 of each side's 25 negatives from the annulus
    /// out to 5 ball radii, 2 epochs. Chosen on a validation split of TOSCA's *training*
    /// shapes (dog and horse7/15 held out; `examples/tune.rs --tosca`): TOSCA's test classes
    /// are barely in its training set (wolf not at all), and a full Eq. 5 block, whose shape is
    /// class-specific, drowned the WKS block there (32 bits, dog0–2 held out: hit@1% 15.9 with
    /// the default recipe, 44.2 with this one, 41.6 for WKS-LSH); the near negatives and the
    /// shorter training each helped on their own too.
    ///
    /// At 64 bits and more the hinge margin is `1.2·√r` instead of `1.4·√r`
    /// ([`TrainConfig::wide_margin_scale`]; the same validation
    /// split at 64 bits: hit@1% / hit@5% on dog0–2 49.0 / 78.8 → 52.1 / 79.3, on horse7–15
    /// 52.1 / 77.2 → 55.1 / 78.9; WKS-LSH-64 50.5 / 78.4 and 49.0 / 80.2), and the output
    /// decorrelation weight is 8 instead of 0.05 ([`TrainConfig::wide_decorrelation`]; same
    /// split, means over seeds 1–3, hit@1% / hit@5% / Fig5: dog0–2 51.0 / 79.1 / 40.2 → 54.0 /
    /// 80.3 / 44.0, horse7–15 53.7 / 78.0 / 43.7 → 56.1 / 79.6 / 47.3).
    pub fn tosca_recipe(bits: usize) -> Self {
        TrainConfig {
            bases: 4,
            near_negatives: 10,
            near_factor: 5.0,
            epochs: 2,
            wide_margin_scale: 1.2,
            wide_decorrelation: 8.0,
            ..TrainConfig::default_recipe(bits)
        }
    }

    /// The recipe for models meant to transfer to other people and triangulations (what `lbssd
    /// train|eval --dataset scape-humans` use): [`TrainConfig::tosca_recipe`] with the default
    /// recipe's 8 epochs and its decorrelation weight 8 at every width — 4 spline bases, 10 near
    /// negatives per side, at 64 bits the hinge margin `1.2·√r`.
    ///
    /// Chosen on a validation split of shapes outside that protocol's test set
    /// (`examples/tune.rs --humans`: trained on SCAPE's 12 training poses, evaluated on the 6
    /// pairs among gorilla1, 5, 8, 14 and the 6 among michael7–10; means over seeds 1–3,
    /// hit@1% / hit@5% / Fig5 at 64 bits, gorilla | michael): the default recipe 48.9 / 83.8 /
    /// 44.9 | 61.2 / 94.0 / 59.6, the TOSCA recipe (2 epochs) 64.2 / 89.2 / 47.5 | 75.5 / 95.8 /
    /// 55.5, this one 65.6 / 90.0 / 47.7 | 77.5 / 97.8 / 58.5, WKS-LSH-64 65.4 / 88.7 / 46.0 |
    /// 71.4 / 93.5 / 51.8 (of nine variants tried, the only one above WKS-LSH on all three
    /// in both groups). Below 64 bits the decorrelation weight 8 is used too: without it, 16
    /// bits gave 44.2 / 80.4 / 36.4 | 56.8 / 89.9 / 45.0 and 32 bits 54.3 / 85.7 / 39.3 | 68.3
    /// / 94.3 / 51.2; with it 52.9 / 83.0 / 43.4 | 66.6 / 92.7 / 52.7 and 61.7 / 88.4 / 46.8 |
    /// 74.7 / 96.5 / 55.1 (WKS-LSH-16 41.1 / 79.3 / 36.7 | 45.7 / 83.3 / 46.2, WKS-LSH-32 58.9
    /// / 86.5 / 43.6 | 63.2 / 90.4 / 51.7); the default recipe's 16/32-bit hit@1% is lower
    /// still (36.8 | 45.5, 44.7 | 55.8).
    pub fn transfer_recipe(bits: usize) -> Self {
        let tosca = TrainConfig::tosca_recipe(bits);
        TrainConfig {
            epochs: TrainConfig::default_recipe(bits).epochs,
            decorrelation: tosca.wide_decorrelation,
            ..tosca
        }
    }

    /// The paper's setup at `bits` bits: Eq. 9, ~100k pairs, plain gradient descent.
    pub fn paper_recipe(bits: usize) -> Self {
        TrainConfig {
            recipe: Recipe::Paper,
            pairs: 100_000,
            epochs: 80,
            lr: 0.05,
            decorrelation: 0.0,
            wide_decorrelation: 0.0,
            wks_energies: 0,
            ..TrainConfig::default_recipe(bits)
        }
    }

    fn loss(&self) -> LossParams {
        LossParams {
            alpha: 0.25,
            lambda: 0.06,
            gamma: 0.001,
            negative: match self.recipe {
                Recipe::Default => NegativeLoss::Hinge {
                    margin: if self.bits >= 64 {
                        self.wide_margin_scale
                    } else {
                        self.margin_scale
                    } * (self.bits as f64).sqrt(),
                },
                Recipe::Paper => NegativeLoss::Paper,
            },
            decorrelation: if self.bits >= 64 {
                self.wide_decorrelation
            } else {
                self.decorrelation
            },
        }
    }
}

/// What training needs, computed once and shared by every method and bit count.
#[derive(Clone, Debug)]
pub struct TrainingData {
    /// The spline table fitted on the training eigenvalues.
    pub spline: lbssd_core::SplineTable,
    /// The LBSSD models' input block (spline, eigenpairs, WKS energies from the config).
    pub spec: InputSpec,
    /// Raw (not z-scored) input vectors of every training vertex, stacked by shape:
    /// `(m + E) × Σ#V` ([`crate::features::input_vectors`]; rows `0..m` are the L2-normalised
    /// geometry vectors).
    pub features: DMatrix<f32>,
    /// OSSD's spline table: [`ossd_bases`] bases fitted on the same eigenvalues (equal to
    /// `spline` when the LBSSD recipe uses that many).
    pub ossd_spline: lbssd_core::SplineTable,
    /// OSSD's raw geometry vectors, `ossd_bases × Σ#V`, when they differ from rows `0..m` of
    /// `features` (the LBSSD recipe uses another `m`); `None` when those rows are OSSD's input.
    pub ossd_geometry: Option<DMatrix<f32>>,
    /// Geodesic balls around the reference vertices.
    pub balls: Balls,
    /// Mean geodesic diameter of the training shapes (unit-area units).
    pub mean_diameter: f64,
    /// Eigenpairs used per shape.
    pub eigenpairs: usize,
}

/// The class index of each shape, classes numbered in order of first appearance.
pub fn class_indices(shapes: &[PreparedShape]) -> Vec<usize> {
    let mut names: Vec<&str> = Vec::new();
    shapes
        .iter()
        .map(|p| {
            names.iter().position(|n| *n == p.class).unwrap_or_else(|| {
                names.push(&p.class);
                names.len() - 1
            })
        })
        .collect()
}

/// Builds the training data: spline fit, geometry vectors, reference points per class
/// (`cfg.references` geodesic farthest points on the class's first shape), balls of
/// `radius_fraction × mean diameter` on every shape.
///
/// # Errors
/// [`ExperimentError::Config`] for fewer than one shape or too few eigenpairs; geodesic errors.
pub fn training_data(
    shapes: &[PreparedShape],
    cfg: &TrainConfig,
) -> Result<TrainingData, ExperimentError> {
    if shapes.is_empty() {
        return Err(ExperimentError::Config("no training shapes".into()));
    }
    let s = cfg.eigenpairs;
    if let Some(short) = shapes.iter().find(|p| p.values.len() < s) {
        return Err(ExperimentError::Config(format!(
            "{} has {} eigenpairs, the model needs {s}",
            short.name,
            short.values.len()
        )));
    }
    let pooled: Vec<f64> = shapes.iter().flat_map(|p| p.values[..s].to_vec()).collect();
    let spline = fit_spline(&pooled, cfg.bases, 99.0);
    let spec = InputSpec::new(spline, s).with_wks(cfg.wks_energies);
    let ossd_spline = fit_spline(&pooled, ossd_bases(cfg), 99.0);
    let ossd_geometry = if ossd_spline == spline {
        None
    } else {
        let blocks: Vec<DMatrix<f32>> = shapes
            .par_iter()
            .map(|p| {
                geometry_vectors(&ossd_spline, &p.values[..s], p.vectors.subcols(0, s)).map_err(
                    |e| ExperimentError::Codes {
                        shape: p.name.clone(),
                        source: e.into(),
                    },
                )
            })
            .collect::<Result<_, _>>()?;
        Some(stack_columns(usize::from(ossd_spline.bases), &blocks))
    };
    let feats: Vec<DMatrix<f32>> = shapes
        .par_iter()
        .map(|p| {
            crate::features::input_vectors(&spec, &p.values, p.vectors.as_ref()).map_err(|e| {
                ExperimentError::Codes {
                    shape: p.name.clone(),
                    source: e.into(),
                }
            })
        })
        .collect::<Result<_, _>>()?;
    let features = stack_columns(spec.width(), &feats);
    let geo_err = |shape: &str| {
        let shape = shape.to_string();
        move |source| ExperimentError::Geodesic { shape, source }
    };
    let solvers: Vec<HeatGeodesics> = shapes
        .par_iter()
        .map(|p| HeatGeodesics::new(&p.mesh).map_err(geo_err(&p.name)))
        .collect::<Result<_, _>>()?;
    let diameters: Vec<f64> = shapes
        .par_iter()
        .zip(&solvers)
        .map(|(p, g)| {
            g.diameter()
                .map(|(_, _, d)| d * p.area_scale)
                .map_err(geo_err(&p.name))
        })
        .collect::<Result<_, _>>()?;
    let mean_diameter = diameters.iter().sum::<f64>() / diameters.len() as f64;
    let class_of = class_indices(shapes);
    let classes = class_of.iter().max().map_or(0, |c| c + 1);
    // References per class: geodesic FPS on the class's first training shape.
    let refs: Vec<Vec<usize>> = (0..classes)
        .into_par_iter()
        .map(|c| {
            let s = class_of
                .iter()
                .position(|&x| x == c)
                .expect("class has a shape");
            let count = cfg.references.min(shapes[s].mesh.vertices.len());
            solvers[s]
                .farthest_point_sampling(count, 0)
                .map(|(r, _)| r)
                .map_err(geo_err(&shapes[s].name))
        })
        .collect::<Result<_, _>>()?;
    let radius = cfg.radius_fraction * mean_diameter;
    let near_radius = radius * cfg.near_factor.max(1.0);
    type Within = (Vec<Vec<u32>>, Vec<Vec<u32>>);
    let within: Vec<Within> = shapes
        .par_iter()
        .zip(&solvers)
        .zip(&class_of)
        .map(|((p, g), &c)| {
            let d = g.distances(&refs[c]).map_err(geo_err(&p.name))?;
            // Back to mesh units.
            let (limit, near_limit) = (radius / p.area_scale, near_radius / p.area_scale);
            Ok((0..refs[c].len())
                .map(|r| crate::pairs::within(d.nrows(), |v| d[(v, r)], limit, near_limit))
                .unzip())
        })
        .collect::<Result<_, ExperimentError>>()?;
    let (members, near): (Vec<_>, Vec<_>) = within.into_iter().unzip();
    let vertices: Vec<usize> = shapes.iter().map(|p| p.mesh.vertices.len()).collect();
    let mut offsets = Vec::with_capacity(vertices.len());
    let mut acc = 0;
    for n in &vertices {
        offsets.push(acc);
        acc += n;
    }
    let hard = if cfg.hard_negatives > 0 {
        hard_pools(
            &features,
            &offsets,
            &vertices,
            &class_of,
            &refs,
            &near,
            cfg.hard_pool,
        )
    } else {
        Vec::new()
    };
    Ok(TrainingData {
        spline,
        spec,
        features,
        balls: Balls {
            refs: refs
                .iter()
                .map(|r| r.iter().map(|&v| v as u32).collect())
                .collect(),
            class_of,
            members,
            near,
            hard,
            vertices,
            offsets,
        },
        ossd_spline,
        ossd_geometry,
        mean_diameter,
        eigenpairs: s,
    })
}

/// Every shape's hard-negative pools ([`Balls::hard`]): inputs z-scored with the statistics of
/// all of `features`, then per reference the `k` vertices outside its near set closest to it.
fn hard_pools(
    features: &DMatrix<f32>,
    offsets: &[usize],
    vertices: &[usize],
    class_of: &[usize],
    refs: &[Vec<usize>],
    near: &[Vec<Vec<u32>>],
    k: usize,
) -> Vec<Vec<Vec<u32>>> {
    let (mean, inv) = zscore_stats(features);
    (0..vertices.len())
        .into_par_iter()
        .map(|s| {
            let mut z = features.columns(offsets[s], vertices[s]).into_owned();
            for (i, mut row) in z.row_iter_mut().enumerate() {
                row.apply(|x| *x = (*x - mean[i]) * inv[i]);
            }
            let norms: Vec<f32> = z.column_iter().map(|c| c.norm_squared()).collect();
            let r = &refs[class_of[s]];
            let q = DMatrix::from_fn(z.nrows(), r.len(), |i, j| z[(i, r[j])]);
            // gram[(j, v)] = q_j · z_v
            let gram = q.tr_mul(&z);
            (0..r.len())
                .map(|j| {
                    let qn = norms[r[j]];
                    crate::pairs::hard_pool(
                        vertices[s],
                        |v| qn + norms[v] - 2.0 * gram[(j, v)],
                        &near[s][j],
                        k,
                    )
                })
                .collect()
        })
        .collect()
}

/// The blocks side by side (`rows × Σ cols`).
fn stack_columns(rows: usize, blocks: &[DMatrix<f32>]) -> DMatrix<f32> {
    let total: usize = blocks.iter().map(|f| f.ncols()).sum();
    let mut out = DMatrix::<f32>::zeros(rows, total);
    let mut col = 0;
    for f in blocks {
        out.columns_mut(col, f.ncols()).copy_from(f);
        col += f.ncols();
    }
    out
}

/// Summary of one training run.
#[derive(Clone, Debug)]
pub struct TrainSummary {
    /// Pairs trained on.
    pub pairs: usize,
    /// Mean loss terms of the last epoch.
    pub final_loss: crate::nn::LossTerms,
    /// Wall time of the optimisation, seconds.
    pub seconds: f64,
}

/// Trains an LBSSD model (`m + E → hidden… → bits`, tanh) on the training data.
pub fn train_lbssd(
    data: &TrainingData,
    cfg: &TrainConfig,
    report: &mut dyn FnMut(&Progress),
) -> (TrainedModel, TrainSummary) {
    let x = data.features.clone();
    let zscore = (cfg.recipe == Recipe::Default).then(|| {
        let (mean, mut inv) = zscore_stats(&x);
        if cfg.pooled_zscore {
            let m = data.spec.bases();
            crate::train::pool_scales(&mut inv, &[0..m, m..x.nrows()]);
        }
        (mean, inv)
    });
    let mut sizes = vec![data.spec.width()];
    sizes.extend(&cfg.hidden);
    sizes.push(cfg.bits);
    let mlp = Mlp::<f32>::new(&sizes, Act::Tanh, cfg.seed);
    let optimizer = match cfg.recipe {
        Recipe::Default => Optimizer::Adam,
        Recipe::Paper => Optimizer::Sgd,
    };
    let model = TrainedModel::new(data.spec, zscore, mlp);
    let (model, summary, _) = fit_model(data, x, cfg, model, cfg.loss(), optimizer, report);
    (model, summary)
}

/// Spline bases of OSSD's geometry vectors under `cfg`: the recipe's `m`, but at least half the
/// eigenpairs (the paper's ratio, `m = 150` for `s = 300`). The TOSCA and transfer recipes give
/// LBSSD only 4 bases next to its WKS block; a 4-dimensional input would cripple OSSD, a linear
/// map that sees nothing else. SCAPE (150 of 300) and the demo (50 of 50) keep the recipe's.
pub fn ossd_bases(cfg: &TrainConfig) -> u16 {
    let half = u16::try_from(cfg.eigenpairs / 2).unwrap_or(u16::MAX);
    cfg.bases.max(half).max(4)
}

/// OSSD's raw input, the `ossd_bases × Σ#V` geometry vectors of the training shapes.
fn geometry_rows(data: &TrainingData) -> DMatrix<f32> {
    match &data.ossd_geometry {
        Some(g) => g.clone(),
        None => data.features.rows(0, data.spec.bases()).into_owned(),
    }
}

/// Trains the OSSD map: geometry vectors (z-scored) through one linear layer to `dims`
/// outputs, with the metric part of the loss only (positives pulled, negatives hinged, no
/// quantisation), as Litman & Bronstein's optimal spectral descriptor. It never sees the WKS
/// block.
pub fn train_ossd(
    data: &TrainingData,
    cfg: &TrainConfig,
    dims: usize,
    report: &mut dyn FnMut(&Progress),
) -> (TrainedModel, TrainSummary) {
    let (model, summary, _) = fit_ossd(data, cfg, dims, report);
    (model, summary)
}

/// [`train_ossd`], also returning its z-scored training inputs (`ossd_bases × Σ#V`), so that
/// fitting the LSH on the map's outputs does not copy the geometry vectors a second time
/// (about 330 MB each on TOSCA).
fn fit_ossd(
    data: &TrainingData,
    cfg: &TrainConfig,
    dims: usize,
    report: &mut dyn FnMut(&Progress),
) -> (TrainedModel, TrainSummary, DMatrix<f32>) {
    let x = geometry_rows(data);
    let zscore = Some(zscore_stats(&x));
    let mlp = Mlp::<f32>::new(&[x.nrows(), dims], Act::Identity, cfg.seed ^ 0x055d);
    let loss = LossParams {
        alpha: 0.25,
        lambda: 0.0,
        gamma: 0.001,
        negative: NegativeLoss::Hinge {
            margin: (dims as f64).sqrt(),
        },
        decorrelation: 0.0,
    };
    let model = TrainedModel::new(
        InputSpec::new(data.ossd_spline, data.eigenpairs),
        zscore,
        mlp,
    );
    fit_model(data, x, cfg, model, loss, Optimizer::Adam, report)
}

/// Trains `model`'s network on the columns of `x` (raw inputs; normalised here with the
/// model's z-score). Returns the trained model, its summary and `x` normalised.
fn fit_model(
    data: &TrainingData,
    mut x: DMatrix<f32>,
    cfg: &TrainConfig,
    mut model: TrainedModel,
    loss: LossParams,
    optimizer: Optimizer,
    report: &mut dyn FnMut(&Progress),
) -> (TrainedModel, TrainSummary, DMatrix<f32>) {
    model.normalise(&mut x);
    let mut mlp = model.mlp.clone();
    let mix = PairMix {
        near_negatives: cfg.near_negatives,
        hard_negatives: cfg.hard_negatives,
        ..PairMix::PAPER
    };
    let pairs: Vec<Pair> = sample_pairs(&data.balls, cfg.pairs, mix, cfg.seed);
    let params = TrainParams {
        epochs: cfg.epochs,
        batch: cfg.batch,
        lr: cfg.lr,
        cosine: optimizer == Optimizer::Adam,
        loss,
        optimizer,
        seed: cfg.seed,
        // Fixed, not the thread count: results must not depend on the machine.
        chunks: 4,
    };
    let t = Instant::now();
    let final_loss = fit(&mut mlp, &x, &pairs, &params, report);
    model.mlp = mlp;
    (
        model,
        TrainSummary {
            pairs: pairs.len(),
            final_loss,
            seconds: t.elapsed().as_secs_f64(),
        },
        x,
    )
}

/// LSH fitted on the training shapes' descriptors (`dim × #V` each), stacked in shape order.
pub fn fit_lsh(training: &[DMatrix<f32>], bits: usize, seed: u64) -> Lsh {
    let dim = training.first().map_or(0, |m| m.nrows());
    Lsh::fit(&stack_columns(dim, training), bits, seed)
}

/// Fits a method for `bits` bits (the bit count is ignored by the real-valued methods).
pub fn fit_method(
    kind: MethodKind,
    bits: usize,
    shapes: &[PreparedShape],
    data: &TrainingData,
    cfg: &TrainConfig,
    report: &mut dyn FnMut(&Progress),
) -> Fitted {
    match kind {
        MethodKind::Lbssd => {
            let cfg = TrainConfig {
                bits,
                ..cfg.clone()
            };
            Fitted::Lbssd(train_lbssd(data, &cfg, report).0)
        }
        MethodKind::OssdLsh => {
            let dims = bits.max(32);
            let (map, _, x) = fit_ossd(data, cfg, dims, report);
            let out = map.mlp.output(x);
            // One block already: no stacking copy.
            Fitted::OssdLsh(map, Lsh::fit(&out, bits, cfg.seed ^ 0x15))
        }
        MethodKind::HksLsh | MethodKind::WksLsh => {
            let descs: Vec<DMatrix<f32>> = shapes
                .iter()
                .map(|p| spectral_descriptor(kind, &p.values, p.vectors.as_ref()))
                .collect();
            Fitted::SpectralLsh(kind, fit_lsh(&descs, bits, cfg.seed ^ 0x1a5))
        }
        MethodKind::Hks | MethodKind::Wks => Fitted::Spectral(kind),
    }
}

/// Geodesic ground truth for evaluation on one shape: distance fields (unit-area units) from a
/// class-wide sample of vertices, and the shape's diameter.
#[derive(Clone, Debug)]
pub struct EvalGeodesics {
    /// The sample vertex ids (geodesic FPS on the class's first test shape, in picking order: any
    /// prefix is itself a farthest point sample).
    pub samples: Vec<u32>,
    /// `#V × samples`: distance from each sample to every vertex, unit-area units.
    pub fields: DMatrix<f32>,
    /// Geodesic diameter estimate, unit-area units.
    pub diameter: f64,
}

/// Evaluation geodesics of every test shape: `count` geodesic farthest points of the first test
/// shape of its class (a class shares vertex ids, so the same ids serve each of its shapes), then
/// each shape's distance fields from them and its diameter. One heat-method factorisation per
/// shape.
///
/// # Errors
/// [`ExperimentError::Geodesic`] naming the shape.
pub fn eval_geodesics(
    test: &[PreparedShape],
    count: usize,
) -> Result<Vec<EvalGeodesics>, ExperimentError> {
    let solvers: Vec<HeatGeodesics> = test
        .par_iter()
        .map(|shape| {
            HeatGeodesics::new(&shape.mesh).map_err(|source| ExperimentError::Geodesic {
                shape: shape.name.clone(),
                source,
            })
        })
        .collect::<Result<_, _>>()?;
    let class_of = class_indices(test);
    let classes = class_of.iter().max().map_or(0, |c| c + 1);
    let samples: Vec<Vec<usize>> = (0..classes)
        .into_par_iter()
        .map(|c| {
            let s = class_of
                .iter()
                .position(|&x| x == c)
                .expect("class has a shape");
            solvers[s]
                .farthest_point_sampling(count.min(test[s].mesh.vertices.len()), 0)
                .map(|(r, _)| r)
                .map_err(|source| ExperimentError::Geodesic {
                    shape: test[s].name.clone(),
                    source,
                })
        })
        .collect::<Result<_, _>>()?;
    test.par_iter()
        .zip(&solvers)
        .zip(&class_of)
        .map(|((shape, g), &c)| {
            let err = |source| ExperimentError::Geodesic {
                shape: shape.name.clone(),
                source,
            };
            let d = g.distances(&samples[c]).map_err(err)?;
            let s = shape.area_scale;
            let fields = DMatrix::from_fn(d.nrows(), d.ncols(), |i, j| (d[(i, j)] * s) as f32);
            let (_, _, diam) = g.diameter().map_err(err)?;
            Ok(EvalGeodesics {
                samples: samples[c].iter().map(|&v| v as u32).collect(),
                fields,
                diameter: diam * s,
            })
        })
        .collect()
}

/// CMC percentages reported (0 = top-1).
pub const CMC_PERCENTS: [f64; 6] = [0.0, 0.1, 1.0, 5.0, 10.0, 25.0];

/// Geodesic-error thresholds of the error curve (fractions of the diameter).
pub fn error_thresholds() -> Vec<f64> {
    (0..=50).map(|i| i as f64 * 0.005).collect()
}

/// The result of one method on one test pair.
#[derive(Clone, Debug)]
pub struct PairResult {
    /// Method.
    pub method: MethodKind,
    /// Bits (0 for real-valued methods).
    pub bits: usize,
    /// Shape A (queries) and B (candidates).
    pub pair: (String, String),
    /// Hit rates at [`CMC_PERCENTS`].
    pub cmc: Vec<f64>,
    /// A dense CMC curve: hit rate at 0, 0.5, …, 25 % of the candidates.
    pub cmc_curve: Vec<f64>,
    /// Error curve of the sampled top-1 matches at [`error_thresholds`], ties at the minimum
    /// distance broken uniformly at random (each sample contributes the fraction of its tied
    /// candidates within a threshold; see [`crate::eval::expected_error_curve`]).
    pub errors: Vec<f64>,
    /// The paper's Figure-5 count: of the first 100 samples on A, top-1 matches with geodesic
    /// error below 10% of B's diameter, **expected under uniform random tie-breaking** (a sample
    /// whose minimum distance is shared by k candidates, j of them within 10%, counts j/k), the
    /// convention the CMC ranks use. Fractional for binary codes; real-valued distances rarely tie.
    pub fig5: f64,
    /// The same count with the lowest-index candidate among the ties taken as the match (the rule
    /// before 2026-12-12; biased by the vertex order, kept for comparison with older tables).
    pub fig5_lowest_index: usize,
    /// Seconds to match every vertex of A against B (top-1), descriptors given.
    pub match_seconds: f64,
    /// The seed the method was trained or fitted with ([`TrainConfig::seed`]: LBSSD's training,
    /// the LSH hyperplanes; see [`run_benchmark`]); `None` for the deterministic real-valued
    /// methods (HKS, WKS).
    pub seed: Option<u64>,
}

/// Describes every shape with a fitted method (in parallel), once, for all the pairs it is in.
///
/// # Errors
/// [`ExperimentError::Codes`] naming the shape that cannot be described.
pub fn describe_all(
    fitted: &Fitted,
    shapes: &[PreparedShape],
) -> Result<Vec<Descriptors>, ExperimentError> {
    shapes
        .par_iter()
        .map(|p| {
            fitted
                .describe(&p.values, p.vectors.as_ref())
                .map_err(|source| ExperimentError::Codes {
                    shape: p.name.clone(),
                    source,
                })
        })
        .collect()
}

/// Evaluates one method on a test pair `(a, b)` with identity ground truth, given both shapes'
/// descriptors under `method` ([`describe_all`]); `geo_b` holds B's distance fields from the
/// evaluation samples.
///
/// # Errors
/// [`ExperimentError::Codes`] when the two descriptor sets cannot be compared.
///
/// # Panics
/// When `da` and `db` are not of the same kind (one binary, one real-valued).
pub fn evaluate_pair(
    method: MethodKind,
    bits: usize,
    (a, da): (&PreparedShape, &Descriptors),
    (b, db): (&PreparedShape, &Descriptors),
    geo_b: &EvalGeodesics,
) -> Result<PairResult, ExperimentError> {
    let n = a.mesh.vertices.len().min(b.mesh.vertices.len());
    let truth: Vec<u32> = (0..n as u32).collect();
    let t = Instant::now();
    let ranks: Ranks = match (da, db) {
        (Descriptors::Binary(ca), Descriptors::Binary(cb)) => {
            ca.ranks_in(cb, &truth)
                .map_err(|source| ExperimentError::Codes {
                    shape: a.name.clone(),
                    source,
                })?
        }
        (Descriptors::Real(ra), Descriptors::Real(rb)) => {
            ranks_real(&ra.columns(0, n).into_owned(), rb, &truth)
        }
        _ => unreachable!("both shapes are described by the same method"),
    };
    // Time top-1 matching alone (ranks also counts every candidate for the CMC).
    let match_seconds = match (da, db) {
        (Descriptors::Binary(ca), Descriptors::Binary(cb)) => {
            let t = Instant::now();
            let _ = ca.nearest_in(cb);
            t.elapsed().as_secs_f64()
        }
        _ => t.elapsed().as_secs_f64(),
    };
    // Every candidate tied at each sample's minimum distance, and their errors.
    let tied: Vec<Vec<u32>> = geo_b
        .samples
        .par_iter()
        .map(|&s| match (da, db) {
            (Descriptors::Binary(ca), Descriptors::Binary(cb)) => ca.tied_minima_in(s as usize, cb),
            (Descriptors::Real(ra), Descriptors::Real(rb)) => {
                tied_minima_real(ra.column(s as usize).as_slice(), rb)
            }
            _ => unreachable!("both shapes are described by the same method"),
        })
        .collect();
    let tied_errors: Vec<Vec<f64>> = tied
        .iter()
        .enumerate()
        .map(|(j, c)| {
            c.iter()
                .map(|&m| f64::from(geo_b.fields[(m as usize, j)]) / geo_b.diameter)
                .collect()
        })
        .collect();
    let fig5 = tied_errors
        .iter()
        .take(100)
        .map(|e| fraction_below(e, 0.1, false))
        .sum();
    let fig5_lowest_index = geo_b
        .samples
        .iter()
        .enumerate()
        .take(100)
        .filter(|(j, &s)| {
            let m = ranks.top1[s as usize] as usize;
            f64::from(geo_b.fields[(m, *j)]) / geo_b.diameter < 0.1
        })
        .count();
    let curve_points: Vec<f64> = (0..=50).map(|i| i as f64 * 0.5).collect();
    Ok(PairResult {
        method,
        bits: if method.is_binary() { bits } else { 0 },
        pair: (a.name.clone(), b.name.clone()),
        cmc: ranks.cmc(&CMC_PERCENTS),
        cmc_curve: ranks.cmc(&curve_points),
        errors: expected_error_curve(&tied_errors, &error_thresholds()),
        fig5,
        fig5_lowest_index,
        match_seconds,
        seed: None,
    })
}

/// Fits every requested method on `train` and evaluates it on the ordered test `pairs`
/// (indices into `test`; A queries, B candidates) with identity ground truth. Evaluation
/// samples are `samples` geodesic farthest points of the first test shape of each class (its shapes share vertex
/// ids, so the same ids serve every test shape). Returns the per-pair results and the fitted
/// methods in the order run. `log` receives one summary line per method, width and seed.
///
/// Every randomised method (the binary ones: LBSSD's training, OSSD's training and LSH
/// hyperplanes, HKS-/WKS-LSH's hyperplanes) is fitted `seeds` times, with
/// [`TrainConfig::seed`] = `cfg.seed`, `cfg.seed + 1`, …, `cfg.seed + seeds − 1`, on the same
/// training data, test pairs and evaluation samples; each result carries its seed
/// ([`PairResult::seed`]). The real-valued HKS and WKS are deterministic and run once (seed
/// `None`). `seeds = 1` is the single-seed evaluation (the results of seed `cfg.seed` do not
/// depend on `seeds`). [`Benchmark::fitted`] keeps the fits of the first seed only.
///
/// # Errors
/// [`ExperimentError::Config`] for `seeds = 0` or no test shapes; any pipeline error, naming
/// the shape.
#[allow(clippy::too_many_arguments)]
pub fn run_benchmark(
    train: &[PreparedShape],
    test: &[PreparedShape],
    pairs: &[(usize, usize)],
    methods: &[MethodKind],
    bits: &[usize],
    cfg: &TrainConfig,
    seeds: usize,
    samples: usize,
    log: &mut dyn FnMut(&str),
    progress: &mut dyn FnMut(&Progress),
) -> Result<Benchmark, ExperimentError> {
    if test.is_empty() {
        return Err(ExperimentError::Config("no test shapes".into()));
    }
    if seeds == 0 {
        return Err(ExperimentError::Config(
            "seeds: must be at least 1 (the number of seeds each randomised method is fitted with)"
                .into(),
        ));
    }
    let t = Instant::now();
    let data = training_data(train, cfg)?;
    log(&format!(
        "training data: {} vertices, {} references, mean diameter {:.3} ({:.1} s)",
        data.features.ncols(),
        data.balls.refs.iter().map(Vec::len).sum::<usize>(),
        data.mean_diameter,
        t.elapsed().as_secs_f64()
    ));
    crate::interrupt::check()?;
    let geo = eval_geodesics(test, samples)?;
    crate::interrupt::check()?;
    let mut results = Vec::new();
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
                crate::interrupt::check()?;
                let fit_seconds = t.elapsed().as_secs_f64();
                let start = results.len();
                let descs = describe_all(&fitted, test)?;
                for &(i, j) in pairs {
                    crate::interrupt::check()?;
                    let mut r = evaluate_pair(
                        method,
                        w,
                        (&test[i], &descs[i]),
                        (&test[j], &descs[j]),
                        &geo[j],
                    )?;
                    r.seed = seed;
                    results.push(r);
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
    })
}

/// What [`run_benchmark`] returns.
#[derive(Clone, Debug)]
pub struct Benchmark {
    /// One entry per (method, width, seed, test pair), in that order.
    pub results: Vec<PairResult>,
    /// The fitted methods with their widths, in the order run; of several seeds, the first's.
    pub fitted: Vec<(Fitted, usize)>,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn margin(p: &LossParams) -> f64 {
        match p.negative {
            NegativeLoss::Hinge { margin } => margin,
            NegativeLoss::Paper => f64::NAN,
        }
    }

    /// The pools equal a brute-force nearest search in z-scored input space, per shape, with
    /// each shape's own reference columns and exclusions.
    #[test]
    fn hard_pools_match_a_brute_force_search() {
        let (dim, n) = (5, [30usize, 24]);
        let mut rng = crate::nn::SplitMix(7);
        let features = DMatrix::<f32>::from_fn(dim, n[0] + n[1], |i, _| {
            (rng.uniform() as f32 - 0.5) * (1.0 + i as f32)
        });
        let offsets = [0, n[0]];
        let refs = vec![vec![3, 17], vec![0, 9, 20]];
        let class_of = [0, 1];
        let near = vec![
            vec![vec![2, 3, 4], vec![17]],
            vec![vec![0, 1], vec![8, 9, 10, 11], vec![20]],
        ];
        let pools = hard_pools(&features, &offsets, &n, &class_of, &refs, &near, 4);
        let (mean, inv) = zscore_stats(&features);
        let z = |c: usize, i: usize| (features[(i, c)] - mean[i]) * inv[i];
        for s in 0..2 {
            assert_eq!(pools[s].len(), refs[s].len());
            for (j, &r) in refs[s].iter().enumerate() {
                let d = |v: usize| {
                    (0..dim)
                        .map(|i| (z(offsets[s] + v, i) - z(offsets[s] + r, i)).powi(2))
                        .sum::<f32>()
                };
                let mut want: Vec<(f32, u32)> = (0..n[s] as u32)
                    .filter(|v| !near[s][j].contains(v))
                    .map(|v| (d(v as usize), v))
                    .collect();
                want.sort_by(|a, b| a.0.total_cmp(&b.0));
                let mut want: Vec<u32> = want[..4].iter().map(|w| w.1).collect();
                want.sort_unstable();
                assert_eq!(pools[s][j], want, "shape {s} reference {r}");
            }
        }
    }

    #[test]
    fn wide_fields_apply_from_64_bits_on_one_config() {
        // One configuration serves every width of an evaluation: the width is set per fit.
        let cfg = TrainConfig {
            decorrelation: 0.01,
            wide_decorrelation: 0.3,
            margin_scale: 1.4,
            wide_margin_scale: 1.2,
            ..TrainConfig::default_recipe(16)
        };
        let at = |bits| {
            TrainConfig {
                bits,
                ..cfg.clone()
            }
            .loss()
        };
        for bits in [16, 32] {
            assert_eq!(at(bits).decorrelation, 0.01);
            assert!((margin(&at(bits)) - 1.4 * (bits as f64).sqrt()).abs() < 1e-12);
        }
        for bits in [64, 128] {
            assert_eq!(at(bits).decorrelation, 0.3);
            assert!((margin(&at(bits)) - 1.2 * (bits as f64).sqrt()).abs() < 1e-12);
        }
    }

    #[test]
    fn recipes_keep_their_decorrelation_weights() {
        // Default: off below 64 bits, 0.05 from 64 (what fit_method used to force); paper: off.
        for bits in [16, 32, 64] {
            let d = TrainConfig::default_recipe(32);
            let w = TrainConfig { bits, ..d }.loss().decorrelation;
            assert_eq!(w, if bits >= 64 { 0.05 } else { 0.0 });
            let p = TrainConfig::paper_recipe(32);
            assert_eq!(TrainConfig { bits, ..p }.loss().decorrelation, 0.0);
        }
    }

    #[test]
    fn transfer_recipe_is_the_tosca_recipe_for_eight_epochs_decorrelated_at_every_width() {
        for bits in [16, 32, 64] {
            let t = TrainConfig::transfer_recipe(bits);
            assert_eq!(t.epochs, 8);
            assert_eq!(t.epochs, TrainConfig::default_recipe(bits).epochs);
            assert_eq!((t.bases, t.near_negatives), (4, 10));
            assert_eq!(
                TrainConfig {
                    epochs: 2,
                    decorrelation: 0.0,
                    ..t.clone()
                },
                TrainConfig::tosca_recipe(bits)
            );
            let loss = t.loss();
            let scale = if bits >= 64 { 1.2 } else { 1.4 };
            assert!((margin(&loss) - scale * (bits as f64).sqrt()).abs() < 1e-12);
            assert_eq!(loss.decorrelation, 8.0);
            use crate::jobs::Protocol;
            assert_eq!(Protocol::Humans.recipe(Recipe::Default, bits), t);
            assert_eq!(
                Protocol::Scape.recipe(Recipe::Default, bits),
                TrainConfig::default_recipe(bits)
            );
        }
    }

    #[test]
    fn ossd_keeps_the_papers_share_of_spline_bases() {
        let at = |bases, eigenpairs| {
            ossd_bases(&TrainConfig {
                bases,
                eigenpairs,
                ..TrainConfig::default_recipe(32)
            })
        };
        assert_eq!(at(4, 300), 150, "TOSCA recipe: OSSD still gets m = 150");
        assert_eq!(at(150, 300), 150, "SCAPE recipe: unchanged");
        assert_eq!(at(50, 50), 50, "demo: unchanged");
        assert_eq!(at(200, 300), 200);
        assert_eq!(at(4, 6), 4, "a cubic table needs 4 bases");
    }
}
