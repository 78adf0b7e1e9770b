//! The encoder: eigenvector row → input vector (geometry vector, Eq. 5, then the optional WKS
//! block) → MLP (Eqs. 6–7) → sign bits (Eq. 8).
//!
//! # Inputs
//! - `eigenvalues`: the shape's first `s` eigenvalues of `L φ = λ M φ` on the **unit-area** shape
//!   (`L` the positive semi-definite cotangent stiffness, `M` the lumped mass), ascending.
//! - `row`: the `s` entries `φ_1(x) … φ_s(x)` of one vertex, from **M-orthonormal** eigenvectors
//!   (`Φᵀ M Φ = I` on the unit-area shape). Only squares `φ_k(x)²` are used, so the eigenvectors'
//!   signs do not matter. A batch is row-major: vertex `v`'s row is `rows[v·s .. (v+1)·s]`.
//!
//! # Per-shape precomputation
//! [`Model::shape_basis`] turns the eigenvalues into a [`ShapeBasis`]: the spline taps (`s` ×
//! [`SplineTap`], 20 bytes each: 6,000 bytes for `s = 300`) and, for a model with a WKS block,
//! the WKS weights (`E × s` `f32`, [`Model::wks_weights_len`]: 120,000 bytes for `E = 100`,
//! `s = 300`), both in caller-provided buffers. A model without a WKS block needs only the taps,
//! so a `&[SplineTap]` converts into a `ShapeBasis` (the version-1 API, [`Model::spectrum_basis`]).
//! Where the WKS table does not fit, [`Model::shape_basis_streamed`] keeps `s + E` `f64`
//! instead ([`crate::WksStream`]) and gives the same descriptors, at one `f64` `exp` per WKS
//! weight and vertex.
//!
//! # Int8 layers
//! An int8 layer ([`crate::Weights::Int8`]) also quantises its input, per vector, to `i16`:
//! `x_i ≈ sx · p_i` with `sx = max_i |x_i| / 32767` and `p_i = round(x_i / sx)` (halves away
//! from zero; all zeros when `x = 0`), so each multiply-add is an exact integer `q_oi · p_i`
//! (`i32`; `127 · 32767 · 256 < 2³¹`), and output `o` is
//! `bias_o + (scale_o · sx) · Σ_i q_oi p_i` in `f32`. The integer part is exact and the float
//! part is plain IEEE single precision, so every target computes the same bits. On a Cortex-M4
//! this is a byte load, a halfword load and an integer `mla` per weight instead of a float
//! multiply-add, and the weights take a quarter of the flash.
//!
//! # Memory
//! Encoding uses two stack arrays of [`MAX_WIDTH`] `f32` (2 KiB) plus a few words, and an int8
//! layer one more array of [`MAX_WIDTH`] `i16` (512 bytes); no heap, no statics. Worst-case
//! stack of [`Model::encode`] / [`Model::forward`] on `thumbv7em-none-eabihf` (release) for an
//! `f32` model: about 2.3 KiB — a 2,112-byte frame holding the two arrays, 128 bytes for the
//! layer loop, and at most 64 bytes in the geometry vector and the `libm` leaves (frame sizes
//! read from the compiler's assembly; the firmware simulation paints the stack to confirm). It
//! does not depend on the model's size. The WKS values are computed straight into the input
//! array and need no more stack. The caller provides the [`ShapeBasis`] buffers (above) and the
//! row (`s` × 4 bytes).

use crate::code::Code;
use crate::error::{Error, Result};
use crate::model::{Layer, Model, Normalization, Weights, MAX_WIDTH};
use crate::spline::SplineTap;
use crate::wks::{wks_vector, WksStream};

/// A shape's per-vertex-independent precomputation: what [`Model::encode`] needs besides a row.
///
/// Build it with [`Model::shape_basis`]. For a model without a WKS block, `wks` is empty and a
/// `&[SplineTap]` (from [`Model::spectrum_basis`]) converts into a `ShapeBasis`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ShapeBasis<'t> {
    /// The spline taps of the `s` eigenvalues.
    pub taps: &'t [SplineTap],
    /// The WKS weights, `E × s` energy-major ([`crate::WksBlock::weights`]); empty without a
    /// WKS block or when `wks_stream` is set.
    pub wks: &'t [f32],
    /// The WKS weights in streamed form ([`crate::WksBlock::stream`], from
    /// [`Model::shape_basis_streamed`]): used instead of `wks` when set (then `wks` must be
    /// empty). The encoder's bits are the same either way.
    pub wks_stream: Option<WksStream<'t>>,
}

impl<'t> From<&'t [SplineTap]> for ShapeBasis<'t> {
    fn from(taps: &'t [SplineTap]) -> Self {
        ShapeBasis {
            taps,
            wks: &[],
            wks_stream: None,
        }
    }
}

impl<'t> From<&'t mut [SplineTap]> for ShapeBasis<'t> {
    fn from(taps: &'t mut [SplineTap]) -> Self {
        ShapeBasis {
            taps,
            wks: &[],
            wks_stream: None,
        }
    }
}

impl<'t, const N: usize> From<&'t [SplineTap; N]> for ShapeBasis<'t> {
    fn from(taps: &'t [SplineTap; N]) -> Self {
        ShapeBasis {
            taps,
            wks: &[],
            wks_stream: None,
        }
    }
}

impl<'t> From<&ShapeBasis<'t>> for ShapeBasis<'t> {
    fn from(b: &ShapeBasis<'t>) -> Self {
        *b
    }
}

impl Model<'_> {
    /// The spline taps of the shape's `s` eigenvalues, written into `out` (see
    /// [`crate::SplineTable::taps`]). For a model with a WKS block use [`Model::shape_basis`].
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

    /// Number of `f32` the WKS weights of one shape take (`E · s`; 0 without a WKS block): the
    /// smallest `wks` buffer [`Model::shape_basis`] accepts.
    pub fn wks_weights_len(&self) -> usize {
        self.wks_energies() * self.eigenpairs()
    }

    /// The per-shape precomputation: spline taps into `taps` (`s` values) and, for a model with a
    /// WKS block, the WKS weights into `wks` (at least [`Model::wks_weights_len`] values; may be
    /// empty otherwise).
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] when `eigenvalues.len() != s`; [`Error::CapacityExceeded`]
    /// when a buffer is too small; [`Error::NonFinite`] for a NaN or infinite eigenvalue;
    /// [`Error::DegenerateSpectrum`] when the eigenvalues cannot define the WKS.
    pub fn shape_basis<'o>(
        &self,
        eigenvalues: &[f32],
        taps: &'o mut [SplineTap],
        wks: &'o mut [f32],
    ) -> Result<ShapeBasis<'o>> {
        let taps = self.spectrum_basis(eigenvalues, taps)?;
        let wks: &'o [f32] = match self.wks() {
            Some(block) => block.weights(eigenvalues, wks)?,
            None => &[],
        };
        Ok(ShapeBasis {
            taps,
            wks,
            wks_stream: None,
        })
    }

    /// [`Model::shape_basis`] for targets without room for the `E × s` WKS table (a
    /// microcontroller: 120,000 bytes at `E = 100`, `s = 300`): the WKS weights in streamed form
    /// ([`crate::WksBlock::stream`]), with `state` holding at least
    /// [`Model::wks_stream_len`] `f64` (`s + E`; 3,200 bytes at `E = 100`, `s = 300`; may be
    /// empty for a model without a WKS block). Descriptors are bit-identical to those of
    /// [`Model::shape_basis`]; encoding a vertex then costs `E · s` more `f64` `exp` calls.
    ///
    /// # Errors
    /// As [`Model::shape_basis`], with [`Error::CapacityExceeded`] for a short `state`.
    pub fn shape_basis_streamed<'o>(
        &self,
        eigenvalues: &'o [f32],
        taps: &'o mut [SplineTap],
        state: &'o mut [f64],
    ) -> Result<ShapeBasis<'o>> {
        let taps = self.spectrum_basis(eigenvalues, taps)?;
        let wks_stream = match self.wks() {
            Some(block) => Some(block.stream(eigenvalues, state)?),
            None => None,
        };
        Ok(ShapeBasis {
            taps,
            wks: &[],
            wks_stream,
        })
    }

    /// Number of `f64` the streamed WKS state of one shape takes (`s + E`; 0 without a WKS
    /// block): the smallest `state` [`Model::shape_basis_streamed`] accepts.
    pub fn wks_stream_len(&self) -> usize {
        match self.wks() {
            Some(_) => self.eigenpairs() + self.wks_energies(),
            None => 0,
        }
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

    /// The network's input vector before normalisation, `m + E` values written to the start of
    /// `out`: the L2-normalised geometry vector ([`Model::geometry_vector`]) followed by the `E`
    /// WKS values ([`crate::wks`]) when the model has a WKS block; returns them.
    ///
    /// # Errors
    /// As [`Model::geometry_vector`]; [`Error::DimensionMismatch`] when `basis.wks` does not hold
    /// [`Model::wks_weights_len`] values; [`Error::CapacityExceeded`] when `out.len() < m + E`.
    pub fn input_vector<'t, 'o>(
        &self,
        basis: impl Into<ShapeBasis<'t>>,
        row: &[f32],
        out: &'o mut [f32],
    ) -> Result<&'o mut [f32]> {
        let basis = basis.into();
        let width = self.input_width();
        let capacity = out.len();
        let x = out.get_mut(..width).ok_or(Error::CapacityExceeded {
            capacity,
            needed: width,
        })?;
        let expected = self.wks_weights_len();
        let found = match &basis.wks_stream {
            // A stream must be for this model's E and s (`vector` checks each), with no table.
            Some(st) if basis.wks.is_empty() => st.energies() * st.eigenpairs(),
            Some(_) => {
                return Err(Error::DimensionMismatch {
                    expected: 0,
                    found: basis.wks.len(),
                })
            }
            None => basis.wks.len(),
        };
        if found != expected {
            return Err(Error::DimensionMismatch { expected, found });
        }
        let m = self.geometry_vector(basis.taps, row, x)?.len();
        if let Some(tail) = x.get_mut(m..) {
            if !tail.is_empty() {
                match &basis.wks_stream {
                    Some(st) => st.vector(row, tail)?,
                    None => wks_vector(basis.wks, row, tail)?,
                }
            }
        }
        Ok(x)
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
        basis: ShapeBasis<'_>,
        row: &[f32],
        a: &mut [f32; MAX_WIDTH],
        b: &mut [f32; MAX_WIDTH],
    ) -> Result<usize> {
        let width = self.input_vector(basis, row, a)?.len();
        if let Normalization::ZScore { mean, inv_std } = self.normalization() {
            for ((x, mu), k) in a
                .iter_mut()
                .take(width)
                .zip(mean.iter())
                .zip(inv_std.iter())
            {
                *x = (*x - mu) * k;
            }
        }
        let layers = self.layers();
        let last = layers.len().saturating_sub(1);
        for (index, layer) in layers.iter().enumerate() {
            match layer.weights {
                Weights::F32(_) => dense(layer, a, b)?,
                Weights::Int8 { .. } => dense_int8(layer, a, b)?,
            }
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

    /// The network's real-valued output `h^K = F_K(x)` (Eq. 7, after the last activation) for the
    /// vertex's input vector `x`, `r` values written to the start of `out`; returns them. Bits are
    /// `h_i > 0`.
    ///
    /// # Errors
    /// As [`Model::input_vector`]; [`Error::CapacityExceeded`] when `out.len() < r`.
    pub fn forward<'t, 'o>(
        &self,
        basis: impl Into<ShapeBasis<'t>>,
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
        self.pre_activation(basis.into(), row, &mut a, &mut b)?;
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
    /// `basis` is the shape's [`ShapeBasis`] (or, for a model without a WKS block, its taps).
    /// `C` must have `C::BITS == r` (`u16` for a 16-bit model, `u32`, `u64`, `[u64; 2..=4]`).
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] when `C::BITS != r`, and the errors of
    /// [`Model::input_vector`].
    pub fn encode<'t, C: Code>(&self, basis: impl Into<ShapeBasis<'t>>, row: &[f32]) -> Result<C> {
        if C::BITS != self.bits() {
            return Err(Error::DimensionMismatch {
                expected: self.bits(),
                found: C::BITS,
            });
        }
        let mut a = [0.0f32; MAX_WIDTH];
        let mut b = [0.0f32; MAX_WIDTH];
        let r = self.pre_activation(basis.into(), row, &mut a, &mut b)?;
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
    pub fn encode_rows<'t, C: Code>(
        &self,
        basis: impl Into<ShapeBasis<'t>>,
        rows: &[f32],
        out: &mut [C],
    ) -> Result<()> {
        let basis = basis.into();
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
            *code = self.encode(basis, row)?;
        }
        Ok(())
    }
}

/// `y = W x + b` for one `f32` layer, `x = a[..inputs]`, `y = b[..outputs]` (pre-activation).
///
/// Two rows at a time, so each `x_i` is loaded once for two outputs (on a Cortex-M4 about 3.5
/// instead of 5 instructions per multiply-add). Each output is still summed alone and in input
/// order, `bias + w_0 x_0 + w_1 x_1 + …`, so the result is the same to the last bit.
#[inline]
fn dense(layer: &Layer<'_>, x: &[f32; MAX_WIDTH], y: &mut [f32; MAX_WIDTH]) -> Result<()> {
    let inputs = usize::from(layer.inputs);
    let outputs = usize::from(layer.outputs);
    let Weights::F32(weights) = layer.weights else {
        return Err(Error::InvalidModel("f32 path given int8 weights"));
    };
    let x = x.get(..inputs).ok_or(Error::CapacityExceeded {
        capacity: MAX_WIDTH,
        needed: inputs,
    })?;
    let y = y.get_mut(..outputs).ok_or(Error::CapacityExceeded {
        capacity: MAX_WIDTH,
        needed: outputs,
    })?;
    let (words, _) = weights.bytes().as_chunks::<4>();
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

/// Rounds to the nearest integer, halves away from zero, saturating (no `std` needed).
#[inline(always)]
fn round_i16(v: f32) -> i16 {
    (if v >= 0.0 { v + 0.5 } else { v - 0.5 }) as i16
}

/// `y = bias + scale · sx · (Q p)` for one int8 layer (see the module docs), `x = a[..inputs]`.
///
/// Two rows at a time like [`dense`], so each `p_i` is loaded once for two outputs.
#[inline]
fn dense_int8(layer: &Layer<'_>, x: &[f32; MAX_WIDTH], y: &mut [f32; MAX_WIDTH]) -> Result<()> {
    let inputs = usize::from(layer.inputs);
    let outputs = usize::from(layer.outputs);
    let Weights::Int8 { scales, values } = layer.weights else {
        return Err(Error::InvalidModel("int8 path given f32 weights"));
    };
    let x = x.get(..inputs).ok_or(Error::CapacityExceeded {
        capacity: MAX_WIDTH,
        needed: inputs,
    })?;
    let amax = x.iter().fold(0.0f32, |m, v| m.max(v.abs()));
    let (sx, inv) = if amax > 0.0 {
        (amax / 32767.0, 32767.0 / amax)
    } else {
        (0.0, 0.0)
    };
    let mut p = [0i16; MAX_WIDTH];
    for (pi, xi) in p.iter_mut().zip(x) {
        *pi = round_i16(xi * inv);
    }
    let p = p.get(..inputs).ok_or(Error::CapacityExceeded {
        capacity: MAX_WIDTH,
        needed: inputs,
    })?;
    let y = y.get_mut(..outputs).ok_or(Error::CapacityExceeded {
        capacity: MAX_WIDTH,
        needed: outputs,
    })?;
    // A validated layer has `outputs × inputs` values, `outputs` scales and biases.
    let row_pairs = values.bytes().chunks_exact(2 * inputs.max(1));
    let last_row = row_pairs.remainder();
    let (y_pairs, y_last) = y.as_chunks_mut::<2>();
    let mut bias = layer.bias.iter();
    let mut scale = scales.iter();
    let q = |b: &u8| i32::from(i8::from_le_bytes([*b]));
    for (yp, rows) in y_pairs.iter_mut().zip(row_pairs) {
        let (r0, r1) = rows.split_at(inputs);
        let (mut a0, mut a1) = (0i32, 0i32);
        for ((q0, q1), &pi) in r0.iter().zip(r1).zip(p) {
            a0 += q(q0) * i32::from(pi);
            a1 += q(q1) * i32::from(pi);
        }
        let (b0, b1) = (bias.next().unwrap_or(0.0), bias.next().unwrap_or(0.0));
        let (s0, s1) = (scale.next().unwrap_or(0.0), scale.next().unwrap_or(0.0));
        *yp = [b0 + (s0 * sx) * a0 as f32, b1 + (s1 * sx) * a1 as f32];
    }
    if let Some(yo) = y_last.first_mut() {
        let acc: i32 = last_row
            .iter()
            .zip(p)
            .map(|(qv, &pi)| q(qv) * i32::from(pi))
            .sum();
        let (b0, s0) = (bias.next().unwrap_or(0.0), scale.next().unwrap_or(0.0));
        *yo = b0 + (s0 * sx) * acc as f32;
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
                weights: F32Le::new(&wb).unwrap().into(),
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
