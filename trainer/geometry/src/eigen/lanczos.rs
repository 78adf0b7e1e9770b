//! Thick-restarted block Lanczos on the shift-inverted operator `T = D (L − σM)⁻¹ D`, `D = M^½`,
//! followed by one refinement step and a Rayleigh–Ritz projection with `(L, M)`.
//!
//! One run ([`run`]) converges the Ritz values of largest `|θ|` (the eigenvalues `λ = σ + 1/θ`
//! nearest σ) that a [`Target`] asks for: a count of them above σ (the plain solve: σ below the
//! spectrum, the `k` smallest λ) and/or all of them within a distance of σ (a slice of
//! [`super::slicing`], σ inside the spectrum, `T` indefinite).
//!
//! Invariant of the basis `Q` (`n × (m + b)`, orthonormal): `T Q[:, ..m] = Q[:, ..m+b] H[..m+b, ..m]`,
//! where column block `j` of `H` holds the Gram–Schmidt coefficients of `T Q_j` against all of
//! `Q` (the upper part, block tridiagonal in exact arithmetic or "arrowhead" right after a
//! restart) and the `b × b` triangle `R` of the new block just below the diagonal. The last `b`
//! columns of `Q` form the pending block whose image has not been computed yet.

use super::factor::LdltFactor;
use super::sparse_ops::{cholesky_lower, scale_rows, spmm_scaled, sym_eigen};
use super::{EigenError, EigenParams, SolveStats, SpdFactor};
use crate::cols::{col_ref, col_slice};
use faer::linalg::matmul::matmul;
use faer::prelude::{IntoConst, Reborrow, ReborrowMut};
use faer::{Accum, Mat, MatMut, MatRef, Par};
use lbssd_core::SplitMix64;
use sprs::CsMat;

/// Uniform in `[−1, 1)`: `2u − 1` for the generator's 53-bit uniform `u` (exact, so the start
/// blocks are the same numbers as ever).
fn signed(rng: &mut SplitMix64) -> f64 {
    2.0 * rng.uniform() - 1.0
}

/// See [`expand`]: when the full re-orthogonalisation pass removes more than this fraction of
/// what remains of a column (relative to its norm afterwards), the pass is repeated for the
/// block (a Daniel–Gragg–Kaufman–Stewart-style test). Skipping the full second pass altogether
/// (one classical pass against the whole basis) was tried: it loses enough orthogonality over a
/// sweep that graph Laplacians with clustered eigenvalues fail the final residual check.
const REORTH_DROP: f64 = 1.0;

/// `(L − σM)⁻¹` applied in place to a block of columns.
pub(super) trait Inverse: Sync {
    /// `x ← (L − σM)⁻¹ x`. `par` may be ignored: both factors solve on the calling thread with
    /// the crate's own supernodal sweeps ([`super::trisolve`]), about twice as fast as faer's
    /// solve on 16-column blocks; the callers split wide blocks between threads themselves.
    fn solve(&self, x: MatMut<'_, f64>, par: Par);
}

impl Inverse for SpdFactor {
    fn solve(&self, x: MatMut<'_, f64>, _par: Par) {
        self.supernodal().solve(x);
    }
}

impl Inverse for LdltFactor<'_> {
    fn solve(&self, x: MatMut<'_, f64>, _par: Par) {
        self.supernodal().solve(x);
    }
}

/// Which Ritz pairs a [`run`] must converge. Ritz pairs are ranked by `|θ|` descending (nearest
/// to σ first); the wanted ones are
/// - the first `above` pairs with `θ > 0` (the nearest eigenvalues above σ), and
/// - every pair with `λ − σ = 1/θ` in `[−1/cut_below, 1/cut_above]` (a window around σ).
///
/// All of them must be converged; the refinement then uses the shortest prefix of the ranking
/// that holds them (plus guards).
#[derive(Clone, Copy, Debug)]
pub(super) struct Target {
    /// Pairs wanted above σ.
    pub above: usize,
    /// `1/distance` of the window below σ (`θ ≤ −cut_below` is wanted); `f64::INFINITY` for
    /// none.
    pub cut_below: f64,
    /// `1/distance` of the window above σ (`θ ≥ cut_above` is wanted); `f64::INFINITY` for
    /// none.
    pub cut_above: f64,
    /// Convergence is not tested before the basis has this many columns (guards a window
    /// against stopping before its eigenvalues have shown up as Ritz values).
    pub min_dim: usize,
}

impl Target {
    /// Whether ranked pair `j` (of `theta`, ranked by `|θ|` descending) is wanted, given that
    /// `positive_before` pairs with `θ > 0` come before it.
    fn wants(&self, t: f64, positive_before: usize) -> bool {
        if t > 0.0 {
            positive_before < self.above || t >= self.cut_above
        } else {
            -t >= self.cut_below
        }
    }

    /// Indices of the wanted pairs of `theta` (ranked by `|θ|` descending), or `None` when the
    /// current Ritz values cannot satisfy `above` yet.
    fn wanted(&self, theta: &[f64]) -> Option<Vec<usize>> {
        let mut positive = 0;
        let mut out = Vec::new();
        for (j, &t) in theta.iter().enumerate() {
            if self.wants(t, positive) {
                out.push(j);
            }
            if t > 0.0 {
                positive += 1;
            }
        }
        (positive >= self.above).then_some(out)
    }
}

struct ShiftInvert<'a> {
    factor: &'a dyn Inverse,
    sqrt_mass: &'a [f64],
    par: Par,
    columns: usize,
    /// The Lanczos operator is `T^power`.
    power: usize,
}

impl ShiftInvert<'_> {
    /// `x ← T^power x`, the Lanczos operator.
    fn apply(&mut self, mut x: MatMut<'_, f64>) {
        for _ in 0..self.power {
            self.apply_once(x.rb_mut());
        }
    }

    /// `x ← T x`. On several threads the columns are split between them, each solving its
    /// share sequentially (the sweeps of one block have no parallelism of their own).
    fn apply_once(&mut self, mut x: MatMut<'_, f64>) {
        scale_rows(x.rb_mut(), self.sqrt_mass);
        let threads = self.par.degree();
        if threads > 1 && x.ncols() > 1 {
            let width = x.ncols().div_ceil(threads);
            let factor = self.factor;
            crate::par::for_each_col_chunk(x.rb_mut(), width, |_, chunk| {
                factor.solve(chunk, Par::Seq)
            });
        } else {
            self.factor.solve(x.rb_mut(), self.par);
        }
        scale_rows(x.rb_mut(), self.sqrt_mass);
        self.columns += x.ncols();
    }
}

/// The plain solve: `L − σM` factored by Cholesky at σ = `shift`, Lanczos on `T^power`
/// (`power` 1 or 2; squaring needs a positive definite `T`, which a shift below the spectrum
/// gives), the `k` smallest pairs. Convergence is first tested at `first_check` columns (at most
/// `subspace`). Returns `(values ascending, M-orthonormal vectors, stats)` before the sign rule
/// and checks.
#[allow(clippy::too_many_arguments)]
pub(super) fn solve(
    l: &CsMat<f64>,
    mass: &[f64],
    params: &EigenParams,
    shift: f64,
    power: usize,
    subspace: usize,
    first_check: usize,
    par: Par,
) -> Result<(Vec<f64>, Mat<f64>, SolveStats), EigenError> {
    let k = params.k;
    let shifted: Vec<f64> = mass.iter().map(|m| -shift * m).collect();
    crate::progress::report(crate::progress::Progress {
        stage: crate::progress::Stage::Factor,
        done: 0,
        total: 1,
        converged: 0,
        wanted: k,
        restarts: 0,
    });
    let factor = SpdFactor::new(l, 1.0, &shifted)?;
    drop(shifted);
    let target = Target {
        above: k,
        cut_below: f64::INFINITY,
        cut_above: f64::INFINITY,
        min_dim: first_check.min(subspace),
    };
    let out = run(
        l,
        mass,
        &factor,
        target,
        subspace,
        power,
        params,
        params.seed,
        par,
    )?;
    let mut stats = out.stats;
    stats.factor_nnz = factor.factor_nnz();
    stats.shift = shift;
    let values = out.values[..k].to_vec();
    let mut vectors = out.vectors;
    vectors.truncate(mass.len(), k);
    Ok((values, vectors, stats))
}

/// Result of one [`run`]: refined pairs of the wanted prefix plus guards, λ ascending.
pub(super) struct RunOutput {
    /// Eigenvalues λ from the final Rayleigh–Ritz with `(L, M)`, ascending.
    pub values: Vec<f64>,
    /// M-orthonormal eigenvectors, one column per value.
    pub vectors: Mat<f64>,
    /// `subspace_dim`, `restarts` and `operator_columns` of this run.
    pub stats: SolveStats,
}

/// Block Lanczos on `T^power`, `T = D (L − σM)⁻¹ D` (`inverse` applies `(L − σM)⁻¹`), until
/// `target` is converged, then refinement (one application of `T` itself) and Rayleigh–Ritz
/// with `(L, M)` on the wanted Ritz vectors plus `max(block, 16)` guards. With `power = 2` the
/// Ritz values are `θ²`, so `T` must be positive definite (σ below the spectrum): ranking by
/// `θ²` is then ranking by `θ`.
#[allow(clippy::too_many_arguments)]
pub(super) fn run(
    l: &CsMat<f64>,
    mass: &[f64],
    inverse: &dyn Inverse,
    target: Target,
    subspace: usize,
    power: usize,
    params: &EigenParams,
    seed: u64,
    par: Par,
) -> Result<RunOutput, EigenError> {
    let n = mass.len();
    let b = params.block_size;
    // The windows of `target` are in units of θ while the Ritz values are θ^power: with the
    // squared operator (T positive definite, no window below σ) the upper cut is squared.
    debug_assert!(power == 1 || target.cut_below.is_infinite());
    let target = if power == 2 {
        Target {
            cut_above: target.cut_above * target.cut_above,
            ..target
        }
    } else {
        target
    };
    let sqrt_mass: Vec<f64> = mass.iter().map(|m| m.sqrt()).collect();
    let mut op = ShiftInvert {
        factor: inverse,
        sqrt_mass: &sqrt_mass,
        par,
        columns: 0,
        power,
    };
    let mmax = subspace.div_ceil(b) * b;
    let mut q = Mat::<f64>::zeros(n, mmax + b);
    let mut h = Mat::<f64>::zeros(mmax + b, mmax + b);
    let mut work = Workspace::new(n, mmax, b);
    let mut rng = SplitMix64(seed);

    // Starting block: random, orthonormalised.
    for j in 0..b {
        for x in col_slice(q.as_mut(), j) {
            *x = signed(&mut rng);
        }
    }
    {
        let mut r = Mat::<f64>::zeros(b, b);
        orthonormalize_block(
            q_empty(n),
            q.as_mut().subcols_mut(0, b),
            r.as_mut(),
            &[],
            &mut rng,
            par,
        );
    }
    let mut m = 0usize; // processed columns
    let mut restarts = 0usize;
    // True before the first expansion and right after a restart, when the pending block couples
    // to every kept vector.
    let mut fresh = true;
    // Convergence is tested from `min_dim` on, then every quarter of the current dimension (at
    // least 4 blocks), and whenever the subspace is full: the dense eigensolves stay a small
    // part of the run while the run stops soon after the target has converged.
    let check_step = |m: usize| (m / 4).max(4 * b).div_ceil(b) * b;
    let mut next_check = target.min_dim.max(b).min(mmax);
    // The previous test's `(columns, wanted pairs converged)`, for the predicted next test.
    let mut last_test: Option<(usize, usize)> = None;
    // Progress reports (observations only, `crate::progress`): pairs converged at the last test.
    let mut converged_so_far = 0usize;
    let report = |stage, done, total, converged, restarts| {
        crate::progress::report(crate::progress::Progress {
            stage,
            done,
            total,
            converged,
            wanted: target.above,
            restarts,
        });
    };
    loop {
        while m + b <= mmax && m < next_check {
            if crate::interrupt::requested() {
                return Err(EigenError::Interrupted);
            }
            report(
                crate::progress::Stage::Lanczos,
                m,
                mmax,
                converged_so_far,
                restarts,
            );
            let lo = if fresh { 0 } else { m - b };
            expand(
                &mut op,
                q.as_mut(),
                h.as_mut(),
                m,
                lo,
                b,
                &mut work,
                &mut rng,
                par,
            );
            fresh = false;
            m += b;
        }

        // Ritz pairs of the symmetrised projection H[..m, ..m] (upper triangle is authoritative).
        let hs = Mat::from_fn(m, m, |i, j| if i <= j { h[(i, j)] } else { h[(j, i)] });
        let (s, u) = sym_eigen(hs.as_ref(), dense_par(m, par)).ok_or(EigenError::DenseEigen)?;
        // Ranked by |θ| descending (ties: larger θ first, then lower index; deterministic).
        let mut order: Vec<usize> = (0..m).collect();
        order.sort_by(|&a, &c| {
            s[c].abs()
                .total_cmp(&s[a].abs())
                .then(s[c].total_cmp(&s[a]))
                .then(a.cmp(&c))
        });
        let theta: Vec<f64> = order.iter().map(|&i| s[i]).collect();
        let y = Mat::from_fn(m, m, |i, j| u[(i, order[j])]);
        // Residual coupling: rows m..m+b of H, columns m-b..m (the last R).
        let r_last = h.as_ref().submatrix(m, m - b, b, b);
        let y_tail = y.as_ref().submatrix(m - b, 0, b, m);
        let mut coupling = Mat::<f64>::zeros(b, m);
        matmul(coupling.as_mut(), Accum::Replace, r_last, y_tail, 1.0, par);
        let conv: Vec<bool> = theta
            .iter()
            .enumerate()
            .map(|(j, t)| col_norm(coupling.as_ref(), j) <= params.tolerance * t.abs())
            .collect();
        let converged = conv.iter().take_while(|&&c| c).count();
        // Wanted pairs and the prefix holding them; the prefix must leave room for a block.
        let wanted = target.wanted(&theta).and_then(|w| {
            let p = w.last().map_or(0, |&j| j + 1);
            (p + b <= m).then_some((w, p))
        });
        let full = m + b > mmax;
        let done = (m >= target.min_dim || full)
            && wanted
                .as_ref()
                .is_some_and(|(w, _)| w.iter().all(|&j| conv[j]));
        converged_so_far = wanted
            .as_ref()
            .map_or(0, |(w, _)| w.iter().filter(|&&j| conv[j]).count());
        if done {
            report(
                crate::progress::Stage::Refine,
                0,
                1,
                converged_so_far,
                restarts,
            );
            let p = wanted.as_ref().map_or(0, |(_, p)| *p);
            let stats = SolveStats {
                subspace_dim: mmax,
                restarts,
                power,
                ..Default::default()
            };
            // Ritz values of `T` itself (the power is odd-symmetric only for power 1; with
            // power 2, T is positive definite).
            let theta: Vec<f64> = if power == 1 {
                theta
            } else {
                theta
                    .iter()
                    .map(|t| t.abs().powf(1.0 / power as f64))
                    .collect()
            };
            return refine(
                l,
                mass,
                &sqrt_mass,
                &mut op,
                q.as_ref(),
                y.as_ref(),
                &theta,
                m,
                p,
                params,
                par,
                stats,
            );
        }
        if !full {
            // Not full yet: expand further before testing again, after the quarter step or,
            // when the convergence rate predicts the wanted pairs sooner, then.
            let have = wanted
                .as_ref()
                .map_or(0, |(w, _)| w.iter().filter(|&&j| conv[j]).count());
            let need = wanted.as_ref().map_or(target.above, |(w, _)| w.len());
            next_check = m + predicted_step(need, have, m, last_test, b).min(check_step(m));
            last_test = Some((m, have));
            continue;
        }
        if restarts >= params.max_restarts {
            return Err(EigenError::NotConverged {
                converged,
                wanted: wanted.map_or(m, |(w, _)| w.len()),
                restarts,
            });
        }
        restarts += 1;
        // Thick restart: keep the p = (wanted + m_max)/2 leading Ritz vectors (at most
        // m_max − b, so that at least one block is expanded before the next check).
        let want = wanted
            .map_or(target.above.max(converged), |(_, p)| p)
            .min(mmax - b);
        let p = ((want + mmax) / 2).clamp(want, mmax - b);
        let mut kept = Mat::<f64>::zeros(n, p);
        product_by_rows(
            kept.as_mut(),
            Accum::Replace,
            q.as_ref().subcols(0, m),
            y.as_ref().subcols(0, p),
            1.0,
            par,
        );
        let pending = q.as_ref().subcols(m, b).to_owned();
        q.as_mut().subcols_mut(0, p).copy_from(&kept);
        q.as_mut().subcols_mut(p, b).copy_from(&pending);
        drop(kept);
        h.fill(0.0);
        for j in 0..p {
            h[(j, j)] = theta[j];
        }
        for j in 0..p {
            for i in 0..b {
                h[(p + i, j)] = coupling[(i, j)];
                h[(j, p + i)] = coupling[(i, j)];
            }
        }
        m = p;
        fresh = true;
        next_check = mmax;
    }
}

/// Projections smaller than this are diagonalised on one thread: faer's parallel
/// `self_adjoint_eigen` was measured slower than the sequential one on two threads at the sizes
/// of a 300-pair solve (SCAPE mesh018, checks at 688 and 752 columns: 0.23–0.42 s for the two
/// in parallel against 0.18–0.19 s sequential).
const DENSE_PARALLEL_MIN: usize = 1536;

/// Parallelism for a dense eigensolve of order `m`, see [`DENSE_PARALLEL_MIN`].
fn dense_par(m: usize, par: Par) -> Par {
    if m < DENSE_PARALLEL_MIN {
        Par::Seq
    } else {
        par
    }
}

/// Wanted pairs converged per basis column assumed before two tests have measured it (measured
/// 0.45–0.5 near the 300th pair of a SCAPE pose with the squared operator, 0.4 without).
const CONVERGENCE_RATE: f64 = 0.4;

/// Columns to add before the next convergence test: enough for the `need − have` pairs still
/// unconverged at the rate measured between the last two tests (`last` = the previous test's
/// columns and converged count; [`CONVERGENCE_RATE`] before that, clamped to 0.1–1 pair per
/// column), plus one block, rounded up to whole blocks.
fn predicted_step(
    need: usize,
    have: usize,
    m: usize,
    last: Option<(usize, usize)>,
    b: usize,
) -> usize {
    let rate = match last {
        Some((m0, h0)) if m > m0 && have > h0 => (have - h0) as f64 / (m - m0) as f64,
        _ => CONVERGENCE_RATE,
    }
    .clamp(0.1, 1.0);
    let cols = (need.saturating_sub(have) as f64 / rate).ceil() as usize + b;
    cols.div_ceil(b) * b
}

/// Buffers reused by every [`expand`] of a run (no per-block allocation).
struct Workspace {
    w: Mat<f64>,
    c: Mat<f64>,
    c2: Mat<f64>,
    c3: Mat<f64>,
    /// `b × (mmax + b)`: the transposed coefficients of [`project`].
    ct: Mat<f64>,
    r: Mat<f64>,
}

impl Workspace {
    fn new(n: usize, mmax: usize, b: usize) -> Self {
        Self {
            w: Mat::zeros(n, b),
            c: Mat::zeros(mmax + b, b),
            c2: Mat::zeros(mmax + b, b),
            c3: Mat::zeros(mmax + b, b),
            ct: Mat::zeros(b, mmax + b),
            r: Mat::zeros(b, b),
        }
    }
}

/// Euclidean norm of column `j` as a plain sum of squares (the vectors here are of order one, so
/// faer's overflow-safe scaled norm is not needed and is several times slower).
fn col_norm(a: MatRef<'_, f64>, j: usize) -> f64 {
    let c = a.col(j);
    let mut s = 0.0;
    for i in 0..c.nrows() {
        let x = c[i];
        s += x * x;
    }
    s.sqrt()
}

/// Rows per chunk of [`product_by_rows`] on one thread.
const SUBTRACT_ROWS: usize = 64;

/// `c ← basisᵀ w` (`c` is `basis.ncols() × w.ncols()`), computed as `(wᵀ basis)ᵀ` into the
/// scratch `ct` (`w.ncols() × ≥ basis.ncols()`): with a column-major basis faer then streams the
/// basis columns without packing them, about twice as fast as `basisᵀ w` for the tall, narrow
/// shapes of the re-orthogonalisation (measured on one thread, 12,500 × 976 basis, block 16).
fn project(
    mut c: MatMut<'_, f64>,
    basis: MatRef<'_, f64>,
    w: MatRef<'_, f64>,
    ct: MatMut<'_, f64>,
    par: Par,
) {
    let mut ct = ct.subcols_mut(0, basis.ncols());
    let threads = par.degree();
    if threads > 1 {
        // Each thread takes a contiguous range of rows and its partial product; the partials
        // are summed (faer's own parallel split of this shape scales poorly).
        let rows = basis.nrows().div_ceil(threads);
        let partials: Vec<Mat<f64>> = crate::par::map_range(threads, |t| {
            let r0 = (t * rows).min(basis.nrows());
            let r = rows.min(basis.nrows() - r0);
            let mut part = Mat::<f64>::zeros(w.ncols(), basis.ncols());
            matmul(
                part.as_mut(),
                Accum::Replace,
                w.subrows(r0, r).transpose(),
                basis.subrows(r0, r),
                1.0,
                Par::Seq,
            );
            part
        });
        ct.copy_from(&partials[0]);
        for part in &partials[1..] {
            ct += part;
        }
    } else {
        matmul(ct.rb_mut(), Accum::Replace, w.transpose(), basis, 1.0, par);
    }
    c.copy_from(ct.rb().transpose());
}

/// `w ← w − basis · c`, see [`product_by_rows`].
fn subtract(w: MatMut<'_, f64>, basis: MatRef<'_, f64>, c: MatRef<'_, f64>, par: Par) {
    product_by_rows(w, Accum::Add, basis, c, -1.0, par);
}

/// `dst ← (dst +) alpha · a · b` for a tall `a`. On one thread the product runs in chunks of
/// [`SUBTRACT_ROWS`] rows of `a` and `dst` (the chunk of `dst` stays in cache while the rows
/// of `a` stream past): for the re-orthogonalisation shapes (`a` 12,500 × 976, 16 columns) about
/// 1.5× faster than one call (64 rows measured best of 32–256). On several threads it is one
/// parallel call.
fn product_by_rows(
    mut dst: MatMut<'_, f64>,
    accum: Accum,
    a: MatRef<'_, f64>,
    b: MatRef<'_, f64>,
    alpha: f64,
    par: Par,
) {
    let threads = par.degree();
    if threads > 1 {
        // Contiguous row ranges, one per thread, each in sequential chunks.
        let rows = dst.nrows().div_ceil(threads).max(1);
        crate::par::for_each_row_chunk(dst, rows, |t, chunk| {
            let r0 = t * rows;
            let r = chunk.nrows();
            product_by_rows(chunk, accum, a.subrows(r0, r), b, alpha, Par::Seq);
        });
        return;
    }
    let n = dst.nrows();
    let mut r0 = 0;
    while r0 < n {
        let rows = SUBTRACT_ROWS.min(n - r0);
        matmul(
            dst.rb_mut().subrows_mut(r0, rows),
            accum,
            a.subrows(r0, rows),
            b,
            alpha,
            par,
        );
        r0 += rows;
    }
}

fn q_empty(n: usize) -> MatRef<'static, f64> {
    MatRef::from_column_major_slice(&[], n, 0)
}

/// Computes the image of the pending block `Q[:, m..m+b]`, orthogonalises it against
/// `Q[:, ..m+b]`, stores the coefficients in `H` and the new block in `Q[:, m+b..m+2b]`.
#[allow(clippy::too_many_arguments)]
fn expand(
    op: &mut ShiftInvert<'_>,
    mut q: MatMut<'_, f64>,
    mut h: MatMut<'_, f64>,
    m: usize,
    lo: usize,
    b: usize,
    work: &mut Workspace,
    rng: &mut SplitMix64,
    par: Par,
) {
    let Workspace {
        w,
        c,
        c2,
        c3,
        ct,
        r,
    } = work;
    w.as_mut().copy_from(q.rb().subcols(m, b));
    op.apply(w.as_mut());
    let norms: Vec<f64> = (0..b).map(|j| col_norm(w.as_ref(), j)).collect();
    let basis = q.rb().subcols(0, m + b);
    let mut c = c.as_mut().subrows_mut(0, m + b);
    let mut c2 = c2.as_mut().subrows_mut(0, m + b);
    c.fill(0.0);
    // Pass 1, local: in exact arithmetic `T Q_j` only has components along `Q[:, lo..m+b]` (the
    // previous and the current block, or everything kept right after a restart), so this pass
    // removes all of its large components with a product of size `n × 2b`.
    let local = basis.subcols(lo, m + b - lo);
    project(
        c.rb_mut().subrows_mut(lo, m + b - lo),
        local,
        w.as_ref(),
        ct.as_mut(),
        par,
    );
    subtract(w.as_mut(), local, c.rb().subrows(lo, m + b - lo), par);
    // Pass 2, full: against the whole basis. What is left is small along every basis vector, so
    // one classical pass restores orthogonality to rounding level (full re-orthogonalisation).
    project(c2.rb_mut(), basis, w.as_ref(), ct.as_mut(), par);
    subtract(w.as_mut(), basis, c2.rb(), par);
    // Pass 3, DGKS: only if the full pass still removed a sizeable part of some column.
    let after: Vec<f64> = (0..b).map(|j| col_norm(w.as_ref(), j)).collect();
    let removed = (0..b)
        .map(|j| col_norm(c2.rb(), j) / after[j].max(f64::MIN_POSITIVE))
        .fold(0.0f64, f64::max);
    if removed > REORTH_DROP {
        let mut c3 = c3.as_mut().subrows_mut(0, m + b);
        project(c3.rb_mut(), basis, w.as_ref(), ct.as_mut(), par);
        subtract(w.as_mut(), basis, c3.rb(), par);
        for j in 0..b {
            for i in 0..m + b {
                c2[(i, j)] += c3[(i, j)];
            }
        }
    }
    for j in 0..b {
        for i in 0..m + b {
            h[(i, m + j)] = c[(i, j)] + c2[(i, j)];
        }
    }
    // One thread: the n × b Gram products and b × b factorisations are too small to split
    // (measured slower on two threads: 0.06–0.10 s per SCAPE solve against 0.04–0.05 s).
    if !cholesky_qr2(w.as_mut(), r.as_mut(), Par::Seq) {
        orthonormalize_block(basis, w.as_mut(), r.as_mut(), &norms, rng, par);
    }
    q.rb_mut().subcols_mut(m + b, b).copy_from(&*w);
    for j in 0..b {
        for i in 0..b {
            h[(m + b + i, m + j)] = r[(i, j)];
        }
    }
}

/// Smallest `R_jj / ‖w_j‖` accepted by [`cholesky_qr2`] (the sine of the angle between a column
/// and the span of the earlier ones). Above it the block's condition number is at most about
/// `√b / CHOLQR_MIN_SINE`, so two Cholesky-QR passes give an orthonormal block to rounding level.
const CHOLQR_MIN_SINE: f64 = 1e-4;

/// Orthonormalises the columns of `w` in place by two Cholesky-QR passes (`G = wᵀw = RᵀR`,
/// `w ← w R⁻¹`, twice), `w_in = w_out·r` with `r` upper triangular: three small products instead
/// of the column-by-column Gram–Schmidt of [`orthonormalize_block`]. Returns `false`, leaving
/// `w` unchanged, when the block is nearly rank deficient (some `R_jj / ‖w_j‖` of the first pass
/// below [`CHOLQR_MIN_SINE`], or a Cholesky failure); the caller then uses
/// [`orthonormalize_block`], which handles breakdown.
fn cholesky_qr2(mut w: MatMut<'_, f64>, mut r: MatMut<'_, f64>, par: Par) -> bool {
    let b = w.ncols();
    let mut g = Mat::<f64>::zeros(b, b);
    let mut total = Mat::<f64>::identity(b, b);
    for pass in 0..2 {
        matmul(
            g.as_mut(),
            Accum::Replace,
            w.rb().transpose(),
            w.rb(),
            1.0,
            par,
        );
        let gs = Mat::from_fn(b, b, |i, j| 0.5 * (g[(i, j)] + g[(j, i)]));
        let Some(lo) = cholesky_lower(gs.as_ref(), par) else {
            return false;
        };
        let lo = lo.as_ref();
        if pass == 0 {
            let ok = (0..b).all(|j| {
                let d = lo[(j, j)];
                d.is_finite() && d > CHOLQR_MIN_SINE * gs[(j, j)].sqrt()
            });
            if !ok {
                return false;
            }
        }
        // w ← w L⁻ᵀ, i.e. wᵀ ← L⁻¹ wᵀ.
        faer::linalg::triangular_solve::solve_lower_triangular_in_place(
            lo,
            w.rb_mut().transpose_mut(),
            par,
        );
        // total ← Lᵀ · total (upper triangular).
        let mut next = Mat::<f64>::zeros(b, b);
        matmul(
            next.as_mut(),
            Accum::Replace,
            lo.transpose(),
            total.as_ref(),
            1.0,
            par,
        );
        total = next;
    }
    for j in 0..b {
        for i in 0..b {
            r[(i, j)] = if i <= j { total[(i, j)] } else { 0.0 };
        }
    }
    true
}

/// Orthonormalises the columns of `w` (already orthogonal to `basis`) in place, `w_in = w_out·r`
/// with `r` upper triangular. Columns that have (numerically) vanished — norm below `1e-10` of
/// `norms[j]` before the projection, an invariant subspace — are replaced by random vectors
/// orthogonal to `basis` and to the earlier columns, with a zero column in `r`.
fn orthonormalize_block(
    basis: MatRef<'_, f64>,
    mut w: MatMut<'_, f64>,
    mut r: MatMut<'_, f64>,
    norms: &[f64],
    rng: &mut SplitMix64,
    par: Par,
) {
    let b = w.ncols();
    r.fill(0.0);
    for j in 0..b {
        let before = norms
            .get(j)
            .copied()
            .unwrap_or(0.0)
            .max(col_norm(w.rb(), j));
        for _ in 0..2 {
            for i in 0..j {
                let dot = w.rb().col(i).transpose() * w.rb().col(j);
                r[(i, j)] += dot;
                let (wi, wj) = two_cols(w.rb_mut(), i, j);
                for (x, y) in wj.iter_mut().zip(wi.iter()) {
                    *x -= dot * y;
                }
            }
        }
        let nrm = col_norm(w.rb(), j);
        if nrm > 1e-10 * before && nrm > 0.0 {
            r[(j, j)] = nrm;
            for x in col_slice(w.rb_mut(), j) {
                *x /= nrm;
            }
            continue;
        }
        // Breakdown: replace by a fresh random direction orthogonal to everything so far.
        for x in col_slice(w.rb_mut(), j) {
            *x = signed(rng);
        }
        for _ in 0..2 {
            if basis.ncols() > 0 {
                let mut c = Mat::<f64>::zeros(basis.ncols(), 1);
                matmul(
                    c.as_mut(),
                    Accum::Replace,
                    basis.transpose(),
                    w.rb().subcols(j, 1),
                    1.0,
                    par,
                );
                matmul(
                    w.rb_mut().subcols_mut(j, 1),
                    Accum::Add,
                    basis,
                    c.as_ref(),
                    -1.0,
                    par,
                );
            }
            for i in 0..j {
                let dot = w.rb().col(i).transpose() * w.rb().col(j);
                let (wi, wj) = two_cols(w.rb_mut(), i, j);
                for (x, y) in wj.iter_mut().zip(wi.iter()) {
                    *x -= dot * y;
                }
            }
        }
        let nrm = col_norm(w.rb(), j);
        for x in col_slice(w.rb_mut(), j) {
            *x /= nrm;
        }
    }
}

/// Column `i` (read) and column `j` (write), `i < j`, as slices.
fn two_cols(w: MatMut<'_, f64>, i: usize, j: usize) -> (&[f64], &mut [f64]) {
    let (left, right) = w.split_at_col_mut(j);
    let wi = col_ref(left.into_const(), i);
    let wj = col_slice(right, 0);
    (wi, wj)
}

/// `aᵀb` for a product known to be symmetric (`S = ZᵀZ`, `G = ZᵀCZ` with `C` symmetric): only
/// the lower triangle is computed (half the flops of the full product), then mirrored.
pub(super) fn symmetric_product(a: MatRef<'_, f64>, b: MatRef<'_, f64>, par: Par) -> Mat<f64> {
    use faer::linalg::matmul::triangular::{self, BlockStructure};
    let k = a.ncols();
    let mut out = Mat::<f64>::zeros(k, k);
    triangular::matmul(
        out.as_mut(),
        BlockStructure::TriangularLower,
        Accum::Replace,
        a.transpose(),
        BlockStructure::Rectangular,
        b,
        BlockStructure::Rectangular,
        1.0,
        par,
    );
    for j in 0..k {
        for i in 0..j {
            out[(i, j)] = out[(j, i)];
        }
    }
    out
}

/// Refinement and final Rayleigh–Ritz with `(L, M)`.
#[allow(clippy::too_many_arguments)]
fn refine(
    l: &CsMat<f64>,
    mass: &[f64],
    sqrt_mass: &[f64],
    op: &mut ShiftInvert<'_>,
    q: MatRef<'_, f64>,
    y: MatRef<'_, f64>,
    theta: &[f64],
    m: usize,
    wanted: usize,
    params: &EigenParams,
    par: Par,
    mut stats: SolveStats,
) -> Result<RunOutput, EigenError> {
    let n = mass.len();
    // Guard vectors beyond the wanted ones: the refinement step damps the error of pair i by
    // |θ_kk/θ_i|.
    let kk = (wanted + params.block_size.max(16)).min(m);
    // X = Q Y[:, ..kk], then Z = T X / θ (one inverse-iteration step, columns stay ≈ unit).
    let mut z = Mat::<f64>::zeros(n, kk);
    product_by_rows(
        z.as_mut(),
        Accum::Replace,
        q.subcols(0, m),
        y.subcols(0, kk),
        1.0,
        par,
    );
    op.apply_once(z.as_mut());
    for (j, t) in theta.iter().enumerate().take(kk) {
        let s = 1.0 / t;
        for x in col_slice(z.as_mut(), j) {
            *x *= s;
        }
    }
    // Gram matrix S = ZᵀZ and projected stiffness G = Zᵀ C Z, C = D⁻¹ L D⁻¹.
    let s = symmetric_product(z.as_ref(), z.as_ref(), par);
    let inv_sqrt: Vec<f64> = sqrt_mass.iter().map(|d| 1.0 / d).collect();
    let cz = spmm_scaled(l, &inv_sqrt, z.as_ref(), params.threads > 1);
    let g = symmetric_product(z.as_ref(), cz.as_ref(), par);
    drop(cz);
    // S = LLᵀ; G' = L⁻¹ G L⁻ᵀ; G' = V Λ Vᵀ; Φ-coefficients W = L⁻ᵀ V.
    let lo = cholesky_lower(s.as_ref(), par).ok_or(EigenError::DenseEigen)?;
    let mut gp = g;
    faer::linalg::triangular_solve::solve_lower_triangular_in_place(lo.as_ref(), gp.as_mut(), par);
    let mut gpt = gp.transpose().to_owned();
    faer::linalg::triangular_solve::solve_lower_triangular_in_place(lo.as_ref(), gpt.as_mut(), par);
    let gsym = Mat::from_fn(kk, kk, |i, j| 0.5 * (gpt[(i, j)] + gpt[(j, i)]));
    let (values, mut wcoef) = sym_eigen(gsym.as_ref(), par).ok_or(EigenError::DenseEigen)?;
    faer::linalg::triangular_solve::solve_upper_triangular_in_place(
        lo.transpose(),
        wcoef.as_mut(),
        par,
    );
    let mut phi = Mat::<f64>::zeros(n, kk);
    product_by_rows(
        phi.as_mut(),
        Accum::Replace,
        z.as_ref(),
        wcoef.as_ref(),
        1.0,
        par,
    );
    scale_rows(phi.as_mut(), &inv_sqrt);
    stats.operator_columns = op.columns;
    Ok(RunOutput {
        values,
        vectors: phi,
        stats,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn random_block(n: usize, b: usize, seed: u64) -> Mat<f64> {
        let mut rng = SplitMix64(seed);
        let mut w = Mat::<f64>::zeros(n, b);
        for j in 0..b {
            for x in col_slice(w.as_mut(), j) {
                *x = signed(&mut rng);
            }
        }
        w
    }

    /// `max |A − B|` over all entries.
    fn max_diff(a: MatRef<'_, f64>, b: MatRef<'_, f64>) -> f64 {
        let mut e = 0.0f64;
        for j in 0..a.ncols() {
            for i in 0..a.nrows() {
                e = e.max((a[(i, j)] - b[(i, j)]).abs());
            }
        }
        e
    }

    #[test]
    fn predicted_step_follows_the_measured_rate() {
        // No earlier test: the default rate 0.4 → 20 pairs need 50 columns, plus a block, in
        // blocks of 16.
        assert_eq!(predicted_step(300, 280, 672, None, 16), 80);
        // Measured 0.5 pairs per column between the tests: 20 pairs → 40 + 16 columns.
        assert_eq!(predicted_step(300, 280, 672, Some((608, 248)), 16), 64);
        // Rates are clamped to 0.1–1: a jump of 200 pairs in 64 columns counts as 1 per column.
        assert_eq!(predicted_step(300, 290, 672, Some((608, 90)), 16), 32);
        // Nothing left (or no progress measured): one block beyond the default-rate estimate.
        assert_eq!(predicted_step(300, 300, 672, Some((608, 300)), 16), 16);
    }

    #[test]
    fn cholesky_qr2_orthonormalises_and_factors() {
        let (n, b) = (500, 16);
        let w0 = random_block(n, b, 7);
        let mut w = w0.clone();
        let mut r = Mat::<f64>::zeros(b, b);
        assert!(cholesky_qr2(w.as_mut(), r.as_mut(), Par::Seq));
        let g = w.transpose() * &w;
        assert!(max_diff(g.as_ref(), Mat::<f64>::identity(b, b).as_ref()) < 1e-14);
        for j in 0..b {
            for i in j + 1..b {
                assert_eq!(r[(i, j)], 0.0);
            }
        }
        let back = &w * &r;
        assert!(max_diff(back.as_ref(), w0.as_ref()) < 1e-13);
    }

    #[test]
    fn cholesky_qr2_declines_a_nearly_dependent_block() {
        // Column 5 = column 2 + 1e-9 · noise: CholQR would lose orthogonality, so it must
        // decline (and leave w alone), and the Gram–Schmidt fallback must still give an
        // orthonormal block with w_in = w_out · r.
        let (n, b) = (400, 8);
        let mut w0 = random_block(n, b, 11);
        let noise = random_block(n, 1, 12);
        for i in 0..n {
            w0[(i, 5)] = w0[(i, 2)] + 1e-9 * noise[(i, 0)];
        }
        let mut w = w0.clone();
        let mut r = Mat::<f64>::zeros(b, b);
        assert!(!cholesky_qr2(w.as_mut(), r.as_mut(), Par::Seq));
        assert_eq!(max_diff(w.as_ref(), w0.as_ref()), 0.0);
        let norms: Vec<f64> = (0..b).map(|j| col_norm(w0.as_ref(), j)).collect();
        let mut rng = SplitMix64(1);
        orthonormalize_block(
            q_empty(n),
            w.as_mut(),
            r.as_mut(),
            &norms,
            &mut rng,
            Par::Seq,
        );
        let g = w.transpose() * &w;
        assert!(max_diff(g.as_ref(), Mat::<f64>::identity(b, b).as_ref()) < 1e-13);
        let back = &w * &r;
        assert!(max_diff(back.as_ref(), w0.as_ref()) < 1e-12);
    }

    #[test]
    fn chunked_products_match_one_call() {
        let (n, m, b) = (1000, 70, 5);
        let q = random_block(n, m, 3);
        let w0 = random_block(n, b, 4);
        let c = random_block(m, b, 5);
        let mut expect = w0.clone();
        matmul(
            expect.as_mut(),
            Accum::Add,
            q.as_ref(),
            c.as_ref(),
            -1.0,
            Par::Seq,
        );
        let mut w = w0.clone();
        subtract(w.as_mut(), q.as_ref(), c.as_ref(), Par::Seq);
        assert!(max_diff(w.as_ref(), expect.as_ref()) < 1e-12);
        let mut cp = Mat::<f64>::zeros(m, b);
        let mut ct = Mat::<f64>::zeros(b, m + 3);
        project(cp.as_mut(), q.as_ref(), w0.as_ref(), ct.as_mut(), Par::Seq);
        let direct = q.transpose() * &w0;
        assert!(max_diff(cp.as_ref(), direct.as_ref()) < 1e-12);
    }
}
