//! The one vectorisable `f32` `tanh` of the host code: the batched encoder's hidden layers
//! ([`super::batch`]) and training's forward and backward passes (`crate::learning::nn`) both
//! use it. `lbssd-core` keeps `libm::tanhf`; that is why the batched encoder's bits may differ
//! from the core's for pre-activations within rounding of zero.

/// `tanh` in `f32`, branch-free so loops over it vectorise: `(1 − e)/(1 + e)` with
/// `e = e^{−2|x|} = 2^t` from a degree-7 Taylor polynomial of `2^f` (`f ∈ [−½, ½]`) times a power
/// of two built in the exponent bits, and the odd Taylor polynomial through `x⁷` below
/// `|x| = 1/8`, where `1 − e` would cancel; `|x| ≥ 9` gives `±1` (what `f32` `tanh` rounds to).
///
/// Accuracy (tests): absolute error below 2e-7 everywhere, and within 8 ulps of the correctly
/// rounded `tanh` on `[−20, 20]`; odd (`tanh(−x) = −tanh(x)` exactly). A NaN input gives `±1`.
#[inline(always)]
pub fn tanh(x: f32) -> f32 {
    let a = x.abs().min(9.0); // tanh(9) rounds to 1 in f32
    let t = -2.0 * core::f32::consts::LOG2_E * a; // e^{-2a} = 2^t, t ∈ [−26, 0]
                                                  // Round to nearest by the 1.5·2²³ trick (`f32::round` is a library call without SSE4.1,
                                                  // which would keep the loops around this function scalar).
    const SHIFT: f32 = 12_582_912.0;
    let shifted = t + SHIFT;
    let n = shifted - SHIFT;
    let f = (t - n) * core::f32::consts::LN_2; // |f| ≤ ln2/2
    let p = 1.0
        + f * (1.0
            + f * (0.5
                + f * (1.0 / 6.0
                    + f * (1.0 / 24.0
                        + f * (1.0 / 120.0 + f * (1.0 / 720.0 + f * (1.0 / 5040.0)))))));
    // 2ⁿ from the integer in the low mantissa bits of `shifted` (`n as i32` would saturate,
    // which LLVM does one lane at a time); the same integer as `n as i32` for |t| < 2²².
    let ni = shifted.to_bits().wrapping_sub(SHIFT.to_bits());
    let scale = f32::from_bits(ni.wrapping_add(127) << 23);
    let e = p * scale;
    let far = (1.0 - e) / (1.0 + e);
    let a2 = a * a;
    let near = a * (1.0 + a2 * (-1.0 / 3.0 + a2 * (2.0 / 15.0 + a2 * (-17.0 / 315.0))));
    let v = if a < 0.125 { near } else { far };
    v.copysign(x)
}

#[cfg(test)]
mod tests {
    use super::tanh;

    #[test]
    fn fast_tanh_is_accurate_and_odd() {
        let mut worst: f64 = 0.0;
        for i in -200_000..=200_000 {
            let x = i as f32 * 6e-5; // ±12, crossing both branch points
            let got = tanh(x);
            worst = worst.max((f64::from(got) - f64::from(x).tanh()).abs());
            assert_eq!(got, -tanh(-x));
            assert!(got.abs() <= 1.0);
        }
        assert!(worst < 2e-7, "worst absolute error {worst:e}");
        assert_eq!(tanh(0.0), 0.0);
        assert_eq!(tanh(50.0), 1.0);
        assert_eq!(tanh(f32::MAX), 1.0);
    }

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

    /// Training's weights depend on every bit of this function: it must equal the form training
    /// used before the two copies were merged (`n as i32` for the power of two), bit for bit.
    #[test]
    fn equals_the_saturating_cast_form_bit_for_bit() {
        let reference = |x: f32| -> f32 {
            let a = x.abs().min(9.0);
            let y = -2.0 * std::f32::consts::LOG2_E * a;
            let n = (y + 12_582_912.0) - 12_582_912.0;
            let f = (y - n) * std::f32::consts::LN_2;
            let p = 1.0
                + f * (1.0
                    + f * (0.5
                        + f * (1.0 / 6.0
                            + f * (1.0 / 24.0
                                + f * (1.0 / 120.0 + f * (1.0 / 720.0 + f * (1.0 / 5040.0)))))));
            let t = p * f32::from_bits(((n as i32 + 127) as u32) << 23);
            let far = (1.0 - t) / (1.0 + t);
            let a2 = a * a;
            let near = a * (1.0 + a2 * (-1.0 / 3.0 + a2 * (2.0 / 15.0 + a2 * (-17.0 / 315.0))));
            (if a < 0.125 { near } else { far }).copysign(x)
        };
        let mut rng = lbssd_core::SplitMix64(17);
        for i in 0..2_000_000u32 {
            let x = if i % 2 == 0 {
                (rng.uniform() as f32 - 0.5) * 24.0
            } else {
                f32::from_bits(rng.next_u64() as u32)
            };
            let (got, want) = (tanh(x), reference(x));
            assert!(
                got.to_bits() == want.to_bits() || (got.is_nan() && want.is_nan()),
                "{x}: {got} vs {want}"
            );
        }
    }
}
