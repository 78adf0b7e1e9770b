//! Sparse Cholesky factorisation of `s·A + diag(d)` for a symmetric sparse `A`, on faer's
//! supernodal Cholesky. Used by the shift-invert eigensolver (`L − σM`) and by the heat method
//! (`M + tL`, `L + εM`).

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt::factor::LltRegularization;
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, CholeskySymbolicParams, LltRef, SymbolicCholesky,
    SymmetricOrdering,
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
        // Lower triangle in CSC: column c holds rows r ≥ c. Every column gets its diagonal.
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
        col_ptr.push(0usize);
        for col in &mut cols {
            col.sort_by_key(|e| e.0);
            let mut last = usize::MAX;
            for &(r, v) in col.iter() {
                if r == last {
                    if let Some(x) = values.last_mut() {
                        *x += v;
                    }
                } else {
                    row_idx.push(r);
                    values.push(v);
                    last = r;
                }
            }
            col_ptr.push(row_idx.len());
        }
        drop(cols);
        let sym = SymbolicSparseColMatRef::new_checked(n, n, &col_ptr, None, &row_idx);
        let mat = SparseColMatRef::new(sym, &values);
        let params = CholeskySymbolicParams {
            supernodal_flop_ratio_threshold: SupernodalThreshold::FORCE_SUPERNODAL,
            ..Default::default()
        };
        let symbolic =
            factorize_symbolic_cholesky(sym, Side::Lower, SymmetricOrdering::Amd, params)
                .map_err(|_| FactorError::OutOfMemory { n })?;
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
