//! The portable kernels: plain Rust over arrays of one 64-byte register's worth of codes, written
//! so the compiler can vectorise them for the build target (with the workspace's `+popcnt` on
//! x86-64, scalar `POPCNT`), and the [`Lane`] trait of the code widths every backend shares.

use super::{TopList, CHUNK, SEGMENT};
use lbssd_core::Match;
use std::ops::BitXor;

/// Queries held at once (register blocking).
const QB: usize = 4;

/// One SIMD lane: a 16-, 32- or 64-bit code, whose popcount is kept in the same width so the
/// whole loop runs in one lane type.
pub(crate) trait Lane: Copy + Ord + BitXor<Output = Self> + Send + Sync {
    /// Larger than any distance.
    const MAX: Self;
    /// Zero.
    const ZERO: Self;
    /// Width in bits (the largest distance).
    const BITS: u32;
    /// Popcount, in the same width.
    fn pop(self) -> Self;
    /// The value as `u32`.
    fn to_u32(self) -> u32;
    /// A small value (< 2^16; distances, chunk ids within a segment, or `u32::MAX` → `MAX`).
    fn from_u32(x: u32) -> Self;
}

macro_rules! lane {
    ($t:ty) => {
        impl Lane for $t {
            const MAX: Self = <$t>::MAX;
            const ZERO: Self = 0;
            const BITS: u32 = <$t>::BITS;
            #[inline(always)]
            fn pop(self) -> Self {
                self.count_ones() as $t
            }
            #[inline(always)]
            fn to_u32(self) -> u32 {
                self as u32
            }
            #[inline(always)]
            fn from_u32(x: u32) -> Self {
                if x == u32::MAX {
                    <$t>::MAX
                } else {
                    x as $t
                }
            }
        }
    };
}
lane!(u16);
lane!(u32);
lane!(u64);

/// Pads a block of 1 ..= QB queries to QB by repeating the first.
#[inline(always)]
fn block<T: Lane>(qb: &[T]) -> [T; QB] {
    let mut q = [qb[0]; QB];
    q[..qb.len()].copy_from_slice(qb);
    q
}

/// Top-1 of every query (see the module docs of `fastmatch` for the chunk scheme).
#[inline(always)]
pub(crate) fn top1<T: Lane, const L: usize>(queries: &[T], db: &[T], out: &mut [Match]) {
    for (qb, ob) in queries.chunks(QB).zip(out.chunks_mut(QB)) {
        let best = top1_block::<T, L>(&block(qb), db);
        ob.copy_from_slice(&best[..qb.len()]);
    }
}

#[inline(always)]
fn top1_block<T: Lane, const L: usize>(q: &[T; QB], db: &[T]) -> [Match; QB] {
    let mut best = [Match {
        distance: u32::MAX,
        index: 0,
    }; QB];
    for (s, seg) in db.chunks(SEGMENT).enumerate() {
        let base = s * SEGMENT;
        let full = seg.len() / CHUNK * CHUNK;
        let mut lane_best = [[T::MAX; L]; QB];
        let mut lane_chunk = [[T::ZERO; L]; QB];
        let mut done = false;
        for (c, chunk) in seg[..full].chunks_exact(CHUNK).enumerate() {
            let mut acc = [[T::MAX; L]; QB];
            for v in chunk.chunks_exact(L) {
                let v: &[T; L] = v.try_into().expect("chunks_exact gives L codes");
                for i in 0..QB {
                    for l in 0..L {
                        acc[i][l] = acc[i][l].min((q[i] ^ v[l]).pop());
                    }
                }
            }
            let cid = T::from_u32(c as u32);
            let mut all_zero = true;
            for i in 0..QB {
                let mut zero = best[i].distance == 0;
                for l in 0..L {
                    let better = acc[i][l] < lane_best[i][l];
                    lane_best[i][l] = if better { acc[i][l] } else { lane_best[i][l] };
                    lane_chunk[i][l] = if better { cid } else { lane_chunk[i][l] };
                    zero |= lane_best[i][l] == T::ZERO;
                }
                all_zero &= zero;
            }
            if all_zero {
                done = true;
                break;
            }
        }
        if full > 0 {
            for i in 0..QB {
                let g = *lane_best[i].iter().min().expect("L > 0");
                let c = (0..L)
                    .filter(|&l| lane_best[i][l] == g)
                    .map(|l| lane_chunk[i][l])
                    .min()
                    .expect("some lane holds the minimum")
                    .to_u32() as usize;
                let start = c * CHUNK;
                let j = seg[start..start + CHUNK]
                    .iter()
                    .position(|x| (q[i] ^ *x).pop() == g)
                    .expect("the chunk that reached the minimum holds it");
                if g.to_u32() < best[i].distance {
                    best[i] = Match {
                        distance: g.to_u32(),
                        index: (base + start + j) as u32,
                    };
                }
            }
        }
        if done {
            break;
        }
        for (j, x) in seg[full..].iter().enumerate() {
            for i in 0..QB {
                let d = (q[i] ^ *x).pop().to_u32();
                if d < best[i].distance {
                    best[i] = Match {
                        distance: d,
                        index: (base + full + j) as u32,
                    };
                }
            }
        }
        if best.iter().all(|m| m.distance == 0) {
            break;
        }
    }
    best
}

/// Top-k of every query, `k` entries each into `out`.
#[inline(always)]
pub(crate) fn topk<T: Lane, const L: usize>(queries: &[T], db: &[T], k: usize, out: &mut [Match]) {
    for (qb, ob) in queries.chunks(QB).zip(out.chunks_mut(QB * k)) {
        let q = block(qb);
        let mut lists: [TopList; QB] = std::array::from_fn(|_| TopList::new(k, T::BITS));
        let mut bound = [T::from_u32(lists[0].bound()); QB];
        let full = db.len() / L * L;
        for (vi, v) in db[..full].chunks_exact(L).enumerate() {
            let v: &[T; L] = v.try_into().expect("chunks_exact gives L codes");
            for i in 0..QB {
                let mut d = [T::ZERO; L];
                let mut any = false;
                for l in 0..L {
                    d[l] = (q[i] ^ v[l]).pop();
                    any |= d[l] < bound[i];
                }
                if any {
                    for (l, dl) in d.iter().enumerate() {
                        let dl = dl.to_u32();
                        if dl < lists[i].bound() {
                            lists[i].insert(dl, (vi * L + l) as u32);
                        }
                    }
                    bound[i] = T::from_u32(lists[i].bound());
                }
            }
            if bound.iter().all(|b| *b == T::ZERO) {
                break;
            }
        }
        if bound.iter().any(|b| *b != T::ZERO) {
            for (j, x) in db[full..].iter().enumerate() {
                for i in 0..QB {
                    let d = (q[i] ^ *x).pop().to_u32();
                    if d < lists[i].bound() {
                        lists[i].insert(d, (full + j) as u32);
                    }
                }
            }
        }
        for (o, list) in ob.chunks_exact_mut(k).zip(lists.iter_mut()) {
            list.write(o);
        }
    }
}
