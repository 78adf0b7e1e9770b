//! Experimental int8 weights (issue item 6), measured here before any model-format change.
//!
//! Each layer's weights are stored as `i8` with one `f32` scale per row (output unit):
//! `w_oi ≈ scale_o · q_oi`, `scale_o = max_i |w_oi| / 127`. The biases, the spline table and the
//! z-score statistics stay `f32` and come from the ordinary model. To make the integer weights
//! pay off on a Cortex-M4, the layer input is quantised too, per vector, to `i16`:
//! `x_i ≈ sx · p_i`, `sx = max_i |x_i| / 32767`, so each multiply-add is an integer
//! `q · p` (load byte, load halfword, `mla`) and each output is
//! `bias_o + (scale_o · sx) · Σ_i q_oi p_i`. The sums fit `i32` (`127 · 32767 · 256 < 2^31`).
//! The integer part is exact and the float part is plain IEEE single precision, so the device and
//! the host compute the same bits.
//!
//! This is not (yet) part of the `.lbssd` format: the firmware carries the quantised arrays next
//! to the `f32` model to measure the trade-off (bits that differ from `f32`, matching quality,
//! flash, instructions).

use lbssd_core::{Activation, Model, Normalization, SplineTap, MAX_WIDTH};

/// One int8 layer, borrowed (from flash on the device).
#[derive(Clone, Copy, Debug)]
pub struct Int8Layer<'a> {
    /// Input width.
    pub inputs: u16,
    /// Output width.
    pub outputs: u16,
    /// The nonlinearity (as in the `f32` model).
    pub activation: Activation,
    /// `outputs × inputs` quantised weights, row-major.
    pub weights: &'a [i8],
    /// One scale per output row.
    pub scales: &'a [f32],
    /// `outputs` biases.
    pub bias: &'a [f32],
}

/// Why an int8 encode failed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Int8Error {
    /// `lbssd-core` rejected the inputs (taps, row).
    Core(lbssd_core::Error),
    /// The int8 layers do not fit the model (widths, array lengths, a 64-bit output).
    Shape,
}

impl From<lbssd_core::Error> for Int8Error {
    fn from(e: lbssd_core::Error) -> Self {
        Int8Error::Core(e)
    }
}

/// Rounds to the nearest integer, halves away from zero (no `std`, no `libm` needed).
#[inline(always)]
fn round_i16(v: f32) -> i16 {
    (if v >= 0.0 { v + 0.5 } else { v - 0.5 }) as i16
}

/// One layer: `y[..outputs] = bias + scale · sx · (Q p)` for the input `x[..inputs]`.
fn dense_int8(
    layer: &Int8Layer<'_>,
    x: &[f32; MAX_WIDTH],
    y: &mut [f32; MAX_WIDTH],
) -> Result<(), Int8Error> {
    let (n_in, n_out) = (usize::from(layer.inputs), usize::from(layer.outputs));
    let x = x.get(..n_in).ok_or(Int8Error::Shape)?;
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
    let p = p.get(..n_in).ok_or(Int8Error::Shape)?;
    let y = y.get_mut(..n_out).ok_or(Int8Error::Shape)?;
    // Two rows at a time, like the f32 encoder, so each p_i is loaded once for two outputs.
    let row_pairs = layer.weights.chunks_exact(2 * n_in.max(1));
    let last_row = row_pairs.remainder();
    let (y_pairs, y_last) = y.as_chunks_mut::<2>();
    let (s_pairs, s_last) = layer.scales.as_chunks::<2>();
    let (b_pairs, b_last) = layer.bias.as_chunks::<2>();
    for (((yp, rows), sp), bp) in y_pairs.iter_mut().zip(row_pairs).zip(s_pairs).zip(b_pairs) {
        let (r0, r1) = rows.split_at(n_in);
        let (mut a0, mut a1) = (0i32, 0i32);
        for ((&q0, &q1), &pi) in r0.iter().zip(r1).zip(p) {
            a0 += i32::from(q0) * i32::from(pi);
            a1 += i32::from(q1) * i32::from(pi);
        }
        *yp = [
            bp[0] + (sp[0] * sx) * a0 as f32,
            bp[1] + (sp[1] * sx) * a1 as f32,
        ];
    }
    if let (Some(yo), Some(scale), Some(bias)) =
        (y_last.first_mut(), s_last.first(), b_last.first())
    {
        let acc: i32 = last_row
            .iter()
            .zip(p)
            .map(|(&q, &pi)| i32::from(q) * i32::from(pi))
            .sum();
        *yo = bias + (scale * sx) * acc as f32;
    }
    Ok(())
}

/// Checks that `layers` can replace `model`'s layers.
fn check(model: &Model<'_>, layers: &[Int8Layer<'_>]) -> Result<(), Int8Error> {
    if layers.len() != model.layers().len() || model.bits() != 64 {
        return Err(Int8Error::Shape);
    }
    for (q, f) in layers.iter().zip(model.layers()) {
        let (i, o) = (usize::from(q.inputs), usize::from(q.outputs));
        if q.inputs != f.inputs
            || q.outputs != f.outputs
            || q.weights.len() != i * o
            || q.scales.len() != o
            || q.bias.len() != o
        {
            return Err(Int8Error::Shape);
        }
    }
    Ok(())
}

/// Encodes one vertex with the int8 layers: the geometry vector and z-score of `model`, then
/// `layers` in place of the model's `f32` layers; bit `i` is output `i`'s pre-activation `> 0`.
///
/// # Errors
/// [`Int8Error::Shape`] when `layers` do not match the model's widths or the model is not 64-bit;
/// [`Int8Error::Core`] for the errors of `Model::geometry_vector`.
pub fn encode_int8(
    model: &Model<'_>,
    layers: &[Int8Layer<'_>],
    taps: &[SplineTap],
    row: &[f32],
) -> Result<u64, Int8Error> {
    check(model, layers)?;
    let mut a = [0.0f32; MAX_WIDTH];
    let mut b = [0.0f32; MAX_WIDTH];
    let m = model.geometry_vector(taps, row, &mut a)?.len();
    if let Normalization::ZScore { mean, inv_std } = model.normalization() {
        for ((x, mu), k) in a.iter_mut().take(m).zip(mean.iter()).zip(inv_std.iter()) {
            *x = (*x - mu) * k;
        }
    }
    let last = layers.len().saturating_sub(1);
    for (index, layer) in layers.iter().enumerate() {
        dense_int8(layer, &a, &mut b)?;
        if index < last {
            for v in b.iter_mut().take(usize::from(layer.outputs)) {
                *v = layer.activation.apply(*v);
            }
        }
        core::mem::swap(&mut a, &mut b);
    }
    Ok(a.iter()
        .take(64)
        .enumerate()
        .filter(|(_, v)| **v > 0.0)
        .fold(0u64, |c, (i, _)| c | (1 << i)))
}
