//! The register-blocked top-1 and top-k kernels of the AVX2 and NEON backends, written once over
//! [`Simd`], one instruction set's operations on a register of codes. Each backend implements
//! [`Simd`] with `#[inline(always)]` methods and calls [`top1`] / [`topk`] from a function
//! compiled for its instruction set, so the whole kernel is inlined and compiled for it.
//!
//! The algorithms are those of the module docs of `fastmatch` (chunked per-lane minima for top-1,
//! an exact bound for top-k), with the same results as [`lbssd_core::nearest`] and
//! [`lbssd_core::top_k`]. Codes after the last whole register (fewer than [`Simd::LANES`], only at
//! the end of the database) are counted with the scalar popcount.

use super::portable::Lane;
use super::{TopList, CHUNK, SEGMENT};
use lbssd_core::Match;

/// Queries held at once (register blocking).
pub(crate) const QB: usize = 4;
/// Database codes entered into each top-k list by [`TopList::seed`] before the vector loop.
const SEED_CODES: usize = 256;

/// One instruction set's operations on registers of `T` codes and of their distances.
///
/// Distance registers hold one small unsigned value per code (a distance `≤ T::BITS + 1`, or a
/// chunk id `< 128`), in code order: lane `l` belongs to code `l` of the register it was counted
/// from. Masks are distance registers with all-ones or all-zero lanes.
///
/// # Safety
/// An implementation's methods may only be called where its instruction set is available; the
/// kernels here are only called from functions compiled for it, after checking the CPU.
pub(crate) unsafe trait Simd<T: Lane>: Copy {
    /// Codes per register of codes (and lanes per distance register).
    const LANES: usize;
    /// A prepared query (broadcast to every lane, in whatever form [`Simd::dist`] needs).
    type Query: Copy;
    /// A prepared register of database codes.
    type Codes: Copy;
    /// A register of distances, chunk ids or mask lanes.
    type Dist: Copy;
    /// Prepares query `q`.
    ///
    /// # Safety
    /// See the trait.
    unsafe fn query(self, q: T) -> Self::Query;
    /// Loads and prepares the `LANES` codes at `p`.
    ///
    /// # Safety
    /// See the trait; `p .. p + LANES` must be readable.
    unsafe fn load(self, p: *const T) -> Self::Codes;
    /// The Hamming distances of `q` to the codes of `x`.
    ///
    /// # Safety
    /// See the trait.
    unsafe fn dist(self, q: &Self::Query, x: &Self::Codes) -> Self::Dist;
    /// Every lane `v` (`v ≤ 255`).
    ///
    /// # Safety
    /// See the trait.
    unsafe fn splat(self, v: u32) -> Self::Dist;
    /// Lane-wise minimum.
    ///
    /// # Safety
    /// See the trait.
    unsafe fn min(self, a: Self::Dist, b: Self::Dist) -> Self::Dist;
    /// Mask of the lanes with `a < b`.
    ///
    /// # Safety
    /// See the trait.
    unsafe fn lt(self, a: Self::Dist, b: Self::Dist) -> Self::Dist;
    /// Mask of the lanes with `a == b`.
    ///
    /// # Safety
    /// See the trait.
    unsafe fn eq(self, a: Self::Dist, b: Self::Dist) -> Self::Dist;
    /// `m ? a : b` per lane, for a mask `m`.
    ///
    /// # Safety
    /// See the trait.
    unsafe fn select(self, m: Self::Dist, a: Self::Dist, b: Self::Dist) -> Self::Dist;
    /// Lane-wise OR of two masks.
    ///
    /// # Safety
    /// See the trait.
    unsafe fn or(self, a: Self::Dist, b: Self::Dist) -> Self::Dist;
    /// Whether any lane of a mask is set.
    ///
    /// # Safety
    /// See the trait.
    unsafe fn any(self, m: Self::Dist) -> bool;
    /// Bit `l` set for each set lane `l` of a mask.
    ///
    /// # Safety
    /// See the trait.
    unsafe fn bits(self, m: Self::Dist) -> u32;
    /// The lanes of a register as numbers (entries `LANES ..` are unspecified).
    ///
    /// # Safety
    /// See the trait.
    unsafe fn to_array(self, v: Self::Dist) -> [u32; 16];
}

/// Top-1 of every query (`out[q] = lbssd_core::nearest(&queries[q], db)`).
///
/// # Safety
/// As [`Simd`].
#[inline(always)]
pub(crate) unsafe fn top1<T: Lane, S: Simd<T>>(s: S, queries: &[T], db: &[T], out: &mut [Match]) {
    for (qb, ob) in queries.chunks(QB).zip(out.chunks_mut(QB)) {
        let mut q = [qb[0]; QB];
        q[..qb.len()].copy_from_slice(qb);
        // SAFETY: the caller's contract.
        let best = unsafe { top1_block(s, &q, db) };
        ob.copy_from_slice(&best[..qb.len()]);
    }
}

/// Top-1 of a block of queries: per segment, the chunk scheme over its whole registers, then the
/// scalar tail.
///
/// # Safety
/// As [`Simd`].
#[inline(always)]
unsafe fn top1_block<T: Lane, S: Simd<T>>(s: S, q: &[T; QB], db: &[T]) -> [Match; QB] {
    // SAFETY (whole function): the caller's contract; every load reads a whole register inside
    // `seg[..whole]`.
    unsafe {
        let mut qv = [s.query(q[0]); QB];
        for i in 1..QB {
            qv[i] = s.query(q[i]);
        }
        let none = s.splat(T::BITS + 1);
        let zero = s.splat(0);
        let mut best = [Match {
            distance: u32::MAX,
            index: 0,
        }; QB];
        for (si, seg) in db.chunks(SEGMENT).enumerate() {
            let base = si * SEGMENT;
            let whole = seg.len() / S::LANES * S::LANES;
            let mut lane_best = [none; QB];
            let mut lane_chunk = [zero; QB];
            let mut done = false;
            for (c, chunk) in seg[..whole].chunks(CHUNK).enumerate() {
                let mut acc = [none; QB];
                let p = chunk.as_ptr();
                for v in 0..chunk.len() / S::LANES {
                    let x = s.load(p.add(v * S::LANES));
                    for i in 0..QB {
                        acc[i] = s.min(acc[i], s.dist(&qv[i], &x));
                    }
                }
                let cid = s.splat(c as u32);
                let mut all_zero = true;
                for i in 0..QB {
                    let better = s.lt(acc[i], lane_best[i]);
                    lane_best[i] = s.min(acc[i], lane_best[i]);
                    lane_chunk[i] = s.select(better, cid, lane_chunk[i]);
                    all_zero &= best[i].distance == 0 || s.any(s.eq(lane_best[i], zero));
                }
                if all_zero {
                    done = true;
                    break;
                }
            }
            if whole > 0 {
                for i in 0..QB {
                    let lb = s.to_array(lane_best[i]);
                    let lc = s.to_array(lane_chunk[i]);
                    let g = *lb[..S::LANES].iter().min().expect("LANES > 0");
                    if g >= best[i].distance {
                        continue; // an earlier segment has this distance at a lower index
                    }
                    let c = (0..S::LANES)
                        .filter(|&l| lb[l] == g)
                        .map(|l| lc[l])
                        .min()
                        .expect("some lane holds the minimum") as usize;
                    let start = c * CHUNK;
                    let chunk = &seg[start..(start + CHUNK).min(whole)];
                    let gv = s.splat(g);
                    let p = chunk.as_ptr();
                    let mut j = usize::MAX;
                    for v in 0..chunk.len() / S::LANES {
                        let x = s.load(p.add(v * S::LANES));
                        let hit = s.eq(s.dist(&qv[i], &x), gv);
                        if s.any(hit) {
                            j = v * S::LANES + s.bits(hit).trailing_zeros() as usize;
                            break;
                        }
                    }
                    debug_assert!(
                        j != usize::MAX,
                        "the chunk that reached the minimum holds it"
                    );
                    best[i] = Match {
                        distance: g,
                        index: (base + start + j) as u32,
                    };
                }
            }
            if done {
                break;
            }
            // The codes after the last whole register (only at the end of the database) come
            // after everything else of the segment: they win only when strictly closer.
            for (j, x) in seg[whole..].iter().enumerate() {
                for i in 0..QB {
                    let d = (q[i] ^ *x).pop().to_u32();
                    if d < best[i].distance {
                        best[i] = Match {
                            distance: d,
                            index: (base + whole + j) as u32,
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
}

/// Top-k of every query, `k` entries each into `out` (as [`lbssd_core::top_k`]).
///
/// The queries and their bounds stay in registers; each register of codes costs one distance
/// and one compare per query, ORed together, and only a register in which some lane beats its
/// query's exact bound (see [`TopList`]) takes the out-of-line [`enter`], about
/// `k·(1 + ln(n/k))` times per query on random codes.
///
/// # Safety
/// As [`Simd`].
#[inline(always)]
pub(crate) unsafe fn topk<T: Lane, S: Simd<T>>(
    s: S,
    queries: &[T],
    db: &[T],
    k: usize,
    out: &mut [Match],
) {
    let p = db.as_ptr();
    let full = db.len() / S::LANES;
    // SAFETY (whole function): the caller's contract; every load reads register `v < full`,
    // inside `db`.
    unsafe {
        for (qb, ob) in queries.chunks(QB).zip(out.chunks_mut(QB * k)) {
            let mut q = [qb[0]; QB];
            for (i, x) in q.iter_mut().enumerate() {
                *x = qb[i.min(qb.len() - 1)];
            }
            let mut qv = [s.query(q[0]); QB];
            for i in 1..QB {
                qv[i] = s.query(q[i]);
            }
            let mut lists: [TopList; QB] = std::array::from_fn(|_| TopList::new(k, T::BITS));
            // The first registers' codes go in by one counting pass per query (TopList::seed).
            let seeded = full.min(SEED_CODES / S::LANES);
            let mut dist = [0u32; SEED_CODES];
            for (i, list) in lists.iter_mut().enumerate() {
                for v in 0..seeded {
                    let d = s.to_array(s.dist(&qv[i], &s.load(p.add(v * S::LANES))));
                    dist[v * S::LANES..(v + 1) * S::LANES].copy_from_slice(&d[..S::LANES]);
                }
                list.seed(&dist[..seeded * S::LANES]);
            }
            let mut bound = [none_bound(s); QB];
            for i in 0..QB {
                bound[i] = s.splat(lists[i].bound());
            }
            let mut done = false;
            for v in seeded..full {
                let x = s.load(p.add(v * S::LANES));
                let mut m = [bound[0]; QB];
                for i in 0..QB {
                    m[i] = s.lt(s.dist(&qv[i], &x), bound[i]);
                }
                let mut any = s.or(m[0], m[1]);
                for mi in &m[2..] {
                    any = s.or(any, *mi);
                }
                if s.any(any) {
                    for i in 0..QB {
                        let bits = s.bits(m[i]);
                        if bits != 0 {
                            let d = s.to_array(s.dist(&qv[i], &x));
                            bound[i] = s.splat(enter(&d, bits, v * S::LANES, &mut lists[i]));
                        }
                    }
                    if lists.iter().all(|l| l.bound() == 0) {
                        done = true;
                        break;
                    }
                }
            }
            if !done {
                for (j, x) in db.iter().enumerate().skip(full * S::LANES) {
                    for (qi, list) in q.iter().zip(lists.iter_mut()) {
                        let d = (*qi ^ *x).pop().to_u32();
                        if d < list.bound() {
                            list.insert(d, j as u32);
                        }
                    }
                }
            }
            for (o, list) in ob.chunks_exact_mut(k).zip(lists.iter_mut()) {
                list.write(o);
            }
        }
    }
}

/// A placeholder bound register (overwritten before use).
///
/// # Safety
/// As [`Simd`].
#[inline(always)]
unsafe fn none_bound<T: Lane, S: Simd<T>>(s: S) -> S::Dist {
    // SAFETY: the caller's contract.
    unsafe { s.splat(0) }
}

/// The rare path of [`topk`]: enters the lanes `bits` of `dist` (the distances of the codes
/// `first ..`) that still beat the list's bound (it tightens as they go in); returns the new
/// bound. Scalar, so it can stay out of line without any vector type crossing the call.
#[inline(never)]
fn enter(dist: &[u32; 16], mut bits: u32, first: usize, list: &mut TopList) -> u32 {
    while bits != 0 {
        let l = bits.trailing_zeros() as usize;
        bits &= bits - 1;
        if dist[l] < list.bound() {
            list.insert(dist[l], (first + l) as u32);
        }
    }
    list.bound()
}
