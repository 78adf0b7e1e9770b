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
    /// `dst ← α·op(a)·op(b)` (or `dst += …` when `accumulate`), with `dst` a column-major
    /// `rows × cols` slice. One sequential call into faer's SIMD kernels (AVX-512 where the CPU has
    /// it), so the result does not depend on the thread count.
    fn gemm(
        dst: &mut [Self],
        rows: usize,
        cols: usize,
        accumulate: bool,
        a: View<'_, Self>,
        b: View<'_, Self>,
        alpha: Self,
    );
    /// `tanh` as training computes it: for `f32` [`tanh_f32`] (vectorisable, absolute error
    /// below 2e-7), for `f64` the standard library's (the gradient checks need it exact).
    fn train_tanh(self) -> Self;
}

/// A vectorisable `tanh` for training: `(1 − t)/(1 + t)` with `t = e^{−2|x|}` from a degree-7
/// polynomial of `2^f` (`f ∈ [−½, ½]`) times an exponent-bit power of two, and an odd Taylor
/// polynomial through `x⁷` below `|x| = 1/8`; `|x| ≥ 9` gives `±1` (as f32's `tanh` rounds to).
/// Absolute error below 2e-7 everywhere (test). The encoders (this crate's forward pass and the
/// core's) keep the exact `tanh`; the approximation only steers gradient steps.
pub fn tanh_f32(x: f32) -> f32 {
    let a = x.abs().min(9.0);
    let y = -2.0 * std::f32::consts::LOG2_E * a; // e^{-2a} = 2^y, y ∈ [−26, 0]
                                                 // Round to nearest with the 1.5·2^23 trick (exact for |y| < 2^22, vectorises).
    let n = (y + 12_582_912.0) - 12_582_912.0;
    let f = (y - n) * std::f32::consts::LN_2; // |f| ≤ ln2/2
    let p = 1.0
        + f * (1.0
            + f * (0.5
                + f * (1.0 / 6.0
                    + f * (1.0 / 24.0
                        + f * (1.0 / 120.0 + f * (1.0 / 720.0 + f * (1.0 / 5040.0)))))));
    let scale = f32::from_bits(((n as i32 + 127) as u32) << 23);
    let t = p * scale;
    let far = (1.0 - t) / (1.0 + t);
    let a2 = a * a;
    let near = a * (1.0 + a2 * (-1.0 / 3.0 + a2 * (2.0 / 15.0 + a2 * (-17.0 / 315.0))));
    let v = if a < 0.125 { near } else { far };
    v.copysign(x)
}

/// A column-major matrix operand of [`Real::gemm`]: `data` holds `rows × cols` (column `j` is
/// `data[j·rows .. (j+1)·rows]`); `transposed` uses its transpose instead.
#[derive(Clone, Copy, Debug)]
pub struct View<'a, T> {
    /// Column-major storage.
    pub data: &'a [T],
    /// Stored rows.
    pub rows: usize,
    /// Stored columns.
    pub cols: usize,
    /// Use the transpose.
    pub transposed: bool,
}

impl<'a, T> View<'a, T> {
    /// The stored matrix itself.
    pub fn of(data: &'a [T], rows: usize, cols: usize) -> Self {
        View {
            data,
            rows,
            cols,
            transposed: false,
        }
    }
    /// Its transpose.
    pub fn t(self) -> Self {
        View {
            transposed: !self.transposed,
            ..self
        }
    }
}

macro_rules! faer_gemm {
    ($t:ty) => {
        fn gemm(
            dst: &mut [$t],
            rows: usize,
            cols: usize,
            accumulate: bool,
            a: View<'_, $t>,
            b: View<'_, $t>,
            alpha: $t,
        ) {
            let d = faer::MatMut::from_column_major_slice_mut(dst, rows, cols);
            let av = faer::MatRef::from_column_major_slice(a.data, a.rows, a.cols);
            let bv = faer::MatRef::from_column_major_slice(b.data, b.rows, b.cols);
            let av = if a.transposed { av.transpose() } else { av };
            let bv = if b.transposed { bv.transpose() } else { bv };
            let accum = if accumulate {
                faer::Accum::Add
            } else {
                faer::Accum::Replace
            };
            faer::linalg::matmul::matmul(d, accum, av, bv, alpha, faer::Par::Seq);
        }
    };
}

impl Real for f32 {
    fn of(v: f64) -> Self {
        v as f32
    }
    fn f64(self) -> f64 {
        f64::from(self)
    }
    faer_gemm!(f32);
    fn train_tanh(self) -> Self {
        tanh_f32(self)
    }
}

impl Real for f64 {
    fn of(v: f64) -> Self {
        v
    }
    fn f64(self) -> f64 {
        self
    }
    faer_gemm!(f64);
    fn train_tanh(self) -> Self {
        self.tanh()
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
    /// `φ(s)` as training computes it ([`Real::train_tanh`] for tanh).
    fn apply_train<T: Real>(self, s: T) -> T {
        match self {
            Act::Tanh => s.train_tanh(),
            _ => self.apply(s),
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
            let mut s = layer.affine(prev.as_slice(), prev.ncols());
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
            let mut s = layer.affine(h.as_slice(), h.ncols());
            s.apply(|v| *v = layer.act.apply(*v));
            h = s;
        }
        last.affine(h.as_slice(), h.ncols())
    }

    /// Backpropagation (Eqs. 16–19): given the forward activations and `∂J/∂h^K` (`r × n`),
    /// returns `∂J/∂W^k` and `∂J/∂b^k` for every layer (summed over the batch).
    pub fn backward(&self, acts: &[DMatrix<T>], grad_out: DMatrix<T>) -> Grads<T> {
        let mut grads = Grads::zeros_like(self);
        let n = grad_out.ncols();
        let slices: Vec<&[T]> = acts.iter().map(|a| a.as_slice()).collect();
        let mut delta = grad_out.as_slice().to_vec();
        let mut next = Vec::new();
        self.backward_into(&slices, n, &mut delta, &mut next, &mut grads);
        grads
    }

    /// [`Mlp::backward`] on column-major slices without allocating: `acts[k]` holds layer `k`'s
    /// input (`acts[0]` the batch, `inputs × n`) and `acts[K]` the output; `delta` holds
    /// `∂J/∂h^K` (`r × n`) on entry and is overwritten, as is `next` (scratch); `grads` is
    /// overwritten with the batch sums.
    fn backward_into(
        &self,
        acts: &[&[T]],
        n: usize,
        delta: &mut Vec<T>,
        next: &mut Vec<T>,
        grads: &mut Grads<T>,
    ) {
        for k in (0..self.layers.len()).rev() {
            let layer = &self.layers[k];
            let (outs, ins) = (layer.w.nrows(), layer.w.ncols());
            // δ = ∂J/∂h ⊙ φ'(s), with φ' expressed through h = φ(s).
            for (d, h) in delta.iter_mut().zip(acts[k + 1].iter()) {
                *d *= layer.act.derivative_from_output(*h);
            }
            T::gemm(
                grads.w[k].as_mut_slice(),
                outs,
                ins,
                false,
                View::of(delta, outs, n),
                View::of(acts[k], ins, n).t(),
                T::one(),
            );
            let gb = grads.b[k].as_mut_slice();
            gb.iter_mut().for_each(|v| *v = T::zero());
            for col in delta.chunks_exact(outs) {
                for (g, d) in gb.iter_mut().zip(col) {
                    *g += *d;
                }
            }
            if k > 0 {
                next.resize(ins * n, T::zero());
                T::gemm(
                    next,
                    ins,
                    n,
                    false,
                    View::of(layer.w.as_slice(), outs, ins).t(),
                    View::of(delta, outs, n),
                    T::one(),
                );
                std::mem::swap(delta, next);
            }
        }
    }
}

impl<T: Real> Dense<T> {
    /// `W x + b 1ᵀ` for a column-major batch `x` (`inputs × n`), without the nonlinearity.
    fn affine(&self, x: &[T], n: usize) -> DMatrix<T> {
        let mut s = DMatrix::<T>::zeros(self.w.nrows(), n);
        self.affine_into(x, n, s.as_mut_slice());
        s
    }

    /// [`Dense::affine`] into `out` (`outputs × n`, overwritten).
    fn affine_into(&self, x: &[T], n: usize, out: &mut [T]) {
        let (outs, ins) = (self.w.nrows(), self.w.ncols());
        let bias = self.b.as_slice();
        for col in out.chunks_exact_mut(outs) {
            col.copy_from_slice(bias);
        }
        T::gemm(
            out,
            outs,
            n,
            true,
            View::of(self.w.as_slice(), outs, ins),
            View::of(x, ins, n),
            T::one(),
        );
    }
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
    fn fast_tanh_is_accurate_and_odd() {
        let mut worst: f64 = 0.0;
        for i in -200_000..=200_000 {
            let x = i as f32 * 6e-5; // ±12, crossing both branch points
            let got = tanh_f32(x);
            worst = worst.max((f64::from(got) - f64::from(x).tanh()).abs());
            assert_eq!(got, -tanh_f32(-x));
            assert!(got.abs() <= 1.0);
        }
        assert!(worst < 2e-7, "worst absolute error {worst:e}");
        assert_eq!(tanh_f32(0.0), 0.0);
        assert_eq!(tanh_f32(50.0), 1.0);
        assert_eq!(tanh_f32(f32::MAX), 1.0);
    }

    #[test]
    fn cosine_schedule_endpoints() {
        assert_eq!(cosine_lr(1e-3, 0, 100), 1e-3);
        assert!(cosine_lr(1e-3, 100, 100).abs() < 1e-18);
        assert!((cosine_lr(1e-3, 50, 100) - 5e-4).abs() < 1e-12);
    }
}
