//! The textbook matcher, kept as the cost baseline: XOR, then `u64::count_ones`.
//!
//! Cortex-M4 has no population-count instruction, so LLVM expands `count_ones` on a `u64` into
//! two 32-bit bit-twiddling sequences. `lbssd-core` uses a cheaper sequence on 32-bit ARM (see
//! `lbssd_core::code`); the firmware times both.

use lbssd_core::Match;

/// The nearest entry of `db` to `query` by Hamming distance, computed with `count_ones`; ties go
/// to the lowest index, exactly like `lbssd_core::nearest`. `None` for an empty database or one
/// with more than `u32::MAX` entries.
///
/// ```
/// use lbssd_firmware_sim::naive::nearest_naive;
/// let m = nearest_naive(0b0110, &[0b1111, 0b0100, 0b0010]).unwrap();
/// assert_eq!((m.index, m.distance), (1, 1));
/// ```
#[inline(never)]
pub fn nearest_naive(query: u64, db: &[u64]) -> Option<Match> {
    if db.is_empty() || u32::try_from(db.len()).is_err() {
        return None;
    }
    let mut best = Match {
        distance: u32::MAX,
        index: 0,
    };
    for (i, code) in db.iter().enumerate() {
        let d = (query ^ code).count_ones();
        if d < best.distance {
            best = Match {
                distance: d,
                index: i as u32,
            };
        }
    }
    Some(best)
}
