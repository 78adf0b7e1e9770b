//! The training loss (Eq. 9 and the working variant) and its gradient through the network,
//! batched over column chunks ([`Workspace`]).
//!
//! # Loss
//! For a batch of `B` pairs `(x_i, x_j, positive?)` with network outputs `h_i, h_j ∈ (−1, 1)^r`:
//! - positives: `α / B · Σ ½‖h_i − h_j‖²`;
//! - negatives, [`NegativeLoss::Paper`]: `−(1 − α) / B · Σ ½‖h_i − h_j‖²` (Eq. 9 as written —
//!   unbounded below except for the tanh bound, and known to collapse to a one-bit code);
//!   [`NegativeLoss::Hinge`]: `(1 − α) / B · Σ ½ max(0, μ − ‖h_i − h_j‖)²`;
//! - quantisation: `λ / N · Σ ½‖b − h‖²` over all `N = 2B` outputs, `b = sign(h) ∈ {−1, +1}`
//!   held constant (Eq. 9's third term; `b = +1` exactly when the stored bit is 1);
//! - weight decay: `γ / 2 · Σ_k ‖W^k‖²_F` (biases are not decayed);
//! - optional decorrelation: `β / (r(r−1)) · Σ_{a≠b} C_ab²`, `C` the batch covariance of the
//!   outputs, which discourages bits that copy each other.

use super::nn::{Grads, Mlp, Real};
use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;

/// How negative pairs enter the loss.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum NegativeLoss {
    /// Eq. 9 as written: `−½‖h_i − h_j‖²`.
    Paper,
    /// `½ max(0, margin − ‖h_i − h_j‖)²` (a contrastive hinge; `margin = √r` works).
    Hinge {
        /// The margin `μ` on the Euclidean output distance.
        margin: f64,
    },
}

/// Weights of the loss terms (module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LossParams {
    /// `α ∈ [0, 1]`: positives get `α`, negatives `1 − α` (paper: 0.25).
    pub alpha: f64,
    /// `λ ≥ 0`: the quantisation term (paper: 0.06).
    pub lambda: f64,
    /// `γ ≥ 0`: weight decay (paper: 0.001).
    pub gamma: f64,
    /// The negative-pair term.
    pub negative: NegativeLoss,
    /// `β ≥ 0`: the output decorrelation penalty (0 = off).
    pub decorrelation: f64,
}

/// The value of each loss term on one batch.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LossTerms {
    /// Positive-pair term.
    pub positive: f64,
    /// Negative-pair term.
    pub negative: f64,
    /// Quantisation term.
    pub quantization: f64,
    /// Weight decay.
    pub decay: f64,
    /// Decorrelation penalty.
    pub decorrelation: f64,
}

impl LossTerms {
    /// The total objective.
    pub fn total(&self) -> f64 {
        self.positive + self.negative + self.quantization + self.decay + self.decorrelation
    }
}

/// The objective's value and its gradient with respect to the network output `h` (`r × 2B`,
/// columns `0..B` the pairs' left sides, `B..2B` their right sides). Weight decay is not
/// included here (it depends on the weights only; see [`loss_and_grad`]).
pub fn output_loss<T: Real>(
    h: &DMatrix<T>,
    positive: &[bool],
    p: &LossParams,
) -> (LossTerms, DMatrix<T>) {
    let b = positive.len();
    let r = h.nrows();
    let n = h.ncols();
    debug_assert_eq!(n, 2 * b);
    let mut terms = LossTerms::default();
    let mut g = DMatrix::<T>::zeros(r, n);
    let bf = b.max(1) as f64;
    for (pair, &pos) in positive.iter().enumerate() {
        let (i, j) = (pair, pair + b);
        let (hi, hj) = (h.column(i), h.column(j));
        let d2: f64 = hi
            .iter()
            .zip(hj.iter())
            .map(|(a, b)| {
                let d = (*a - *b).f64();
                d * d
            })
            .sum();
        // coefficient c such that ∂/∂h_i = c · (h_i − h_j), ∂/∂h_j = −c · (h_i − h_j)
        let c = if pos {
            terms.positive += p.alpha / bf * 0.5 * d2;
            p.alpha / bf
        } else {
            match p.negative {
                NegativeLoss::Paper => {
                    terms.negative -= (1.0 - p.alpha) / bf * 0.5 * d2;
                    -(1.0 - p.alpha) / bf
                }
                NegativeLoss::Hinge { margin } => {
                    let d = d2.sqrt();
                    if d < margin {
                        terms.negative += (1.0 - p.alpha) / bf * 0.5 * (margin - d) * (margin - d);
                        // ∂/∂h_i ½(μ − d)² = −(μ − d) (h_i − h_j) / d
                        if d > 0.0 {
                            -(1.0 - p.alpha) / bf * (margin - d) / d
                        } else {
                            0.0
                        }
                    } else {
                        0.0
                    }
                }
            }
        };
        if c != 0.0 {
            let c = T::of(c);
            for k in 0..r {
                let v = c * (h[(k, i)] - h[(k, j)]);
                g[(k, i)] += v;
                g[(k, j)] -= v;
            }
        }
    }
    if p.lambda > 0.0 {
        let nf = n.max(1) as f64;
        let mut q = 0.0;
        for (gv, hv) in g.iter_mut().zip(h.iter()) {
            let hv = hv.f64();
            let bit = if hv > 0.0 { 1.0 } else { -1.0 };
            q += 0.5 * (bit - hv) * (bit - hv);
            *gv += T::of(p.lambda / nf * (hv - bit));
        }
        terms.quantization = p.lambda / nf * q;
    }
    if p.decorrelation > 0.0 && r > 1 && n > 1 {
        let nf = n as f64;
        let hd = DMatrix::<f64>::from_fn(r, n, |a, c| h[(a, c)].f64());
        let mean = DVector::<f64>::from_fn(r, |a, _| hd.row(a).sum() / nf);
        let mut hc = hd;
        for mut col in hc.column_iter_mut() {
            col -= &mean;
        }
        let mut cov = &hc * hc.transpose() / nf;
        cov.fill_diagonal(0.0);
        let kappa = p.decorrelation / (r * (r - 1)) as f64;
        terms.decorrelation = kappa * cov.iter().map(|v| v * v).sum::<f64>();
        // ∂/∂H κ Σ_{a≠b} C_ab² = 4κ/N · C_off · H_c (the centring passes through unchanged
        // because C_off · H_c has zero row means).
        let gd = cov * hc * (4.0 * kappa / nf);
        for (gv, dv) in g.iter_mut().zip(gd.iter()) {
            *gv += T::of(*dv);
        }
    }
    (terms, g)
}

/// Loss and parameter gradients of one batch of pairs. `left` and `right` are `inputs × B`;
/// `positive[p]` says whether pair `p` is a positive. Work is split into `chunks` column blocks
/// run in parallel with rayon; the result depends on `chunks` only through rounding, and not at
/// all on the number of threads or their scheduling.
pub fn loss_and_grad<T: Real>(
    mlp: &Mlp<T>,
    left: &DMatrix<T>,
    right: &DMatrix<T>,
    positive: &[bool],
    p: &LossParams,
    chunks: usize,
) -> (LossTerms, Grads<T>) {
    let b = positive.len();
    let d = left.nrows();
    let mut x = DMatrix::<T>::zeros(d, 2 * b);
    x.columns_mut(0, b).copy_from(left);
    x.columns_mut(b, b).copy_from(right);
    let mut ws = Workspace::new(mlp, chunks);
    let terms = ws.loss_and_grad(mlp, &x, positive, p);
    (terms, ws.grads)
}

/// Reusable buffers of [`Workspace::loss_and_grad`], so a training loop allocates nothing per
/// batch but the loss gradient.
#[derive(Clone, Debug)]
pub struct Workspace<T: Real> {
    chunks: Vec<ChunkWork<T>>,
    /// The gradients of the last batch (written by [`Workspace::loss_and_grad`]).
    pub grads: Grads<T>,
}

#[derive(Clone, Debug)]
struct ChunkWork<T: Real> {
    /// Layer outputs, `outputs_k × width` each.
    acts: Vec<Vec<T>>,
    delta: Vec<T>,
    next: Vec<T>,
    grads: Grads<T>,
}

impl<T: Real> Workspace<T> {
    /// Buffers for `mlp` with `chunks` column blocks per batch (a fixed count, not the thread
    /// count, so results are the same on every machine).
    pub fn new(mlp: &Mlp<T>, chunks: usize) -> Self {
        let chunk = ChunkWork {
            acts: vec![Vec::new(); mlp.layers.len()],
            delta: Vec::new(),
            next: Vec::new(),
            grads: Grads::zeros_like(mlp),
        };
        Workspace {
            chunks: vec![chunk; chunks.max(1)],
            grads: Grads::zeros_like(mlp),
        }
    }

    /// Loss and parameter gradients (into [`Workspace::grads`]) of one batch `x` (`inputs × 2B`:
    /// columns `0..B` the pairs' left sides, `B..2B` their right sides); `positive[p]` says
    /// whether pair `p` is a positive.
    ///
    /// # Panics
    /// When `x` does not have `2 · positive.len()` columns or `mlp.inputs()` rows.
    pub fn loss_and_grad(
        &mut self,
        mlp: &Mlp<T>,
        x: &DMatrix<T>,
        positive: &[bool],
        p: &LossParams,
    ) -> LossTerms {
        let n = 2 * positive.len();
        assert_eq!(x.ncols(), n, "batch columns");
        let d = mlp.inputs();
        assert_eq!(x.nrows(), d, "batch rows");
        let width = n.div_ceil(self.chunks.len()).max(1);
        let ranges: Vec<(usize, usize)> = (0..n)
            .step_by(width)
            .map(|s| (s, width.min(n - s)))
            .collect();
        let xs = x.as_slice();
        let used = &mut self.chunks[..ranges.len()];
        used.par_iter_mut()
            .zip(ranges.par_iter())
            .for_each(|(c, &(s, w))| {
                let mut prev: &[T] = &xs[s * d..(s + w) * d];
                for (layer, out) in mlp.layers.iter().zip(c.acts.iter_mut()) {
                    out.resize(layer.w.nrows() * w, T::zero());
                    layer.affine_into(prev, w, out);
                    out.iter_mut().for_each(|v| *v = layer.act.apply_train(*v));
                    prev = out;
                }
            });
        let r = mlp.outputs();
        let mut h = DMatrix::<T>::zeros(r, n);
        for (c, &(s, w)) in used.iter().zip(&ranges) {
            h.as_mut_slice()[s * r..(s + w) * r]
                .copy_from_slice(c.acts.last().expect("an MLP has layers"));
        }
        let (mut terms, g) = output_loss(&h, positive, p);
        let gs = g.as_slice();
        used.par_iter_mut()
            .zip(ranges.par_iter())
            .for_each(|(c, &(s, w))| {
                c.delta.clear();
                c.delta.extend_from_slice(&gs[s * r..(s + w) * r]);
                let mut acts: Vec<&[T]> = Vec::with_capacity(c.acts.len() + 1);
                acts.push(&xs[s * d..(s + w) * d]);
                acts.extend(c.acts.iter().map(|a| a.as_slice()));
                mlp.backward_into(&acts, w, &mut c.delta, &mut c.next, &mut c.grads);
            });
        // Summed in chunk order, so the result does not depend on thread scheduling.
        let grads = &mut self.grads;
        for k in 0..mlp.layers.len() {
            grads.w[k].copy_from(&used[0].grads.w[k]);
            grads.b[k].copy_from(&used[0].grads.b[k]);
            for c in &used[1..] {
                grads.w[k] += &c.grads.w[k];
                grads.b[k] += &c.grads.b[k];
            }
        }
        if p.gamma > 0.0 {
            let mut decay = 0.0;
            for (gw, layer) in grads.w.iter_mut().zip(&mlp.layers) {
                decay += layer.w.iter().map(|v| v.f64() * v.f64()).sum::<f64>();
                gw.zip_apply(&layer.w, |g, w| *g += w * T::of(p.gamma));
            }
            terms.decay = 0.5 * p.gamma * decay;
        }
        terms
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::learning::nn::Act;
    use lbssd_core::SplitMix64 as SplitMix;

    fn batch(seed: u64, d: usize, b: usize) -> (DMatrix<f64>, DMatrix<f64>, Vec<bool>) {
        let mut rng = SplitMix(seed);
        let l = DMatrix::from_fn(d, b, |_, _| rng.normal());
        let r = DMatrix::from_fn(d, b, |_, _| rng.normal());
        let pos = (0..b).map(|i| i % 3 == 0).collect();
        (l, r, pos)
    }

    fn total(
        mlp: &Mlp<f64>,
        l: &DMatrix<f64>,
        r: &DMatrix<f64>,
        pos: &[bool],
        p: &LossParams,
    ) -> f64 {
        loss_and_grad(mlp, l, r, pos, p, 1).0.total()
    }

    /// Central finite differences against backprop, every parameter of a small net, for each
    /// loss variant.
    #[test]
    fn gradients_match_finite_differences() {
        let variants = [
            LossParams {
                alpha: 0.25,
                lambda: 0.06,
                gamma: 0.001,
                negative: NegativeLoss::Paper,
                decorrelation: 0.0,
            },
            LossParams {
                alpha: 0.25,
                lambda: 0.06,
                gamma: 0.001,
                negative: NegativeLoss::Hinge { margin: 2.0 },
                decorrelation: 0.3,
            },
        ];
        for (vi, p) in variants.iter().enumerate() {
            let mut mlp = Mlp::<f64>::new(&[6, 5, 4, 3], Act::Tanh, 11 + vi as u64);
            for l in &mut mlp.layers {
                l.b.iter_mut()
                    .enumerate()
                    .for_each(|(i, b)| *b = 0.1 * i as f64 - 0.1);
            }
            let (l, r, pos) = batch(5, 6, 9);
            let (_, g) = loss_and_grad(&mlp, &l, &r, &pos, p, 3);
            let eps = 1e-6;
            let mut worst: f64 = 0.0;
            for k in 0..mlp.layers.len() {
                for idx in 0..mlp.layers[k].w.len() {
                    let mut plus = mlp.clone();
                    plus.layers[k].w[idx] += eps;
                    let mut minus = mlp.clone();
                    minus.layers[k].w[idx] -= eps;
                    let fd = (total(&plus, &l, &r, &pos, p) - total(&minus, &l, &r, &pos, p))
                        / (2.0 * eps);
                    let an = g.w[k][idx];
                    worst = worst.max((fd - an).abs() / (fd.abs() + an.abs()).max(1e-6));
                }
                for idx in 0..mlp.layers[k].b.len() {
                    let mut plus = mlp.clone();
                    plus.layers[k].b[idx] += eps;
                    let mut minus = mlp.clone();
                    minus.layers[k].b[idx] -= eps;
                    let fd = (total(&plus, &l, &r, &pos, p) - total(&minus, &l, &r, &pos, p))
                        / (2.0 * eps);
                    let an = g.b[k][idx];
                    worst = worst.max((fd - an).abs() / (fd.abs() + an.abs()).max(1e-6));
                }
            }
            assert!(
                worst < 1e-5,
                "variant {vi}: worst relative gradient error {worst:e}"
            );
        }
    }

    #[test]
    fn chunking_does_not_change_the_gradient() {
        let mlp = Mlp::<f64>::new(&[6, 5, 3], Act::Tanh, 3);
        let (l, r, pos) = batch(8, 6, 20);
        let p = LossParams {
            alpha: 0.25,
            lambda: 0.06,
            gamma: 0.001,
            negative: NegativeLoss::Hinge { margin: 1.7 },
            decorrelation: 0.1,
        };
        let (t1, g1) = loss_and_grad(&mlp, &l, &r, &pos, &p, 1);
        let (t4, g4) = loss_and_grad(&mlp, &l, &r, &pos, &p, 4);
        assert!((t1.total() - t4.total()).abs() < 1e-12);
        for (a, b) in g1.w.iter().zip(&g4.w) {
            assert!((a - b).amax() < 1e-12);
        }
    }
}
