//! The wave kernel signature (WKS) input block of format version 2.
//!
//! A model may append `E` WKS values to the geometry vector (Aubry et al. 2011, with the pyFM
//! conventions of the trainer's `lbssd_trainer::encoding::descriptors::wks`, which this module reproduces):
//!
//! - of the shape's `s` eigenvalues (those the model consumes, unit-area shape), the ones
//!   `> `[`WKS_MIN_EIGENVALUE`] are used (the zero eigenvalue and numerical noise around it are
//!   dropped); `e_k = ln λ_k`;
//! - `e_min`, `e_max` are the smallest and largest `e_k`; `σ = 7 (e_max − e_min) / E`;
//! - the energies are `ε_f = lo + (f / (E − 1)) (hi − lo)` for `f = 0 … E − 1` with
//!   `lo = e_min + 2σ`, `hi = e_max − 2σ` (NumPy's `linspace`; `ε_0 = lo` when `E = 1`);
//! - `c_fk = exp(−(ε_f − e_k)² / 2σ²)` (0 for a dropped eigenvalue), and
//!   `wks_f(x) = Σ_k c_fk φ_k(x)² / Σ_k c_fk`.
//!
//! The WKS is not L2-normalised (the geometry vector is); the model's z-score, which covers the
//! whole input vector, puts both blocks on the same scale.
//!
//! # Computation and memory
//! The per-shape part, [`WksBlock::weights`], computes the normalised weights
//! `w_fk = c_fk / Σ_k c_fk` in `f64` (with `libm`'s `log` and `exp`) and stores them as `f32`
//! in a caller-provided buffer of `E × s` values, energy-major (`w[f·s + k]`): 4·E·s bytes,
//! 120,000 bytes for `E = 100`, `s = 300`. The per-vertex part, [`wks_vector`], is then `E · s`
//! `f32` multiply-adds, `wks_f = Σ_k w_fk · φ_k²`, summed in `k` order, with no other memory
//! than its output. Nothing is allocated and no scratch is needed beyond the weight buffer.
//!
//! Where the table does not fit (a microcontroller with 64 KiB of RAM), [`WksBlock::stream`]
//! keeps only `ln λ_k` and the `E` reciprocal sums (`s + E` `f64`, 3,200 bytes at `E = 100`,
//! `s = 300`) and [`WksStream`] recomputes each weight from them with the table's own `f64`
//! operations, so every weight and every WKS value has the table's bits; the cost is one `f64`
//! `exp` per weight and vertex (`E · s` per vertex; about 92 M instructions per vertex on a
//! Cortex-M4 without a double-precision FPU, `firmware-sim/README.md`).
//!
//! The trainer sums in `f64` and divides at the end; the core's `f32` sums differ from it by a
//! relative `≈ 1e-6` (bounded by `s · 2⁻²⁴`), which the tests check.

use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};

/// Eigenvalues at or below this value (unit-area shape) are left out of the WKS, as in pyFM.
pub const WKS_MIN_EIGENVALUE: f64 = 1e-5;

/// The WKS block of a model's input: `energies` WKS values follow the geometry vector.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct WksBlock {
    /// Number of energies `E ≥ 1` (the trainer's default is 100).
    pub energies: u16,
}

/// The log-eigenvalue range `(e_min, e_max)` of the eigenvalues above [`WKS_MIN_EIGENVALUE`].
fn log_range(eigenvalues: &[f32]) -> Result<(f64, f64)> {
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for &l in eigenvalues {
        if !l.is_finite() {
            return Err(Error::NonFinite);
        }
        let l = f64::from(l);
        if l > WKS_MIN_EIGENVALUE {
            let e = libm::log(l);
            lo = lo.min(e);
            hi = hi.max(e);
        }
    }
    if hi > lo {
        Ok((lo, hi))
    } else {
        Err(Error::DegenerateSpectrum)
    }
}

/// The shape-level constants of the WKS energies: `ε_f = lo + (f / (E − 1)) (hi − lo)` and
/// `2σ²`. Shared by [`WksBlock::weights`] and [`WksStream`] so both compute every weight with the
/// same operations (and so the same bits).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Energies {
    energies: u16,
    lo: f64,
    hi: f64,
    two_sigma2: f64,
}

impl Energies {
    fn of(energies: u16, eigenvalues: &[f32]) -> Result<Self> {
        let (e_min, e_max) = log_range(eigenvalues)?;
        let sigma = 7.0 * (e_max - e_min) / f64::from(energies);
        Ok(Energies {
            energies,
            lo: e_min + 2.0 * sigma,
            hi: e_max - 2.0 * sigma,
            two_sigma2: 2.0 * sigma * sigma,
        })
    }

    /// Energy `ε_f`.
    #[inline(always)]
    fn energy(&self, f: usize) -> f64 {
        let a = if self.energies > 1 {
            f as f64 / f64::from(self.energies - 1)
        } else {
            0.0
        };
        self.lo + a * (self.hi - self.lo)
    }

    /// `c_fk` for `log_l = ln λ_k` (`None`: λ_k is dropped, `c_fk = 0`).
    #[inline(always)]
    fn coef(&self, energy: f64, log_l: Option<f64>) -> f64 {
        match log_l {
            Some(e) => {
                let d = energy - e;
                libm::exp(-d * d / self.two_sigma2)
            }
            None => 0.0,
        }
    }
}

/// `ln λ` for an eigenvalue the WKS uses, `None` for one it drops.
#[inline(always)]
fn log_of(l: f32) -> Option<f64> {
    let l = f64::from(l);
    (l > WKS_MIN_EIGENVALUE).then(|| libm::log(l))
}

impl WksBlock {
    /// Number of `f32` values [`WksBlock::weights`] writes for `s` eigenvalues (`E · s`), or
    /// `None` on overflow.
    pub fn weights_len(&self, s: usize) -> Option<usize> {
        usize::from(self.energies).checked_mul(s)
    }

    /// The per-shape WKS weights `w_fk = c_fk / Σ_k c_fk` (see the module docs) of a shape's
    /// eigenvalues, written energy-major into the start of `out` (`E × s` values, row `f` holds
    /// energy `f`'s weights on the `s` eigenvalues); returns them.
    ///
    /// `eigenvalues` are those of the unit-area shape in the order of the eigenvector columns
    /// (they need not be sorted).
    ///
    /// # Errors
    /// [`Error::CapacityExceeded`] when `out` holds fewer than `E · s` values;
    /// [`Error::NonFinite`] for a NaN or infinite eigenvalue; [`Error::DegenerateSpectrum`] when
    /// fewer than two distinct eigenvalues exceed [`WKS_MIN_EIGENVALUE`] (then `σ = 0`) or an
    /// energy's weight sum underflows.
    pub fn weights<'o>(&self, eigenvalues: &[f32], out: &'o mut [f32]) -> Result<&'o [f32]> {
        let s = eigenvalues.len();
        let capacity = out.len();
        let needed = self.weights_len(s).ok_or(Error::CapacityExceeded {
            capacity,
            needed: usize::MAX,
        })?;
        let w = out
            .get_mut(..needed)
            .ok_or(Error::CapacityExceeded { capacity, needed })?;
        if self.energies == 0 {
            return Ok(w);
        }
        let en = Energies::of(self.energies, eigenvalues)?;
        for (f, row) in w.chunks_exact_mut(s.max(1)).enumerate() {
            let energy = en.energy(f);
            let mut sum = 0.0f64;
            for (slot, &l) in row.iter_mut().zip(eigenvalues) {
                let c = en.coef(energy, log_of(l));
                sum += c;
                *slot = c as f32;
            }
            if !(sum > 0.0 && sum.is_finite()) {
                return Err(Error::DegenerateSpectrum);
            }
            let inv = 1.0 / sum;
            for (slot, &l) in row.iter_mut().zip(eigenvalues) {
                *slot = (en.coef(energy, log_of(l)) * inv) as f32;
            }
        }
        Ok(w)
    }

    /// Number of `f64` values of the per-shape state [`WksBlock::stream`] needs for `s`
    /// eigenvalues: `s + E` (the `s` log-eigenvalues and the `E` reciprocal weight sums; 3,200
    /// bytes for `E = 100`, `s = 300`, against `4 · E · s` = 120,000 bytes for the table of
    /// [`WksBlock::weights`]). `None` on overflow.
    pub fn stream_len(&self, s: usize) -> Option<usize> {
        s.checked_add(usize::from(self.energies))
    }

    /// The streamed form of [`WksBlock::weights`] for memory-bound targets: instead of the
    /// `E × s` table it keeps `ln λ_k` and the `E` reciprocal weight sums (written to the start of
    /// `state`, at least [`WksBlock::stream_len`] values) and recomputes each weight when it is
    /// used ([`WksStream::weight`], [`WksStream::vector`]). Every weight has the bits of the
    /// table's entry; the cost is one `f64` `exp` per weight use (`E · s` per vertex) instead of a
    /// load.
    ///
    /// # Errors
    /// [`Error::CapacityExceeded`] when `state` holds fewer than `s + E` values, and the errors
    /// of [`WksBlock::weights`].
    pub fn stream<'a>(
        &self,
        eigenvalues: &'a [f32],
        state: &'a mut [f64],
    ) -> Result<WksStream<'a>> {
        let s = eigenvalues.len();
        let capacity = state.len();
        let needed = self.stream_len(s).ok_or(Error::CapacityExceeded {
            capacity,
            needed: usize::MAX,
        })?;
        let state = state
            .get_mut(..needed)
            .ok_or(Error::CapacityExceeded { capacity, needed })?;
        if self.energies == 0 {
            return Err(Error::InvalidModel("WKS block has no energies"));
        }
        let en = Energies::of(self.energies, eigenvalues)?;
        let (logs, inv_sums) = state.split_at_mut(s);
        // A dropped eigenvalue is marked NaN (a used one has a finite log: λ is finite and
        // above WKS_MIN_EIGENVALUE).
        for (slot, &l) in logs.iter_mut().zip(eigenvalues) {
            *slot = log_of(l).unwrap_or(f64::NAN);
        }
        for (f, inv) in inv_sums.iter_mut().enumerate() {
            let energy = en.energy(f);
            let mut sum = 0.0f64;
            for &e in logs.iter() {
                sum += en.coef(energy, finite(e));
            }
            if !(sum > 0.0 && sum.is_finite()) {
                return Err(Error::DegenerateSpectrum);
            }
            *inv = 1.0 / sum;
        }
        Ok(WksStream {
            energies: en,
            logs,
            inv_sums,
        })
    }
}

/// `Some(e)` for a stored log, `None` for the NaN mark of a dropped eigenvalue.
#[inline(always)]
fn finite(e: f64) -> Option<f64> {
    (!e.is_nan()).then_some(e)
}

/// A shape's WKS weights in streamed form ([`WksBlock::stream`]): `s + E` `f64` of state, each
/// weight recomputed on use, bit-identical to [`WksBlock::weights`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WksStream<'a> {
    energies: Energies,
    logs: &'a [f64],
    inv_sums: &'a [f64],
}

impl WksStream<'_> {
    /// Number of energies `E`.
    pub fn energies(&self) -> usize {
        self.inv_sums.len()
    }

    /// Number of eigenvalues `s`.
    pub fn eigenpairs(&self) -> usize {
        self.logs.len()
    }

    /// Weight `w_fk` (`f < E`, `k < s`), the same `f32` as `weights[f · s + k]` of
    /// [`WksBlock::weights`]; `None` out of range.
    #[inline]
    pub fn weight(&self, f: usize, k: usize) -> Option<f32> {
        let inv = *self.inv_sums.get(f)?;
        let e = *self.logs.get(k)?;
        Some((self.energies.coef(self.energies.energy(f), finite(e)) * inv) as f32)
    }

    /// One vertex's WKS values from its eigenvector row (`s` values) into `out` (`E` values):
    /// the same values, to the bit, as [`wks_vector`] on the table of [`WksBlock::weights`].
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] when `row` does not hold `s` values or `out` not `E`;
    /// [`Error::NonFinite`] when a value overflows or the row holds NaN or infinity.
    pub fn vector(&self, row: &[f32], out: &mut [f32]) -> Result<()> {
        for (len, want) in [(row.len(), self.eigenpairs()), (out.len(), self.energies())] {
            if len != want {
                return Err(Error::DimensionMismatch {
                    expected: want,
                    found: len,
                });
            }
        }
        for ((f, o), &inv) in out.iter_mut().enumerate().zip(self.inv_sums) {
            let energy = self.energies.energy(f);
            let mut acc = 0.0f32;
            for (&e, &phi) in self.logs.iter().zip(row) {
                let w = (self.energies.coef(energy, finite(e)) * inv) as f32;
                acc += w * (phi * phi);
            }
            if !acc.is_finite() {
                return Err(Error::NonFinite);
            }
            *o = acc;
        }
        Ok(())
    }
}

/// One vertex's WKS values `wks_f = Σ_k w_fk φ_k²` for `f < E`, from the per-shape `weights`
/// (`E × s`, from [`WksBlock::weights`]) and the vertex's eigenvector row (`s` values); written
/// to `out` (`E = out.len()` values). `f32` multiply-adds in `k` order.
///
/// # Errors
/// [`Error::DimensionMismatch`] when `weights.len() != out.len() · row.len()`;
/// [`Error::NonFinite`] when a value overflows or the row holds NaN or infinity.
pub fn wks_vector(weights: &[f32], row: &[f32], out: &mut [f32]) -> Result<()> {
    let s = row.len();
    let expected = out.len().checked_mul(s).ok_or(Error::CapacityExceeded {
        capacity: usize::MAX,
        needed: usize::MAX,
    })?;
    if weights.len() != expected {
        return Err(Error::DimensionMismatch {
            expected,
            found: weights.len(),
        });
    }
    if s == 0 {
        out.fill(0.0);
        return Ok(());
    }
    for (o, wrow) in out.iter_mut().zip(weights.chunks_exact(s)) {
        let mut acc = 0.0f32;
        for (w, &phi) in wrow.iter().zip(row) {
            acc += w * (phi * phi);
        }
        if !acc.is_finite() {
            return Err(Error::NonFinite);
        }
        *o = acc;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::vec;
    use std::vec::Vec;

    #[test]
    fn weights_of_each_energy_sum_to_one_and_peak_near_the_energy() {
        let eig: Vec<f32> = (0..50).map(|k| k as f32 * 3.0).collect();
        let block = WksBlock { energies: 10 };
        let mut w = vec![0.0f32; 500];
        let w = block.weights(&eig, &mut w).unwrap();
        let (e_min, e_max) = (3.0f64.ln(), 147.0f64.ln());
        let sigma = 7.0 * (e_max - e_min) / 10.0;
        for (f, row) in w.chunks_exact(50).enumerate() {
            assert_eq!(row[0], 0.0, "λ = 0 is dropped");
            let sum: f64 = row.iter().map(|v| f64::from(*v)).sum();
            assert!((sum - 1.0).abs() < 1e-6, "energy {f}: {sum}");
            // The largest weight sits at the eigenvalue whose log is nearest the energy.
            let energy = e_min + 2.0 * sigma + f as f64 / 9.0 * (e_max - e_min - 4.0 * sigma);
            let best = (1..50)
                .min_by(|&a, &b| {
                    let da = ((a as f64 * 3.0).ln() - energy).abs();
                    let db = ((b as f64 * 3.0).ln() - energy).abs();
                    da.total_cmp(&db)
                })
                .unwrap();
            let argmax = (0..50).max_by(|&a, &b| row[a].total_cmp(&row[b])).unwrap();
            assert_eq!(argmax, best, "energy {f}");
        }
    }

    #[test]
    fn the_stream_reproduces_the_table_bit_for_bit() {
        // Unsorted, with a zero and a value below WKS_MIN_EIGENVALUE that are dropped.
        let mut eig: Vec<f32> = (0..60).map(|k| (k as f32 * 7.3) % 251.0).collect();
        eig[3] = 1e-7;
        let mut rng = crate::SplitMix64(9);
        let row: Vec<f32> = (0..60).map(|_| rng.normal() as f32).collect();
        for energies in [1u16, 2, 17, 100] {
            let block = WksBlock { energies };
            let e = usize::from(energies);
            let mut table = vec![0.0f32; e * 60];
            let table = block.weights(&eig, &mut table).unwrap();
            let mut state = vec![0.0f64; block.stream_len(60).unwrap()];
            let stream = block.stream(&eig, &mut state).unwrap();
            assert_eq!((stream.energies(), stream.eigenpairs()), (e, 60));
            for f in 0..e {
                for k in 0..60 {
                    let w = stream.weight(f, k).unwrap();
                    assert_eq!(
                        w.to_bits(),
                        table[f * 60 + k].to_bits(),
                        "E {e} f {f} k {k}"
                    );
                }
            }
            assert_eq!(stream.weight(e, 0), None);
            assert_eq!(stream.weight(0, 60), None);
            let (mut a, mut b) = (vec![0.0f32; e], vec![0.0f32; e]);
            wks_vector(table, &row, &mut a).unwrap();
            stream.vector(&row, &mut b).unwrap();
            let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&a), bits(&b), "E {e}");
            assert!(matches!(
                stream.vector(&row[..59], &mut b),
                Err(Error::DimensionMismatch { .. })
            ));
            let mut bad = row.clone();
            bad[7] = f32::INFINITY;
            assert_eq!(stream.vector(&bad, &mut b), Err(Error::NonFinite));
        }
        let block = WksBlock { energies: 4 };
        let mut state = [0.0f64; 63];
        assert!(matches!(
            block.stream(&eig, &mut state),
            Err(Error::CapacityExceeded { .. })
        ));
        let mut state = [0.0f64; 8];
        assert_eq!(
            block.stream(&[0.0, 1e-6, 2.0, 2.0], &mut state).map(|_| ()),
            Err(Error::DegenerateSpectrum)
        );
        assert_eq!(
            block
                .stream(&[0.0, 1.0, f32::NAN, 2.0], &mut state)
                .map(|_| ()),
            Err(Error::NonFinite)
        );
        assert!(WksBlock { energies: 0 }
            .stream(&eig, &mut [0.0; 60])
            .is_err());
    }

    #[test]
    fn a_constant_row_gives_its_square_and_inputs_are_checked() {
        let eig = [0.0f32, 1.0, 2.0, 5.0];
        let block = WksBlock { energies: 3 };
        let mut w = [0.0f32; 12];
        let w = block.weights(&eig, &mut w).unwrap();
        let mut out = [0.0f32; 3];
        wks_vector(w, &[0.5, -2.0, 2.0, 2.0], &mut out).unwrap();
        for v in out {
            assert!((v - 4.0).abs() < 1e-5, "{v}");
        }
        assert!(matches!(
            wks_vector(w, &[1.0; 3], &mut out),
            Err(Error::DimensionMismatch { .. })
        ));
        assert_eq!(
            wks_vector(w, &[f32::NAN, 1.0, 1.0, 1.0], &mut out),
            Err(Error::NonFinite)
        );
        let mut small = [0.0f32; 11];
        assert!(matches!(
            block.weights(&eig, &mut small),
            Err(Error::CapacityExceeded { .. })
        ));
        let mut w2 = [0.0f32; 12];
        assert_eq!(
            block.weights(&[0.0, 1e-6, 2.0, 2.0], &mut w2).map(|_| ()),
            Err(Error::DegenerateSpectrum)
        );
        assert_eq!(
            block
                .weights(&[0.0, 1.0, f32::NAN, 2.0], &mut w2)
                .map(|_| ()),
            Err(Error::NonFinite)
        );
    }
}
