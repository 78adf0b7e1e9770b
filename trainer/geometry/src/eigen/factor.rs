//! Sparse Cholesky factorisation of `s·A + diag(d)` for a symmetric sparse `A`, on faer's
//! supernodal Cholesky. Used by the shift-invert eigensolver (`L − σM`) and by the heat method
//! (`M + tL`, `L + εM`).

use super::trisolve::SupernodalSolve;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::ldlt::factor::LdltRegularization;
use faer::linalg::cholesky::llt::factor::LltRegularization;
use faer::sparse::linalg::cholesky::supernodal::SupernodalLdltRef;
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, CholeskySymbolicParams, LltRef, SymbolicCholesky,
    SymbolicCholeskyRaw, SymmetricOrdering,
};
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Conj, MatMut, Par, Side};
use sprs::CsMat;

/// Why a sparse Cholesky factorisation could not be built.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum FactorError {
    /// The matrix is not square or the diagonal has the wrong length.
    #[error("shape mismatch: matrix is {rows}×{cols}, diagonal has {diag} entries")]
    ShapeMismatch {
        /// Rows of the sparse matrix.
        rows: usize,
        /// Columns of the sparse matrix.
        cols: usize,
        /// Length of the added diagonal.
        diag: usize,
    },
    /// An entry of the matrix, the diagonal or the scale is NaN or infinite.
    #[error("non-finite entry in the matrix to factor")]
    NonFinite,
    /// The matrix `s·A + diag(d)` is not numerically positive definite.
    #[error("matrix is not positive definite (non-positive pivot at row {index})")]
    NotPositiveDefinite {
        /// Row (in faer's fill-reducing order) of the failing pivot.
        index: usize,
    },
    /// A right-hand side has the wrong number of rows.
    #[error("right-hand side has {got} rows, the factor is of order {expected}")]
    RhsMismatch {
        /// Order of the factored matrix.
        expected: usize,
        /// Rows of the right-hand side.
        got: usize,
    },
    /// faer could not allocate the factor or its workspace.
    #[error("out of memory while factoring a {n}×{n} sparse matrix")]
    OutOfMemory {
        /// Order of the matrix.
        n: usize,
    },
}

/// A sparse `LLᵀ` factorisation (AMD ordering, supernodal) of `s·A + diag(d)`, where `A` is a
/// symmetric sparse matrix of which only the lower triangle is read.
///
/// Factor once, then [`solve_in_place`](Self::solve_in_place) any number of right-hand-side
/// blocks. Supernodal is forced because faer's automatic choice picks the simplicial variant for
/// triangle-mesh Laplacians, whose solves are then about twice as slow.
#[derive(Debug)]
pub struct SpdFactor {
    symbolic: SymbolicCholesky<usize>,
    values: Vec<f64>,
}

impl SpdFactor {
    /// Factors `scale·a + diag(diag)`.
    ///
    /// `a` is `n × n` (CSR or CSC); only its lower triangle (row ≥ column) is read, so it must be
    /// symmetric. `diag` has `n` entries. Structural zeros on the diagonal of `a` are fine.
    ///
    /// # Errors
    /// [`FactorError::ShapeMismatch`], [`FactorError::NonFinite`],
    /// [`FactorError::NotPositiveDefinite`] (e.g. a singular Laplacian without a shift) or
    /// [`FactorError::OutOfMemory`].
    pub fn new(a: &CsMat<f64>, scale: f64, diag: &[f64]) -> Result<Self, FactorError> {
        let n = a.rows();
        if a.cols() != n || diag.len() != n {
            return Err(FactorError::ShapeMismatch {
                rows: a.rows(),
                cols: a.cols(),
                diag: diag.len(),
            });
        }
        if !scale.is_finite() || diag.iter().any(|d| !d.is_finite()) {
            return Err(FactorError::NonFinite);
        }
        let LowerCsc {
            col_ptr,
            row_idx,
            values,
            ..
        } = LowerCsc::new(a, scale, diag)?;
        let sym = SymbolicSparseColMatRef::new_checked(n, n, &col_ptr, None, &row_idx);
        let mat = SparseColMatRef::new(sym, &values);
        let symbolic = symbolic_supernodal(sym)?;
        let mut l_values = Vec::new();
        l_values
            .try_reserve_exact(symbolic.len_val())
            .map_err(|_| FactorError::OutOfMemory { n })?;
        l_values.resize(symbolic.len_val(), 0.0);
        let par = Par::Seq;
        let req = symbolic.factorize_numeric_llt_scratch::<f64>(par, Default::default());
        let mut mem = MemBuffer::try_new(req).map_err(|_| FactorError::OutOfMemory { n })?;
        symbolic
            .factorize_numeric_llt::<f64>(
                &mut l_values,
                mat,
                Side::Lower,
                LltRegularization::default(),
                par,
                MemStack::new(&mut mem),
                Default::default(),
            )
            .map_err(|e| match e {
                faer::linalg::cholesky::llt::factor::LltError::NonPositivePivot { index } => {
                    FactorError::NotPositiveDefinite { index }
                }
            })?;
        Ok(Self {
            symbolic,
            values: l_values,
        })
    }

    /// Order `n` of the factored matrix.
    pub fn dim(&self) -> usize {
        self.symbolic.nrows()
    }

    /// Number of stored entries of the Cholesky factor (a measure of its memory: 8 bytes each).
    pub fn factor_nnz(&self) -> usize {
        self.values.len()
    }

    /// Overwrites each column `b` of `rhs` (`n × r`, any `r`) with the solution `x` of
    /// `(s·A + diag(d)) x = b`. `par` chooses faer's parallelism for the triangular solves.
    ///
    /// # Errors
    /// [`FactorError::RhsMismatch`] if `rhs` does not have [`dim`](Self::dim) rows.
    pub fn solve_in_place(&self, rhs: MatMut<'_, f64>, par: Par) -> Result<(), FactorError> {
        if rhs.nrows() != self.dim() {
            return Err(FactorError::RhsMismatch {
                expected: self.dim(),
                got: rhs.nrows(),
            });
        }
        self.solve_unchecked(rhs, par);
        Ok(())
    }

    /// The eigensolver's block solve of the factor ([`super::trisolve`]).
    pub(super) fn supernodal(&self) -> SupernodalSolve<'_> {
        supernodal_solve(&self.symbolic, &self.values, false)
    }

    /// [`solve_in_place`](Self::solve_in_place) for callers in this crate that built `rhs` with
    /// `dim()` rows themselves.
    pub(crate) fn solve_unchecked(&self, rhs: MatMut<'_, f64>, par: Par) {
        let req = self
            .symbolic
            .solve_in_place_scratch::<f64>(rhs.ncols(), par);
        let mut mem = MemBuffer::new(req);
        LltRef::new(&self.symbolic, &self.values).solve_in_place_with_conj(
            Conj::No,
            rhs,
            par,
            MemStack::new(&mut mem),
        );
    }
}

/// The lower triangle (row ≥ column) of `scale·a + diag(d)` in CSC form with sorted rows and
/// every diagonal entry present; `diag_pos[c]` is the position of entry `(c, c)` in `values`.
struct LowerCsc {
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    values: Vec<f64>,
    diag_pos: Vec<usize>,
}

impl LowerCsc {
    fn new(a: &CsMat<f64>, scale: f64, diag: &[f64]) -> Result<Self, FactorError> {
        let n = a.rows();
        // Column c holds rows r ≥ c. Every column gets its diagonal (first after sorting).
        let mut cols: Vec<Vec<(usize, f64)>> = (0..n).map(|c| vec![(c, diag[c])]).collect();
        for (&v, (r, c)) in a.iter() {
            if !v.is_finite() {
                return Err(FactorError::NonFinite);
            }
            if r >= c {
                cols[c].push((r, scale * v));
            }
        }
        let mut col_ptr = Vec::with_capacity(n + 1);
        let mut row_idx = Vec::new();
        let mut values = Vec::new();
        let mut diag_pos = Vec::with_capacity(n);
        col_ptr.push(0usize);
        for (c, col) in cols.iter_mut().enumerate() {
            // Stable: the diagonal seed (c, d_c) stays before any stored (c, c) entry of `a`.
            col.sort_by_key(|e| e.0);
            let mut last = usize::MAX;
            for &(r, v) in col.iter() {
                if r == last {
                    if let Some(x) = values.last_mut() {
                        *x += v;
                    }
                } else {
                    if r == c {
                        diag_pos.push(values.len());
                    }
                    row_idx.push(r);
                    values.push(v);
                    last = r;
                }
            }
            col_ptr.push(row_idx.len());
        }
        Ok(Self {
            col_ptr,
            row_idx,
            values,
            diag_pos,
        })
    }
}

/// The block solve ([`super::trisolve`]) of a supernodal factor's `values` (`LDLᵀ` when
/// `ldlt`, else `LLᵀ`).
fn supernodal_solve<'a>(
    symbolic: &'a SymbolicCholesky<usize>,
    values: &'a [f64],
    ldlt: bool,
) -> SupernodalSolve<'a> {
    let SymbolicCholeskyRaw::Supernodal(sn) = symbolic.raw() else {
        unreachable!("supernodal factorisation is forced")
    };
    SupernodalSolve {
        symbolic: sn,
        values,
        fwd: symbolic.perm().map(|p| p.arrays().0),
        ldlt,
    }
}

/// AMD-ordered supernodal symbolic Cholesky of a lower-triangle pattern.
fn symbolic_supernodal(
    sym: SymbolicSparseColMatRef<'_, usize>,
) -> Result<SymbolicCholesky<usize>, FactorError> {
    let params = CholeskySymbolicParams {
        supernodal_flop_ratio_threshold: SupernodalThreshold::FORCE_SUPERNODAL,
        ..Default::default()
    };
    factorize_symbolic_cholesky(sym, Side::Lower, SymmetricOrdering::Amd, params)
        .map_err(|_| FactorError::OutOfMemory { n: sym.nrows() })
}

/// The pencil `A − σ·diag(m)` for many shifts σ: the pattern and the symbolic analysis (AMD
/// ordering, supernodes) are done once in [`ShiftedPencil::new`], each shift only pays the
/// numeric `LDLᵀ` factorisation ([`ShiftedPencil::factor`]). Used by spectrum slicing, where
/// `σ` lies inside the spectrum and `A − σM` is indefinite.
pub(crate) struct ShiftedPencil {
    lower: LowerCsc,
    mass: Vec<f64>,
    symbolic: SymbolicCholesky<usize>,
}

/// A numeric `LDLᵀ` factorisation (no pivoting across supernodes) of `A − σM` from
/// [`ShiftedPencil::factor`], with its inertia.
pub(crate) struct LdltFactor<'a> {
    symbolic: &'a SymbolicCholesky<usize>,
    values: Vec<f64>,
    negative: usize,
    shift: f64,
}

impl ShiftedPencil {
    /// Pattern and symbolic factorisation of `a − σ·diag(mass)` (only the lower triangle of `a`
    /// is read).
    pub(crate) fn new(a: &CsMat<f64>, mass: &[f64]) -> Result<Self, FactorError> {
        let n = a.rows();
        if a.cols() != n || mass.len() != n {
            return Err(FactorError::ShapeMismatch {
                rows: a.rows(),
                cols: a.cols(),
                diag: mass.len(),
            });
        }
        if mass.iter().any(|d| !d.is_finite()) {
            return Err(FactorError::NonFinite);
        }
        let lower = LowerCsc::new(a, 1.0, &vec![0.0; n])?;
        let sym = SymbolicSparseColMatRef::new_checked(n, n, &lower.col_ptr, None, &lower.row_idx);
        let symbolic = symbolic_supernodal(sym)?;
        Ok(Self {
            lower,
            mass: mass.to_vec(),
            symbolic,
        })
    }

    /// `LDLᵀ` of `A − σM`. Returns `None` when a pivot is exactly zero (σ is numerically an
    /// eigenvalue); the caller then moves the shift.
    pub(crate) fn factor(&self, sigma: f64) -> Result<Option<LdltFactor<'_>>, FactorError> {
        let n = self.mass.len();
        let mut values = self.lower.values.clone();
        for (c, &p) in self.lower.diag_pos.iter().enumerate() {
            values[p] -= sigma * self.mass[c];
        }
        let sym = SymbolicSparseColMatRef::new_checked(
            n,
            n,
            &self.lower.col_ptr,
            None,
            &self.lower.row_idx,
        );
        let mat = SparseColMatRef::new(sym, &values);
        let mut l_values = Vec::new();
        l_values
            .try_reserve_exact(self.symbolic.len_val())
            .map_err(|_| FactorError::OutOfMemory { n })?;
        l_values.resize(self.symbolic.len_val(), 0.0);
        let par = Par::Seq;
        let req = self
            .symbolic
            .factorize_numeric_ldlt_scratch::<f64>(par, Default::default());
        let mut mem = MemBuffer::try_new(req).map_err(|_| FactorError::OutOfMemory { n })?;
        let ok = self.symbolic.factorize_numeric_ldlt::<f64>(
            &mut l_values,
            mat,
            Side::Lower,
            LdltRegularization::default(),
            par,
            MemStack::new(&mut mem),
            Default::default(),
        );
        if ok.is_err() {
            return Ok(None);
        }
        let SymbolicCholeskyRaw::Supernodal(sn) = self.symbolic.raw() else {
            unreachable!("supernodal factorisation is forced")
        };
        let lref = SupernodalLdltRef::new(sn, &l_values);
        let mut negative = 0usize;
        for s in 0..sn.n_supernodes() {
            let block = lref.supernode(s).val();
            for j in 0..block.ncols() {
                let d = block[(j, j)];
                if !d.is_finite() {
                    return Ok(None);
                }
                if d < 0.0 {
                    negative += 1;
                }
            }
        }
        Ok(Some(LdltFactor {
            symbolic: &self.symbolic,
            values: l_values,
            negative,
            shift: sigma,
        }))
    }
}

impl LdltFactor<'_> {
    /// Number of negative pivots: by Sylvester's law of inertia, the number of eigenvalues of
    /// the pencil `(A, M)` below σ.
    pub(crate) fn negative_pivots(&self) -> usize {
        self.negative
    }

    /// The shift σ that was factored.
    pub(crate) fn shift(&self) -> f64 {
        self.shift
    }

    /// Stored entries of the factor.
    pub(crate) fn factor_nnz(&self) -> usize {
        self.values.len()
    }

    /// The eigensolver's block solve of the factor ([`super::trisolve`]).
    pub(super) fn supernodal(&self) -> SupernodalSolve<'_> {
        supernodal_solve(self.symbolic, &self.values, true)
    }

    /// Overwrites each column of `rhs` (`n × r`) with `(A − σM)⁻¹` applied to it, with faer's
    /// solve (the reference the eigensolver's own sweeps, [`Self::supernodal`], are tested
    /// against).
    #[cfg(test)]
    pub(crate) fn solve_unchecked(&self, rhs: MatMut<'_, f64>, par: Par) {
        let req = self
            .symbolic
            .solve_in_place_scratch::<f64>(rhs.ncols(), par);
        let mut mem = MemBuffer::new(req);
        faer::sparse::linalg::cholesky::LdltRef::new(self.symbolic, &self.values)
            .solve_in_place_with_conj(Conj::No, rhs, par, MemStack::new(&mut mem));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Path graph with `n` vertices and unit masses: λ_j = 2 − 2cos(πj/n), j = 0..n.
    fn path(n: usize) -> CsMat<f64> {
        let mut t = sprs::TriMat::new((n, n));
        for i in 0..n - 1 {
            t.add_triplet(i, i + 1, -1.0);
            t.add_triplet(i + 1, i, -1.0);
            t.add_triplet(i, i, 1.0);
            t.add_triplet(i + 1, i + 1, 1.0);
        }
        t.to_csc()
    }

    #[test]
    fn ldlt_inertia_counts_eigenvalues_below_the_shift() {
        let n = 300;
        let pencil = ShiftedPencil::new(&path(n), &vec![0.5; n]).unwrap();
        // (L, 0.5·I) has eigenvalues 2·(2 − 2cos(πj/n)).
        let lam = |j: usize| 2.0 * (2.0 - 2.0 * (std::f64::consts::PI * j as f64 / n as f64).cos());
        for sigma in [-0.01, 0.001, 0.37, 1.0, 3.3, 7.99] {
            let f = pencil.factor(sigma).unwrap().expect("no zero pivot");
            let exact = (0..n).filter(|&j| lam(j) < sigma).count();
            assert_eq!(f.negative_pivots(), exact, "σ = {sigma}");
            assert_eq!(f.shift(), sigma);
        }
        // A solve with the indefinite factor inverts L − σM.
        let f = pencil.factor(1.0).unwrap().unwrap();
        let x = faer::Mat::<f64>::from_fn(n, 2, |i, j| ((i * 7 + j * 3) % 11) as f64 - 5.0);
        let mut y = x.clone();
        f.solve_unchecked(y.as_mut(), Par::Seq);
        let l = path(n);
        for j in 0..2 {
            for i in 0..n {
                // −σ·m·y with σ = 1, m = 0.5.
                let mut s = -0.5 * y[(i, j)];
                for (&v, (r, c)) in l.iter() {
                    if r == i {
                        s += v * y[(c, j)];
                    }
                }
                assert!(
                    (s - x[(i, j)]).abs() < 1e-9,
                    "row {i}: {s} vs {}",
                    x[(i, j)]
                );
            }
        }
    }
}
