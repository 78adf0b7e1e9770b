//! The batched host encoder: the same computation as `lbssd_core`'s per-vertex encoder (Eqs. 5–8),
//! organised as matrix products over blocks of vertices so it runs at memory and FMA speed.
//!
//! For a block of `n` vertices (rows of the eigenvector matrix Φ, `#V × k`, first `s` columns):
//! 1. `G = Φ² · B` (`n × m`): `B` is the `s × m` spline matrix of the shape's eigenvalues. Each
//!    eigenvalue touches at most 4 bases, so the product is 4 column updates `G[:, j] += b · Φ²[:, k]`
//!    per eigenpair over contiguous columns (a banded GEMM without the zeros).
//! 2. Each row L2-normalised, then z-scored with the model's statistics.
//! 3. Each layer `H' = φ(H Wᵀ + 1 bᵀ)` as one `f32` GEMM (faer, sequential inside a block);
//!    `tanh` is a vectorisable rational-exponential form accurate to a few ulps.
//! 4. Bit `i` = last pre-activation `> 0` (Eq. 8), packed in the core's bit order.
//!
//! Blocks run in parallel on the current rayon pool. Results are **not** bit-identical to the
//! core (sums are ordered differently and `tanh` differs in the last bits), so a pre-activation
//! within rounding of 0 can flip: on real and random models fewer than 0.1% of the bits differ
//! (tested). Use [`crate::codes::Codes::encode`] where bit-exact agreement with a microcontroller or
//! the browser matters.

use crate::codes::{Codes, CodesError};
use faer::linalg::matmul::matmul;
use faer::{Accum, Mat, MatRef, Par};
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
struct ShapeBasis {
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
            .map(|&start| self.block(&taps, vectors, start, BLOCK.min(n - start)))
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
            taps: &ShapeBasis,
            vectors: MatRef<'_, f64>,
        ) -> Result<Vec<C>, CodesError> {
            let n = vectors.nrows();
            let starts: Vec<usize> = (0..n).step_by(BLOCK).collect();
            let parts: Vec<Vec<C>> = starts
                .par_iter()
                .map(|&start| {
                    let h = enc.block(taps, vectors, start, BLOCK.min(n - start))?;
                    Ok((0..h.nrows())
                        .map(|v| {
                            (0..h.ncols())
                                .filter(|&i| h[(v, i)] > 0.0)
                                .fold(C::ZERO, |c, i| c.with_bit(i))
                        })
                        .collect())
                })
                .collect::<Result<_, CodesError>>()?;
            Ok(parts.concat())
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

    fn taps(&self, values: &[f64], vectors: MatRef<'_, f64>) -> Result<ShapeBasis, CodesError> {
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
        Ok(ShapeBasis { taps, wks_t })
    }

    /// The pre-activations of rows `start .. start + n` (`n × r`).
    fn block(
        &self,
        basis: &ShapeBasis,
        vectors: MatRef<'_, f64>,
        start: usize,
        n: usize,
    ) -> Result<Mat<f32>, CodesError> {
        let m = self.bases;
        let taps = &basis.taps;
        let e = basis.wks_t.as_ref().map_or(0, |w| w.ncols());
        // 1. G = Φ² B, column by column (and Φ² kept for the WKS block when there is one).
        let mut g = Mat::<f32>::zeros(n, m + e);
        let mut p2 = vec![0.0f32; n];
        let mut phi2 = Mat::<f32>::zeros(if e > 0 { n } else { 0 }, taps.len());
        for (k, tap) in taps.iter().enumerate() {
            let col = vectors.col(k).subrows(start, n);
            for (p, x) in p2.iter_mut().zip(col.iter()) {
                let f = *x as f32;
                *p = f * f;
            }
            if e > 0 {
                phi2.col_mut(k)
                    .try_as_col_major_mut()
                    .expect("owned column")
                    .as_slice_mut()
                    .copy_from_slice(&p2);
            }
            let first = usize::from(tap.first);
            for (j, w) in tap.weights.iter().enumerate() {
                if *w == 0.0 || first + j >= m {
                    continue;
                }
                let gcol = g
                    .col_mut(first + j)
                    .try_as_col_major_mut()
                    .expect("owned column");
                for (gv, p) in gcol.as_slice_mut().iter_mut().zip(&p2) {
                    *gv += w * p;
                }
            }
        }
        // 2. Row L2 normalisation and z-score.
        let mut norm2 = vec![0.0f32; n];
        for j in 0..m {
            let c = g.col(j).try_as_col_major().expect("owned column");
            for (s, v) in norm2.iter_mut().zip(c.as_slice()) {
                *s += v * v;
            }
        }
        if norm2.iter().any(|v| !v.is_finite()) {
            return Err(lbssd_core::Error::NonFinite.into());
        }
        let inv: Vec<f32> = norm2
            .iter()
            .map(|&v| if v > 0.0 { 1.0 / v.sqrt() } else { 0.0 })
            .collect();
        // The WKS block (format v2): `Φ² · Wᵀ` into columns `m .. m + E`, not L2-normalised
        // (as in the core's `input_vector`).
        if let Some(wt) = &basis.wks_t {
            matmul(
                g.as_mut().submatrix_mut(0, m, n, e),
                Accum::Replace,
                phi2.as_ref(),
                wt.as_ref(),
                1.0,
                Par::Seq,
            );
            for j in m..m + e {
                let c = g.col(j).try_as_col_major().expect("owned column");
                if c.as_slice().iter().any(|v| !v.is_finite()) {
                    return Err(lbssd_core::Error::NonFinite.into());
                }
            }
        }
        for j in 0..m {
            let c = g.col_mut(j).try_as_col_major_mut().expect("owned column");
            for (v, s) in c.as_slice_mut().iter_mut().zip(&inv) {
                *v *= s;
            }
        }
        for j in 0..m + e {
            let (mu, k) = self
                .zscore
                .as_ref()
                .map_or((0.0, 1.0), |(mean, inv_std)| (mean[j], inv_std[j]));
            let c = g.col_mut(j).try_as_col_major_mut().expect("owned column");
            for v in c.as_slice_mut().iter_mut() {
                *v = (*v - mu) * k;
            }
        }
        // 3. The layers.
        let mut h = g;
        let last = self.layers.len().saturating_sub(1);
        for (index, layer) in self.layers.iter().enumerate() {
            let outputs = layer.wt.ncols();
            let mut next = Mat::<f32>::zeros(n, outputs);
            for (o, b) in layer.bias.iter().enumerate() {
                next.col_mut(o).fill(*b);
            }
            matmul(
                next.as_mut(),
                Accum::Add,
                h.as_ref(),
                layer.wt.as_ref(),
                1.0,
                Par::Seq,
            );
            if index < last {
                for o in 0..outputs {
                    let c = next
                        .col_mut(o)
                        .try_as_col_major_mut()
                        .expect("owned column");
                    activate(layer.activation, c.as_slice_mut());
                }
            }
            h = next;
        }
        Ok(h)
    }
}

/// Encodes a shape with a host model through the batched encoder (the model is exported to
/// bytes first, so exactly what a model file holds is used). What `lbssd encode` and
/// `lbssd match` run.
///
/// # Errors
/// As [`BatchEncoder::encode`]; the export's format errors as [`CodesError::Invalid`].
pub fn encode_with(
    model: &crate::export::TrainedModel,
    values: &[f64],
    vectors: MatRef<'_, f64>,
) -> Result<Codes, CodesError> {
    let bytes = model.to_bytes().map_err(|e| CodesError::Invalid {
        path: std::path::PathBuf::from("<model>"),
        what: e.to_string(),
    })?;
    BatchEncoder::from_bytes(&bytes)?.encode(values, vectors)
}

/// Applies a nonlinearity in place.
fn activate(act: Activation, v: &mut [f32]) {
    match act {
        Activation::Identity => {}
        Activation::Relu => v.iter_mut().for_each(|x| *x = x.max(0.0)),
        Activation::Tanh => v.iter_mut().for_each(|x| *x = tanh(*x)),
    }
}

/// `tanh` in `f32`, branch-free so loops over it vectorise: `(1 − e)/(1 + e)` with
/// `e = exp(−2|x|)` from a degree-7 polynomial of `2^f`, and the odd Taylor series below
/// `|x| < 1/16` where `1 − e` would cancel. Within a few ulps of `libm::tanhf` (tested).
#[inline(always)]
pub fn tanh(x: f32) -> f32 {
    let a = x.abs().min(9.0); // tanh(9) rounds to 1 in f32
                              // exp(-2a) = 2^t, t = -2a·log2(e) in [-26, 0].
    let t = -2.0 * core::f32::consts::LOG2_E * a;
    let n = t.round();
    let f = t - n; // [-0.5, 0.5]
    let y = f * core::f32::consts::LN_2;
    // e^y, Taylor to degree 7 (error < 1e-8 relative on |y| ≤ 0.35).
    let p = 1.0
        + y * (1.0
            + y * (0.5
                + y * (1.0 / 6.0
                    + y * (1.0 / 24.0
                        + y * (1.0 / 120.0 + y * (1.0 / 720.0 + y * (1.0 / 5040.0)))))));
    let scale = f32::from_bits(((n as i32 + 127) as u32) << 23);
    let e = p * scale;
    let big = (1.0 - e) / (1.0 + e);
    let a2 = a * a;
    let small = a * (1.0 + a2 * (-1.0 / 3.0 + a2 * (2.0 / 15.0 + a2 * (-17.0 / 315.0))));
    let r = if a < 0.0625 { small } else { big };
    r.copysign(x)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::export::TrainedModel;
    use crate::nn::{Act, Mlp, SplitMix};

    #[test]
    fn tanh_is_within_a_few_ulps_of_libm() {
        let mut worst = 0.0f32;
        for i in -200_000..=200_000 {
            let x = i as f32 * 1e-4; // [-20, 20]
            let want = libm_tanh(x);
            let got = tanh(x);
            let ulp = (want.abs().max(f32::MIN_POSITIVE) * f32::EPSILON).max(1e-30);
            worst = worst.max((got - want).abs() / ulp);
            assert_eq!(got.is_sign_negative(), x.is_sign_negative(), "{x}");
        }
        assert!(worst < 8.0, "worst {worst} ulp");
        assert_eq!(tanh(0.0), 0.0);
        assert_eq!(tanh(40.0), 1.0);
        assert_eq!(tanh(-40.0), -1.0);
    }

    fn libm_tanh(x: f32) -> f32 {
        (x as f64).tanh() as f32
    }

    #[test]
    fn batched_bits_agree_with_the_core_encoder_on_the_full_size_model() {
        // The 150-100-80-64 network on 300 eigenpairs with z-scored inputs, on a random spectrum.
        let mut rng = SplitMix(3);
        let (n, s, m) = (3000, 300, 150);
        let values: Vec<f64> = (0..s).map(|k| 4.6 + 12.0 * k as f64).collect();
        let vectors = Mat::from_fn(n, s, |_, _| rng.normal() * 0.02);
        let spacing = (values[s - 1] as f32) / (m as f32 - 3.0);
        let model = TrainedModel {
            eigenpairs: s,
            spline: lbssd_core::SplineTable {
                bases: m as u16,
                origin: -3.0 * spacing,
                spacing,
            },
            zscore: Some((vec![0.08; m], vec![14.0; m])),
            wks_energies: None,
            mlp: Mlp::new(&[m, 100, 80, 64], Act::Tanh, 11),
        };
        let bytes = model.to_bytes().unwrap();
        let exact = Codes::encode(&bytes, &values, vectors.as_ref()).unwrap();
        let enc = BatchEncoder::from_bytes(&bytes).unwrap();
        let fast = enc.encode(&values, vectors.as_ref()).unwrap();
        let (Codes::B64(a), Codes::B64(b)) = (&exact, &fast) else {
            panic!("64-bit codes")
        };
        let differing: u32 = a.iter().zip(b).map(|(x, y)| (x ^ y).count_ones()).sum();
        let total = (n * 64) as f64;
        assert!(
            f64::from(differing) / total < 1e-3,
            "{differing} of {total} bits differ"
        );
        // Bits are the signs of the pre-activations, which are close to the core's outputs.
        let h = enc.pre_activations(&values, vectors.as_ref()).unwrap();
        let core = lbssd_core::Model::from_bytes(&bytes).unwrap();
        let eig: Vec<f32> = values.iter().map(|v| *v as f32).collect();
        let mut taps = vec![SplineTap::default(); s];
        core.spectrum_basis(&eig, &mut taps).unwrap();
        let mut out = [0.0f32; 64];
        for v in (0..n).step_by(97) {
            let row: Vec<f32> = (0..s).map(|k| vectors[(v, k)] as f32).collect();
            core.forward(taps.as_slice(), &row, &mut out).unwrap();
            for i in 0..64 {
                // forward applies tanh to the last layer; compare through it.
                assert!(
                    (tanh(h[(v, i)]) - out[i]).abs() < 1e-3,
                    "vertex {v} bit {i}"
                );
            }
        }
    }

    #[test]
    fn batched_bits_agree_with_the_core_on_a_wks_model() {
        // The default recipe's input block: 150 bases followed by 100 WKS energies (format v2).
        let mut rng = SplitMix(9);
        let (n, s, m, e) = (2000, 300, 150, 100);
        let values: Vec<f64> = (0..s).map(|k| 4.6 + 12.0 * k as f64).collect();
        let vectors = Mat::from_fn(n, s, |_, _| rng.normal() * 0.02);
        let spacing = (values[s - 1] as f32) / (m as f32 - 3.0);
        let mut mean = vec![0.08f32; m];
        let mut inv_std = vec![14.0f32; m];
        mean.extend(std::iter::repeat_n(4e-4, e));
        inv_std.extend(std::iter::repeat_n(2500.0, e));
        let model = TrainedModel {
            eigenpairs: s,
            spline: lbssd_core::SplineTable {
                bases: m as u16,
                origin: -3.0 * spacing,
                spacing,
            },
            zscore: Some((mean, inv_std)),
            wks_energies: Some(e as u16),
            mlp: Mlp::new(&[m + e, 100, 80, 32], Act::Tanh, 13),
        };
        let bytes = model.to_bytes().unwrap();
        let exact = Codes::encode(&bytes, &values, vectors.as_ref()).unwrap();
        let fast = BatchEncoder::from_bytes(&bytes)
            .unwrap()
            .encode(&values, vectors.as_ref())
            .unwrap();
        let (Codes::B32(a), Codes::B32(b)) = (&exact, &fast) else {
            panic!("32-bit codes")
        };
        // Not all codes equal: the WKS inputs must move the bits (a zero WKS would pass trivially).
        assert!(a.iter().collect::<std::collections::HashSet<_>>().len() > n / 2);
        let differing: u32 = a.iter().zip(b).map(|(x, y)| (x ^ y).count_ones()).sum();
        assert!(
            f64::from(differing) / ((n * 32) as f64) < 1e-3,
            "{differing} of {} bits differ",
            n * 32
        );
    }

    #[test]
    fn every_width_and_bad_input() {
        let mut rng = SplitMix(5);
        for bits in [16, 32, 128] {
            let model = TrainedModel {
                eigenpairs: 20,
                spline: lbssd_core::SplineTable {
                    bases: 10,
                    origin: -15.0,
                    spacing: 5.0,
                },
                zscore: None,
                wks_energies: None,
                mlp: Mlp::new(&[10, 16, bits], Act::Tanh, bits as u64),
            };
            let values: Vec<f64> = (0..25).map(|k| 1.5 * k as f64).collect();
            let vectors = Mat::from_fn(2500, 25, |_, _| rng.normal());
            let bytes = model.to_bytes().unwrap();
            let enc = BatchEncoder::from_bytes(&bytes).unwrap();
            let fast = enc.encode(&values, vectors.as_ref()).unwrap();
            let exact = Codes::encode(&bytes, &values, vectors.as_ref()).unwrap();
            assert_eq!((fast.bits(), fast.len()), (bits, 2500));
            let (fb, eb) = (fast.to_bytes(), exact.to_bytes());
            let differing: u32 = fb.iter().zip(&eb).map(|(a, b)| (a ^ b).count_ones()).sum();
            assert!(
                f64::from(differing) < 1e-3 * (2500 * bits) as f64,
                "{differing} bits differ at {bits} bits"
            );
            let mut bad = vectors.clone();
            bad[(7, 3)] = f64::NAN;
            assert!(enc.encode(&values, bad.as_ref()).is_err());
            assert!(matches!(
                enc.encode(&values[..5], vectors.as_ref()),
                Err(CodesError::TooFewEigenpairs {
                    needed: 20,
                    found: 5
                })
            ));
        }
    }
}
