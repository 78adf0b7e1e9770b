//! The encoder: eigenvector row → geometry vector (Eq. 5) → MLP (Eqs. 6–7) → sign bits (Eq. 8).
//!
//! # Inputs
//! - `eigenvalues`: the shape's first `s` eigenvalues of `L φ = λ M φ` on the **unit-area** shape
//!   (`L` the positive semi-definite cotangent stiffness, `M` the lumped mass), ascending.
//! - `row`: the `s` entries `φ_1(x) … φ_s(x)` of one vertex, from **M-orthonormal** eigenvectors
//!   (`Φᵀ M Φ = I` on the unit-area shape). Only squares `φ_k(x)²` are used, so the eigenvectors'
//!   signs do not matter. A batch is row-major: vertex `v`'s row is `rows[v·s .. (v+1)·s]`.
//!
//! # Memory
//! Encoding uses two stack arrays of [`MAX_WIDTH`] `f32` (2 KiB) plus a few words; no heap, no
//! statics. Worst-case stack of [`Model::encode`] / [`Model::forward`] on `thumbv7em-none-eabihf`
//! (release): about 2.3 KiB — a 2,112-byte frame holding the two arrays, 128 bytes for the layer
//! loop, and at most 64 bytes in the geometry vector and the `libm` leaves (frame sizes read from
//! the compiler's assembly; the firmware simulation paints the stack to confirm). It does not
//! depend on the model's size. The caller provides the per-shape taps (`s` × [`SplineTap`],
//! 20 bytes each: 6,000 bytes for s = 300) and the row (`s` × 4 bytes).

use crate::code::Code;
use crate::error::{Error, Result};
use crate::model::{Layer, Model, Normalization, MAX_WIDTH};
use crate::spline::SplineTap;

impl Model<'_> {
    /// The per-shape precomputation: the spline taps of the shape's `s` eigenvalues, written into
    /// `out` (see [`crate::SplineTable::taps`]).
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] when `eigenvalues.len() != s`; [`Error::CapacityExceeded`]
    /// when `out.len() < s`; [`Error::NonFinite`] for a NaN or infinite eigenvalue.
    pub fn spectrum_basis<'o>(
        &self,
        eigenvalues: &[f32],
        out: &'o mut [SplineTap],
    ) -> Result<&'o [SplineTap]> {
        if eigenvalues.len() != self.eigenpairs() {
            return Err(Error::DimensionMismatch {
                expected: self.eigenpairs(),
                found: eigenvalues.len(),
            });
        }
        self.spline().taps(eigenvalues, out)
    }

    /// The L2-normalised geometry vector `g(x) = Σ_k b(λ_k) φ_k(x)²` (Eq. 5), `m` values written to
    /// the start of `out`; returns them. No input normalisation is applied here. A zero vector
    /// (possible only for an all-zero row) is returned as zeros.
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] when `taps` or `row` do not hold `s` values or a tap points
    /// outside the `m` bases; [`Error::CapacityExceeded`] when `out.len() < m`;
    /// [`Error::NonFinite`] when `row` holds NaN or infinity (or values whose squares overflow).
    pub fn geometry_vector<'o>(
        &self,
        taps: &[SplineTap],
        row: &[f32],
        out: &'o mut [f32],
    ) -> Result<&'o mut [f32]> {
        let m = usize::from(self.spline().bases);
        let capacity = out.len();
        let g = out.get_mut(..m).ok_or(Error::CapacityExceeded {
            capacity,
            needed: m,
        })?;
        self.check_row(taps, row)?;
        g.fill(0.0);
        for (tap, &phi) in taps.iter().zip(row) {
            let p2 = phi * phi;
            let first = usize::from(tap.first);
            let window = g
                .get_mut(first..first + 4)
                .ok_or(Error::DimensionMismatch {
                    expected: m,
                    found: first + 4,
                })?;
            for (gj, w) in window.iter_mut().zip(tap.weights) {
                *gj += w * p2;
            }
        }
        let norm2: f32 = g.iter().map(|v| v * v).sum();
        if !norm2.is_finite() {
            return Err(Error::NonFinite);
        }
        if norm2 > 0.0 {
            let inv = 1.0 / libm::sqrtf(norm2);
            g.iter_mut().for_each(|v| *v *= inv);
        }
        Ok(g)
    }

    fn check_row(&self, taps: &[SplineTap], row: &[f32]) -> Result<()> {
        let s = self.eigenpairs();
        for len in [taps.len(), row.len()] {
            if len != s {
                return Err(Error::DimensionMismatch {
                    expected: s,
                    found: len,
                });
            }
        }
        Ok(())
    }

    /// Runs everything up to the last layer's pre-activation `s^K`. Returns its width (`r`); the
    /// values are in `a[..r]`.
    fn pre_activation(
        &self,
        taps: &[SplineTap],
        row: &[f32],
        a: &mut [f32; MAX_WIDTH],
        b: &mut [f32; MAX_WIDTH],
    ) -> Result<usize> {
        let m = self.geometry_vector(taps, row, a)?.len();
        if let Normalization::ZScore { mean, inv_std } = self.normalization() {
            for ((x, mu), k) in a.iter_mut().take(m).zip(mean.iter()).zip(inv_std.iter()) {
                *x = (*x - mu) * k;
            }
        }
        let layers = self.layers();
        let last = layers.len().saturating_sub(1);
        for (index, layer) in layers.iter().enumerate() {
            dense(layer, a, b)?;
            let outputs = usize::from(layer.outputs);
            if index < last {
                for v in b.iter_mut().take(outputs) {
                    *v = layer.activation.apply(*v);
                }
            }
            core::mem::swap(a, b);
        }
        Ok(self.bits())
    }

    /// The network's real-valued output `h^K = F_K(g(x))` (Eq. 7, after the last activation), `r`
    /// values written to the start of `out`; returns them. Bits are `h_i > 0`.
    ///
    /// # Errors
    /// As [`Model::geometry_vector`]; [`Error::CapacityExceeded`] when `out.len() < r`.
    pub fn forward<'o>(
        &self,
        taps: &[SplineTap],
        row: &[f32],
        out: &'o mut [f32],
    ) -> Result<&'o mut [f32]> {
        let r = self.bits();
        let capacity = out.len();
        let h = out.get_mut(..r).ok_or(Error::CapacityExceeded {
            capacity,
            needed: r,
        })?;
        let mut a = [0.0f32; MAX_WIDTH];
        let mut b = [0.0f32; MAX_WIDTH];
        self.pre_activation(taps, row, &mut a, &mut b)?;
        let act = self
            .layers()
            .last()
            .map(|l| l.activation)
            .ok_or(Error::InvalidModel("model has no layers"))?;
        for (hi, si) in h.iter_mut().zip(a.iter()) {
            *hi = act.apply(*si);
        }
        Ok(h)
    }

    /// Encodes one vertex: bit `i` of the result is 1 exactly when output unit `i`'s
    /// pre-activation is `> 0` (Eq. 8; see [`crate::code`] for the bit order).
    ///
    /// `C` must have `C::BITS == r` (`u16` for a 16-bit model, `u32`, `u64`, `[u64; 2..=4]`).
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] when `C::BITS != r`, and the errors of
    /// [`Model::geometry_vector`].
    pub fn encode<C: Code>(&self, taps: &[SplineTap], row: &[f32]) -> Result<C> {
        if C::BITS != self.bits() {
            return Err(Error::DimensionMismatch {
                expected: self.bits(),
                found: C::BITS,
            });
        }
        let mut a = [0.0f32; MAX_WIDTH];
        let mut b = [0.0f32; MAX_WIDTH];
        let r = self.pre_activation(taps, row, &mut a, &mut b)?;
        Ok(a.iter()
            .take(r)
            .enumerate()
            .filter(|(_, v)| **v > 0.0)
            .fold(C::ZERO, |c, (i, _)| c.with_bit(i)))
    }

    /// Encodes a batch: `rows` holds `out.len()` rows of `s` values, row-major.
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] when `rows.len() != out.len() · s` or `C::BITS != r`; the
    /// errors of [`Model::encode`] for the first bad row (earlier descriptors are written).
    pub fn encode_rows<C: Code>(
        &self,
        taps: &[SplineTap],
        rows: &[f32],
        out: &mut [C],
    ) -> Result<()> {
        let s = self.eigenpairs();
        let expected = out.len().checked_mul(s).ok_or(Error::CapacityExceeded {
            capacity: usize::MAX,
            needed: usize::MAX,
        })?;
        if rows.len() != expected {
            return Err(Error::DimensionMismatch {
                expected,
                found: rows.len(),
            });
        }
        for (code, row) in out.iter_mut().zip(rows.chunks_exact(s)) {
            *code = self.encode(taps, row)?;
        }
        Ok(())
    }
}

/// `y = W x + b` for one layer, `x = a[..inputs]`, `y = b[..outputs]` (pre-activation).
///
/// Two rows at a time, so each `x_i` is loaded once for two outputs (on a Cortex-M4 about 3.5
/// instead of 5 instructions per multiply-add). Each output is still summed alone and in input
/// order, `bias + w_0 x_0 + w_1 x_1 + …`, so the result is the same to the last bit.
#[inline]
fn dense(layer: &Layer<'_>, x: &[f32; MAX_WIDTH], y: &mut [f32; MAX_WIDTH]) -> Result<()> {
    let inputs = usize::from(layer.inputs);
    let outputs = usize::from(layer.outputs);
    let x = x.get(..inputs).ok_or(Error::CapacityExceeded {
        capacity: MAX_WIDTH,
        needed: inputs,
    })?;
    let y = y.get_mut(..outputs).ok_or(Error::CapacityExceeded {
        capacity: MAX_WIDTH,
        needed: outputs,
    })?;
    let (words, _) = layer.weights.bytes().as_chunks::<4>();
    // A validated layer has `outputs × inputs` weights and `outputs` biases.
    let row_pairs = words.chunks_exact(2 * inputs.max(1));
    let last_row = row_pairs.remainder();
    let (y_pairs, y_last) = y.as_chunks_mut::<2>();
    let mut bias = layer.bias.iter();
    for (yp, rows) in y_pairs.iter_mut().zip(row_pairs) {
        let (r0, r1) = rows.split_at(inputs);
        let mut a0 = bias.next().unwrap_or(0.0);
        let mut a1 = bias.next().unwrap_or(0.0);
        for ((w0, w1), xi) in r0.iter().zip(r1).zip(x) {
            a0 += f32::from_le_bytes(*w0) * xi;
            a1 += f32::from_le_bytes(*w1) * xi;
        }
        *yp = [a0, a1];
    }
    if let Some(yo) = y_last.first_mut() {
        let mut acc = bias.next().unwrap_or(0.0);
        for (w, xi) in last_row.iter().zip(x) {
            acc += f32::from_le_bytes(*w) * xi;
        }
        *yo = acc;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Activation, F32Le};
    use std::vec::Vec;

    /// The one-row-at-a-time sum `bias + w_0 x_0 + w_1 x_1 + …` that `dense` must reproduce.
    fn dense_one_row(w: &[f32], b: &[f32], x: &[f32]) -> Vec<f32> {
        w.chunks_exact(x.len())
            .zip(b)
            .map(|(row, &bias)| {
                let mut acc = bias;
                for (wi, xi) in row.iter().zip(x) {
                    acc += wi * xi;
                }
                acc
            })
            .collect()
    }

    #[test]
    fn two_row_dense_is_bit_identical_to_one_row_sums() {
        let mut state = 0x1b55du64;
        let mut next = || {
            // splitmix64 → a float in [-2, 2) with varied magnitudes, so rounding matters.
            state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
            let mut z = state;
            z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
            z ^= z >> 31;
            ((z >> 40) as f32 / (1u64 << 24) as f32 * 4.0 - 2.0) * (1 + (z & 7)) as f32
        };
        for (inputs, outputs) in [
            (1u16, 1u16),
            (3, 2),
            (150, 100),
            (100, 80),
            (80, 64),
            (7, 5),
        ] {
            let (i, o) = (usize::from(inputs), usize::from(outputs));
            let w: Vec<f32> = (0..i * o).map(|_| next()).collect();
            let b: Vec<f32> = (0..o).map(|_| next()).collect();
            let mut x = [0.0f32; MAX_WIDTH];
            x.iter_mut().take(i).for_each(|v| *v = next());
            let wb: Vec<u8> = w.iter().flat_map(|v| v.to_le_bytes()).collect();
            let bb: Vec<u8> = b.iter().flat_map(|v| v.to_le_bytes()).collect();
            let layer = Layer {
                inputs,
                outputs,
                activation: Activation::Identity,
                weights: F32Le::new(&wb).unwrap(),
                bias: F32Le::new(&bb).unwrap(),
            };
            let mut y = [f32::NAN; MAX_WIDTH];
            dense(&layer, &x, &mut y).unwrap();
            let want = dense_one_row(&w, &b, &x[..i]);
            let got: Vec<u32> = y[..o].iter().map(|v| v.to_bits()).collect();
            let want: Vec<u32> = want.iter().map(|v| v.to_bits()).collect();
            assert_eq!(got, want, "{inputs} -> {outputs}");
        }
    }
}
