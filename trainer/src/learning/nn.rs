//! The metric network (Eqs. 6–7): a tanh MLP over column-major batches and its backpropagation
//! (Eqs. 12–19) with batched dense products. The loss is [`super::loss`], the optimisers
//! [`super::optim`].
//!
//! # Layout
//! Activations are column-major batches: a matrix `d × n` holds `n` vectors of dimension `d`, one
//! per column, so every layer is one matrix product `S = W H + b 1ᵀ` (through faer's SIMD GEMM,
//! [`Real::gemm`], one sequential call per product). Weights are `outputs × inputs`, the same
//! row-major order `lbssd-core` stores.

use crate::encoding::tanh::tanh;
use nalgebra::{DMatrix, DVector, RealField};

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
    /// `tanh` as training computes it: for `f32` [`crate::encoding::tanh::tanh`] (vectorisable, absolute error
    /// below 2e-7), for `f64` the standard library's (the gradient checks need it exact).
    fn train_tanh(self) -> Self;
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
        tanh(self)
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
    pub(super) fn apply_train<T: Real>(self, s: T) -> T {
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
        let mut rng = lbssd_core::SplitMix64(seed);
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
    pub(super) fn backward_into(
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
    pub(super) fn affine_into(&self, x: &[T], n: usize, out: &mut [T]) {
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

#[cfg(test)]
mod tests {
    use super::*;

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
}
