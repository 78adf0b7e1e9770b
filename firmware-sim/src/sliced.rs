//! A bit-sliced database of 64-bit codes, and a top-1 search over it that needs no popcount.
//!
//! Cortex-M4 has no population-count instruction: XOR + `count_ones` costs about 20
//! instructions per 64-bit code, and about 29 per database entry with the search loop. Stored
//! bit-sliced, 32 entries share each word (word `b` of a group holds bit `b` of 32 entries), and
//! their 32 distances are added at once in binary "vertical" counters with carry-save adders
//! (the Harley–Seal scheme): 64 XORs and 56 carry-save adders (5 operations each) per group of
//! 32 entries, plus a bit-serial minimum over the 7-bit counters. The result is the same as
//! `lbssd_core::nearest` on the plain codes, ties to the lowest index included.
//!
//! # Layout
//! Entries are grouped by 32: group `g` holds entries `32 g .. 32 g + 32`. Word `64 g + b` of the
//! sliced database has bit `j` set exactly when bit `b` (see `lbssd_core::code` for the bit
//! order) of entry `32 g + j` is set. Lanes past the last entry are 0 and never reported.

use lbssd_core::Match;

/// Entries per group: one per bit of a `u32` word.
pub const LANES: usize = 32;
/// Words per group: one per descriptor bit.
pub const GROUP_WORDS: usize = 64;

/// Number of `u32` words the sliced form of `len` codes takes: `64 · ⌈len / 32⌉`.
pub const fn sliced_len(len: usize) -> usize {
    len.div_ceil(LANES) * GROUP_WORDS
}

/// Writes the sliced form of `db` (see the module docs) into the start of `out` and returns the
/// used prefix ([`sliced_len`]`(db.len())` words), or `None` when `out` is too short.
///
/// ```
/// use lbssd_firmware_sim::sliced::{slice, sliced_len};
/// let db = [0b01u64, 0b11, 0b10];
/// let mut out = [0u32; sliced_len(3)];
/// let planes = slice(&db, &mut out).unwrap();
/// assert_eq!((planes[0], planes[1], planes[2]), (0b011, 0b110, 0)); // bit 0, bit 1, bit 2
/// ```
pub fn slice<'o>(db: &[u64], out: &'o mut [u32]) -> Option<&'o mut [u32]> {
    let used = out.get_mut(..sliced_len(db.len()))?;
    used.fill(0);
    let (groups, _) = used.as_chunks_mut::<GROUP_WORDS>();
    for (group, codes) in groups.iter_mut().zip(db.chunks(LANES)) {
        for (lane, code) in codes.iter().enumerate() {
            for (b, word) in group.iter_mut().enumerate() {
                *word |= (((code >> b) & 1) as u32) << lane;
            }
        }
    }
    Some(used)
}

/// One carry-save (full) adder over 32 lanes: `a + b + c = sum + 2 · carry` in every lane.
/// Returns `(carry, sum)`.
#[inline(always)]
fn csa(a: u32, b: u32, c: u32) -> (u32, u32) {
    let u = a ^ b;
    ((a & b) | (u & c), u ^ c)
}

/// The Hamming distances of one group's 32 entries to the query, as 7 bit-planes: lane `j` of
/// word `k` is bit `k` of entry `j`'s distance. `qmask[b]` is all ones when bit `b` of the query
/// is set, else 0.
#[inline(always)]
fn group_distances(planes: &[u32; GROUP_WORDS], qmask: &[u32; GROUP_WORDS]) -> [u32; 7] {
    let (mut ones, mut twos, mut fours) = (0u32, 0u32, 0u32);
    let mut eights = [0u32; 8];
    let (p8, _) = planes.as_chunks::<8>();
    let (q8, _) = qmask.as_chunks::<8>();
    for ((e, p), q) in eights.iter_mut().zip(p8).zip(q8) {
        // d[i]: lanes whose entry differs from the query in this bit.
        let d: [u32; 8] = core::array::from_fn(|i| p[i] ^ q[i]);
        let (twos_a, s) = csa(ones, d[0], d[1]);
        let (twos_b, s) = csa(s, d[2], d[3]);
        let (fours_a, t) = csa(twos, twos_a, twos_b);
        let (twos_a, s) = csa(s, d[4], d[5]);
        let (twos_b, s) = csa(s, d[6], d[7]);
        let (fours_b, t) = csa(t, twos_a, twos_b);
        let (carry, f) = csa(fours, fours_a, fours_b);
        (ones, twos, fours) = (s, t, f);
        *e = carry;
    }
    // The eight weight-8 words: add them into weights 8, 16, 32 and 64.
    let [e0, e1, e2, e3, e4, e5, e6, e7] = eights;
    let (t_a, s) = csa(0, e0, e1);
    let (t_b, s) = csa(s, e2, e3);
    let (f_a, t) = csa(0, t_a, t_b);
    let (t_a, s) = csa(s, e4, e5);
    let (t_b, s) = csa(s, e6, e7);
    let (f_b, t) = csa(t, t_a, t_b);
    let (x, f) = csa(0, f_a, f_b);
    [ones, twos, fours, s, t, f, x]
}

/// The smallest of the counters in the lanes of `valid` (non-zero), and the lanes that hold it.
#[inline(always)]
fn group_min(counts: &[u32; 7], valid: u32) -> (u32, u32) {
    let mut lanes = valid;
    let mut min = 0;
    for k in (0..7).rev() {
        let zero = lanes & !counts[k];
        if zero != 0 {
            lanes = zero;
        } else {
            min |= 1 << k;
        }
    }
    (min, lanes)
}

/// The nearest of the first `len` entries of a sliced database to `query` (ties: lowest index),
/// exactly as `lbssd_core::nearest` on the plain codes. `None` when `len` is 0, exceeds
/// `u32::MAX`, or `planes` holds fewer than [`sliced_len`]`(len)` words.
///
/// ```
/// use lbssd_firmware_sim::sliced::{nearest_sliced, slice, sliced_len};
/// let db = [0b1111u64, 0b0001, 0b0011, 0b0001];
/// let mut planes = [0u32; sliced_len(4)];
/// slice(&db, &mut planes).unwrap();
/// let m = nearest_sliced(0, &planes, 4).unwrap();
/// assert_eq!((m.index, m.distance), (1, 1));
/// ```
pub fn nearest_sliced(query: u64, planes: &[u32], len: usize) -> Option<Match> {
    if len == 0 || u32::try_from(len).is_err() {
        return None;
    }
    let planes = planes.get(..sliced_len(len))?;
    let qmask: [u32; GROUP_WORDS] =
        core::array::from_fn(|b| 0u32.wrapping_sub(((query >> b) & 1) as u32));
    let mut best = Match {
        distance: u32::MAX,
        index: 0,
    };
    let (groups, _) = planes.as_chunks::<GROUP_WORDS>();
    for (g, group) in groups.iter().enumerate() {
        let first = g * LANES;
        let remaining = len - first;
        let valid = if remaining >= LANES {
            u32::MAX
        } else {
            (1u32 << remaining) - 1
        };
        let counts = group_distances(group, &qmask);
        let (min, lanes) = group_min(&counts, valid);
        if min < best.distance {
            best = Match {
                distance: min,
                index: (first as u32) + lanes.trailing_zeros(),
            };
        }
    }
    Some(best)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::vec::Vec;

    fn splitmix(state: &mut u64) -> u64 {
        *state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = *state;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    #[test]
    fn agrees_with_the_core_including_ties_and_partial_groups() {
        let mut state = 0x1b55d;
        for len in [1usize, 2, 31, 32, 33, 63, 64, 65, 200, 1000] {
            for sparse in [false, true] {
                // Sparse codes (few bits) make many equal distances: ties must go to the lowest
                // index, across lanes and across groups.
                let code = |s: &mut u64| {
                    let v = splitmix(s);
                    if sparse {
                        v & splitmix(s) & splitmix(s) & 0x0f0f_00ff_0000_f00f
                    } else {
                        v
                    }
                };
                let db: Vec<u64> = (0..len).map(|_| code(&mut state)).collect();
                let mut planes = std::vec![0u32; sliced_len(len)];
                slice(&db, &mut planes).unwrap();
                for _ in 0..20 {
                    let q = code(&mut state);
                    let want = lbssd_core::nearest(&q, &db).unwrap();
                    assert_eq!(nearest_sliced(q, &planes, len), Some(want), "len {len}");
                }
                // Exact hits, including the last entry of a partial group.
                let want = lbssd_core::nearest(&db[len - 1], &db).unwrap();
                assert_eq!(nearest_sliced(db[len - 1], &planes, len), Some(want));
                assert_eq!(want.distance, 0);
            }
        }
    }

    #[test]
    fn distances_cover_the_full_range() {
        // Entry j differs from the query in exactly j bits (0 ..= 64 needs all 7 counter bits).
        let db: Vec<u64> = (0..=64u32)
            .map(|j| if j == 64 { u64::MAX } else { (1u64 << j) - 1 })
            .collect();
        let mut planes = std::vec![0u32; sliced_len(db.len())];
        slice(&db, &mut planes).unwrap();
        let (groups, _) = planes.as_chunks::<GROUP_WORDS>();
        let qmask = [0u32; GROUP_WORDS];
        for (g, group) in groups.iter().enumerate() {
            let counts = group_distances(group, &qmask);
            for lane in 0..LANES {
                let j = g * LANES + lane;
                let d: u32 = (0..7).map(|k| ((counts[k] >> lane) & 1) << k).sum();
                let want = if j < db.len() { j as u32 } else { 0 };
                assert_eq!(d, want, "entry {j}");
            }
        }
        let m = nearest_sliced(u64::MAX, &planes, db.len()).unwrap();
        assert_eq!((m.index, m.distance), (64, 0));
    }

    #[test]
    fn rejects_short_and_empty_inputs() {
        let planes = [0u32; GROUP_WORDS];
        assert_eq!(nearest_sliced(0, &planes, 0), None);
        assert_eq!(nearest_sliced(0, &planes, 33), None);
        assert!(slice(&[0u64; 33], &mut [0u32; GROUP_WORDS]).is_none());
    }
}
