//! The AVX2 backend: 16, 8 or 4 codes per 256-bit register, the kernels of [`super::simd`].
//!
//! AVX2 has no vector popcount, so distances are counted by nibble lookup: a register of
//! database codes is split into its low and high nibbles once, for all the block's queries
//! ([`Simd::load`]); per query, each nibble register is XORed with the query's nibbles and looked
//! up in a 16-entry popcount table (`VPSHUFB`), the two byte counts are added, and the bytes of a
//! lane are summed into the lane width: `VPMADDUBSW` for 16-bit codes, `VPMADDUBSW` + `VPMADDWD`
//! for 32-bit, `VPSADBW` for 64-bit. That is 7, 8 or 7 instructions per query and register, plus
//! the minimum (top-1) or the bound compare (top-k). Every lane value is small (a distance
//! `≤ BITS + 1` or a chunk id `< 128`), so signed compares are exact, and for 64-bit lanes, whose
//! upper halves are zero after `VPSADBW`, so is the 32-bit `VPMINUD` (AVX2 has no `VPMINUQ`).

#![cfg(target_arch = "x86_64")]

use super::portable::Lane;
use super::simd::{self, Simd};
use lbssd_core::Match;
use std::arch::x86_64::*;

/// Whether this CPU runs these kernels.
pub(crate) fn supported() -> bool {
    std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("popcnt")
}

/// The AVX2 instruction set, with the constants its kernels share: the nibble popcount table
/// and the nibble mask.
#[derive(Clone, Copy)]
pub(crate) struct Avx2 {
    /// `popcount(i)` for `i` in `0..16`, in both 128-bit halves (`VPSHUFB` looks up per half).
    table: __m256i,
    /// `0x0F` in every byte.
    low: __m256i,
}

impl Avx2 {
    #[inline(always)]
    fn new() -> Avx2 {
        // SAFETY: only called from the functions below, compiled for AVX2.
        unsafe {
            Avx2 {
                table: _mm256_setr_epi8(
                    0, 1, 1, 2, 1, 2, 2, 3, 1, 2, 2, 3, 2, 3, 3, 4, 0, 1, 1, 2, 1, 2, 2, 3, 1, 2,
                    2, 3, 2, 3, 3, 4,
                ),
                low: _mm256_set1_epi8(0x0F),
            }
        }
    }

    /// `(x & 0x0F, (x >> 4) & 0x0F)` per byte.
    #[inline(always)]
    unsafe fn split(self, x: __m256i) -> [__m256i; 2] {
        // SAFETY: the caller runs on an AVX2 CPU.
        unsafe {
            [
                _mm256_and_si256(x, self.low),
                _mm256_and_si256(_mm256_srli_epi16(x, 4), self.low),
            ]
        }
    }

    /// The per-byte popcounts (0..=8) of `x ^ q`, from the nibbles of both.
    #[inline(always)]
    unsafe fn byte_counts(self, q: &[__m256i; 2], x: &[__m256i; 2]) -> __m256i {
        // SAFETY: the caller runs on an AVX2 CPU.
        unsafe {
            let lo = _mm256_shuffle_epi8(self.table, _mm256_xor_si256(x[0], q[0]));
            let hi = _mm256_shuffle_epi8(self.table, _mm256_xor_si256(x[1], q[1]));
            _mm256_add_epi8(lo, hi)
        }
    }
}

macro_rules! avx2_lane {
    ($t:ty, $lanes:expr, $set1:ident, $st:ty, $min:ident, $gt:ident, $eq:ident,
     |$c:ident| $widen:expr, |$m:ident| $bits:expr) => {
        // SAFETY: the kernels only run in functions compiled for AVX2 + POPCNT, dispatched on
        // `supported`.
        unsafe impl Simd<$t> for Avx2 {
            const LANES: usize = $lanes;
            type Query = [__m256i; 2];
            type Codes = [__m256i; 2];
            type Dist = __m256i;
            #[inline(always)]
            unsafe fn query(self, q: $t) -> [__m256i; 2] {
                // SAFETY: the trait's contract.
                unsafe { self.split($set1(q as $st)) }
            }
            #[inline(always)]
            unsafe fn load(self, p: *const $t) -> [__m256i; 2] {
                // SAFETY: the trait's contract (32 readable bytes at `p`).
                unsafe { self.split(_mm256_loadu_si256(p.cast())) }
            }
            #[inline(always)]
            unsafe fn dist(self, q: &[__m256i; 2], x: &[__m256i; 2]) -> __m256i {
                // SAFETY: the trait's contract.
                unsafe {
                    let $c = self.byte_counts(q, x);
                    $widen
                }
            }
            #[inline(always)]
            unsafe fn splat(self, v: u32) -> __m256i {
                // SAFETY: the trait's contract.
                unsafe { $set1(v as $st) }
            }
            #[inline(always)]
            unsafe fn min(self, a: __m256i, b: __m256i) -> __m256i {
                // SAFETY: the trait's contract.
                unsafe { $min(a, b) }
            }
            #[inline(always)]
            unsafe fn lt(self, a: __m256i, b: __m256i) -> __m256i {
                // SAFETY: the trait's contract.
                unsafe { $gt(b, a) }
            }
            #[inline(always)]
            unsafe fn eq(self, a: __m256i, b: __m256i) -> __m256i {
                // SAFETY: the trait's contract.
                unsafe { $eq(a, b) }
            }
            #[inline(always)]
            unsafe fn select(self, m: __m256i, a: __m256i, b: __m256i) -> __m256i {
                // SAFETY: the trait's contract.
                unsafe { _mm256_blendv_epi8(b, a, m) }
            }
            #[inline(always)]
            unsafe fn or(self, a: __m256i, b: __m256i) -> __m256i {
                // SAFETY: the trait's contract.
                unsafe { _mm256_or_si256(a, b) }
            }
            #[inline(always)]
            unsafe fn any(self, m: __m256i) -> bool {
                // SAFETY: the trait's contract.
                unsafe { _mm256_testz_si256(m, m) == 0 }
            }
            #[inline(always)]
            unsafe fn bits(self, $m: __m256i) -> u32 {
                // SAFETY: the trait's contract.
                unsafe { $bits }
            }
            #[inline(always)]
            unsafe fn to_array(self, v: __m256i) -> [u32; 16] {
                let mut lanes = [0 as $t; 32 / size_of::<$t>()];
                // SAFETY: the trait's contract; `lanes` holds 32 bytes.
                unsafe { _mm256_storeu_si256(lanes.as_mut_ptr().cast(), v) };
                let mut out = [0u32; 16];
                for (o, l) in out.iter_mut().zip(lanes) {
                    *o = l as u32;
                }
                out
            }
        }
    };
}

avx2_lane!(
    u16,
    16,
    _mm256_set1_epi16,
    i16,
    _mm256_min_epu16,
    _mm256_cmpgt_epi16,
    _mm256_cmpeq_epi16,
    |c| _mm256_maddubs_epi16(c, _mm256_set1_epi8(1)),
    // Packing to bytes works per 128-bit half: lanes 0..8 land in bits 0..8, lanes 8..16 in
    // bits 16..24.
    |m| {
        let b = _mm256_movemask_epi8(_mm256_packs_epi16(m, _mm256_setzero_si256())) as u32;
        (b & 0xFF) | (b >> 8 & 0xFF00)
    }
);
avx2_lane!(
    u32,
    8,
    _mm256_set1_epi32,
    i32,
    _mm256_min_epu32,
    _mm256_cmpgt_epi32,
    _mm256_cmpeq_epi32,
    |c| _mm256_madd_epi16(
        _mm256_maddubs_epi16(c, _mm256_set1_epi8(1)),
        _mm256_set1_epi16(1)
    ),
    |m| _mm256_movemask_ps(_mm256_castsi256_ps(m)) as u32
);
avx2_lane!(
    u64,
    4,
    _mm256_set1_epi64x,
    i64,
    _mm256_min_epu32,
    _mm256_cmpgt_epi64,
    _mm256_cmpeq_epi64,
    |c| _mm256_sad_epu8(c, _mm256_setzero_si256()),
    |m| _mm256_movemask_pd(_mm256_castsi256_pd(m)) as u32
);

/// Top-1 of every query on AVX2.
///
/// # Safety
/// The CPU must support the features of [`supported`].
#[target_feature(enable = "avx2,popcnt")]
pub(crate) unsafe fn top1<T: Lane>(queries: &[T], db: &[T], out: &mut [Match])
where
    Avx2: Simd<T>,
{
    // SAFETY: this function is compiled for AVX2 + POPCNT, which the caller checked.
    unsafe { simd::top1(Avx2::new(), queries, db, out) }
}

/// Top-k of every query on AVX2, `k` entries each into `out`.
///
/// # Safety
/// The CPU must support the features of [`supported`].
#[target_feature(enable = "avx2,popcnt")]
pub(crate) unsafe fn topk<T: Lane>(queries: &[T], db: &[T], k: usize, out: &mut [Match])
where
    Avx2: Simd<T>,
{
    // SAFETY: as in `top1`.
    unsafe { simd::topk(Avx2::new(), queries, db, k, out) }
}
