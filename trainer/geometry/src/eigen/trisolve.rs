//! The eigensolver's triangular solves: `(L − σM)⁻¹` applied to a block of right-hand sides
//! with a supernodal factor from faer (`LLᵀ` of [`super::SpdFactor`] or `LDLᵀ` of
//! [`super::factor::LdltFactor`]), without faer's own solve.
//!
//! faer's supernodal solve runs, per supernode, a dense triangular solve and a GEMM on the
//! column-major block plus a scatter; on triangle-mesh Laplacians most supernodes hold a handful
//! of columns, so those calls' overhead dominates. Here the block is gathered once into a
//! row-major copy in the factor's (fill-reducing) order, `R` right-hand sides per row
//! contiguous (`R` = 16, 8, 4 or 1: a block is cut into such groups), so that every factor
//! entry updates a whole row with `R` fused multiply-adds (AVX2 + FMA when the CPU has them, via
//! `pulp`'s runtime dispatch; plain multiply and add otherwise), and both sweeps walk the
//! supernodes directly. The result is scattered back into the caller's block.
//!
//! The arithmetic is that of the textbook sweeps (forward with `L`, the diagonal, backward with
//! `Lᵀ`); only the order of the additions differs from faer's, so results agree with faer's
//! solve to rounding (tested), not bit for bit.

use faer::prelude::ReborrowMut;
use faer::sparse::linalg::cholesky::supernodal::SymbolicSupernodalCholesky;
use faer::MatMut;

/// Widths of the right-hand-side groups, widest first.
const GROUPS: [usize; 4] = [16, 8, 4, 1];

/// A supernodal factor of `A = P⁻¹ L D Lᵀ P⁻ᵀ` ready for block solves (borrowed from its
/// owner).
pub(super) struct SupernodalSolve<'a> {
    /// Supernode structure (column ranges, row patterns, value offsets).
    pub(super) symbolic: &'a SymbolicSupernodalCholesky<usize>,
    /// The factor's values, supernode by supernode, each block column-major.
    pub(super) values: &'a [f64],
    /// The fill-reducing permutation: row `i` of the factor's order is row `fwd[i]` of the
    /// caller's; `None` for the identity.
    pub(super) fwd: Option<&'a [usize]>,
    /// `true` for `LDLᵀ` (unit `L`, `D` on the diagonal of each supernode's block), `false` for
    /// `LLᵀ` (the diagonal of each block is `L`'s).
    pub(super) ldlt: bool,
}

impl SupernodalSolve<'_> {
    /// `x ← A⁻¹ x` for every column of `x` (`n × r`, any `r`, column-major, `n` the factor's
    /// order).
    pub(super) fn solve(&self, mut x: MatMut<'_, f64>) {
        debug_assert_eq!(x.nrows(), self.symbolic.nrows());
        let mut buf = Vec::new();
        let mut c0 = 0;
        while c0 < x.ncols() {
            let left = x.ncols() - c0;
            let width = GROUPS.into_iter().find(|&g| g <= left).unwrap_or(1);
            let group = x.rb_mut().subcols_mut(c0, width);
            match width {
                16 => self.group::<16>(group, &mut buf),
                8 => self.group::<8>(group, &mut buf),
                4 => self.group::<4>(group, &mut buf),
                _ => self.group::<1>(group, &mut buf),
            }
            c0 += width;
        }
    }

    /// One group of exactly `R` columns: gather, sweeps, scatter.
    fn group<const R: usize>(&self, mut x: MatMut<'_, f64>, buf: &mut Vec<f64>) {
        let n = x.nrows();
        buf.clear();
        buf.resize(n * R, 0.0);
        for c in 0..R {
            let col = crate::cols::col_slice(x.rb_mut(), c);
            match self.fwd {
                Some(fwd) => {
                    for (i, &f) in fwd.iter().enumerate() {
                        buf[i * R + c] = col[f];
                    }
                }
                None => {
                    for (i, &v) in col.iter().enumerate() {
                        buf[i * R + c] = v;
                    }
                }
            }
        }
        let sweeps = Sweeps::<R> {
            solve: self,
            y: buf.as_mut_slice(),
        };
        sweeps.dispatch();
        for c in 0..R {
            let col = crate::cols::col_slice(x.rb_mut(), c);
            match self.fwd {
                Some(fwd) => {
                    for (i, &f) in fwd.iter().enumerate() {
                        col[f] = buf[i * R + c];
                    }
                }
                None => {
                    for (i, v) in col.iter_mut().enumerate() {
                        *v = buf[i * R + c];
                    }
                }
            }
        }
    }
}

/// Both sweeps over a row-major block `y` (`n × R`) in the factor's order.
struct Sweeps<'s, 'a, const R: usize> {
    solve: &'s SupernodalSolve<'a>,
    y: &'s mut [f64],
}

impl<const R: usize> Sweeps<'_, '_, R> {
    /// Runs [`Self::run`] with fused multiply-adds under AVX2 + FMA when the CPU has them.
    fn dispatch(self) {
        #[cfg(target_arch = "x86_64")]
        if let Some(v3) = pulp::x86::V3::try_new() {
            return pulp::Simd::vectorize(v3, self);
        }
        self.run::<false>();
    }

    /// Forward sweep with `L`, the diagonal (`LDLᵀ`), backward sweep with `Lᵀ`. `FMA` chooses
    /// `a·b + c` rounded once (only where the hardware has it) or twice.
    #[inline(always)]
    fn run<const FMA: bool>(self) {
        let sym = self.solve.symbolic;
        let values = self.solve.values;
        let ldlt = self.solve.ldlt;
        let y = self.y;
        let ns = sym.n_supernodes();
        let begin = sym.supernode_begin();
        let end = sym.supernode_end();
        let val_ptr = sym.col_ptr_for_val();
        for s in 0..ns {
            let (c0, w) = (begin[s], end[s] - begin[s]);
            let pattern = sym.supernode(s).pattern();
            let ld = w + pattern.len();
            let block = &values[val_ptr[s]..val_ptr[s] + ld * w];
            // Diagonal block: column by column (the columns are final once reached).
            for jj in 0..w {
                let col = &block[jj * ld..(jj + 1) * ld];
                let mut xj = load::<R>(y, c0 + jj);
                if !ldlt {
                    let inv = 1.0 / col[jj];
                    xj.iter_mut().for_each(|v| *v *= inv);
                    store::<R>(y, c0 + jj, &xj);
                }
                for (ii, &l) in col.iter().enumerate().take(w).skip(jj + 1) {
                    let mut xi = load::<R>(y, c0 + ii);
                    sub_scaled::<R, FMA>(&mut xi, l, &xj);
                    store::<R>(y, c0 + ii, &xi);
                }
            }
            // Rows below the block: each row once, against the block's (final) rows.
            for (t, &i) in pattern.iter().enumerate() {
                let mut xi = load::<R>(y, i);
                for jj in 0..w {
                    let xj = load::<R>(y, c0 + jj);
                    sub_scaled::<R, FMA>(&mut xi, block[jj * ld + w + t], &xj);
                }
                store::<R>(y, i, &xi);
            }
            if ldlt {
                for jj in 0..w {
                    let inv = 1.0 / block[jj * ld + jj];
                    let mut xj = load::<R>(y, c0 + jj);
                    xj.iter_mut().for_each(|v| *v *= inv);
                    store::<R>(y, c0 + jj, &xj);
                }
            }
        }
        for s in (0..ns).rev() {
            let (c0, w) = (begin[s], end[s] - begin[s]);
            let pattern = sym.supernode(s).pattern();
            let ld = w + pattern.len();
            let block = &values[val_ptr[s]..val_ptr[s] + ld * w];
            for jj in (0..w).rev() {
                let col = &block[jj * ld..(jj + 1) * ld];
                let mut xj = load::<R>(y, c0 + jj);
                for (&l, &i) in col[w..].iter().zip(pattern) {
                    let xi = load::<R>(y, i);
                    sub_scaled::<R, FMA>(&mut xj, l, &xi);
                }
                for (ii, &l) in col.iter().enumerate().take(w).skip(jj + 1) {
                    let xi = load::<R>(y, c0 + ii);
                    sub_scaled::<R, FMA>(&mut xj, l, &xi);
                }
                if !ldlt {
                    let inv = 1.0 / col[jj];
                    xj.iter_mut().for_each(|v| *v *= inv);
                }
                store::<R>(y, c0 + jj, &xj);
            }
        }
    }
}

impl<const R: usize> pulp::WithSimd for Sweeps<'_, '_, R> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) {
        self.run::<true>();
    }
}

/// Row `i` of the row-major block.
#[inline(always)]
fn load<const R: usize>(y: &[f64], i: usize) -> [f64; R] {
    let mut out = [0.0; R];
    out.copy_from_slice(&y[i * R..(i + 1) * R]);
    out
}

/// Writes row `i` of the row-major block.
#[inline(always)]
fn store<const R: usize>(y: &mut [f64], i: usize, row: &[f64; R]) {
    y[i * R..(i + 1) * R].copy_from_slice(row);
}

/// `acc ← acc − l·x`, fused when `FMA`.
#[inline(always)]
fn sub_scaled<const R: usize, const FMA: bool>(acc: &mut [f64; R], l: f64, x: &[f64; R]) {
    for (a, &v) in acc.iter_mut().zip(x) {
        *a = if FMA { (-l).mul_add(v, *a) } else { *a - l * v };
    }
}

#[cfg(test)]
mod tests {
    use super::super::factor::ShiftedPencil;
    use super::super::SpdFactor;
    use faer::{Mat, Par};
    use sprs::CsMat;

    /// 5-point Laplacian of a `g × g` grid (Neumann), positive semi-definite.
    fn grid(g: usize) -> CsMat<f64> {
        let n = g * g;
        let mut t = sprs::TriMat::new((n, n));
        let id = |x: usize, y: usize| y * g + x;
        for y in 0..g {
            for x in 0..g {
                for (dx, dy) in [(1, 0), (0, 1)] {
                    let (x2, y2) = (x + dx, y + dy);
                    if x2 < g && y2 < g {
                        let (a, b) = (id(x, y), id(x2, y2));
                        t.add_triplet(a, b, -1.0);
                        t.add_triplet(b, a, -1.0);
                        t.add_triplet(a, a, 1.0);
                        t.add_triplet(b, b, 1.0);
                    }
                }
            }
        }
        t.to_csc()
    }

    fn rhs(n: usize, r: usize) -> Mat<f64> {
        Mat::from_fn(n, r, |i, j| (((i * 31 + j * 17) % 23) as f64 - 11.0) / 7.0)
    }

    /// `max |a − b| / max |b|`.
    fn rel_diff(a: &Mat<f64>, b: &Mat<f64>) -> f64 {
        let (mut d, mut s) = (0.0f64, 0.0f64);
        for j in 0..a.ncols() {
            for i in 0..a.nrows() {
                d = d.max((a[(i, j)] - b[(i, j)]).abs());
                s = s.max(b[(i, j)].abs());
            }
        }
        d / s
    }

    /// `max |(L − σM) x − b|` for unit masses, relative to `max |b|`.
    fn residual(l: &CsMat<f64>, sigma: f64, x: &Mat<f64>, b: &Mat<f64>) -> f64 {
        let mut worst = 0.0f64;
        let mut scale = 0.0f64;
        for j in 0..x.ncols() {
            let mut ax: Vec<f64> = (0..x.nrows()).map(|i| -sigma * x[(i, j)]).collect();
            for (&v, (r, c)) in l.iter() {
                ax[r] += v * x[(c, j)];
            }
            for (i, a) in ax.iter().enumerate() {
                worst = worst.max((a - b[(i, j)]).abs());
                scale = scale.max(b[(i, j)].abs());
            }
        }
        worst / scale
    }

    #[test]
    fn cholesky_block_solves_match_faer_and_invert() {
        let l = grid(30);
        let n = l.rows();
        let sigma = -0.05;
        let f = SpdFactor::new(&l, 1.0, &vec![-sigma; n]).unwrap();
        let s = f.supernodal();
        // The grid must exercise wide supernodes and off-block rows, or the test says little.
        let sym = s.symbolic;
        assert!(
            (0..sym.n_supernodes()).any(|k| sym.supernode_end()[k] - sym.supernode_begin()[k] >= 4)
        );
        assert!((0..sym.n_supernodes()).any(|k| !sym.supernode(k).pattern().is_empty()));
        // Every group width and mixtures of them.
        for r in [1, 2, 3, 4, 5, 8, 13, 16, 21, 37] {
            let b = rhs(n, r);
            let mut ours = b.clone();
            s.solve(ours.as_mut());
            let mut theirs = b.clone();
            f.solve_unchecked(theirs.as_mut(), Par::Seq);
            assert!(rel_diff(&ours, &theirs) < 1e-12, "r = {r}");
            assert!(residual(&l, sigma, &ours, &b) < 1e-11, "r = {r}");
        }
    }

    #[test]
    fn ldlt_block_solves_of_an_indefinite_shift_invert() {
        let l = grid(24);
        let n = l.rows();
        let pencil = ShiftedPencil::new(&l, &vec![1.0; n]).unwrap();
        // σ inside the spectrum (0 … 8): L − σI is indefinite.
        let sigma = 0.731;
        let f = pencil.factor(sigma).unwrap().expect("no zero pivot");
        assert!(f.negative_pivots() > 0);
        let s = f.supernodal();
        for r in [1, 7, 16, 19] {
            let b = rhs(n, r);
            let mut ours = b.clone();
            s.solve(ours.as_mut());
            let mut theirs = b.clone();
            f.solve_unchecked(theirs.as_mut(), Par::Seq);
            assert!(rel_diff(&ours, &theirs) < 1e-10, "r = {r}");
            assert!(residual(&l, sigma, &ours, &b) < 1e-10, "r = {r}");
        }
    }
}
