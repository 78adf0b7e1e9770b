//! ZoomOut-style spectral refinement of a pointwise map (written from Melzi et al., *ZoomOut:
//! Spectral Upsampling for Efficient Shape Correspondence*, 2019): alternate a functional map
//! estimated from the pointwise map and a pointwise map recovered from the functional map by
//! nearest neighbours, while the spectral basis grows from `k_start` to `k_end` eigenfunctions.
//!
//! Conventions (the map direction matters):
//!
//! - The pointwise map `T: A → B` is a list with one entry per vertex of A, the 0-based index of
//!   its image on B (`map[i] = T(i)`).
//! - Its functional map `C` (`k × k`) transfers functions from B to A in the spectral bases:
//!   `f ∘ T ≈ Φ_A C Φ_B⁺ f`. With M-orthonormal bases (`Φᵀ M Φ = I`, the eigenvectors of
//!   [`crate::eigen`]) it is `C = Φ_A[:, :k]ᵀ M_A Π Φ_B[:, :k]`, `Π` the `#A × #B` 0/1 matrix of
//!   `T`, `M_A` A's lumped mass.
//! - The pointwise map recovered from `C`: `T(i) = argmin_j ‖(Φ_A[:, :k] C)[i] − Φ_B[j, :k]‖`
//!   (nearest neighbours, [`super::knn`]).
//! - Sign and order of eigenvectors do not matter (the map absorbs them), but both shapes' bases
//!   must be of the same operator (unit-area cotangent Laplacian, lumped mass) so that
//!   eigenfunction `k` on A and on B belong to the same eigenvalue range.
//!
//! **Sampled refinement** ([`ZoomOutParams::samples`]): the iterations run on a subset `S` of A's
//! vertices (Euclidean farthest points), each step fitting `C` by mass-weighted least squares on
//! `S`, `min ‖W^½ (Φ_A[S] C − Φ_B[T(S)])‖` (with `S` = every vertex this is the formula above,
//! since `Φᵀ M Φ = I`); the last `C` then maps every vertex. The paper reports this as much
//! faster at a small loss; `docs/correspondence.md` has the measurement here.
//!
//! **Orientation cue** ([`Cue`]): extra per-vertex columns appended to both sides of every
//! nearest-neighbour search (A's as queries, B's with the points), for instance the
//! reflection-odd descriptors of [`super::orientation`], so that the search prefers images whose
//! cue agrees.

use super::knn::PointSet;
use super::local::{nearest_near, Neighbours};
use super::RefineError;
use faer::linalg::matmul::matmul;
use faer::linalg::solvers::Solve;
use faer::{Accum, Mat, MatRef, Par, Side};

/// The iteration schedule of [`zoomout`]. Defaults: `k_start` 20, `k_end` 120, `step` 5 (the
/// schedule the paper and pyFM use on human shapes: about 15 eigenfunctions tell front from
/// back), `samples` 0 (every vertex; adopted 2026-12-24 over 2,000 samples: fewer failures and
/// a lower mean on the SCAPE validation folds), `full_from` 0 (running only the steps from a
/// basis of 90 or 105 on every vertex was faster but failed 9 of 35 validation pairs against
/// 6), `local_from` 90 with `local_rings` 3 (adopted 2026-12-24: the same 6 failures of 35 and
/// the folds' mean 0.0002 higher, for about a quarter less time per pair; from 70 it failed 7),
/// no polish, orthogonal projection on (chosen on validation splits,
/// `docs/correspondence.md`). The browser keeps a sample
/// ([`BROWSER_SAMPLES`]): it has one thread, and every vertex costs `#A · #B` per step.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ZoomOutParams {
    /// Basis size of the first step (≥ 1).
    pub k_start: usize,
    /// Basis size of the last step (≥ `k_start`; at most the eigenpairs of either shape).
    pub k_end: usize,
    /// Increase of the basis size per step (≥ 1). The last step is always `k_end`.
    pub step: usize,
    /// Vertices of A the iterations run on (Euclidean farthest-point sample from vertex 0); 0 or
    /// at least `#A` runs on every vertex.
    pub samples: usize,
    /// With a sample (`samples` above 0 and below `#A`): the basis size from which the steps
    /// run on every vertex of A instead (the map of the sample is carried to every vertex by
    /// that step's `C`). 0: never; the sample runs the whole schedule and only the last map
    /// covers every vertex.
    pub full_from: usize,
    /// The basis size from which each step searches, for every vertex of A, only the vertices
    /// of B within [`ZoomOutParams::local_rings`] edge rings of its previous image (exact
    /// distances, [`super::local`]) instead of all of B. Needs B's adjacency
    /// ([`zoomout_with`]); applies only to steps on every vertex (not to a sample's steps). 0:
    /// never (every step searches all of B).
    pub local_from: usize,
    /// The rings of the local search (`local_from` above 0).
    pub local_rings: usize,
    /// Extra iterations at `k_end` after the schedule (each refits `C` and the map at the full
    /// basis size; the low-`k` steps leave an error that these remove).
    pub polish: usize,
    /// Replace each fitted `C` by the nearest orthogonal matrix (`U Vᵀ` of its SVD), the
    /// functional map of an isometry between M-orthonormal bases.
    pub orthogonal: bool,
}

/// The sample the browser page's refinement iterates on (`web/geometry.mjs`; the command line
/// runs on every vertex by default). `lbssd correspond --samples 2000` gives the page's map.
pub const BROWSER_SAMPLES: usize = 2000;

impl Default for ZoomOutParams {
    fn default() -> Self {
        ZoomOutParams {
            k_start: 20,
            k_end: 120,
            step: 5,
            samples: 0,
            full_from: 0,
            local_from: 90,
            local_rings: 3,
            polish: 0,
            orthogonal: true,
        }
    }
}

impl ZoomOutParams {
    /// The basis sizes of the steps: `k_start, k_start + step, …, k_end` (always ending at
    /// `k_end`), then `polish` more at `k_end`.
    pub fn schedule(&self) -> Vec<usize> {
        let mut ks: Vec<usize> = (self.k_start..self.k_end)
            .step_by(self.step.max(1))
            .collect();
        ks.extend(std::iter::repeat_n(self.k_end, 1 + self.polish));
        ks
    }
}

/// A shape as the refinement sees it: M-orthonormal eigenvectors (`#V × K`, ascending
/// eigenvalues, `Φᵀ M Φ = I`) and the diagonal of the lumped mass (`#V`), both of the unit-area
/// shape (as [`crate::spectrum::compute`] gives them).
#[derive(Clone, Copy, Debug)]
pub struct SpectralShape<'a> {
    /// Eigenvectors, `#V × K`.
    pub vectors: MatRef<'a, f64>,
    /// Lumped mass diagonal, `#V`.
    pub mass: &'a [f64],
}

/// Extra per-vertex columns appended to every nearest-neighbour search of [`zoomout`]: `a`
/// (`#A × c`) to the queries, `b` (`#B × c`) to the points, both multiplied by `weight`.
#[derive(Clone, Copy, Debug)]
pub struct Cue<'a> {
    /// A's columns, `#A × c`.
    pub a: MatRef<'a, f64>,
    /// B's columns, `#B × c`.
    pub b: MatRef<'a, f64>,
    /// Their weight against the spectral embedding (whose rows have squared norms of order `k`
    /// on a unit-area shape).
    pub weight: f64,
}

/// What [`zoomout`] returns.
#[derive(Clone, Debug)]
pub struct Refined {
    /// The refined map `T: A → B`, one index into B per vertex of A.
    pub map: Vec<u32>,
    /// The last functional map, `k_end × k_end`, B's coefficients to A's (see the module docs).
    pub fmap: Mat<f64>,
    /// The basis sizes of the steps that ran.
    pub schedule: Vec<usize>,
    /// The objective of the last nearest-neighbour search, needing no ground truth: the
    /// mass-weighted mean over every vertex `i` of A of `‖[Φ_A[i, :k_end] C, w·cue_A(i)] −
    /// [Φ_B[T(i), :k_end], w·cue_B(T(i))]‖²` (how far the final map is from being the map of its
    /// own functional map). Lower is better; comparable between runs on the same two shapes
    /// with the same `k_end` and cue.
    pub energy: f64,
}

/// Refines the pointwise map `init: A → B` (one index into B per vertex of A) by ZoomOut (the
/// [module docs](self) give the conventions), optionally with a [`Cue`]. Every step searches
/// all of B ([`ZoomOutParams::local_from`] is not used: it needs B's mesh, [`zoomout_with`]).
///
/// # Errors
/// [`RefineError`] for a schedule that does not fit the bases, an `init` or `mass` of the wrong
/// length, an index out of range, or cue columns that do not match.
///
/// ```
/// use lbssd_geometry::refine::{zoomout, SpectralShape, ZoomOutParams};
/// use lbssd_geometry::{eigen::EigenParams, shapes::icosphere, spectrum::compute};
/// // A shape matched to itself from a map that is wrong on a tenth of the vertices.
/// let mesh = icosphere(3, 1.0);
/// let c = compute(&mesh, &EigenParams { k: 30, ..Default::default() }).unwrap();
/// let shape = SpectralShape { vectors: c.record.vectors.as_ref(), mass: &c.operators.mass };
/// let n = mesh.vertices.len() as u32;
/// let init: Vec<u32> = (0..n).map(|i| if i % 10 == 0 { (i + 1) % n } else { i }).collect();
/// let params = ZoomOutParams { k_start: 4, k_end: 25, step: 3, samples: 0, ..Default::default() };
/// let r = zoomout(shape, shape, &init, &params, None).unwrap();
/// assert!(r.map.iter().enumerate().all(|(i, &j)| j as usize == i));
/// ```
pub fn zoomout(
    a: SpectralShape<'_>,
    b: SpectralShape<'_>,
    init: &[u32],
    params: &ZoomOutParams,
    cue: Option<Cue<'_>>,
) -> Result<Refined, RefineError> {
    zoomout_with(a, b, init, params, cue, None)
}

/// [`zoomout`] with B's vertex adjacency, which the local search of
/// [`ZoomOutParams::local_from`] needs (`None`: every step searches all of B, as [`zoomout`]).
///
/// # Errors
/// As [`zoomout`]; [`RefineError::Length`] for an adjacency over another vertex count than B's.
pub fn zoomout_with(
    a: SpectralShape<'_>,
    b: SpectralShape<'_>,
    init: &[u32],
    params: &ZoomOutParams,
    cue: Option<Cue<'_>>,
    neighbours: Option<&Neighbours>,
) -> Result<Refined, RefineError> {
    let (na, nb) = (a.vectors.nrows(), b.vectors.nrows());
    check(a, b, init, params, cue)?;
    let local = match (params.local_from, neighbours) {
        (0, _) | (_, None) => None,
        (_, Some(n)) if n.len() != nb => {
            return Err(RefineError::Length {
                what: "B's adjacency",
                expected: nb,
                found: n.len(),
            })
        }
        (from, Some(n)) => Some((from, n)),
    };
    let mut sample: Vec<usize> = if params.samples == 0 || params.samples >= na {
        (0..na).collect()
    } else {
        euclidean_fps(a.vectors, params.samples)
    };
    let mut map_s: Vec<u32> = sample.iter().map(|&i| init[i]).collect();
    let schedule = params.schedule();
    let widens = |k: usize| params.full_from > 0 && k >= params.full_from;
    let carried = sample.len() != na && !widens(params.k_end);
    let steps = schedule.len() + usize::from(carried);
    let report = |done: usize, k: usize| {
        crate::progress::report(crate::progress::Progress {
            stage: crate::progress::Stage::ZoomOut,
            done,
            total: steps,
            converged: k,
            wanted: params.k_end,
            restarts: 0,
        })
    };
    report(0, 0);
    let mut fmap = Mat::zeros(0, 0);
    let mut energy = 0.0;
    for (step, &k) in schedule.iter().enumerate() {
        crate::interrupt::check().map_err(|_| RefineError::Interrupted)?;
        fmap = fit_fmap(a, b, &sample, &map_s, k)?;
        if params.orthogonal {
            fmap = nearest_orthogonal(&fmap)?;
        }
        if sample.len() != na && widens(k) {
            sample = (0..na).collect();
        }
        let near = match local {
            Some((from, n)) if k >= from && sample.len() == na && map_s.len() == na => {
                Some((&map_s[..], n, params.local_rings))
            }
            _ => None,
        };
        (map_s, energy) = recover(a, b, &sample, &fmap, k, cue, near);
        report(step + 1, k);
    }
    let (map, energy) = if sample.len() == na {
        (map_s, energy)
    } else {
        crate::interrupt::check().map_err(|_| RefineError::Interrupted)?;
        let k = params.k_end;
        fmap = fit_fmap(a, b, &sample, &map_s, k)?;
        if params.orthogonal {
            fmap = nearest_orthogonal(&fmap)?;
        }
        let refined = recover(a, b, &(0..na).collect::<Vec<_>>(), &fmap, k, cue, None);
        report(steps, k);
        refined
    };
    debug_assert!(map.iter().all(|&j| (j as usize) < nb));
    Ok(Refined {
        map,
        fmap,
        schedule,
        energy,
    })
}

fn check(
    a: SpectralShape<'_>,
    b: SpectralShape<'_>,
    init: &[u32],
    params: &ZoomOutParams,
    cue: Option<Cue<'_>>,
) -> Result<(), RefineError> {
    let (na, nb) = (a.vectors.nrows(), b.vectors.nrows());
    if params.k_start == 0 || params.step == 0 || params.k_end < params.k_start {
        return Err(RefineError::Schedule(format!(
            "k_start {} / k_end {} / step {}: need 1 ≤ k_start ≤ k_end and step ≥ 1",
            params.k_start, params.k_end, params.step
        )));
    }
    let have = a.vectors.ncols().min(b.vectors.ncols());
    if params.k_end > have {
        return Err(RefineError::BasisTooSmall {
            needed: params.k_end,
            have,
        });
    }
    if a.mass.len() != na || b.mass.len() != nb {
        return Err(RefineError::Length {
            what: "mass",
            expected: if a.mass.len() != na { na } else { nb },
            found: if a.mass.len() != na {
                a.mass.len()
            } else {
                b.mass.len()
            },
        });
    }
    if init.len() != na {
        return Err(RefineError::Length {
            what: "initial map",
            expected: na,
            found: init.len(),
        });
    }
    if let Some((vertex, &index)) = init.iter().enumerate().find(|(_, &j)| j as usize >= nb) {
        return Err(RefineError::IndexOutOfRange {
            vertex,
            index,
            vertices: nb,
        });
    }
    if let Some(c) = cue {
        if c.a.nrows() != na || c.b.nrows() != nb || c.a.ncols() != c.b.ncols() {
            return Err(RefineError::Length {
                what: "cue rows",
                expected: na,
                found: c.a.nrows(),
            });
        }
        if !c.weight.is_finite() || c.weight < 0.0 {
            return Err(RefineError::Schedule(format!(
                "cue weight {}: must be finite and ≥ 0",
                c.weight
            )));
        }
    }
    Ok(())
}

/// `C = argmin Σ_{s ∈ S} m_s ‖Φ_A[s, :k] C − Φ_B[T(s), :k]‖²` (`k × k`): the normal equations
/// `(Φ_Sᵀ W Φ_S) C = Φ_Sᵀ W Φ_B[T(S)]`, solved by Cholesky.
fn fit_fmap(
    a: SpectralShape<'_>,
    b: SpectralShape<'_>,
    sample: &[usize],
    map_s: &[u32],
    k: usize,
) -> Result<Mat<f64>, RefineError> {
    let s = sample.len();
    let w: Vec<f64> = sample.iter().map(|&i| a.mass[i].sqrt()).collect();
    let pa = Mat::from_fn(s, k, |r, c| w[r] * a.vectors[(sample[r], c)]);
    let pb = Mat::from_fn(s, k, |r, c| w[r] * b.vectors[(map_s[r] as usize, c)]);
    let mut gram = Mat::<f64>::zeros(k, k);
    matmul(
        gram.as_mut(),
        Accum::Replace,
        pa.transpose(),
        pa.as_ref(),
        1.0,
        Par::Seq,
    );
    let mut rhs = Mat::<f64>::zeros(k, k);
    matmul(
        rhs.as_mut(),
        Accum::Replace,
        pa.transpose(),
        pb.as_ref(),
        1.0,
        Par::Seq,
    );
    let llt = gram
        .llt(Side::Lower)
        .map_err(|_| RefineError::Singular { k, samples: s })?;
    Ok(llt.solve(rhs))
}

/// `U Vᵀ` for the SVD `C = U S Vᵀ`: the orthogonal matrix nearest to `C` in Frobenius norm.
fn nearest_orthogonal(c: &Mat<f64>) -> Result<Mat<f64>, RefineError> {
    let svd = c.svd().map_err(|_| RefineError::Singular {
        k: c.nrows(),
        samples: 0,
    })?;
    let mut out = Mat::<f64>::zeros(c.nrows(), c.ncols());
    matmul(
        out.as_mut(),
        Accum::Replace,
        svd.U(),
        svd.V().transpose(),
        1.0,
        Par::Seq,
    );
    Ok(out)
}

/// `T(i) = argmin_j ‖[(Φ_A[i, :k] C), w·cue_A(i)] − [Φ_B[j, :k], w·cue_B(j)]‖` for every `i` of
/// `rows`, and the mass-weighted mean of the squared distances to the chosen images. With
/// `near` (the previous images of `rows`, B's adjacency and the rings) only the vertices near
/// each previous image are searched ([`super::local`]).
fn recover(
    a: SpectralShape<'_>,
    b: SpectralShape<'_>,
    rows: &[usize],
    fmap: &Mat<f64>,
    k: usize,
    cue: Option<Cue<'_>>,
    near: Option<(&[u32], &Neighbours, usize)>,
) -> (Vec<u32>, f64) {
    debug_assert_eq!(fmap.nrows(), k);
    let (q, pts) = super::fmap::search_rows(a, b, Some(rows), fmap.as_ref(), cue);
    let map = match near {
        Some((previous, n, rings)) => nearest_near(q.as_ref(), pts.as_ref(), previous, n, rings),
        None => PointSet::new(pts.as_ref()).nearest(q.as_ref()),
    };
    let (mut num, mut den) = (0.0, 0.0);
    for (r, (&i, &j)) in rows.iter().zip(&map).enumerate() {
        let d2: f64 = (0..q.ncols())
            .map(|c| (q[(r, c)] - pts[(j as usize, c)]).powi(2))
            .sum();
        num += a.mass[i] * d2;
        den += a.mass[i];
    }
    (map, if den > 0.0 { num / den } else { 0.0 })
}

/// `count` farthest points of the rows of `x` (Euclidean in the row space), from row 0. In the
/// spectral embedding the first columns carry the shape's large-scale layout, so a farthest
/// sample there spreads over the surface; the first 9 non-constant columns are used (the
/// constant eigenfunction 0 is left out).
fn euclidean_fps(x: MatRef<'_, f64>, count: usize) -> Vec<usize> {
    let n = x.nrows();
    let cols: Vec<usize> = (1..x.ncols().min(10)).collect();
    let d2 = |i: usize, j: usize| -> f64 {
        cols.iter()
            .map(|&c| (x[(i, c)] - x[(j, c)]).powi(2))
            .sum::<f64>()
    };
    let mut chosen = vec![0usize];
    let mut dist: Vec<f64> = (0..n).map(|i| d2(i, 0)).collect();
    while chosen.len() < count.min(n) {
        let (far, _) = dist
            .iter()
            .enumerate()
            .fold(
                (0, f64::NEG_INFINITY),
                |acc, (i, &d)| {
                    if d > acc.1 {
                        (i, d)
                    } else {
                        acc
                    }
                },
            );
        chosen.push(far);
        for (i, d) in dist.iter_mut().enumerate() {
            *d = d.min(d2(i, far));
        }
    }
    chosen
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_schedule_always_ends_at_k_end() {
        let p = ZoomOutParams {
            k_start: 20,
            k_end: 32,
            step: 5,
            samples: 0,
            full_from: 0,
            local_from: 0,
            local_rings: 3,
            polish: 0,
            orthogonal: false,
        };
        assert_eq!(p.schedule(), vec![20, 25, 30, 32]);
        let polished = ZoomOutParams { polish: 2, ..p };
        assert_eq!(polished.schedule(), vec![20, 25, 30, 32, 32, 32]);
        assert_eq!(ZoomOutParams::default().schedule().len(), 21);
        let one = ZoomOutParams {
            k_start: 7,
            k_end: 7,
            ..p
        };
        assert_eq!(one.schedule(), vec![7]);
    }
}
