//! Training data: everything the fits share, computed once per training set: the spline table
//! fitted on the training eigenvalues, every training vertex's input vector, geodesic balls of
//! `radius_fraction ×` the mean diameter around geodesic farthest-point references per class
//! ([`super::pairs::Balls`]), and optional hard-negative pools. The ground truth is "same vertex
//! id within a class" ([`training_data`]) or a per-shape correspondence to a class-wide template
//! ([`training_data_with`], [`Templates`]).

use super::pairs::Balls;
use super::recipe::{ossd_bases, TrainConfig};
use super::train::zscore_stats;
use crate::encoding::descriptors::{fit_spline, geometry_vectors};
use crate::encoding::features::InputSpec;
use crate::geometry::geodesic::HeatGeodesics;
use crate::geometry::spectrum::PreparedShape;
use nalgebra::DMatrix;
use rayon::prelude::*;

/// Why the training data could not be built; each names the shape it concerns.
#[derive(Debug, thiserror::Error)]
pub enum TrainingDataError {
    /// The training set cannot work (no shapes, too few eigenpairs for the recipe).
    #[error("{0}")]
    Config(String),
    /// A shape's input vectors could not be formed (a non-finite eigenpair, …).
    #[error("{shape}: {source}")]
    Inputs {
        /// The shape.
        shape: String,
        /// The core's reason.
        source: lbssd_core::Error,
    },
    /// Geodesic distances on a shape failed.
    #[error("{shape}: geodesics: {source}")]
    Geodesic {
        /// The shape.
        shape: String,
        /// Why.
        source: crate::geometry::geodesic::GeodesicError,
    },
}

/// What training needs, computed once and shared by every method and bit count.
#[derive(Clone, Debug)]
pub struct TrainingData {
    /// The spline table fitted on the training eigenvalues.
    pub spline: lbssd_core::SplineTable,
    /// The LBSSD models' input block (spline, eigenpairs, WKS energies from the config).
    pub spec: InputSpec,
    /// Raw (not z-scored) input vectors of every training vertex, stacked by shape:
    /// `(m + E) × Σ#V` ([`crate::encoding::features::input_vectors`]; rows `0..m` are the L2-normalised
    /// geometry vectors).
    pub features: DMatrix<f32>,
    /// OSSD's spline table: [`super::recipe::ossd_bases`] bases fitted on the same eigenvalues (equal to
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

/// Ground truth as a correspondence to a template, per shape: `templates[s]` is `None` for the
/// "same vertex id" ground truth (template point `t` is vertex `t`), or `Some(points)` with
/// `points[t]` the 0-based vertex of shape `s` at template point `t` (every shape of a class has
/// the same number of template points; see `docs/collections.md`).
pub type Templates = [Option<Vec<u32>>];

/// Builds the training data with the "same vertex id" ground truth: [`training_data_with`]
/// with no template correspondences.
///
/// # Errors
/// As [`training_data_with`].
pub fn training_data(
    shapes: &[PreparedShape],
    cfg: &TrainConfig,
) -> Result<TrainingData, TrainingDataError> {
    training_data_with(shapes, &vec![None; shapes.len()], cfg)
}

/// Geodesic farthest point sampling restricted to `candidates` (vertices of the solver's mesh):
/// starts at `candidates[0]`, then repeatedly adds the candidate farthest from all picked ones
/// (ties: the lowest candidate index). Returns `count.min(candidates.len())` indices into
/// `candidates`, in the order picked. Candidates at one vertex are picked at most once.
///
/// # Errors
/// Geodesic errors (a candidate out of range).
pub fn farthest_candidates(
    solver: &HeatGeodesics,
    candidates: &[u32],
    count: usize,
) -> Result<Vec<usize>, crate::geometry::geodesic::GeodesicError> {
    let count = count.min(candidates.len());
    let mut picked = Vec::with_capacity(count);
    let mut nearest = vec![f64::INFINITY; candidates.len()];
    let mut next = 0;
    while picked.len() < count {
        picked.push(next);
        let d = solver.distance_from(candidates[next] as usize)?;
        let mut best = (f64::NEG_INFINITY, usize::MAX);
        for (i, (m, &c)) in nearest.iter_mut().zip(candidates).enumerate() {
            *m = m.min(d[c as usize]);
            if *m > best.0 && *m > 0.0 {
                best = (*m, i);
            }
        }
        if best.1 == usize::MAX {
            break; // every candidate sits on a picked vertex
        }
        next = best.1;
    }
    Ok(picked)
}

/// Builds the training data: spline fit, geometry vectors, reference points per class
/// (`cfg.references` geodesic farthest points on the class's first shape: among all its
/// vertices for the same-vertex-id ground truth, among its template points when
/// `templates[s]` is set, [`farthest_candidates`]), balls of `radius_fraction × mean diameter`
/// around each reference's vertex on every shape ([`Balls::anchor`]).
///
/// # Errors
/// [`TrainingDataError::Config`] for fewer than one shape, too few eigenpairs, `templates` of
/// the wrong length, a class mixing template and same-id shapes, different template sizes in
/// one class or a template vertex out of range; geodesic errors.
pub fn training_data_with(
    shapes: &[PreparedShape],
    templates: &Templates,
    cfg: &TrainConfig,
) -> Result<TrainingData, TrainingDataError> {
    if templates.len() != shapes.len() {
        return Err(TrainingDataError::Config(format!(
            "{} template correspondences for {} training shapes",
            templates.len(),
            shapes.len()
        )));
    }
    if let Some((p, t)) = shapes.iter().zip(templates).find(|(p, t)| {
        t.as_ref()
            .is_some_and(|t| t.iter().any(|&v| v as usize >= p.mesh.vertices.len()))
    }) {
        let bad = t
            .as_ref()
            .and_then(|t| t.iter().find(|&&v| v as usize >= p.mesh.vertices.len()));
        return Err(TrainingDataError::Config(format!(
            "{}: template vertex {} out of range ({} vertices)",
            p.name,
            bad.copied().unwrap_or(0),
            p.mesh.vertices.len()
        )));
    }
    if shapes.is_empty() {
        return Err(TrainingDataError::Config("no training shapes".into()));
    }
    let s = cfg.eigenpairs;
    if let Some(short) = shapes.iter().find(|p| p.values.len() < s) {
        return Err(TrainingDataError::Config(format!(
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
                    |source| TrainingDataError::Inputs {
                        shape: p.name.clone(),
                        source,
                    },
                )
            })
            .collect::<Result<_, _>>()?;
        Some(stack_columns(usize::from(ossd_spline.bases), &blocks))
    };
    let feats: Vec<DMatrix<f32>> = shapes
        .par_iter()
        .map(|p| {
            crate::encoding::features::input_vectors(&spec, &p.values, p.vectors.as_ref()).map_err(
                |source| TrainingDataError::Inputs {
                    shape: p.name.clone(),
                    source,
                },
            )
        })
        .collect::<Result<_, _>>()?;
    let features = stack_columns(spec.width(), &feats);
    let geo_err = |shape: &str| {
        let shape = shape.to_string();
        move |source| TrainingDataError::Geodesic { shape, source }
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
    for (s, &c) in class_of.iter().enumerate() {
        let first = class_of
            .iter()
            .position(|&x| x == c)
            .expect("class has a shape");
        let size = |i: usize| templates[i].as_ref().map(Vec::len);
        if size(s).is_some() != size(first).is_some()
            || (size(s).is_some() && size(s) != size(first))
        {
            return Err(TrainingDataError::Config(format!(
                "{} and {} are of one class but their ground truth differs ({} and {})",
                shapes[first].name,
                shapes[s].name,
                size(first).map_or("same vertex id".into(), |n| format!("{n} template points")),
                size(s).map_or("same vertex id".into(), |n| format!("{n} template points")),
            )));
        }
    }
    // References per class: geodesic FPS on the class's first training shape (among its
    // template points when it has a template correspondence).
    let refs: Vec<Vec<usize>> = (0..classes)
        .into_par_iter()
        .map(|c| {
            let s = class_of
                .iter()
                .position(|&x| x == c)
                .expect("class has a shape");
            match &templates[s] {
                Some(points) => farthest_candidates(&solvers[s], points, cfg.references)
                    .map_err(geo_err(&shapes[s].name)),
                None => {
                    let count = cfg.references.min(shapes[s].mesh.vertices.len());
                    solvers[s]
                        .farthest_point_sampling(count, 0)
                        .map(|(r, _)| r)
                        .map_err(geo_err(&shapes[s].name))
                }
            }
        })
        .collect::<Result<_, _>>()?;
    // Each shape's vertex at each reference of its class.
    let anchors: Vec<Vec<usize>> = (0..shapes.len())
        .map(|s| match &templates[s] {
            Some(points) => refs[class_of[s]]
                .iter()
                .map(|&t| points[t] as usize)
                .collect(),
            None => refs[class_of[s]].clone(),
        })
        .collect();
    let radius = cfg.radius_fraction * mean_diameter;
    let near_radius = radius * cfg.near_factor.max(1.0);
    type Within = (Vec<Vec<u32>>, Vec<Vec<u32>>);
    let within: Vec<Within> = shapes
        .par_iter()
        .zip(&solvers)
        .zip(&class_of)
        .enumerate()
        .map(|(s, ((p, g), &c))| {
            let d = g.distances(&anchors[s]).map_err(geo_err(&p.name))?;
            // Back to mesh units.
            let (limit, near_limit) = (radius / p.area_scale, near_radius / p.area_scale);
            Ok((0..refs[c].len())
                .map(|r| super::pairs::within(d.nrows(), |v| d[(v, r)], limit, near_limit))
                .unzip())
        })
        .collect::<Result<_, TrainingDataError>>()?;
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
            &anchors,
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
            anchors: templates.iter().any(Option::is_some).then(|| {
                anchors
                    .iter()
                    .map(|r| r.iter().map(|&v| v as u32).collect())
                    .collect()
            }),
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
/// all of `features`, then per reference the `k` vertices outside its near set closest to it
/// (`anchors[s]`: shape `s`'s vertex at each reference of its class).
fn hard_pools(
    features: &DMatrix<f32>,
    offsets: &[usize],
    vertices: &[usize],
    anchors: &[Vec<usize>],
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
            let r = &anchors[s];
            let q = DMatrix::from_fn(z.nrows(), r.len(), |i, j| z[(i, r[j])]);
            // gram[(j, v)] = q_j · z_v
            let gram = q.tr_mul(&z);
            (0..r.len())
                .map(|j| {
                    let qn = norms[r[j]];
                    super::pairs::hard_pool(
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

/// The blocks side by side (`rows × Σ cols`): per-shape column blocks stacked in shape order.
pub fn stack_columns(rows: usize, blocks: &[DMatrix<f32>]) -> DMatrix<f32> {
    let total: usize = blocks.iter().map(|f| f.ncols()).sum();
    let mut out = DMatrix::<f32>::zeros(rows, total);
    let mut col = 0;
    for f in blocks {
        out.columns_mut(col, f.ncols()).copy_from(f);
        col += f.ncols();
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The pools equal a brute-force nearest search in z-scored input space, per shape, with
    /// each shape's own reference columns and exclusions.
    #[test]
    fn hard_pools_match_a_brute_force_search() {
        let (dim, n) = (5, [30usize, 24]);
        let mut rng = lbssd_core::SplitMix64(7);
        let features = DMatrix::<f32>::from_fn(dim, n[0] + n[1], |i, _| {
            (rng.uniform() as f32 - 0.5) * (1.0 + i as f32)
        });
        let offsets = [0, n[0]];
        let refs = vec![vec![3, 17], vec![0, 9, 20]];
        let near = vec![
            vec![vec![2, 3, 4], vec![17]],
            vec![vec![0, 1], vec![8, 9, 10, 11], vec![20]],
        ];
        let pools = hard_pools(&features, &offsets, &n, &refs, &near, 4);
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
}
