//! The cubic B-spline spectrum basis: each eigenvalue's weights on the `m` bases (Eq. 5).

use crate::error::{Error, Result};
use crate::model::SplineTable;

/// The weights of one eigenvalue `λ_k` on the spline bases: `b_j(λ_k) = weights[j − first]` for
/// `first ≤ j < first + 4`, and 0 for every other basis `j`.
///
/// A uniform cubic B-spline touches at most 4 bases, so `g(x)` costs 4 multiply-adds per
/// eigenpair instead of an `m × s` matrix product.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SplineTap {
    /// Index of the first basis with a (possibly zero) weight; `first + 3 < m` always holds.
    pub first: u16,
    /// Weights on bases `first ..= first + 3`.
    pub weights: [f32; 4],
}

/// The value of the uniform cubic B-spline with support `[0, 4)` at `u` (0 outside).
///
/// Pieces: `u³/6` on `[0,1)`, `(−3u³ + 12u² − 12u + 4)/6` on `[1,2)`,
/// `(3u³ − 24u² + 60u − 44)/6` on `[2,3)`, `(4 − u)³/6` on `[3,4)`.
pub fn cubic_bspline(u: f64) -> f64 {
    if !(0.0..4.0).contains(&u) {
        0.0
    } else if u < 1.0 {
        u * u * u / 6.0
    } else if u < 2.0 {
        (-3.0 * u * u * u + 12.0 * u * u - 12.0 * u + 4.0) / 6.0
    } else if u < 3.0 {
        (3.0 * u * u * u - 24.0 * u * u + 60.0 * u - 44.0) / 6.0
    } else {
        let v = 4.0 - u;
        v * v * v / 6.0
    }
}

impl SplineTable {
    /// The tap of one eigenvalue: its weights on the (at most 4) bases whose support contains it.
    ///
    /// With `u = (λ − origin) / spacing`, `i = ⌊u⌋`, `f = u − i`, the bases `i − 3 ..= i` get
    /// `(1−f)³/6`, `(3f³ − 6f² + 4)/6`, `(−3f³ + 3f² + 3f + 1)/6`, `f³/6`. Bases outside `0..m`
    /// are dropped, so an eigenvalue beyond the table gets all-zero weights. Computed in `f64`
    /// and rounded once, so the taps of the core and the trainer agree to the last bit.
    ///
    /// # Errors
    /// [`Error::NonFinite`] when `eigenvalue` is NaN or infinite.
    pub fn tap(&self, eigenvalue: f32) -> Result<SplineTap> {
        if !eigenvalue.is_finite() {
            return Err(Error::NonFinite);
        }
        let m = i64::from(self.bases);
        let u = (f64::from(eigenvalue) - f64::from(self.origin)) / f64::from(self.spacing);
        // Clamp before converting: far-away eigenvalues only need "outside the table".
        let u = u.clamp(-8.0, (m + 8) as f64);
        let i = libm::floor(u);
        let f = u - i;
        let i = i as i64;
        let (f2, f3) = (f * f, f * f * f);
        let raw = [
            (1.0 - f) * (1.0 - f) * (1.0 - f) / 6.0,
            (3.0 * f3 - 6.0 * f2 + 4.0) / 6.0,
            (-3.0 * f3 + 3.0 * f2 + 3.0 * f + 1.0) / 6.0,
            f3 / 6.0,
        ];
        // Place the 4 raw weights (bases i-3 ..= i) into a window that lies inside 0..m.
        let first = (i - 3).clamp(0, m - 4);
        let mut weights = [0.0f32; 4];
        for (k, w) in raw.iter().enumerate() {
            let j = i - 3 + k as i64;
            if (0..m).contains(&j) {
                if let Some(slot) = usize::try_from(j - first)
                    .ok()
                    .and_then(|s| weights.get_mut(s))
                {
                    *slot += *w as f32;
                }
            }
        }
        Ok(SplineTap {
            first: u16::try_from(first).unwrap_or(0),
            weights,
        })
    }

    /// Writes the taps of a shape's eigenvalues into `out` and returns the used prefix
    /// (`eigenvalues.len()` taps). This is the per-shape precomputation of the encoder.
    ///
    /// `eigenvalues` are those of the unit-area shape, in the order of the eigenvector columns.
    ///
    /// # Errors
    /// [`Error::CapacityExceeded`] when `out` is shorter than `eigenvalues`;
    /// [`Error::NonFinite`] for a NaN or infinite eigenvalue (then `out` may hold partial taps).
    pub fn taps<'o>(
        &self,
        eigenvalues: &[f32],
        out: &'o mut [SplineTap],
    ) -> Result<&'o [SplineTap]> {
        let capacity = out.len();
        let used = out
            .get_mut(..eigenvalues.len())
            .ok_or(Error::CapacityExceeded {
                capacity,
                needed: eigenvalues.len(),
            })?;
        for (slot, &lambda) in used.iter_mut().zip(eigenvalues) {
            *slot = self.tap(lambda)?;
        }
        Ok(used)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table() -> SplineTable {
        SplineTable {
            bases: 10,
            origin: -3.0,
            spacing: 1.0,
        }
    }

    #[test]
    fn bspline_is_a_partition_of_unity_and_matches_the_taps() {
        let t = table();
        for step in 0..=700 {
            let lambda = step as f32 * 0.01; // inside [t_3, t_10) = [0, 7]
            let tap = t.tap(lambda).unwrap();
            let sum: f32 = tap.weights.iter().sum();
            assert!((sum - 1.0).abs() < 1e-6, "λ={lambda}: sum {sum}");
            for j in 0..10u16 {
                let u = (f64::from(lambda) + 3.0) - f64::from(j);
                let expect = cubic_bspline(u) as f32;
                let got = if j >= tap.first && j < tap.first + 4 {
                    tap.weights[usize::from(j - tap.first)]
                } else {
                    0.0
                };
                assert!((got - expect).abs() < 1e-6, "λ={lambda} j={j}");
            }
        }
    }

    #[test]
    fn spline_values_at_knots() {
        assert_eq!(cubic_bspline(0.0), 0.0);
        assert!((cubic_bspline(1.0) - 1.0 / 6.0).abs() < 1e-15);
        assert!((cubic_bspline(2.0) - 2.0 / 3.0).abs() < 1e-15);
        assert!((cubic_bspline(3.0) - 1.0 / 6.0).abs() < 1e-15);
        assert_eq!(cubic_bspline(4.0), 0.0);
        assert_eq!(cubic_bspline(-0.5), 0.0);
    }

    #[test]
    fn eigenvalues_outside_the_table_get_zero_weight() {
        let t = table();
        for lambda in [-100.0f32, -4.5, 10.5, 1e30] {
            let tap = t.tap(lambda).unwrap();
            assert_eq!(tap.weights, [0.0; 4], "λ={lambda}");
            assert!(usize::from(tap.first) + 3 < 10);
        }
        assert_eq!(t.tap(f32::NAN), Err(Error::NonFinite));
        assert_eq!(t.tap(f32::INFINITY), Err(Error::NonFinite));
    }

    #[test]
    fn taps_checks_capacity() {
        let t = table();
        let mut out = [SplineTap::default(); 2];
        assert!(matches!(
            t.taps(&[0.0, 1.0, 2.0], &mut out),
            Err(Error::CapacityExceeded { .. })
        ));
        assert_eq!(t.taps(&[0.5, 1.5], &mut out).unwrap().len(), 2);
    }
}
