//! The generalised Laplace–Beltrami eigenproblem `L φ = λ M φ`: the `k` smallest eigenpairs.
//!
//! # Conventions
//! - `L` is the **positive semi-definite** cotangent stiffness matrix (`L_ii > 0`, `L_ij ≤ 0` for
//!   Delaunay edges; `L·1 = 0`), `M` the lumped (diagonal, positive) mass matrix. Eigenvalues are
//!   therefore `≥ 0`, the first one ≈ 0 with a constant eigenvector on a connected mesh.
//! - Eigenvalues come in **ascending** order.
//! - Eigenvectors are **M-orthonormal**: `Φᵀ M Φ = I`, *not* `ΦᵀΦ = I`. On a unit-area mesh the
//!   constant eigenvector is therefore `±1` everywhere.
//! - **Sign rule**: each eigenvector is flipped so that its entry of largest absolute value is
//!   positive; among entries whose absolute values are within a relative `1e-9` of that maximum
//!   (symmetric shapes produce near ties) the one with the lowest vertex index decides. Inside a
//!   repeated eigenvalue (e.g. a sphere) the basis of the eigenspace is arbitrary but
//!   deterministic for a given input and [`EigenParams::seed`].
//!
//! # Method
//! Shift-invert: with `D = M^½`, the pencil becomes the standard symmetric operator
//! `T = D (L − σM)⁻¹ D` (σ < 0 makes `L − σM` positive definite), whose largest eigenvalues
//! `θ = 1/(λ − σ)` are the wanted smallest `λ`. `L − σM` is factored once with faer's supernodal
//! sparse Cholesky ([`SpdFactor`]); the triangular solves of each block run the crate's own
//! supernodal sweeps on a row-major copy of the block (`trisolve.rs`). A thick-restarted block Lanczos on `T` with full
//! re-orthogonalisation (a local classical Gram–Schmidt pass against the previous block, then a
//! full pass against the whole basis as dense matrix products, repeated only when it removed
//! more than what remains) runs until the
//! `k` wanted Ritz pairs have relative residual `‖T y − θ y‖ ≤ tol·θ`; then the Ritz vectors are
//! refined by one more application of `T` and a final Rayleigh–Ritz step with `(L, M)` itself,
//! and every returned pair is checked against `L` and `M` directly.
//!
//! By default ([`EigenParams::power`]) the plain solve runs this Lanczos on `T²` instead of `T`,
//! at the shift `min(σ, −4π/area)`: squaring doubles the relative gaps at the end of the wanted
//! spectrum, so the basis shrinks from about 3.2k to 2.5k columns (the re-orthogonalisation,
//! which dominates, shrinks with its square) for one more pair of triangular solves per column;
//! the shift keeps the spread of `T²` near `k²` instead of `(λ_k/0.01)²`. The refinement uses
//! `T` itself. If that run does not converge within a few restarts or fails the final checks,
//! the plain solve on `T` at σ runs instead.
//!
//! With [`EigenParams::slices`] `≥ 2` (the default on two or more threads for `k ≥ 120`) the `k`
//! pairs come instead from several independent runs at shifts spread over the wanted part of
//! the spectrum (spectrum slicing), run in parallel, each converging only the eigenvalues near its
//! shift. Every shift is factored as `LDLᵀ`, whose negative pivots count the eigenvalues below it
//! (Sylvester's law of inertia); the merged result is accepted only if every interval between two
//! shifts holds exactly that many eigenvalues and one more factorisation just past `λ_{k−1}`
//! counts `k` below it, else the plain solve runs. Unless power 1 is asked for, the bottom run
//! (below the first interior shift, a one-sided window) uses `T²` at `min(σ, −4π/area)` like the
//! plain solve and takes a larger share of the pairs. See `slicing.rs` for the details.
//!
//! # Tolerances
//! A solve fails with [`EigenError::ResidualTooLarge`] when its max relative residual exceeds
//! [`EigenParams::residual_tolerance`] (1e-8) and with [`EigenError::NotOrthogonal`] when
//! `max |ΦᵀMΦ − I|` exceeds [`EigenParams::orthogonality_tolerance`] (1e-8). The plain solve
//! reaches about 1e-10 and 1e-14 on real meshes; sliced eigenvectors from different slices are
//! orthogonal to about 1e-11 (they are only as orthogonal as their residuals allow).

mod factor;
mod lanczos;
mod slicing;
pub(crate) mod sparse_ops;
mod trisolve;

pub use factor::{FactorError, SpdFactor};

use faer::{Mat, MatRef};
use sprs::CsMat;

/// Tuning of [`solve`], with documented defaults (see [`EigenParams::default`]).
#[derive(Clone, Debug, PartialEq)]
pub struct EigenParams {
    /// Number of eigenpairs wanted, the smallest ones. Default 300. Must satisfy `1 ≤ k < n`.
    pub k: usize,
    /// Shift σ of the shift-invert transform; must be negative so that `L − σM` is positive
    /// definite. Default −0.01 (as pyFM; suits unit-area meshes, whose λ₁ is of order 1–10).
    pub shift: f64,
    /// Lanczos block size (vectors per operator application). Default 16. Must be ≥ 1. It also
    /// bounds the multiplicity of a repeated eigenvalue that is found reliably (a sphere has
    /// multiplicity 2l+1). Below 16 the re-orthogonalisation products become memory-bound.
    pub block_size: usize,
    /// Maximum Krylov subspace dimension before a thick restart. `None` (the default) picks
    /// `3k + 4·block_size`, at least `k + 64`, rounded up to a multiple of the block size
    /// (976 for `k = 300`, block 16: enough to converge 300 pairs of a SCAPE pose without a
    /// restart). When it reaches `#V` the problem is solved densely instead.
    pub subspace_dim: Option<usize>,
    /// Lanczos convergence tolerance on the relative shift-inverted residual
    /// `‖T y − θ y‖ / θ`. Default 1e-8: the refinement step after convergence brings the final
    /// residuals to about 1e-10 on real meshes whatever this is, and the acceptance check
    /// ([`residual_tolerance`](Self::residual_tolerance)) is applied anyway.
    pub tolerance: f64,
    /// Acceptance tolerance on the final max relative residual (see [`Spectrum::residuals`]);
    /// a solve whose residual exceeds it returns [`EigenError::ResidualTooLarge`]. Default 1e-8.
    pub residual_tolerance: f64,
    /// Maximum number of thick restarts before [`EigenError::NotConverged`]. Default 50.
    pub max_restarts: usize,
    /// Seed of the random starting block (SplitMix64). Default 0x5EED. Same seed, same input ⇒
    /// bit-identical output on the same machine and thread count.
    pub seed: u64,
    /// Threads (1 = sequential). Default 1. With spectrum slicing the slices run in parallel,
    /// one per thread, each sequential inside; the plain solve splits the rows of its basis
    /// products and the columns of each block's triangular solves between them instead.
    pub threads: usize,
    /// Spectrum slicing: the number of independent shift-invert runs the `k` pairs are split
    /// into (see the module docs). `0` (the default) chooses automatically: 1 on one thread or
    /// below `k = 120`, else one per thread but no more than one per about 75 pairs (2 on two
    /// threads, 4 for `k = 300` on four or more), at most 8. `1` forces the plain
    /// single-shift solve. When slicing cannot be completed and verified (shift placement or a
    /// count check fails) the plain solve runs instead and [`SolveStats::slices`] is 1.
    pub slices: usize,
    /// Acceptance tolerance on [`Spectrum::orthogonality_error`]; a larger error returns
    /// [`EigenError::NotOrthogonal`]. Default 1e-8.
    pub orthogonality_tolerance: f64,
    /// Power `p` of the operator the plain (single-shift) Lanczos runs on, `T^p`: `0` (the
    /// default) = automatic, `1` or `2`. Squaring doubles the relative gaps at the end of the
    /// wanted part of the spectrum (`θ_k² − θ_{k+1}² ≈ 2θ_k(θ_k − θ_{k+1})`), so the `k` pairs
    /// converge in a smaller basis (about 2.5k instead of 3.2k columns for 300 pairs of a
    /// SCAPE pose) for twice the triangular solves per column, which are cheap next to the
    /// re-orthogonalisation. It also squares the spread `θ_max/θ_k` of the operator, which must
    /// stay far from `1/ε`: with `p = 2` the run uses the shift `min(shift, −4π/Σmass)` (Weyl's
    /// law puts `λ_j` near `4πj/area` on a surface, so the spread is then about `k`) instead of
    /// `shift`. Automatic: `p = 2` for the plain solve, falling back to `p = 1` at `shift` when
    /// that run does not converge within 4 restarts or fails the final checks. With spectrum
    /// slices, automatic and `2` square the bottom run's operator only (at the same shift);
    /// the interior runs use `p = 1` (their shifted operators are indefinite).
    pub power: usize,
}

impl Default for EigenParams {
    fn default() -> Self {
        Self {
            k: 300,
            shift: -0.01,
            block_size: 16,
            subspace_dim: None,
            tolerance: 1e-8,
            residual_tolerance: 1e-8,
            max_restarts: 50,
            seed: 0x5EED,
            threads: 1,
            slices: 0,
            orthogonality_tolerance: 1e-8,
            power: 0,
        }
    }
}

/// Counters describing how a solve went.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SolveStats {
    /// Subspace dimension used before each restart (0 for the dense path).
    pub subspace_dim: usize,
    /// Thick restarts performed.
    pub restarts: usize,
    /// Columns to which `(L − σM)⁻¹` was applied (one column = one pair of triangular solves).
    pub operator_columns: usize,
    /// Stored entries of the sparse Cholesky factor (0 for the dense path).
    pub factor_nnz: usize,
    /// How many times the Lanczos tolerance was tightened 100× after a failed residual check.
    pub tightenings: usize,
    /// True when the problem was small enough (`n` at most the subspace size) to be solved as a
    /// dense eigenproblem instead.
    pub dense: bool,
    /// Spectrum slices the pairs came from (1 = the plain single-shift solve, 0 = dense). With
    /// slices, `subspace_dim` is the largest of the runs', `restarts` and `operator_columns`
    /// are summed and `factor_nnz` is the largest factor.
    pub slices: usize,
    /// Power of the Lanczos operator of the run that produced the pairs (see
    /// [`EigenParams::power`]; with slices, the bottom run's; 0 for the dense path).
    pub power: usize,
    /// Shift σ that run factored `L − σM` at (the bottom shift with slices, 0 for the dense
    /// path).
    pub shift: f64,
}

/// The `k` smallest eigenpairs of `L φ = λ M φ`.
#[derive(Clone, Debug)]
pub struct Spectrum {
    /// Eigenvalues λ, ascending, in the units of `L`/`M` (1/area for a cotangent Laplacian).
    pub values: Vec<f64>,
    /// Eigenvectors, `#V × k`, column `j` belongs to `values[j]`; M-orthonormal and signed by
    /// the module's sign rule.
    pub vectors: Mat<f64>,
    /// Per-pair relative residual
    /// `‖Lφ − λMφ‖ / max(|λ|‖Mφ‖ + ‖Lφ‖, 1e-6·‖|L|·|φ|‖)` (Euclidean norms; `|L|·|φ|` is the
    /// product of the entrywise absolute values, the scale of the rounding error of `Lφ`). The
    /// floor only matters for (numerically) zero eigenvalues such as the constant vector's, whose
    /// `Lφ` is pure rounding noise and would otherwise give a ratio near 1 however accurate the
    /// vector is; for a smooth eigenvector `‖|L|·|φ|‖ ≈ 2‖diag(L)φ‖`, so the floor is far below
    /// the plain denominator for every eigenvalue that is not at rounding level.
    pub residuals: Vec<f64>,
    /// `max(residuals)`.
    pub max_residual: f64,
    /// `max |ΦᵀMΦ − I|` over all entries.
    pub orthogonality_error: f64,
    /// Diagnostics.
    pub stats: SolveStats,
}

impl Spectrum {
    /// Number of vertices `#V` (rows of [`vectors`](Self::vectors)).
    pub fn n(&self) -> usize {
        self.vectors.nrows()
    }

    /// Number of eigenpairs `k`.
    pub fn k(&self) -> usize {
        self.values.len()
    }
}

/// Why [`solve`] returned no eigenpairs.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum EigenError {
    /// `L` is not square or `M` has a different length.
    #[error("shape mismatch: stiffness is {rows}×{cols} but the mass has {mass} entries")]
    ShapeMismatch {
        /// Rows of `L`.
        rows: usize,
        /// Columns of `L`.
        cols: usize,
        /// Entries of the lumped mass.
        mass: usize,
    },
    /// A mass entry is zero, negative or not finite.
    #[error("mass entry {index} is {value}; lumped masses must be positive and finite")]
    BadMass {
        /// Vertex index.
        index: usize,
        /// The offending value.
        value: f64,
    },
    /// `k` is zero or not smaller than the number of vertices.
    #[error("asked for {k} eigenpairs of a problem of order {n}; need 1 ≤ k < n")]
    BadK {
        /// Requested number of eigenpairs.
        k: usize,
        /// Problem order `#V`.
        n: usize,
    },
    /// A parameter is out of range.
    #[error("invalid eigensolver parameter: {0}")]
    BadParams(&'static str),
    /// Factoring `L − σM` failed (e.g. `L` has NaNs or is not positive semi-definite).
    #[error("factoring L − σM: {0}")]
    Factor(#[from] FactorError),
    /// The dense eigensolver (small problems, Rayleigh–Ritz) failed to converge.
    #[error("dense symmetric eigensolver did not converge")]
    DenseEigen,
    /// The Lanczos iteration hit `max_restarts` with fewer than `k` converged pairs.
    #[error("Lanczos did not converge: {converged} of {wanted} pairs after {restarts} restarts")]
    NotConverged {
        /// Pairs converged (leading ones).
        converged: usize,
        /// Pairs wanted.
        wanted: usize,
        /// Restarts performed.
        restarts: usize,
    },
    /// The run was interrupted ([`crate::interrupt::request`], the `lbssd` binary's SIGINT
    /// handler) before the pairs converged.
    #[error("interrupted")]
    Interrupted,
    /// The final check against `L` and `M` failed: the eigenpairs are not trustworthy.
    #[error("max relative residual {max_residual:.3e} exceeds the tolerance {tolerance:.1e}")]
    ResidualTooLarge {
        /// Worst relative residual measured.
        max_residual: f64,
        /// The tolerance it was checked against.
        tolerance: f64,
    },
    /// The returned eigenvectors are not M-orthonormal to
    /// [`EigenParams::orthogonality_tolerance`].
    #[error("orthogonality error {error:.3e} exceeds the tolerance {tolerance:.1e}")]
    NotOrthogonal {
        /// `max |ΦᵀMΦ − I|` measured.
        error: f64,
        /// The tolerance it was checked against.
        tolerance: f64,
    },
    /// A dense problem larger than [`DENSE_LIMIT`] would be needed (k too close to n).
    #[error("k = {k} is too close to n = {n} for Lanczos and n exceeds the dense limit")]
    TooDenseForLanczos {
        /// Requested number of eigenpairs.
        k: usize,
        /// Problem order.
        n: usize,
    },
}

/// Largest order solved as a dense eigenproblem when the Krylov subspace would not fit (`8·n²`
/// bytes, 128 MiB at this limit).
pub const DENSE_LIMIT: usize = 4096;

/// Floor factor of the residual denominator, see [`Spectrum::residuals`].
const NULL_FLOOR: f64 = 1e-6;

/// Computes the `params.k` smallest eigenpairs of `stiffness · φ = λ · diag(mass) · φ`.
///
/// - `stiffness`: `L`, `#V × #V`, symmetric positive semi-definite (CSR or CSC). Only its lower
///   triangle enters the factorisation; the whole matrix is used for the final residual check, so
///   an asymmetric `L` is caught there.
/// - `mass`: the lumped mass diagonal, `#V` positive entries.
///
/// Memory: about `8·#V·(subspace + 2·block)` bytes for the Krylov basis plus the Cholesky
/// factor and a few `#V × k` blocks (peak RSS of `lbssd spectrum` 671 MiB measured for 52,565 vertices,
/// `k = 300`, one thread; 761 MiB with two slices at once).
///
/// ```
/// // Path graph with 5 vertices and unit masses: λ_j = 2 − 2cos(πj/5).
/// let mut t = sprs::TriMat::new((5, 5));
/// for i in 0..4 {
///     t.add_triplet(i, i + 1, -1.0);
///     t.add_triplet(i + 1, i, -1.0);
///     t.add_triplet(i, i, 1.0);
///     t.add_triplet(i + 1, i + 1, 1.0);
/// }
/// let l: sprs::CsMat<f64> = t.to_csc();
/// let params = lbssd_geometry::eigen::EigenParams { k: 3, ..Default::default() };
/// let s = lbssd_geometry::eigen::solve(&l, &[1.0; 5], &params).unwrap();
/// let exact = 2.0 - 2.0 * (std::f64::consts::PI / 5.0).cos();
/// assert!((s.values[1] - exact).abs() < 1e-12);
/// assert!(s.orthogonality_error < 1e-12);
/// ```
///
/// # Errors
/// [`EigenError::ShapeMismatch`], [`EigenError::BadMass`], [`EigenError::BadK`] (including
/// `k ≥ #V`), [`EigenError::BadParams`], [`EigenError::Factor`], [`EigenError::NotConverged`],
/// [`EigenError::ResidualTooLarge`], [`EigenError::DenseEigen`],
/// [`EigenError::TooDenseForLanczos`].
pub fn solve(
    stiffness: &CsMat<f64>,
    mass: &[f64],
    params: &EigenParams,
) -> Result<Spectrum, EigenError> {
    let n = stiffness.rows();
    if stiffness.cols() != n || mass.len() != n {
        return Err(EigenError::ShapeMismatch {
            rows: n,
            cols: stiffness.cols(),
            mass: mass.len(),
        });
    }
    if let Some((index, &value)) = mass
        .iter()
        .enumerate()
        .find(|(_, m)| !(m.is_finite() && **m > 0.0))
    {
        return Err(EigenError::BadMass { index, value });
    }
    let k = params.k;
    if k == 0 || k >= n {
        return Err(EigenError::BadK { k, n });
    }
    if !(params.shift < 0.0 && params.shift.is_finite()) {
        return Err(EigenError::BadParams("shift must be negative and finite"));
    }
    if params.block_size == 0 {
        return Err(EigenError::BadParams("block_size must be at least 1"));
    }
    if !(params.tolerance > 0.0 && params.tolerance < 1.0) {
        return Err(EigenError::BadParams("tolerance must be in (0, 1)"));
    }
    if params.residual_tolerance.is_nan() || params.residual_tolerance <= 0.0 {
        return Err(EigenError::BadParams("residual_tolerance must be positive"));
    }
    if params.threads == 0 {
        return Err(EigenError::BadParams("threads must be at least 1"));
    }
    if params.orthogonality_tolerance.is_nan() || params.orthogonality_tolerance <= 0.0 {
        return Err(EigenError::BadParams(
            "orthogonality_tolerance must be positive",
        ));
    }
    if params.power > 2 {
        return Err(EigenError::BadParams("power must be 0 (automatic), 1 or 2"));
    }
    let b = params.block_size;
    if let Some(m) = params.subspace_dim {
        if m < k + b {
            return Err(EigenError::BadParams(
                "subspace_dim must be at least k + block_size",
            ));
        }
    }
    let subspace = subspace_for(params, 1);
    let par = crate::par::faer_par(params.threads);
    let (values, vectors, stats) = if subspace + 2 * b >= n {
        if n > DENSE_LIMIT {
            return Err(EigenError::TooDenseForLanczos { k, n });
        }
        let (v, x) = dense_solve(stiffness, mass, k, par)?;
        (
            v,
            x,
            SolveStats {
                dense: true,
                ..Default::default()
            },
        )
    } else {
        let slices = if params.slices == 0 {
            slicing::auto_slices(k, params.threads)
        } else {
            params.slices
        };
        if slices >= 2 {
            if let Some((values, vectors, stats)) = slicing::solve(stiffness, mass, params, slices)?
            {
                match finish(stiffness, mass, values, vectors, stats, params) {
                    Err(EigenError::ResidualTooLarge { .. } | EigenError::NotOrthogonal { .. }) => {
                    }
                    other => return other,
                }
            }
        }
        if params.power != 1 {
            let shift = squared_shift(params.shift, mass);
            let mut p = params.clone();
            if params.power == 0 {
                p.max_restarts = p.max_restarts.min(SQUARED_MAX_RESTARTS);
            }
            let sub = subspace_for(params, 2);
            let first = (SQUARED_FIRST_CHECK * k as f64) as usize + b;
            let run = lanczos::solve(stiffness, mass, &p, shift, 2, sub, first, par);
            let explicit = params.power == 2;
            match run {
                Ok((values, vectors, mut stats)) => {
                    stats.slices = 1;
                    match finish(stiffness, mass, values, vectors, stats, params) {
                        Err(
                            EigenError::ResidualTooLarge { .. } | EigenError::NotOrthogonal { .. },
                        ) if !explicit => {}
                        other => return other,
                    }
                }
                Err(EigenError::NotConverged { .. }) if !explicit => {}
                Err(e) => return Err(e),
            }
        }
        // Hard pencils (tiny, tightly clustered eigenvalues) can fail the final check at the
        // default Lanczos tolerance; retry with a 100× tighter one, down to 1e-12, before
        // giving up. Real meshes pass on the first try.
        let mut p = params.clone();
        loop {
            let (values, vectors, mut stats) =
                lanczos::solve(stiffness, mass, &p, p.shift, 1, subspace, subspace, par)?;
            stats.slices = 1;
            stats.tightenings = ((params.tolerance / p.tolerance).log10() / 2.0).round() as usize;
            match finish(stiffness, mass, values, vectors, stats, params) {
                Err(EigenError::ResidualTooLarge { .. }) if p.tolerance > 1.5e-12 => {
                    p.tolerance = (p.tolerance * 1e-2).max(1e-12);
                }
                other => return other,
            }
        }
    };
    finish(stiffness, mass, values, vectors, stats, params)
}

/// The shift of a run on the squared operator `T²`: `min(shift, −4π/Σmass)`, near λ₁'s scale
/// by Weyl's law, so that the spread of `T²` stays near `k²` (see [`EigenParams::power`]).
pub(super) fn squared_shift(shift: f64, mass: &[f64]) -> f64 {
    let area: f64 = mass.iter().sum();
    shift.min(-4.0 * std::f64::consts::PI / area)
}

/// Restarts allowed to the automatic squared run before it gives way to the plain one.
const SQUARED_MAX_RESTARTS: usize = 4;

/// First convergence test of the squared run at this many columns per wanted pair (plus a
/// block): 300 pairs of a SCAPE pose converge at about 2.5 per pair.
const SQUARED_FIRST_CHECK: f64 = 2.2;

/// Krylov basis size of the plain solve with operator power `power`: `params.subspace_dim`, or
/// `3k + 4·block` (power 1) / `2.6k + 4·block` (power 2), at least `k + 64`, rounded up to a
/// multiple of the block size.
fn subspace_for(params: &EigenParams, power: usize) -> usize {
    let (k, b) = (params.k, params.block_size);
    params.subspace_dim.unwrap_or_else(|| {
        let per_pair = if power == 2 { 2.6 } else { 3.0 };
        let m = ((per_pair * k as f64).ceil() as usize + 4 * b).max(k + 64);
        m.div_ceil(b) * b
    })
}

/// Dense fallback: `C = M^-½ L M^-½`, full symmetric eigendecomposition, first `k` pairs.
fn dense_solve(
    l: &CsMat<f64>,
    mass: &[f64],
    k: usize,
    par: faer::Par,
) -> Result<(Vec<f64>, Mat<f64>), EigenError> {
    let n = mass.len();
    let isq: Vec<f64> = mass.iter().map(|m| 1.0 / m.sqrt()).collect();
    let mut c = Mat::<f64>::zeros(n, n);
    for (&v, (r, col)) in l.iter() {
        if !v.is_finite() {
            return Err(EigenError::Factor(FactorError::NonFinite));
        }
        c[(r, col)] += v * isq[r] * isq[col];
    }
    let sym = Mat::from_fn(n, n, |i, j| 0.5 * (c[(i, j)] + c[(j, i)]));
    let (s, u) = sparse_ops::sym_eigen(sym.as_ref(), par).ok_or(EigenError::DenseEigen)?;
    let values = s[..k].to_vec();
    let vectors = Mat::from_fn(n, k, |i, j| u[(i, j)] * isq[i]);
    Ok((values, vectors))
}

/// Applies the sign rule, measures residuals and orthogonality, and enforces the tolerance.
fn finish(
    l: &CsMat<f64>,
    mass: &[f64],
    values: Vec<f64>,
    mut vectors: Mat<f64>,
    stats: SolveStats,
    params: &EigenParams,
) -> Result<Spectrum, EigenError> {
    let k = vectors.ncols();
    for j in 0..k {
        let col = crate::cols::col_slice(vectors.as_mut(), j);
        apply_sign_rule(col);
    }
    // The two checks are independent: on several threads they run side by side (each alone
    // scales poorly at these sizes).
    let (sums, orthogonality_error) = if params.threads > 1 {
        crate::par::join(
            || sparse_ops::residual_sums(l, mass, &values, vectors.as_ref(), true),
            || m_orthogonality_error(vectors.as_ref(), mass, params.threads),
        )
    } else {
        (
            sparse_ops::residual_sums(l, mass, &values, vectors.as_ref(), false),
            m_orthogonality_error(vectors.as_ref(), mass, 1),
        )
    };
    let residuals: Vec<f64> = values
        .iter()
        .zip(&sums)
        .map(|(&lam, &[r2, lp2, mp2, a2])| {
            let denom = (lam.abs() * mp2.sqrt() + lp2.sqrt()).max(NULL_FLOOR * a2.sqrt());
            let res = if denom > 0.0 {
                r2.sqrt() / denom
            } else {
                f64::INFINITY
            };
            if res.is_nan() {
                f64::INFINITY
            } else {
                res
            }
        })
        .collect();
    let max_residual = residuals.iter().fold(0.0f64, |a, &r| a.max(r));
    if max_residual.is_nan() || max_residual > params.residual_tolerance {
        return Err(EigenError::ResidualTooLarge {
            max_residual,
            tolerance: params.residual_tolerance,
        });
    }
    if orthogonality_error.is_nan() || orthogonality_error > params.orthogonality_tolerance {
        return Err(EigenError::NotOrthogonal {
            error: orthogonality_error,
            tolerance: params.orthogonality_tolerance,
        });
    }
    Ok(Spectrum {
        values,
        vectors,
        residuals,
        max_residual,
        orthogonality_error,
        stats,
    })
}

/// Flips `v` so that its entry of largest magnitude is positive (ties within 1e-9 relative go to
/// the lowest index). See the module docs.
pub fn apply_sign_rule(v: &mut [f64]) {
    let max = v.iter().fold(0.0f64, |a, x| a.max(x.abs()));
    if let Some(first) = v.iter().find(|x| x.abs() >= max * (1.0 - 1e-9)) {
        if *first < 0.0 {
            v.iter_mut().for_each(|x| *x = -*x);
        }
    }
}

/// `max |ΦᵀMΦ − I|` for an `n × k` block `phi` and a diagonal mass.
pub fn m_orthogonality_error(phi: MatRef<'_, f64>, mass: &[f64], threads: usize) -> f64 {
    use faer::linalg::matmul::triangular::{self, BlockStructure};
    let sq: Vec<f64> = mass.iter().map(|m| m.sqrt()).collect();
    let (n, k) = (phi.nrows(), phi.ncols());
    let par = crate::par::faer_par(threads);
    // ΦᵀMΦ = Σ over row chunks of (DΦ_chunk)ᵀ(DΦ_chunk), D = M^½: a chunk-sized scaled copy
    // instead of an n × k one; only the lower triangle is formed.
    const CHUNK: usize = 512;
    let mut g = Mat::<f64>::zeros(k, k);
    let mut y = Mat::<f64>::zeros(CHUNK.min(n), k);
    let mut r0 = 0;
    while r0 < n {
        let rows = CHUNK.min(n - r0);
        for j in 0..k {
            for i in 0..rows {
                y[(i, j)] = phi[(r0 + i, j)] * sq[r0 + i];
            }
        }
        let yc = y.as_ref().subrows(0, rows);
        triangular::matmul(
            g.as_mut(),
            BlockStructure::TriangularLower,
            if r0 == 0 {
                faer::Accum::Replace
            } else {
                faer::Accum::Add
            },
            yc.transpose(),
            BlockStructure::Rectangular,
            yc,
            BlockStructure::Rectangular,
            1.0,
            par,
        );
        r0 += rows;
    }
    let mut err = 0.0f64;
    for j in 0..k {
        for i in j..k {
            let e = g[(i, j)] - if i == j { 1.0 } else { 0.0 };
            err = err.max(e.abs());
        }
    }
    if err.is_nan() {
        f64::INFINITY
    } else {
        err
    }
}
