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
//!
//! [`fit_fmap_with_operators`] adds operator-commutativity terms `Σ_p w_p² ‖C O^B_p − O^A_p C‖²_F
//! / ‖O^A_p‖²_F` (with this direction of `C`: a map that commutes with the operator satisfies
//! `C O_B = O_A C`; papers that write `C` from A to B have `‖C O_A − O_B C‖`), for instance the
//! orientation operators of [`super::spectral_ops`] (Ren et al. 2018). They couple the rows, so it
//! solves all `k²` normal equations at once; [`fit_energy`] evaluates the energy.

use super::knn::PointSet;
use super::spectral_ops::coefficients;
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
    let inputs = FitInputs {
        a,
        b,
        values_a,
        values_b,
        desc_a,
        desc_b,
        weights,
    };
    let t = terms(&inputs, fit)?;
    let k = fit.k;
    let mut c = Mat::<f64>::zeros(k, k);
    for i in 0..k {
        let mut sys = t.gram.clone();
        for j in 0..k {
            sys[(j, j)] += t.lap[(i, j)];
        }
        let llt = sys.llt(Side::Lower).map_err(|_| RefineError::Singular {
            k,
            samples: desc_a.ncols(),
        })?;
        let row = llt.solve(t.rhs.col(i).as_mat());
        for j in 0..k {
            c[(i, j)] = row[(j, 0)];
        }
    }
    Ok(c)
}

/// The inputs of a functional-map fit, as [`fit_descriptor_fmap`] takes them one by one: both
/// shapes' spectra, their ascending unit-area eigenvalues (at least `k` each), matching
/// descriptor columns (`#A × d` and `#B × d`) and one weight per column.
#[derive(Clone, Copy, Debug)]
pub struct FitInputs<'a> {
    /// Shape A (eigenvectors and mass).
    pub a: SpectralShape<'a>,
    /// Shape B.
    pub b: SpectralShape<'a>,
    /// A's eigenvalues, ascending.
    pub values_a: &'a [f64],
    /// B's eigenvalues, ascending.
    pub values_b: &'a [f64],
    /// A's descriptor columns, `#A × d`.
    pub desc_a: MatRef<'a, f64>,
    /// B's descriptor columns, `#B × d` (column `g` matches A's column `g`).
    pub desc_b: MatRef<'a, f64>,
    /// One weight `w_g` per column (finite, ≥ 0).
    pub weights: &'a [f64],
}

/// An operator-commutativity term of [`fit_fmap_with_operators`]: `k × k` operators `O_A`,
/// `O_B` of one function in the two shapes' bases (e.g. [`super::spectral_ops::orientation_basis`]
/// combined with the function's coefficients), entering as `w² ‖C O_B − O_A C‖²_F / ‖O_A‖²_F`.
///
/// Direction: `C` maps B's coefficients to A's (the [module docs](self)), so a map that carries
/// `f_B` to `f_A = f_B ∘ T` and commutes with the operator satisfies `C O_B = O_A C` (pull back
/// `O_B g`, or apply `O_A` to the pulled-back `g`: the same function). A pair whose `O_A` is zero
/// is ignored.
#[derive(Clone, Copy, Debug)]
pub struct OperatorPair<'a> {
    /// The operator on A, `k × k`.
    pub a: MatRef<'a, f64>,
    /// The operator on B, `k × k`.
    pub b: MatRef<'a, f64>,
    /// Its weight `w` (finite, ≥ 0).
    pub weight: f64,
}

/// The largest basis [`fit_fmap_with_operators`] accepts: its dense system has `k²` unknowns
/// (`k` = 80: 6,400, a 330 MB matrix and about 9·10¹⁰ flops for its Cholesky factor).
pub const MAX_COUPLED_K: usize = 80;

/// The relative ridge [`fit_fmap_with_operators`] adds when its system fails to factor.
const RIDGE: f64 = 1e-8;

/// Fits `C` (`k × k`, B's coefficients to A's) by the energy of the [module docs](self) plus the
/// operator-commutativity terms `Σ_p w_p² ‖C O^B_p − O^A_p C‖²_F / ‖O^A_p‖²_F` of `ops` (for
/// instance the orientation operators of Ren et al. 2018, which tell an orientation-preserving
/// map from its mirror). These couple the rows of `C`, so all `k²` normal equations are solved
/// at once (dense Cholesky; `O(k⁶)`, see [`MAX_COUPLED_K`]). Without terms (or all weights 0)
/// the answer is [`fit_descriptor_fmap`]'s.
///
/// # Errors
/// As [`fit_descriptor_fmap`], and [`RefineError::Length`] for an operator that is not `k × k`,
/// [`RefineError::Schedule`] for a negative or non-finite operator weight or `k` above
/// [`MAX_COUPLED_K`], [`RefineError::Singular`] when the whole system is singular (a system that
/// fails to factor is first retried with a ridge of `1e-8` times its mean diagonal: the
/// semi-definite case of a symmetric shape).
pub fn fit_fmap_with_operators(
    inputs: &FitInputs<'_>,
    ops: &[OperatorPair<'_>],
    fit: &FmapFit,
) -> Result<Mat<f64>, RefineError> {
    let k = fit.k;
    if k > MAX_COUPLED_K {
        return Err(RefineError::Schedule(format!(
            "functional-map fit with operator terms: k {k} is above the limit {MAX_COUPLED_K}"
        )));
    }
    let t = terms(inputs, fit)?;
    let scaled = operator_scales(ops, k)?;
    let kk = k * k;
    let idx = |i: usize, j: usize| i * k + j;
    let mut h = Mat::<f64>::zeros(kk, kk);
    // Descriptor and Laplacian terms: block-diagonal over the rows of C.
    for i in 0..k {
        for j in 0..k {
            for jj in 0..k {
                h[(idx(i, j), idx(i, jj))] += t.gram[(j, jj)];
            }
            h[(idx(i, j), idx(i, j))] += t.lap[(i, j)];
        }
    }
    if !scaled.is_empty() {
        // ‖C O_B − O_A C‖² = Σ_pq (Σ_l C_pl O_B[l,q] − Σ_l O_A[p,l] C_lq)²; its Hessian at
        // (ij, i'j') is δ_ii' (O_B O_Bᵀ)_jj' + δ_jj' (O_Aᵀ O_A)_ii' − O_A[i,i'] O_B[j,j'] −
        // O_A[i',i] O_B[j',j].
        let mut sb = Mat::<f64>::zeros(k, k);
        let mut sa = Mat::<f64>::zeros(k, k);
        let p = scaled.len();
        let mut xa = Mat::<f64>::zeros(kk, p);
        let mut xb = Mat::<f64>::zeros(kk, p);
        for (col, (op, s)) in scaled.iter().enumerate() {
            matmul(
                sb.as_mut(),
                Accum::Add,
                op.b,
                op.b.transpose(),
                *s,
                Par::Seq,
            );
            matmul(
                sa.as_mut(),
                Accum::Add,
                op.a.transpose(),
                op.a,
                *s,
                Par::Seq,
            );
            let r = s.sqrt();
            for i in 0..k {
                for ii in 0..k {
                    xa[(idx(i, ii), col)] = r * op.a[(i, ii)];
                    xb[(idx(i, ii), col)] = r * op.b[(i, ii)];
                }
            }
        }
        // cross[(i, i'), (j, j')] = Σ_p s_p O_A[i,i'] O_B[j,j'].
        let mut cross = Mat::<f64>::zeros(kk, kk);
        matmul(
            cross.as_mut(),
            Accum::Replace,
            xa.as_ref(),
            xb.transpose(),
            1.0,
            Par::Seq,
        );
        for i in 0..k {
            for j in 0..k {
                let row = idx(i, j);
                for ii in 0..k {
                    for jj in 0..k {
                        h[(row, idx(ii, jj))] -=
                            cross[(idx(i, ii), idx(j, jj))] + cross[(idx(ii, i), idx(jj, j))];
                    }
                    h[(row, idx(i, ii))] += sb[(j, ii)];
                    h[(row, idx(ii, j))] += sa[(i, ii)];
                }
            }
        }
    }
    let rhs = Mat::from_fn(kk, 1, |r, _| t.rhs[(r % k, r / k)]);
    // A system that is only semi-definite (a symmetric shape whose descriptors say nothing about
    // some directions) can fail the factorisation by rounding; it is retried once with a ridge
    // of RIDGE times the mean diagonal added (the minimiser of the energy plus that small
    // multiple of ‖C‖²).
    let llt = match h.llt(Side::Lower) {
        Ok(llt) => llt,
        Err(_) => {
            let singular = RefineError::Singular {
                k,
                samples: inputs.desc_a.ncols(),
            };
            let mean = (0..kk).map(|r| h[(r, r)]).sum::<f64>() / kk as f64;
            if mean.is_nan() || mean <= 0.0 {
                return Err(singular);
            }
            for r in 0..kk {
                h[(r, r)] += RIDGE * mean;
            }
            h.llt(Side::Lower).map_err(|_| singular)?
        }
    };
    let x = llt.solve(rhs.as_ref());
    Ok(Mat::from_fn(k, k, |i, j| x[(idx(i, j), 0)]))
}

/// The energy [`fit_fmap_with_operators`] minimises, at `c` (`k × k`, `k` = `fit.k`): descriptor
/// term, Laplacian term and the operator terms of `ops` (no ground truth; for comparing fits).
///
/// # Errors
/// As [`fit_fmap_with_operators`], and [`RefineError::Length`] for a `c` that is not `k × k`.
pub fn fit_energy(
    inputs: &FitInputs<'_>,
    ops: &[OperatorPair<'_>],
    fit: &FmapFit,
    c: MatRef<'_, f64>,
) -> Result<f64, RefineError> {
    let k = fit.k;
    if c.nrows() != k || c.ncols() != k {
        return Err(RefineError::Length {
            what: "functional map size",
            expected: k,
            found: if c.nrows() != k { c.nrows() } else { c.ncols() },
        });
    }
    let t = terms(inputs, fit)?;
    let scaled = operator_scales(ops, k)?;
    let sq = |m: &Mat<f64>| {
        let mut s = 0.0;
        for j in 0..m.ncols() {
            for i in 0..m.nrows() {
                s += m[(i, j)].powi(2);
            }
        }
        s
    };
    let d = t.cb.ncols();
    let mut cb = Mat::<f64>::zeros(k, d);
    matmul(cb.as_mut(), Accum::Replace, c, t.cb.as_ref(), 1.0, Par::Seq);
    let desc = sq(&Mat::from_fn(k, d, |i, g| cb[(i, g)] - t.ca[(i, g)]));
    let lap: f64 = (0..k)
        .flat_map(|i| (0..k).map(move |j| (i, j)))
        .map(|(i, j)| t.lap[(i, j)] * c[(i, j)].powi(2))
        .sum();
    let mut comm = 0.0;
    for (op, s) in &scaled {
        let mut d = Mat::<f64>::zeros(k, k);
        matmul(d.as_mut(), Accum::Replace, c, op.b, 1.0, Par::Seq);
        matmul(d.as_mut(), Accum::Add, op.a, c, -1.0, Par::Seq);
        comm += s * sq(&d);
    }
    Ok(desc + lap + comm)
}

/// The operator terms with their factors `w² / ‖O_A‖²_F` (zero operators and zero weights
/// dropped), after checking their sizes and weights.
fn operator_scales<'o, 'a>(
    ops: &'o [OperatorPair<'a>],
    k: usize,
) -> Result<Vec<(&'o OperatorPair<'a>, f64)>, RefineError> {
    let mut out = Vec::with_capacity(ops.len());
    for op in ops {
        for (what, m) in [("operator on A", op.a), ("operator on B", op.b)] {
            if m.nrows() != k || m.ncols() != k {
                return Err(RefineError::Length {
                    what,
                    expected: k,
                    found: if m.nrows() != k { m.nrows() } else { m.ncols() },
                });
            }
        }
        if !op.weight.is_finite() || op.weight < 0.0 {
            return Err(RefineError::Schedule(format!(
                "operator weight {}: must be finite and ≥ 0",
                op.weight
            )));
        }
        let mut norm2 = 0.0;
        for j in 0..k {
            for i in 0..k {
                norm2 += op.a[(i, j)].powi(2);
            }
        }
        if op.weight > 0.0 && norm2 > 0.0 {
            out.push((op, op.weight.powi(2) / norm2));
        }
    }
    Ok(out)
}

/// The descriptor and Laplacian terms of a fit: the weighted coefficients (`k × d`, column `g`
/// scaled by `w_g / ‖g_A‖_M`), their Gram matrix `B Bᵀ`, the right-hand sides `B Aᵀ` (column `i`
/// for row `i` of `C`) and the Laplacian weights `μ W_ij`.
struct Terms {
    ca: Mat<f64>,
    cb: Mat<f64>,
    gram: Mat<f64>,
    rhs: Mat<f64>,
    lap: Mat<f64>,
}

fn terms(inputs: &FitInputs<'_>, fit: &FmapFit) -> Result<Terms, RefineError> {
    let FitInputs {
        a,
        b,
        values_a,
        values_b,
        desc_a,
        desc_b,
        weights,
    } = *inputs;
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
    let (mut ca, mut cb) = (coefficients(a, desc_a, k), coefficients(b, desc_b, k));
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
    Ok(Terms {
        lap: Mat::from_fn(k, k, |i, j| scale * diff2(i, j)),
        ca,
        cb,
        gram,
        rhs,
    })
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
