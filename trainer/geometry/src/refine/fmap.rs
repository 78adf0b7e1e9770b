//! A functional map fitted from descriptors (the functional-map estimate of Ovsjanikov et al.
//! 2012 as used by ZoomOut's and pyFM's pipelines, written from the papers' descriptions):
//! descriptor preservation plus Laplacian commutativity in the first `k` eigenfunctions, and the
//! pointwise map such a functional map induces ([`pointwise_from_fmap`]).
//!
//! Conventions (as [`mod@super::zoomout`]): `C` (`k × k`) maps B's spectral coefficients to A's,
//! `f ∘ T ≈ Φ_A C Φ_B⁺ f` for a map `T: A → B`. A descriptor column `g` (one value per vertex)
//! has coefficients `a = Φ_A[:, :k]ᵀ M_A g_A` on A and `b = Φ_B[:, :k]ᵀ M_B g_B` on B, and a
//! good map carries one onto the other: `C b ≈ a`. [`fit_descriptor_fmap`] minimises
//!
//! ```text
//! E(C) = Σ_g w_g² ‖C b_g − a_g‖² / ‖g_A‖²_M  +  μ Σ_ij W_ij C_ij²,
//! W_ij = (λ^A_i − λ^B_j)² / mean_ij (λ^A_i − λ^B_j)²,
//! ```
//!
//! the second term being `‖C Λ_B − Λ_A C‖²_F` (commutativity with the Laplacians, diagonal in
//! the eigenbases) normalised to unit mean weight. `E` separates over the rows of `C`: row `i`
//! solves the `k × k` system `(B Bᵀ + μ diag(W_i·)) c_i = B a_i` (the descriptors' `b` as the
//! columns of `B`, scaled by their weights), by Cholesky.

use super::knn::PointSet;
use super::zoomout::{Cue, SpectralShape};
use super::RefineError;
use faer::linalg::matmul::matmul;
use faer::linalg::solvers::Solve;
use faer::{Accum, Mat, MatRef, Par, Side};

/// What [`fit_descriptor_fmap`] fits.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FmapFit {
    /// Basis size of the fitted `C` (≥ 1; at most either shape's eigenpairs).
    pub k: usize,
    /// Weight `μ` of the Laplacian commutativity term against the descriptor term (≥ 0, finite).
    pub laplacian: f64,
}

impl Default for FmapFit {
    /// `k` 30, `μ` 0.01.
    fn default() -> Self {
        FmapFit {
            k: 30,
            laplacian: 0.01,
        }
    }
}

/// Fits `C` (`k × k`, B's coefficients to A's) to the descriptor columns `desc_a` (`#A × d`) and
/// `desc_b` (`#B × d`, column `g` of one matching column `g` of the other) with per-column
/// weights `weights` (`d`), by the energy of the [module docs](self). `values_a`/`values_b` are
/// the shapes' ascending unit-area eigenvalues (at least `k` each).
///
/// # Errors
/// [`RefineError::BasisTooSmall`] when either shape has fewer than `fit.k` eigenpairs or
/// eigenvalues; [`RefineError::Length`] for descriptors or weights of the wrong size;
/// [`RefineError::Schedule`] for `k` = 0 or a negative / non-finite `μ` or weight;
/// [`RefineError::Singular`] when a row's system is singular (too few informative descriptors
/// and `μ` = 0).
#[allow(clippy::too_many_arguments)]
pub fn fit_descriptor_fmap(
    a: SpectralShape<'_>,
    b: SpectralShape<'_>,
    values_a: &[f64],
    values_b: &[f64],
    desc_a: MatRef<'_, f64>,
    desc_b: MatRef<'_, f64>,
    weights: &[f64],
    fit: &FmapFit,
) -> Result<Mat<f64>, RefineError> {
    let k = fit.k;
    if k == 0 || !fit.laplacian.is_finite() || fit.laplacian < 0.0 {
        return Err(RefineError::Schedule(format!(
            "functional-map fit: k {k}, Laplacian weight {}: need k ≥ 1 and a finite weight ≥ 0",
            fit.laplacian
        )));
    }
    let have = a
        .vectors
        .ncols()
        .min(b.vectors.ncols())
        .min(values_a.len())
        .min(values_b.len());
    if k > have {
        return Err(RefineError::BasisTooSmall { needed: k, have });
    }
    let d = desc_a.ncols();
    for (what, expected, found) in [
        ("descriptors of A (rows)", a.vectors.nrows(), desc_a.nrows()),
        ("descriptors of B (rows)", b.vectors.nrows(), desc_b.nrows()),
        ("descriptors of B (columns)", d, desc_b.ncols()),
        ("descriptor weights", d, weights.len()),
        ("mass of A", a.vectors.nrows(), a.mass.len()),
        ("mass of B", b.vectors.nrows(), b.mass.len()),
    ] {
        if expected != found {
            return Err(RefineError::Length {
                what,
                expected,
                found,
            });
        }
    }
    if let Some(w) = weights.iter().find(|w| !w.is_finite() || **w < 0.0) {
        return Err(RefineError::Schedule(format!(
            "descriptor weight {w}: must be finite and ≥ 0"
        )));
    }
    // Coefficients k × d, each column scaled by w_g / ‖g_A‖_M.
    let coef = |s: SpectralShape<'_>, g: MatRef<'_, f64>| {
        let mg = Mat::from_fn(g.nrows(), d, |i, c| s.mass[i] * g[(i, c)]);
        let mut out = Mat::<f64>::zeros(k, d);
        matmul(
            out.as_mut(),
            Accum::Replace,
            s.vectors.subcols(0, k).transpose(),
            mg.as_ref(),
            1.0,
            Par::Seq,
        );
        out
    };
    let (mut ca, mut cb) = (coef(a, desc_a), coef(b, desc_b));
    for g in 0..d {
        let norm = (0..desc_a.nrows())
            .map(|i| a.mass[i] * desc_a[(i, g)].powi(2))
            .sum::<f64>()
            .sqrt();
        let s = if norm > 0.0 { weights[g] / norm } else { 0.0 };
        for i in 0..k {
            ca[(i, g)] *= s;
            cb[(i, g)] *= s;
        }
    }
    let mut gram = Mat::<f64>::zeros(k, k);
    matmul(
        gram.as_mut(),
        Accum::Replace,
        cb.as_ref(),
        cb.transpose(),
        1.0,
        Par::Seq,
    );
    // rhs[:, i] = B a_i (a_i: row i of A's coefficients).
    let mut rhs = Mat::<f64>::zeros(k, k);
    matmul(
        rhs.as_mut(),
        Accum::Replace,
        cb.as_ref(),
        ca.transpose(),
        1.0,
        Par::Seq,
    );
    let diff2 = |i: usize, j: usize| (values_a[i] - values_b[j]).powi(2);
    let mean = (0..k)
        .flat_map(|i| (0..k).map(move |j| (i, j)))
        .map(|(i, j)| diff2(i, j))
        .sum::<f64>()
        / (k * k) as f64;
    let scale = if mean > 0.0 {
        fit.laplacian / mean
    } else {
        0.0
    };
    let mut c = Mat::<f64>::zeros(k, k);
    for i in 0..k {
        let mut sys = gram.clone();
        for j in 0..k {
            sys[(j, j)] += scale * diff2(i, j);
        }
        let llt = sys
            .llt(Side::Lower)
            .map_err(|_| RefineError::Singular { k, samples: d })?;
        let row = llt.solve(rhs.col(i).as_mat());
        for j in 0..k {
            c[(i, j)] = row[(j, 0)];
        }
    }
    Ok(c)
}

/// The pointwise map `A → B` a functional map induces: `T(i) = argmin_j ‖[(Φ_A[i, :k] C),
/// w·cue_A(i)] − [Φ_B[j, :k], w·cue_B(j)]‖` for every vertex `i` of A (`k` = `C`'s size), with
/// the optional [`Cue`] columns as in [`super::zoomout()`].
///
/// # Errors
/// [`RefineError::BasisTooSmall`] when `C` is larger than a shape's basis;
/// [`RefineError::Length`] for a non-square `C` or cue rows that do not match the shapes.
pub fn pointwise_from_fmap(
    a: SpectralShape<'_>,
    b: SpectralShape<'_>,
    fmap: MatRef<'_, f64>,
    cue: Option<Cue<'_>>,
) -> Result<Vec<u32>, RefineError> {
    let k = fmap.nrows();
    if fmap.ncols() != k {
        return Err(RefineError::Length {
            what: "functional map columns",
            expected: k,
            found: fmap.ncols(),
        });
    }
    let have = a.vectors.ncols().min(b.vectors.ncols());
    if k > have {
        return Err(RefineError::BasisTooSmall { needed: k, have });
    }
    if let Some(c) = cue {
        if c.a.nrows() != a.vectors.nrows()
            || c.b.nrows() != b.vectors.nrows()
            || c.a.ncols() != c.b.ncols()
        {
            return Err(RefineError::Length {
                what: "cue rows",
                expected: a.vectors.nrows(),
                found: c.a.nrows(),
            });
        }
    }
    let (q, pts) = search_rows(a, b, None, fmap, cue);
    Ok(PointSet::new(pts.as_ref()).nearest(q.as_ref()))
}

/// The queries `[Φ_A[rows, :k] C, w·cue_A]` and the points `[Φ_B[:, :k], w·cue_B]` of a
/// nearest-neighbour search (`rows` = `None`: every vertex of A).
pub(crate) fn search_rows(
    a: SpectralShape<'_>,
    b: SpectralShape<'_>,
    rows: Option<&[usize]>,
    fmap: MatRef<'_, f64>,
    cue: Option<Cue<'_>>,
) -> (Mat<f64>, Mat<f64>) {
    let k = fmap.nrows();
    let n = rows.map_or(a.vectors.nrows(), <[usize]>::len);
    let row = |r: usize| rows.map_or(r, |rs| rs[r]);
    let c = cue.map_or(0, |c| c.a.ncols());
    let wt = cue.map_or(0.0, |c| c.weight);
    let pa = Mat::from_fn(n, k, |r, col| a.vectors[(row(r), col)]);
    let mut q = Mat::<f64>::zeros(n, k + c);
    matmul(
        q.as_mut().subcols_mut(0, k),
        Accum::Replace,
        pa.as_ref(),
        fmap,
        1.0,
        Par::Seq,
    );
    let nb = b.vectors.nrows();
    let mut pts = Mat::<f64>::zeros(nb, k + c);
    pts.as_mut()
        .subcols_mut(0, k)
        .copy_from(b.vectors.subcols(0, k));
    if let Some(cue) = cue {
        for r in 0..n {
            for col in 0..c {
                q[(r, k + col)] = wt * cue.a[(row(r), col)];
            }
        }
        for j in 0..nb {
            for col in 0..c {
                pts[(j, k + col)] = wt * cue.b[(j, col)];
            }
        }
    }
    (q, pts)
}
