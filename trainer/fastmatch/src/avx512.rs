//! The AVX-512 kernels: 32, 16 or 8 codes per 512-bit register (`VPOPCNTW/D/Q`), eight queries
//! per block. Same algorithms and results as the portable kernels; partial registers at the end
//! of the database use masked loads and masked minima, so no scalar tail loop is needed.

#![cfg(target_arch = "x86_64")]

use super::portable::Lane;
use super::{TopList, CHUNK, SEGMENT};
use lbssd_core::Match;
use std::arch::x86_64::*;

/// Queries held at once (register blocking): 8 broadcast queries and 8 accumulators use 16 of
/// the 32 vector registers.
const QB: usize = 8;
/// Database codes entered into each top-k list by [`TopList::seed`] before the vector loop.
const SEED_CODES: usize = 256;

/// Whether this CPU runs these kernels.
pub(crate) fn supported() -> bool {
    std::arch::is_x86_feature_detected!("avx512f")
        && std::arch::is_x86_feature_detected!("avx512bw")
        && std::arch::is_x86_feature_detected!("avx512vpopcntdq")
        && std::arch::is_x86_feature_detected!("avx512bitalg")
}

/// A lane type's 512-bit operations. Masks are the low `LANES` bits of a `u64`.
///
/// # Safety
/// Every method needs the CPU features of [`supported`].
pub(crate) unsafe trait Vector: Lane {
    /// Codes per register.
    const LANES: usize;
    /// Every lane `x`.
    unsafe fn splat(x: Self) -> __m512i;
    /// Per-lane popcount.
    unsafe fn popcount(v: __m512i) -> __m512i;
    /// Per-lane unsigned minimum.
    unsafe fn vmin(a: __m512i, b: __m512i) -> __m512i;
    /// `k ? min(a, b) : src` per lane.
    unsafe fn mask_min(src: __m512i, k: u64, a: __m512i, b: __m512i) -> __m512i;
    /// Lanes with `a < b` (unsigned).
    unsafe fn vlt(a: __m512i, b: __m512i) -> u64;
    /// Lanes with `a == b`.
    unsafe fn veq(a: __m512i, b: __m512i) -> u64;
    /// `k ? a : src` per lane.
    unsafe fn mask_mov(src: __m512i, k: u64, a: __m512i) -> __m512i;
    /// Loads the lanes in `k` from `p` (others zero; masked-off memory is not touched).
    unsafe fn maskz_load(k: u64, p: *const Self) -> __m512i;
}

macro_rules! vector {
    ($t:ty, $lanes:expr, $set1:ident, $st:ty, $pop:ident, $min:ident, $mmin:ident, $lt:ident,
     $eq:ident, $mov:ident, $load:ident, $mask:ty) => {
        // SAFETY: every method is only called from functions compiled with (and dispatched on) the
        // features of `supported`.
        unsafe impl Vector for $t {
            const LANES: usize = $lanes;
            #[inline]
            #[target_feature(enable = "avx512f,avx512bw,avx512vpopcntdq,avx512bitalg")]
            unsafe fn splat(x: Self) -> __m512i {
                $set1(x as $st)
            }
            #[inline]
            #[target_feature(enable = "avx512f,avx512bw,avx512vpopcntdq,avx512bitalg")]
            unsafe fn popcount(v: __m512i) -> __m512i {
                $pop(v)
            }
            #[inline]
            #[target_feature(enable = "avx512f,avx512bw,avx512vpopcntdq,avx512bitalg")]
            unsafe fn vmin(a: __m512i, b: __m512i) -> __m512i {
                $min(a, b)
            }
            #[inline]
            #[target_feature(enable = "avx512f,avx512bw,avx512vpopcntdq,avx512bitalg")]
            unsafe fn mask_min(src: __m512i, k: u64, a: __m512i, b: __m512i) -> __m512i {
                $mmin(src, k as $mask, a, b)
            }
            #[inline]
            #[target_feature(enable = "avx512f,avx512bw,avx512vpopcntdq,avx512bitalg")]
            unsafe fn vlt(a: __m512i, b: __m512i) -> u64 {
                u64::from($lt(a, b))
            }
            #[inline]
            #[target_feature(enable = "avx512f,avx512bw,avx512vpopcntdq,avx512bitalg")]
            unsafe fn veq(a: __m512i, b: __m512i) -> u64 {
                u64::from($eq(a, b))
            }
            #[inline]
            #[target_feature(enable = "avx512f,avx512bw,avx512vpopcntdq,avx512bitalg")]
            unsafe fn mask_mov(src: __m512i, k: u64, a: __m512i) -> __m512i {
                $mov(src, k as $mask, a)
            }
            #[inline]
            #[target_feature(enable = "avx512f,avx512bw,avx512vpopcntdq,avx512bitalg")]
            unsafe fn maskz_load(k: u64, p: *const Self) -> __m512i {
                // SAFETY: the caller guarantees the lanes in `k` are readable.
                unsafe { $load(k as $mask, p.cast()) }
            }
        }
    };
}

vector!(
    u16,
    32,
    _mm512_set1_epi16,
    i16,
    _mm512_popcnt_epi16,
    _mm512_min_epu16,
    _mm512_mask_min_epu16,
    _mm512_cmplt_epu16_mask,
    _mm512_cmpeq_epu16_mask,
    _mm512_mask_mov_epi16,
    _mm512_maskz_loadu_epi16,
    u32
);
vector!(
    u32,
    16,
    _mm512_set1_epi32,
    i32,
    _mm512_popcnt_epi32,
    _mm512_min_epu32,
    _mm512_mask_min_epu32,
    _mm512_cmplt_epu32_mask,
    _mm512_cmpeq_epu32_mask,
    _mm512_mask_mov_epi32,
    _mm512_maskz_loadu_epi32,
    u16
);
vector!(
    u64,
    8,
    _mm512_set1_epi64,
    i64,
    _mm512_popcnt_epi64,
    _mm512_min_epu64,
    _mm512_mask_min_epu64,
    _mm512_cmplt_epu64_mask,
    _mm512_cmpeq_epu64_mask,
    _mm512_mask_mov_epi64,
    _mm512_maskz_loadu_epi64,
    u8
);

/// Lanes `0 .. n` set.
#[inline(always)]
fn low_mask(n: usize) -> u64 {
    if n >= 64 {
        u64::MAX
    } else {
        (1u64 << n) - 1
    }
}

/// Stores a register as lanes of `T` (the first `T::LANES` entries are written).
#[inline]
#[target_feature(enable = "avx512f,avx512bw,avx512vpopcntdq,avx512bitalg")]
fn lanes<T: Vector>(v: __m512i) -> [T; 32] {
    let mut buf = [T::ZERO; 32];
    // SAFETY: `buf` holds at least 64 bytes (32 lanes of at least 2 bytes).
    unsafe { _mm512_storeu_si512(buf.as_mut_ptr().cast(), v) };
    buf
}

/// Top-1 of every query.
///
/// # Safety
/// The CPU must support the features of [`supported`].
#[target_feature(enable = "avx512f,avx512bw,avx512vpopcntdq,avx512bitalg")]
pub(crate) unsafe fn top1<T: Vector>(queries: &[T], db: &[T], out: &mut [Match]) {
    for (qb, ob) in queries.chunks(QB).zip(out.chunks_mut(QB)) {
        let mut q = [qb[0]; QB];
        q[..qb.len()].copy_from_slice(qb);
        // SAFETY: same features as this function.
        let best = unsafe { top1_block::<T>(&q, db) };
        ob.copy_from_slice(&best[..qb.len()]);
    }
}

#[inline]
#[target_feature(enable = "avx512f,avx512bw,avx512vpopcntdq,avx512bitalg")]
unsafe fn top1_block<T: Vector>(q: &[T; QB], db: &[T]) -> [Match; QB] {
    // SAFETY (whole function): the vector helpers need the features this function has; every
    // load reads `T::LANES` codes inside a chunk, or the masked lanes of its last register.
    unsafe {
        let mut qv = [_mm512_setzero_si512(); QB];
        for i in 0..QB {
            qv[i] = T::splat(q[i]);
        }
        let max = T::splat(T::MAX);
        let zero = T::splat(T::ZERO);
        let mut best = [Match {
            distance: u32::MAX,
            index: 0,
        }; QB];
        for (s, seg) in db.chunks(SEGMENT).enumerate() {
            let base = s * SEGMENT;
            let mut lane_best = [max; QB];
            let mut lane_chunk = [zero; QB];
            let mut done = false;
            for (c, chunk) in seg.chunks(CHUNK).enumerate() {
                let mut acc = [max; QB];
                let p = chunk.as_ptr();
                let full = chunk.len() / T::LANES;
                for v in 0..full {
                    let x = _mm512_loadu_si512(p.add(v * T::LANES).cast());
                    for i in 0..QB {
                        acc[i] = T::vmin(acc[i], T::popcount(_mm512_xor_si512(qv[i], x)));
                    }
                }
                let rest = chunk.len() - full * T::LANES;
                if rest > 0 {
                    let k = low_mask(rest);
                    let x = T::maskz_load(k, p.add(full * T::LANES));
                    for i in 0..QB {
                        acc[i] =
                            T::mask_min(acc[i], k, acc[i], T::popcount(_mm512_xor_si512(qv[i], x)));
                    }
                }
                let cid = T::splat(T::from_u32(c as u32));
                let mut all_zero = true;
                for i in 0..QB {
                    let better = T::vlt(acc[i], lane_best[i]);
                    lane_best[i] = T::vmin(acc[i], lane_best[i]);
                    lane_chunk[i] = T::mask_mov(lane_chunk[i], better, cid);
                    all_zero &= best[i].distance == 0 || T::veq(lane_best[i], zero) != 0;
                }
                if all_zero {
                    done = true;
                    break;
                }
            }
            for i in 0..QB {
                let lb = lanes::<T>(lane_best[i]);
                let lc = lanes::<T>(lane_chunk[i]);
                let lb = &lb[..T::LANES];
                let g = *lb.iter().min().expect("LANES > 0");
                if g.to_u32() >= best[i].distance {
                    continue; // an earlier segment already has this distance at a lower index
                }
                let c = (0..T::LANES)
                    .filter(|&l| lb[l] == g)
                    .map(|l| lc[l])
                    .min()
                    .expect("some lane holds the minimum")
                    .to_u32() as usize;
                let start = c * CHUNK;
                let chunk = &seg[start..(start + CHUNK).min(seg.len())];
                let gv = T::splat(g);
                let mut j = usize::MAX;
                for (v, part) in chunk.chunks(T::LANES).enumerate() {
                    let k = low_mask(part.len());
                    let x = T::maskz_load(k, part.as_ptr());
                    let hit = T::veq(T::popcount(_mm512_xor_si512(qv[i], x)), gv) & k;
                    if hit != 0 {
                        j = v * T::LANES + hit.trailing_zeros() as usize;
                        break;
                    }
                }
                debug_assert!(
                    j != usize::MAX,
                    "the chunk that reached the minimum holds it"
                );
                best[i] = Match {
                    distance: g.to_u32(),
                    index: (base + start + j) as u32,
                };
            }
            if done || best.iter().all(|m| m.distance == 0) {
                break;
            }
        }
        best
    }
}

/// Top-k of every query, `k` entries each into `out`.
///
/// The eight queries' broadcasts and bounds stay in registers; each register of codes costs
/// XOR, popcount and one compare per query, and only a lane closer than the query's exact bound
/// (see [`TopList`]) leaves the loop for the out-of-line [`topk_enter`]. That happens about
/// `k·(1 + ln(n/k))` times per query (records of a random sequence), so for `n ≫ k` nearly
/// every register takes the fast path.
///
/// # Safety
/// The CPU must support the features of [`supported`].
#[target_feature(enable = "avx512f,avx512bw,avx512vpopcntdq,avx512bitalg")]
pub(crate) unsafe fn topk<T: Vector>(queries: &[T], db: &[T], k: usize, out: &mut [Match]) {
    // SAFETY (whole function): as in `top1_block`.
    unsafe {
        for (qb, ob) in queries.chunks(QB).zip(out.chunks_mut(QB * k)) {
            let mut qv = [_mm512_setzero_si512(); QB];
            for i in 0..QB {
                qv[i] = T::splat(qb[i.min(qb.len() - 1)]);
            }
            let mut lists: [TopList; QB] = std::array::from_fn(|_| TopList::new(k, T::BITS));
            let p = db.as_ptr();
            let full = db.len() / T::LANES;
            // The first registers' codes go in by one counting pass per query (TopList::seed).
            let seeded = full.min(SEED_CODES / T::LANES);
            let mut dist = [0u32; SEED_CODES];
            for (i, list) in lists.iter_mut().enumerate() {
                for v in 0..seeded {
                    let x = _mm512_loadu_si512(p.add(v * T::LANES).cast());
                    let d = lanes::<T>(T::popcount(_mm512_xor_si512(qv[i], x)));
                    for (o, l) in dist[v * T::LANES..(v + 1) * T::LANES].iter_mut().zip(&d) {
                        *o = l.to_u32();
                    }
                }
                list.seed(&dist[..seeded * T::LANES]);
            }
            let mut bound: [__m512i; QB] =
                std::array::from_fn(|i| T::splat(T::from_u32(lists[i].bound())));
            let mut done = false;
            for v in seeded..full {
                let x = _mm512_loadu_si512(p.add(v * T::LANES).cast());
                let mut entered = false;
                for i in 0..QB {
                    let d = T::popcount(_mm512_xor_si512(qv[i], x));
                    let m = T::vlt(d, bound[i]);
                    if m != 0 {
                        bound[i] = topk_enter::<T>(d, m, v * T::LANES, &mut lists[i]);
                        entered = true;
                    }
                }
                if entered && lists.iter().all(|l| l.bound() == 0) {
                    done = true;
                    break;
                }
            }
            let rest = db.len() - full * T::LANES;
            if !done && rest > 0 {
                let valid = low_mask(rest);
                let x = T::maskz_load(valid, p.add(full * T::LANES));
                for i in 0..QB {
                    let d = T::popcount(_mm512_xor_si512(qv[i], x));
                    let m = T::vlt(d, bound[i]) & valid;
                    if m != 0 {
                        bound[i] = topk_enter::<T>(d, m, full * T::LANES, &mut lists[i]);
                    }
                }
            }
            for (o, list) in ob.chunks_exact_mut(k).zip(lists.iter_mut()) {
                list.write(o);
            }
        }
    }
}

/// The rare path of [`topk`]: enters the lanes `m` of `d` (distances of the codes `first ..`)
/// that still beat the list's bound (it tightens as they go in); returns the new bound, splat.
///
/// # Safety
/// The CPU must support the features of [`supported`].
#[inline(never)]
#[target_feature(enable = "avx512f,avx512bw,avx512vpopcntdq,avx512bitalg")]
unsafe fn topk_enter<T: Vector>(
    d: __m512i,
    mut m: u64,
    first: usize,
    list: &mut TopList,
) -> __m512i {
    let dl = lanes::<T>(d);
    while m != 0 {
        let l = m.trailing_zeros() as usize;
        m &= m - 1;
        let dist = dl[l].to_u32();
        if dist < list.bound() {
            list.insert(dist, (first + l) as u32);
        }
    }
    // SAFETY: same features as this function.
    unsafe { T::splat(T::from_u32(list.bound())) }
}
