//! The aarch64 NEON backend: the kernels of [`super::simd`] on pairs of 128-bit registers (32
//! bytes of codes, as one AVX2 register), so 16, 8 or 4 codes per step.
//!
//! NEON counts bits per byte (`CNT`); pairwise adds then sum each code's bytes, and the pairwise
//! add across the two registers (`ADDP`) leaves the distances in code order in one register: 8-bit
//! lanes for 16-bit codes (`EOR`×2, `CNT`×2, `ADDP`), 16-bit lanes for 32-bit codes (… then
//! `UADDLP`), 32-bit lanes for 64-bit codes (… `UADDLP`×2). With the minimum (top-1) or the bound
//! compare (top-k) that is 6, 7 or 8 instructions per query for 16, 8 or 4 comparisons, besides
//! the two loads shared by the block's queries. NEON is part of the aarch64 baseline, so this
//! backend needs no run-time check.

#![cfg(target_arch = "aarch64")]

use super::portable::Lane;
use super::simd::{self, Simd};
use core::arch::aarch64::*;
use lbssd_core::Match;

/// The NEON instruction set.
#[derive(Clone, Copy)]
pub(crate) struct Neon;

/// The two registers of codes (or of a query's broadcast) of one step.
type Pair = [uint8x16_t; 2];

/// The byte popcounts of `x ^ q`, pairwise added across the two registers: byte `j < 8` is the
/// sum of bytes `2j, 2j + 1` of the first register's counts, byte `8 + j` of the second's.
#[inline(always)]
unsafe fn pair_counts(q: &Pair, x: &Pair) -> uint8x16_t {
    // SAFETY: NEON is always present on aarch64.
    unsafe {
        vpaddq_u8(
            vcntq_u8(veorq_u8(x[0], q[0])),
            vcntq_u8(veorq_u8(x[1], q[1])),
        )
    }
}

macro_rules! neon_lane {
    ($t:ty, $lanes:expr, $dup:ident, $q_as_u8:ident, $lane:ty, $st:ident, $as_u8:ident,
     $from_u8:ident, $min:ident, $lt:ident, $eq:ident, |$c:ident| $reduce:expr) => {
        // SAFETY: NEON is part of the aarch64 baseline.
        unsafe impl Simd<$t> for Neon {
            const LANES: usize = $lanes;
            type Query = Pair;
            type Codes = Pair;
            type Dist = uint8x16_t;
            #[inline(always)]
            unsafe fn query(self, q: $t) -> Pair {
                // SAFETY: the trait's contract.
                unsafe {
                    let b = $q_as_u8($dup(q));
                    [b, b]
                }
            }
            #[inline(always)]
            unsafe fn load(self, p: *const $t) -> Pair {
                // SAFETY: the trait's contract (32 readable bytes at `p`).
                unsafe {
                    let p = p.cast::<u8>();
                    [vld1q_u8(p), vld1q_u8(p.add(16))]
                }
            }
            #[inline(always)]
            unsafe fn dist(self, q: &Pair, x: &Pair) -> uint8x16_t {
                // SAFETY: the trait's contract.
                unsafe {
                    let $c = pair_counts(q, x);
                    $reduce
                }
            }
            #[inline(always)]
            unsafe fn splat(self, v: u32) -> uint8x16_t {
                // SAFETY: the trait's contract.
                unsafe { $as_u8($st(v as $lane)) }
            }
            #[inline(always)]
            unsafe fn min(self, a: uint8x16_t, b: uint8x16_t) -> uint8x16_t {
                // SAFETY: the trait's contract.
                unsafe { $as_u8($min($from_u8(a), $from_u8(b))) }
            }
            #[inline(always)]
            unsafe fn lt(self, a: uint8x16_t, b: uint8x16_t) -> uint8x16_t {
                // SAFETY: the trait's contract.
                unsafe { $as_u8($lt($from_u8(a), $from_u8(b))) }
            }
            #[inline(always)]
            unsafe fn eq(self, a: uint8x16_t, b: uint8x16_t) -> uint8x16_t {
                // SAFETY: the trait's contract.
                unsafe { $as_u8($eq($from_u8(a), $from_u8(b))) }
            }
            #[inline(always)]
            unsafe fn select(self, m: uint8x16_t, a: uint8x16_t, b: uint8x16_t) -> uint8x16_t {
                // SAFETY: the trait's contract.
                unsafe { vbslq_u8(m, a, b) }
            }
            #[inline(always)]
            unsafe fn or(self, a: uint8x16_t, b: uint8x16_t) -> uint8x16_t {
                // SAFETY: the trait's contract.
                unsafe { vorrq_u8(a, b) }
            }
            #[inline(always)]
            unsafe fn any(self, m: uint8x16_t) -> bool {
                // SAFETY: the trait's contract.
                unsafe { vmaxvq_u8(m) != 0 }
            }
            #[inline(always)]
            unsafe fn bits(self, m: uint8x16_t) -> u32 {
                // SAFETY: the trait's contract.
                let a = unsafe { <Self as Simd<$t>>::to_array(self, m) };
                (0..$lanes).fold(0, |bits, l| bits | (u32::from(a[l] != 0) << l))
            }
            #[inline(always)]
            unsafe fn to_array(self, v: uint8x16_t) -> [u32; 16] {
                let mut lanes = [0 as $lane; 16 / size_of::<$lane>()];
                // SAFETY: the trait's contract; `lanes` holds 16 bytes.
                unsafe { vst1q_u8(lanes.as_mut_ptr().cast(), v) };
                let mut out = [0u32; 16];
                for (o, l) in out.iter_mut().zip(lanes) {
                    *o = u32::from(l);
                }
                out
            }
        }
    };
}

/// The identity, for distance registers that already are bytes.
#[inline(always)]
fn bytes(v: uint8x16_t) -> uint8x16_t {
    v
}

// 16-bit codes: the pairwise byte sums are the distances (8-bit lanes).
neon_lane!(
    u16,
    16,
    vdupq_n_u16,
    vreinterpretq_u8_u16,
    u8,
    vdupq_n_u8,
    bytes,
    bytes,
    vminq_u8,
    vcltq_u8,
    vceqq_u8,
    |c| c
);
// 32-bit codes: one more pairwise widening add (16-bit lanes).
neon_lane!(
    u32,
    8,
    vdupq_n_u32,
    vreinterpretq_u8_u32,
    u16,
    vdupq_n_u16,
    vreinterpretq_u8_u16,
    vreinterpretq_u16_u8,
    vminq_u16,
    vcltq_u16,
    vceqq_u16,
    |c| vreinterpretq_u8_u16(vpaddlq_u8(c))
);
// 64-bit codes: two (32-bit lanes).
neon_lane!(
    u64,
    4,
    vdupq_n_u64,
    vreinterpretq_u8_u64,
    u32,
    vdupq_n_u32,
    vreinterpretq_u8_u32,
    vreinterpretq_u32_u8,
    vminq_u32,
    vcltq_u32,
    vceqq_u32,
    |c| vreinterpretq_u8_u32(vpaddlq_u16(vpaddlq_u8(c)))
);

/// Top-1 of every query on NEON.
pub(crate) fn top1<T: Lane>(queries: &[T], db: &[T], out: &mut [Match])
where
    Neon: Simd<T>,
{
    // SAFETY: NEON is part of the aarch64 baseline.
    unsafe { simd::top1(Neon, queries, db, out) }
}

/// Top-k of every query on NEON, `k` entries each into `out`.
pub(crate) fn topk<T: Lane>(queries: &[T], db: &[T], k: usize, out: &mut [Match])
where
    Neon: Simd<T>,
{
    // SAFETY: NEON is part of the aarch64 baseline.
    unsafe { simd::topk(Neon, queries, db, k, out) }
}
