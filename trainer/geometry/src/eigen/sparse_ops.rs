//! Small dense/sparse kernels shared by the eigensolver and the heat method.

use crate::cols::{col_ref, col_slice};
use faer::prelude::ReborrowMut;
use faer::{Mat, MatMut, MatRef};
use sprs::CsMat;

/// `y = D A D x` with `D = diag(d)`, for a sparse `A` (CSR or CSC, used as stored, not assumed
/// symmetric) and a dense column-major block `x`, without a scaled copy of `x`. Columns are
/// processed in parallel when `parallel` is true.
pub(crate) fn spmm_scaled(
    a: &CsMat<f64>,
    d: &[f64],
    x: MatRef<'_, f64>,
    parallel: bool,
) -> Mat<f64> {
    let mut y = Mat::<f64>::zeros(a.rows(), x.ncols());
    let indptr = a.indptr();
    let (indices, data) = (a.indices(), a.data());
    let kernel = |j: usize, yj: &mut [f64]| {
        let xj = col_ref(x, j);
        if a.is_csr() {
            for (o, yo) in yj.iter_mut().enumerate() {
                let mut s = 0.0;
                for p in indptr.outer_inds_sz(o) {
                    let i = indices[p];
                    s += data[p] * d[i] * xj[i];
                }
                *yo = d[o] * s;
            }
        } else {
            for o in 0..a.outer_dims() {
                let xo = d[o] * xj[o];
                for p in indptr.outer_inds_sz(o) {
                    yj[indices[p]] += data[p] * xo;
                }
            }
            for (yo, s) in yj.iter_mut().zip(d) {
                *yo *= s;
            }
        }
    };
    if parallel {
        crate::par::for_each_col_chunk(y.as_mut(), 1, |j, mut col| {
            kernel(j, col_slice(col.as_mut(), 0))
        });
    } else {
        for j in 0..x.ncols() {
            kernel(j, col_slice(y.as_mut(), j));
        }
    }
    y
}

/// Per-column sums of squares for the residual of the pairs `(values[j], x[:, j])` of the pencil
/// `(A, diag(mass))`, in one pass over `A` per column and without storing `A x`: for each `j`
/// `[‖A x_j − λ_j M x_j‖², ‖A x_j‖², ‖M x_j‖², ‖|A| |x_j|‖²]` (the last is the scale of the
/// rounding error of `A x_j`). `A` is used as stored (a CSC matrix is converted to CSR first),
/// not assumed symmetric. Columns run in parallel when `parallel` is true.
pub(crate) fn residual_sums(
    a: &CsMat<f64>,
    mass: &[f64],
    values: &[f64],
    x: MatRef<'_, f64>,
    parallel: bool,
) -> Vec<[f64; 4]> {
    let csr;
    let a = if a.is_csr() {
        a
    } else {
        csr = a.to_csr();
        &csr
    };
    let indptr = a.indptr();
    let (indices, data) = (a.indices(), a.data());
    let column = |j: usize| {
        let xj = col_ref(x, j);
        let lam = values[j];
        let mut sums = [0.0; 4];
        for (o, (&m, &xo)) in mass.iter().zip(xj).enumerate() {
            let (mut lp, mut abs) = (0.0, 0.0);
            for p in indptr.outer_inds_sz(o) {
                let (v, xi) = (data[p], xj[indices[p]]);
                lp += v * xi;
                abs += (v * xi).abs();
            }
            let mx = m * xo;
            sums[0] += (lp - lam * mx) * (lp - lam * mx);
            sums[1] += lp * lp;
            sums[2] += mx * mx;
            sums[3] += abs * abs;
        }
        sums
    };
    if parallel {
        crate::par::map_range(x.ncols(), column)
    } else {
        (0..x.ncols()).map(column).collect()
    }
}

/// Multiplies row `i` of `m` by `d[i]`.
pub(crate) fn scale_rows(mut m: MatMut<'_, f64>, d: &[f64]) {
    for j in 0..m.ncols() {
        for (x, s) in col_slice(m.rb_mut(), j).iter_mut().zip(d) {
            *x *= s;
        }
    }
}

/// Eigen-decomposition of the symmetric matrix `a` (its lower triangle is read) with faer's
/// divide-and-conquer solver on `par`: `(values ascending, orthonormal eigenvectors)`, or
/// `None` when it does not converge. faer's `self_adjoint_eigen` would use its global
/// parallelism (every core by default), so a one-thread solve would not stay on one thread.
pub(crate) fn sym_eigen(a: MatRef<'_, f64>, par: faer::Par) -> Option<(Vec<f64>, Mat<f64>)> {
    use faer::dyn_stack::{MemBuffer, MemStack};
    use faer::linalg::evd;
    let n = a.nrows();
    let mut s = faer::diag::Diag::<f64>::zeros(n);
    let mut u = Mat::<f64>::zeros(n, n);
    let mut mem = MemBuffer::new(evd::self_adjoint_evd_scratch::<f64>(
        n,
        evd::ComputeEigenvectors::Yes,
        par,
        Default::default(),
    ));
    let lower = Mat::from_fn(n, n, |i, j| if i >= j { a[(i, j)] } else { a[(j, i)] });
    evd::self_adjoint_evd(
        lower.as_ref(),
        s.as_mut(),
        Some(u.as_mut()),
        par,
        MemStack::new(&mut mem),
        Default::default(),
    )
    .ok()?;
    let values: Vec<f64> = (0..n).map(|j| s[j]).collect();
    values.iter().all(|v| v.is_finite()).then_some((values, u))
}

/// Lower Cholesky factor `L` of the symmetric positive definite `a` (lower triangle read,
/// `a = L Lᵀ`) on `par`, or `None` when `a` is not (numerically) positive definite.
pub(crate) fn cholesky_lower(a: MatRef<'_, f64>, par: faer::Par) -> Option<Mat<f64>> {
    use faer::dyn_stack::{MemBuffer, MemStack};
    use faer::linalg::cholesky::llt::factor;
    let n = a.nrows();
    let mut l = Mat::from_fn(n, n, |i, j| if i >= j { a[(i, j)] } else { 0.0 });
    let mut mem = MemBuffer::new(factor::cholesky_in_place_scratch::<f64>(
        n,
        par,
        Default::default(),
    ));
    factor::cholesky_in_place(
        l.as_mut(),
        Default::default(),
        par,
        MemStack::new(&mut mem),
        Default::default(),
    )
    .ok()?;
    for j in 0..n {
        for i in 0..j {
            l[(i, j)] = 0.0;
        }
    }
    Some(l)
}
