//! The metric network (Eqs. 6–7), its loss (Eq. 9 and the working variant), backpropagation
//! (Eqs. 12–19) with batched dense products, and the Adam optimiser.
//!
//! # Layout
//! Activations are column-major batches: a matrix `d × n` holds `n` vectors of dimension `d`, one
//! per column, so every layer is one matrix product `S = W H + b 1ᵀ` (nalgebra dispatches it to
//! `matrixmultiply`'s SIMD GEMM). Weights are `outputs × inputs`, the same row-major order
//! `lbssd-core` stores.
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

use nalgebra::{DMatrix, DVector, RealField};
use rayon::prelude::*;

/// A scalar the network can train in: `f32` (training) or `f64` (gradient checks).
pub trait Real: RealField + Copy + Send + Sync + 'static {
    /// Converts from `f64` (rounding for `f32`).
    fn of(v: f64) -> Self;
    /// Converts to `f64`.
    fn f64(self) -> f64;
}

impl Real for f32 {
    fn of(v: f64) -> Self {
        v as f32
    }
    fn f64(self) -> f64 {
        f64::from(self)
    }
}

impl Real for f64 {
    fn of(v: f64) -> Self {
        v
    }
    fn f64(self) -> f64 {
        self
    }
}

/// A layer's nonlinearity. Maps one-to-one onto [`lbssd_core::Activation`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Act {
    /// `φ(s) = s`.
    Identity,
    /// `φ(s) = tanh s`; the output layer uses it so outputs are bounded (see the module docs).
    Tanh,
    /// `φ(s) = max(0, s)`.
    Relu,
}

impl Act {
    fn apply<T: Real>(self, s: T) -> T {
        match self {
            Act::Identity => s,
            Act::Tanh => s.tanh(),
            Act::Relu => s.max(T::zero()),
        }
    }
    /// `φ'(s)` written in terms of the output `h = φ(s)` (all three allow it).
    fn derivative_from_output<T: Real>(self, h: T) -> T {
        match self {
            Act::Identity => T::one(),
            Act::Tanh => T::one() - h * h,
            Act::Relu => {
                if h > T::zero() {
                    T::one()
                } else {
                    T::zero()
                }
            }
        }
    }
    /// The core's equivalent.
    pub fn to_core(self) -> lbssd_core::Activation {
        match self {
            Act::Identity => lbssd_core::Activation::Identity,
            Act::Tanh => lbssd_core::Activation::Tanh,
            Act::Relu => lbssd_core::Activation::Relu,
        }
    }
}

/// One fully connected layer `h' = φ(W h + b)`.
#[derive(Clone, Debug, PartialEq)]
pub struct Dense<T: Real> {
    /// Weights, `outputs × inputs`.
    pub w: DMatrix<T>,
    /// Biases, `outputs`.
    pub b: DVector<T>,
    /// Nonlinearity.
    pub act: Act,
}

/// A multilayer perceptron, input layer first.
#[derive(Clone, Debug, PartialEq)]
pub struct Mlp<T: Real> {
    /// The layers; layer `k + 1`'s inputs equal layer `k`'s outputs.
    pub layers: Vec<Dense<T>>,
}

/// Gradients (or Adam moments) with the shapes of an [`Mlp`]'s parameters.
#[derive(Clone, Debug, PartialEq)]
pub struct Grads<T: Real> {
    /// One per layer, `outputs × inputs`.
    pub w: Vec<DMatrix<T>>,
    /// One per layer, `outputs`.
    pub b: Vec<DVector<T>>,
}

impl<T: Real> Grads<T> {
    /// All-zero gradients shaped like `mlp`.
    pub fn zeros_like(mlp: &Mlp<T>) -> Self {
        Grads {
            w: mlp
                .layers
                .iter()
                .map(|l| DMatrix::zeros(l.w.nrows(), l.w.ncols()))
                .collect(),
            b: mlp
                .layers
                .iter()
                .map(|l| DVector::zeros(l.b.len()))
                .collect(),
        }
    }
    fn add_assign(&mut self, other: &Grads<T>) {
        for (a, b) in self.w.iter_mut().zip(&other.w) {
            *a += b;
        }
        for (a, b) in self.b.iter_mut().zip(&other.b) {
            *a += b;
        }
    }
}

/// The seeded generator behind every random choice in training (initialisation, shuffling):
/// the core's splitmix64, so the trainer, the firmware test data and the WASM fixtures share one.
pub use lbssd_core::SplitMix64 as SplitMix;

impl<T: Real> Mlp<T> {
    /// A network with the given widths (`sizes[0]` inputs … `sizes.last()` outputs), `act` on
    /// every layer, Glorot-uniform weights (`±√(6 / (in + out))`) and zero biases, from `seed`.
    ///
    /// # Panics
    /// When fewer than two sizes are given (a programming error, not an input error).
    pub fn new(sizes: &[usize], act: Act, seed: u64) -> Self {
        assert!(
            sizes.len() >= 2,
            "an MLP needs at least an input and an output size"
        );
        let mut rng = SplitMix(seed);
        let layers = sizes
            .windows(2)
            .map(|p| {
                let (i, o) = (p[0], p[1]);
                let limit = (6.0 / (i + o) as f64).sqrt();
                Dense {
                    w: DMatrix::from_fn(o, i, |_, _| T::of((2.0 * rng.uniform() - 1.0) * limit)),
                    b: DVector::zeros(o),
                    act,
                }
            })
            .collect();
        Mlp { layers }
    }

    /// Input width.
    pub fn inputs(&self) -> usize {
        self.layers.first().map_or(0, |l| l.w.ncols())
    }

    /// Output width `r`.
    pub fn outputs(&self) -> usize {
        self.layers.last().map_or(0, |l| l.w.nrows())
    }

    /// Forward pass of a batch `x` (`inputs × n`); returns every layer's output, input first
    /// (`acts[0] = x`, `acts.last()` = the network output `h^K`, `r × n`).
    pub fn forward(&self, x: DMatrix<T>) -> Vec<DMatrix<T>> {
        let mut acts = Vec::with_capacity(self.layers.len() + 1);
        acts.push(x);
        for layer in &self.layers {
            let prev = acts.last().expect("acts starts non-empty");
            let mut s = &layer.w * prev;
            for mut col in s.column_iter_mut() {
                col += &layer.b;
            }
            s.apply(|v| *v = layer.act.apply(*v));
            acts.push(s);
        }
        acts
    }

    /// The network output `h^K` (`r × n`) of a batch (`inputs × n`).
    pub fn output(&self, x: DMatrix<T>) -> DMatrix<T> {
        self.forward(x)
            .pop()
            .expect("forward returns at least the input")
    }

    /// The last layer's pre-activations `s^K` (`r × n`); bits are `s^K > 0`.
    pub fn pre_activation(&self, x: DMatrix<T>) -> DMatrix<T> {
        let (last, hidden) = self.layers.split_last().expect("an MLP has layers");
        let mut h = x;
        for layer in hidden {
            let mut s = &layer.w * &h;
            for mut col in s.column_iter_mut() {
                col += &layer.b;
            }
            s.apply(|v| *v = layer.act.apply(*v));
            h = s;
        }
        let mut s = &last.w * &h;
        for mut col in s.column_iter_mut() {
            col += &last.b;
        }
        s
    }

    /// Backpropagation (Eqs. 16–19): given the forward activations and `∂J/∂h^K` (`r × n`),
    /// returns `∂J/∂W^k` and `∂J/∂b^k` for every layer (summed over the batch).
    pub fn backward(&self, acts: &[DMatrix<T>], grad_out: DMatrix<T>) -> Grads<T> {
        let n_layers = self.layers.len();
        let mut gw = Vec::with_capacity(n_layers);
        let mut gb = Vec::with_capacity(n_layers);
        let mut delta = grad_out;
        for k in (0..n_layers).rev() {
            let layer = &self.layers[k];
            let out = &acts[k + 1];
            // δ = ∂J/∂h ⊙ φ'(s), with φ' expressed through h = φ(s).
            delta.zip_apply(out, |d, h| *d *= layer.act.derivative_from_output(h));
            gw.push(&delta * acts[k].transpose());
            gb.push(row_sums(&delta));
            if k > 0 {
                delta = layer.w.transpose() * &delta;
            }
        }
        gw.reverse();
        gb.reverse();
        Grads { w: gw, b: gb }
    }
}

fn row_sums<T: Real>(m: &DMatrix<T>) -> DVector<T> {
    let mut s = DVector::zeros(m.nrows());
    for col in m.column_iter() {
        s += col;
    }
    s
}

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
        let diff: Vec<f64> = (0..r).map(|k| (h[(k, i)] - h[(k, j)]).f64()).collect();
        let d2: f64 = diff.iter().map(|v| v * v).sum();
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
        for (k, dk) in diff.iter().enumerate() {
            let v = T::of(c * dk);
            g[(k, i)] += v;
            g[(k, j)] -= v;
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
    let n = 2 * b;
    let chunks = chunks.clamp(1, n.max(1));
    let width = n.div_ceil(chunks);
    let ranges: Vec<(usize, usize)> = (0..n)
        .step_by(width.max(1))
        .map(|s| (s, width.min(n - s)))
        .collect();
    let forwards: Vec<Vec<DMatrix<T>>> = ranges
        .par_iter()
        .map(|&(s, w)| mlp.forward(x.columns(s, w).into_owned()))
        .collect();
    let r = mlp.outputs();
    let mut h = DMatrix::<T>::zeros(r, n);
    for (&(s, w), acts) in ranges.iter().zip(&forwards) {
        h.columns_mut(s, w)
            .copy_from(acts.last().expect("forward output"));
    }
    let (mut terms, g) = output_loss(&h, positive, p);
    let parts: Vec<Grads<T>> = ranges
        .par_iter()
        .zip(forwards.par_iter())
        .map(|(&(s, w), acts)| mlp.backward(acts, g.columns(s, w).into_owned()))
        .collect();
    // Summed in chunk order, so the result does not depend on thread scheduling.
    let mut grads = Grads::zeros_like(mlp);
    for part in &parts {
        grads.add_assign(part);
    }
    if p.gamma > 0.0 {
        let mut decay = 0.0;
        for (gw, layer) in grads.w.iter_mut().zip(&mlp.layers) {
            decay += layer.w.iter().map(|v| v.f64() * v.f64()).sum::<f64>();
            *gw += &layer.w * T::of(p.gamma);
        }
        terms.decay = 0.5 * p.gamma * decay;
    }
    (terms, grads)
}

/// The Adam optimiser (Kingma & Ba) with bias correction.
#[derive(Clone, Debug)]
pub struct Adam<T: Real> {
    m: Grads<T>,
    v: Grads<T>,
    t: i32,
    /// `β₁` (default 0.9).
    pub beta1: f64,
    /// `β₂` (default 0.999).
    pub beta2: f64,
    /// `ε` (default 1e-8).
    pub eps: f64,
}

impl<T: Real> Adam<T> {
    /// Zero moments shaped like `mlp`, default hyper-parameters.
    pub fn new(mlp: &Mlp<T>) -> Self {
        Adam {
            m: Grads::zeros_like(mlp),
            v: Grads::zeros_like(mlp),
            t: 0,
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
        }
    }

    /// One step with learning rate `lr` on gradients `g`.
    pub fn step(&mut self, mlp: &mut Mlp<T>, g: &Grads<T>, lr: f64) {
        self.t += 1;
        let (b1, b2) = (self.beta1, self.beta2);
        let c1 = 1.0 - b1.powi(self.t);
        let c2 = 1.0 - b2.powi(self.t);
        let update = |p: &mut T, m: &mut T, v: &mut T, g: T| {
            let gf = g.f64();
            let mf = b1 * m.f64() + (1.0 - b1) * gf;
            let vf = b2 * v.f64() + (1.0 - b2) * gf * gf;
            *m = T::of(mf);
            *v = T::of(vf);
            *p -= T::of(lr * (mf / c1) / ((vf / c2).sqrt() + self.eps));
        };
        for (k, layer) in mlp.layers.iter_mut().enumerate() {
            for ((p, m), (v, g)) in layer
                .w
                .iter_mut()
                .zip(self.m.w[k].iter_mut())
                .zip(self.v.w[k].iter_mut().zip(g.w[k].iter()))
            {
                update(p, m, v, *g);
            }
            for ((p, m), (v, g)) in layer
                .b
                .iter_mut()
                .zip(self.m.b[k].iter_mut())
                .zip(self.v.b[k].iter_mut().zip(g.b[k].iter()))
            {
                update(p, m, v, *g);
            }
        }
    }
}

/// Plain gradient descent (Algorithm 1 of the paper): `θ ← θ − lr · g`.
pub fn sgd_step<T: Real>(mlp: &mut Mlp<T>, g: &Grads<T>, lr: f64) {
    for (k, layer) in mlp.layers.iter_mut().enumerate() {
        layer.w -= &g.w[k] * T::of(lr);
        layer.b -= &g.b[k] * T::of(lr);
    }
}

/// Cosine learning-rate decay from `lr0` at step 0 to 0 at step `total`.
pub fn cosine_lr(lr0: f64, step: usize, total: usize) -> f64 {
    let t = step as f64 / total.max(1) as f64;
    lr0 * 0.5 * (1.0 + (std::f64::consts::PI * t.min(1.0)).cos())
}

#[cfg(test)]
mod tests {
    use super::*;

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

    #[test]
    fn pre_activation_sign_is_the_output_sign() {
        let mlp = Mlp::<f32>::new(&[4, 6, 8], Act::Tanh, 2);
        let x = DMatrix::from_fn(4, 30, |i, j| ((i * 7 + j * 3) as f32).sin());
        let h = mlp.output(x.clone());
        let s = mlp.pre_activation(x);
        for (a, b) in h.iter().zip(s.iter()) {
            assert_eq!(*a > 0.0, *b > 0.0);
            assert!((a - b.tanh()).abs() < 1e-6);
        }
    }

    #[test]
    fn adam_minimises_a_separable_problem() {
        // Two clusters must map to opposite codes: positives within a cluster, negatives across.
        let mut rng = SplitMix(1);
        let d = 4;
        let b = 64;
        let centre = |c: usize, k: usize| if (c + k).is_multiple_of(2) { 1.0 } else { -1.0 };
        let mut l = DMatrix::<f64>::zeros(d, b);
        let mut r = DMatrix::<f64>::zeros(d, b);
        let mut pos = Vec::new();
        for p in 0..b {
            let (ca, cb) = (p % 2, if p % 4 < 2 { p % 2 } else { 1 - p % 2 });
            for k in 0..d {
                l[(k, p)] = centre(ca, k) + 0.1 * rng.normal();
                r[(k, p)] = centre(cb, k) + 0.1 * rng.normal();
            }
            pos.push(ca == cb);
        }
        let p = LossParams {
            alpha: 0.25,
            lambda: 0.06,
            gamma: 0.0,
            negative: NegativeLoss::Hinge { margin: 2.0 },
            decorrelation: 0.0,
        };
        let mut mlp = Mlp::<f64>::new(&[d, 8, 4], Act::Tanh, 9);
        let mut adam = Adam::new(&mlp);
        let first = loss_and_grad(&mlp, &l, &r, &pos, &p, 1).0.total();
        for step in 0..300 {
            let (_, g) = loss_and_grad(&mlp, &l, &r, &pos, &p, 2);
            adam.step(&mut mlp, &g, cosine_lr(0.05, step, 300));
        }
        let last = loss_and_grad(&mlp, &l, &r, &pos, &p, 1).0.total();
        assert!(last < 0.2 * first, "loss {first} -> {last}");
        // The learned codes are constant within a cluster and differ across the two.
        let s = mlp.pre_activation(l.clone());
        let bits = |c: usize| (0..4).map(|k| s[(k, c)] > 0.0).collect::<Vec<_>>();
        for p in 2..b {
            assert_eq!(bits(p), bits(p % 2), "column {p}");
        }
        assert_ne!(bits(0), bits(1));
    }

    #[test]
    fn cosine_schedule_endpoints() {
        assert_eq!(cosine_lr(1e-3, 0, 100), 1e-3);
        assert!(cosine_lr(1e-3, 100, 100).abs() < 1e-18);
        assert!((cosine_lr(1e-3, 50, 100) - 5e-4).abs() < 1e-12);
    }
}
