//! The batched host encoder: the same computation as `lbssd_core`'s per-vertex encoder (Eqs. 5–8),
//! organised as matrix products over blocks of vertices so it runs at memory and FMA speed.
//!
//! For a block of `n` vertices (rows of the eigenvector matrix Φ, `#V × k`, first `s` columns):
//! 1. `G = Φ² · B` (`n × m`): `B` is the `s × m` spline matrix of the shape's eigenvalues. Each
//!    eigenvalue touches at most 4 bases, so the product is 4 column updates `G[:, j] += b · Φ²[:, k]`
//!    per eigenpair over contiguous columns (a banded GEMM without the zeros).
//! 2. Each row L2-normalised, then z-scored with the model's statistics.
//! 3. Each layer `H' = φ(H Wᵀ + 1 bᵀ)` as one `f32` GEMM (faer, sequential inside a block);
//!    `tanh` is [`super::tanh::tanh`], a vectorisable form accurate to a few ulps.
//! 4. Bit `i` = last pre-activation `> 0` (Eq. 8), packed in the core's bit order.
//!
//! Blocks run in parallel on the current rayon pool. Results are **not** bit-identical to the
//! core (sums are ordered differently and `tanh` differs in the last bits), so a pre-activation
//! within rounding of 0 can flip: on real and random models fewer than 0.1% of the bits differ
//! (tested). Use [`super::codes::Codes::encode_exact`] where bit-exact agreement with a
//! microcontroller or the browser matters. `lbssd encode` and `lbssd match` run this encoder.

use super::codes::{Codes, CodesError};
use super::tanh::tanh;
use faer::linalg::matmul::matmul;
use faer::{Accum, Mat, MatMut, MatRef, Par};
use lbssd_core::{Activation, Code, Model, Normalization, SplineTap, WksBlock};
use rayon::prelude::*;

/// Vertices per block: the block's activations (`BLOCK × 150` floats and the layers' outputs) stay
/// in the L2 cache.
pub const BLOCK: usize = 1024;

/// One dense layer, transposed for `H Wᵀ`.
#[derive(Clone, Debug)]
struct DenseLayer {
    /// `inputs × outputs` (the model's `outputs × inputs` row-major weights, transposed).
    wt: Mat<f32>,
    bias: Vec<f32>,
    activation: Activation,
}

/// One shape's precomputation: the spline taps of its `s` eigenvalues and, for a model with a
/// WKS block, the transposed WKS weights (`s × E`).
#[derive(Clone, Debug)]
struct ShapeTables {
    taps: Vec<SplineTap>,
    wks_t: Option<Mat<f32>>,
}

/// A model unpacked for batched encoding.
#[derive(Clone, Debug)]
pub struct BatchEncoder {
    bits: usize,
    eigenpairs: usize,
    bases: usize,
    spline: lbssd_core::SplineTable,
    /// The model's WKS input block (format v2), if any: `E` more inputs after the `m` bases.
    wks: Option<WksBlock>,
    /// `(mean, inv_std)` of the z-score, when the model has one.
    zscore: Option<(Vec<f32>, Vec<f32>)>,
    layers: Vec<DenseLayer>,
}

impl BatchEncoder {
    /// Unpacks a model (weights copied into column-major `f32` matrices).
    pub fn new(model: &Model<'_>) -> BatchEncoder {
        let layers = model
            .layers()
            .iter()
            .map(|l| {
                let (i, o) = (usize::from(l.inputs), usize::from(l.outputs));
                let w: Vec<f32> = l.weights.iter().collect();
                DenseLayer {
                    wt: Mat::from_fn(i, o, |r, c| w[c * i + r]),
                    bias: l.bias.iter().collect(),
                    activation: l.activation,
                }
            })
            .collect();
        let zscore = match model.normalization() {
            Normalization::ZScore { mean, inv_std } => {
                Some((mean.iter().collect(), inv_std.iter().collect()))
            }
            Normalization::None => None,
        };
        BatchEncoder {
            bits: model.bits(),
            eigenpairs: model.eigenpairs(),
            bases: usize::from(model.spline().bases),
            spline: model.spline(),
            wks: model.wks(),
            zscore,
            layers,
        }
    }

    /// Decodes and unpacks a model file's bytes.
    ///
    /// # Errors
    /// The core's decoding errors.
    pub fn from_bytes(bytes: &[u8]) -> Result<BatchEncoder, lbssd_core::Error> {
        Ok(BatchEncoder::new(&Model::from_bytes(bytes)?))
    }

    /// Descriptor bits `r`.
    pub fn bits(&self) -> usize {
        self.bits
    }

    /// Eigenpairs `s` the model consumes.
    pub fn eigenpairs(&self) -> usize {
        self.eigenpairs
    }

    /// The last layer's pre-activations of every vertex, `#V × r` (row `v` = vertex `v`): the
    /// values whose signs are the bits. `values` are the shape's unit-area eigenvalues and
    /// `vectors` its `#V × k` M-orthonormal eigenvectors (`k ≥ s`).
    ///
    /// # Errors
    /// [`CodesError::TooFewEigenpairs`]; [`CodesError::Core`] with
    /// [`lbssd_core::Error::NonFinite`] for a NaN or infinite eigenvalue or eigenvector entry.
    pub fn pre_activations(
        &self,
        values: &[f64],
        vectors: MatRef<'_, f64>,
    ) -> Result<Mat<f32>, CodesError> {
        let taps = self.taps(values, vectors)?;
        let n = vectors.nrows();
        let r = self.bits;
        let starts: Vec<usize> = (0..n).step_by(BLOCK).collect();
        let blocks: Vec<Mat<f32>> = starts
            .par_iter()
            .map_init(Scratch::default, |scratch, &start| {
                self.block(&taps, vectors, start, BLOCK.min(n - start), scratch)
                    .map(|h| h.to_owned())
            })
            .collect::<Result<_, _>>()?;
        let mut out = Mat::<f32>::zeros(n, r);
        for (&start, b) in starts.iter().zip(&blocks) {
            out.as_mut()
                .submatrix_mut(start, 0, b.nrows(), r)
                .copy_from(b.as_ref());
        }
        Ok(out)
    }

    /// Encodes every vertex: bit `i` of vertex `v` is `pre_activations[(v, i)] > 0`.
    ///
    /// # Errors
    /// As [`BatchEncoder::pre_activations`].
    pub fn encode(&self, values: &[f64], vectors: MatRef<'_, f64>) -> Result<Codes, CodesError> {
        let taps = self.taps(values, vectors)?;
        let n = vectors.nrows();
        fn pack<C: Code + Send>(
            enc: &BatchEncoder,
            taps: &ShapeTables,
            vectors: MatRef<'_, f64>,
        ) -> Result<Vec<C>, CodesError> {
            let n = vectors.nrows();
            let mut out = vec![C::ZERO; n];
            out.par_chunks_mut(BLOCK).enumerate().try_for_each_init(
                || (Scratch::default(), Vec::new()),
                |(scratch, words), (b, codes)| {
                    let h = enc.block(taps, vectors, b * BLOCK, codes.len(), scratch)?;
                    pack_signs(h, words, codes);
                    Ok::<(), CodesError>(())
                },
            )?;
            Ok(out)
        }
        let codes = match self.bits {
            16 => Codes::B16(pack(self, &taps, vectors)?),
            32 => Codes::B32(pack(self, &taps, vectors)?),
            64 => Codes::B64(pack(self, &taps, vectors)?),
            128 => Codes::B128(pack(self, &taps, vectors)?),
            192 => Codes::B192(pack(self, &taps, vectors)?),
            _ => Codes::B256(pack(self, &taps, vectors)?),
        };
        debug_assert_eq!(codes.len(), n);
        Ok(codes)
    }

    fn taps(&self, values: &[f64], vectors: MatRef<'_, f64>) -> Result<ShapeTables, CodesError> {
        let s = self.eigenpairs;
        if values.len() < s || vectors.ncols() < s {
            return Err(CodesError::TooFewEigenpairs {
                needed: s,
                found: values.len().min(vectors.ncols()),
            });
        }
        let eig: Vec<f32> = values[..s].iter().map(|v| *v as f32).collect();
        let mut taps = vec![SplineTap::default(); s];
        self.spline.taps(&eig, &mut taps)?;
        // The WKS weights (`E × s`, row-major, the core's own computation) transposed to `s × E`,
        // so a block's WKS values are one GEMM `Φ² · Wᵀ`.
        let wks_t = match self.wks {
            Some(block) => {
                let e = usize::from(block.energies);
                let mut w = vec![0.0f32; e * s];
                let w = block.weights(&eig, &mut w)?;
                Some(Mat::from_fn(s, e, |k, j| w[j * s + k]))
            }
            None => None,
        };
        Ok(ShapeTables { taps, wks_t })
    }

    /// The pre-activations of rows `start .. start + n` (`n × r`, in `scratch`), on the widest
    /// instruction set this CPU has (the element-wise passes are compiled once per set; faer
    /// picks its own GEMM kernels).
    fn block<'s>(
        &self,
        basis: &ShapeTables,
        vectors: MatRef<'_, f64>,
        start: usize,
        n: usize,
        scratch: &'s mut Scratch,
    ) -> Result<MatRef<'s, f32>, CodesError> {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx512f") {
                // SAFETY: the CPU has AVX-512F (checked just above).
                unsafe { self.block_avx512(basis, vectors, start, n, scratch)? };
            } else if std::arch::is_x86_feature_detected!("avx2")
                && std::arch::is_x86_feature_detected!("fma")
            {
                // SAFETY: the CPU has AVX2 and FMA (checked just above).
                unsafe { self.block_avx2(basis, vectors, start, n, scratch)? };
            } else {
                self.block_into(basis, vectors, start, n, scratch)?;
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        self.block_into(basis, vectors, start, n, scratch)?;
        let r = self.bits;
        let h = &scratch.h[(self.layers.len() + 1) % 2][..n * r];
        Ok(MatRef::from_column_major_slice(h, n, r))
    }

    /// [`BatchEncoder::block_into`] compiled for AVX-512F.
    ///
    /// # Safety
    /// The CPU must support AVX-512F.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx2,fma")]
    unsafe fn block_avx512(
        &self,
        basis: &ShapeTables,
        vectors: MatRef<'_, f64>,
        start: usize,
        n: usize,
        scratch: &mut Scratch,
    ) -> Result<(), CodesError> {
        self.block_into(basis, vectors, start, n, scratch)
    }

    /// [`BatchEncoder::block_into`] compiled for AVX2 + FMA.
    ///
    /// # Safety
    /// The CPU must support AVX2 and FMA.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn block_avx2(
        &self,
        basis: &ShapeTables,
        vectors: MatRef<'_, f64>,
        start: usize,
        n: usize,
        scratch: &mut Scratch,
    ) -> Result<(), CodesError> {
        self.block_into(basis, vectors, start, n, scratch)
    }

    /// The pre-activations of rows `start .. start + n` into `scratch.h[(layers + 1) % 2]`
    /// (`n × r`, column-major). Inlined into the feature-specific wrappers, so every element-wise
    /// loop here is vectorised for their instruction set.
    #[inline(always)]
    fn block_into(
        &self,
        basis: &ShapeTables,
        vectors: MatRef<'_, f64>,
        start: usize,
        n: usize,
        sc: &mut Scratch,
    ) -> Result<(), CodesError> {
        let m = self.bases;
        let taps = &basis.taps;
        let e = basis.wks_t.as_ref().map_or(0, |w| w.ncols());
        let width = self.layers.iter().map(|l| l.wt.ncols()).max().unwrap_or(0);
        resize(&mut sc.g, n * (m + e));
        resize(&mut sc.p2, n);
        resize(&mut sc.norm2, n);
        resize(&mut sc.phi2, if e > 0 { n * taps.len() } else { 0 });
        resize(&mut sc.h[0], n * width);
        resize(&mut sc.h[1], n * width);
        let g = &mut sc.g[..n * (m + e)];
        g.fill(0.0);
        // 1. G = Φ² B: one pass over each eigenvector's rows updates the (up to 4) basis columns
        //    its eigenvalue touches (and keeps Φ² for the WKS block when there is one).
        for (k, tap) in taps.iter().enumerate() {
            let col = vectors.col(k).subrows(start, n);
            let p2 = &mut sc.p2[..n];
            // Eigenvector `k + AHEAD`'s rows are prefetched one line per line consumed here, so
            // the columns stream in from memory while the arithmetic runs.
            let ahead = taps
                .get(k + AHEAD)
                .and_then(|_| vectors.col(k + AHEAD).subrows(start, n).try_as_col_major())
                .map(|c| c.as_slice());
            match (col.try_as_col_major(), ahead) {
                (Some(c), Some(a)) => square_f64_prefetch(c.as_slice(), a, p2),
                (Some(c), None) => square_f64(c.as_slice(), p2),
                _ => p2.iter_mut().zip(col.iter()).for_each(|(p, x)| {
                    let f = *x as f32;
                    *p = f * f;
                }),
            }
            if e > 0 {
                sc.phi2[k * n..(k + 1) * n].copy_from_slice(p2);
            }
            let first = usize::from(tap.first);
            let all4 = first + 4 <= m && tap.weights.iter().all(|w| *w != 0.0);
            if all4 {
                let w = tap.weights;
                let (c0, rest) = g[first * n..(first + 4) * n].split_at_mut(n);
                let (c1, rest) = rest.split_at_mut(n);
                let (c2, c3) = rest.split_at_mut(n);
                for (i, p) in p2.iter().enumerate() {
                    c0[i] += w[0] * p;
                    c1[i] += w[1] * p;
                    c2[i] += w[2] * p;
                    c3[i] += w[3] * p;
                }
            } else {
                for (j, w) in tap.weights.iter().enumerate() {
                    if *w == 0.0 || first + j >= m {
                        continue;
                    }
                    let gcol = &mut g[(first + j) * n..(first + j + 1) * n];
                    for (gv, p) in gcol.iter_mut().zip(p2.iter()) {
                        *gv += w * p;
                    }
                }
            }
        }
        // 2. Row L2 normalisation and z-score.
        let norm2 = &mut sc.norm2[..n];
        norm2.fill(0.0);
        for c in g[..m * n].chunks_exact(n) {
            for (s, v) in norm2.iter_mut().zip(c) {
                *s += v * v;
            }
        }
        if !all_finite(norm2) {
            return Err(lbssd_core::Error::NonFinite.into());
        }
        for v in norm2.iter_mut() {
            *v = if *v > 0.0 { 1.0 / v.sqrt() } else { 0.0 };
        }
        let inv = &*norm2;
        // The WKS block (format v2): `Φ² · Wᵀ` into columns `m .. m + E`, not L2-normalised
        // (as in the core's `input_vector`).
        if let Some(wt) = &basis.wks_t {
            let phi2 = MatRef::from_column_major_slice(&sc.phi2[..n * taps.len()], n, taps.len());
            matmul(
                MatMut::from_column_major_slice_mut(&mut g[m * n..], n, e),
                Accum::Replace,
                phi2,
                wt.as_ref(),
                1.0,
                Par::Seq,
            );
            if !all_finite(&g[m * n..]) {
                return Err(lbssd_core::Error::NonFinite.into());
            }
        }
        for (j, c) in g.chunks_exact_mut(n).enumerate() {
            let (mu, k) = self
                .zscore
                .as_ref()
                .map_or((0.0, 1.0), |(mean, inv_std)| (mean[j], inv_std[j]));
            if j < m {
                for (v, s) in c.iter_mut().zip(inv) {
                    *v = (*v * s - mu) * k;
                }
            } else {
                for v in c.iter_mut() {
                    *v = (*v - mu) * k;
                }
            }
        }
        // 3. The layers, alternating between the two output buffers: `H' = φ(H Wᵀ + b)`.
        let last = self.layers.len().saturating_sub(1);
        for (index, layer) in self.layers.iter().enumerate() {
            let (inputs, outputs) = (layer.wt.nrows(), layer.wt.ncols());
            let [h0, h1] = &mut sc.h;
            let (src, dst): (&[f32], &mut [f32]) = match index {
                0 => (&*g, &mut h0[..]),
                i if i % 2 == 1 => (&h0[..], &mut h1[..]),
                _ => (&h1[..], &mut h0[..]),
            };
            let dst = &mut dst[..n * outputs];
            matmul(
                MatMut::from_column_major_slice_mut(dst, n, outputs),
                Accum::Replace,
                MatRef::from_column_major_slice(&src[..n * inputs], n, inputs),
                layer.wt.as_ref(),
                1.0,
                Par::Seq,
            );
            let act = if index < last {
                layer.activation
            } else {
                Activation::Identity
            };
            for (c, b) in dst.chunks_exact_mut(n).zip(&layer.bias) {
                bias_activate(act, *b, c);
            }
        }
        Ok(())
    }
}

/// A block's buffers, reused from block to block on one thread (no allocation per block).
#[derive(Default)]
struct Scratch {
    /// The input matrix `n × (m + E)`, column-major.
    g: Vec<f32>,
    /// One eigenvector's squared rows.
    p2: Vec<f32>,
    /// Squared norms of the rows, then their inverse square roots.
    norm2: Vec<f32>,
    /// Φ² (`n × s`, WKS models only).
    phi2: Vec<f32>,
    /// Layer outputs, alternately (`n ×` the widest layer).
    h: [Vec<f32>; 2],
}

fn resize(v: &mut Vec<f32>, len: usize) {
    if v.len() < len {
        v.resize(len, 0.0);
    }
}

/// `out[i] = (x[i] as f32)²`.
#[inline(always)]
fn square_f64(x: &[f64], out: &mut [f32]) {
    for (p, x) in out.iter_mut().zip(x) {
        let f = *x as f32;
        *p = f * f;
    }
}

/// How many eigenvectors ahead [`square_f64_prefetch`] asks for.
const AHEAD: usize = 3;

/// [`square_f64`], prefetching `ahead` (a later eigenvector's rows, same length) into the L2
/// cache one 64-byte line per line of `x`.
#[inline(always)]
fn square_f64_prefetch(x: &[f64], ahead: &[f64], out: &mut [f32]) {
    for ((o, x), a) in out.chunks_mut(8).zip(x.chunks(8)).zip(ahead.chunks(8)) {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: a prefetch never faults (and the address is inside `ahead`).
        unsafe {
            use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T1};
            _mm_prefetch::<_MM_HINT_T1>(a.as_ptr().cast());
        }
        #[cfg(not(target_arch = "x86_64"))]
        let _ = a;
        square_f64(x, o);
    }
}

/// Whether every value is finite (branch-free accumulation, so the loop vectorises).
#[inline(always)]
fn all_finite(v: &[f32]) -> bool {
    let mut bad = 0u32;
    for x in v {
        bad |= u32::from(!x.is_finite());
    }
    bad == 0
}

/// Packs the signs of `h` (`n × r`, `r` = the code width) into `codes` (`n` entries): bit `i` of
/// code `v` is `h[(v, i)] > 0`, in the core's bit order.
fn pack_signs<C: Code>(h: MatRef<'_, f32>, words: &mut Vec<u64>, codes: &mut [C]) {
    let (n, r) = (h.nrows(), h.ncols());
    let nw = r.div_ceil(64);
    words.clear();
    words.resize(n * nw, 0);
    for i in 0..r {
        let c = h
            .col(i)
            .try_as_col_major()
            .expect("a block is column-major");
        let (w, b) = (i / 64, i % 64);
        for (word, x) in words[w * n..(w + 1) * n].iter_mut().zip(c.as_slice()) {
            *word |= u64::from(*x > 0.0) << b;
        }
    }
    let mut bytes = [0u8; 32];
    for (v, code) in codes.iter_mut().enumerate() {
        for w in 0..nw {
            bytes[8 * w..8 * w + 8].copy_from_slice(&words[w * n + v].to_le_bytes());
        }
        *code = C::read_le(&bytes).unwrap_or(C::ZERO);
    }
}

/// `v ← φ(v + b)` in place.
#[inline(always)]
fn bias_activate(act: Activation, b: f32, v: &mut [f32]) {
    match act {
        Activation::Identity => v.iter_mut().for_each(|x| *x += b),
        Activation::Relu => v.iter_mut().for_each(|x| *x = (*x + b).max(0.0)),
        Activation::Tanh => v.iter_mut().for_each(|x| *x = tanh(*x + b)),
    }
}
