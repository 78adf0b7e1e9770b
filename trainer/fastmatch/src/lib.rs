//! # lbssd-fastmatch
//!
//! Fast all-pairs Hamming matching on the host: every query against every database code, top-1
//! and top-k, with results **identical** to [`lbssd_core::nearest`] and [`lbssd_core::top_k`]
//! (distance first, then the lowest database index).
//!
//! `lbssd-core`'s matcher is written for a microcontroller (no `std`, no `unsafe`, no SIMD). On
//! the host this crate adds what a desktop core can do:
//!
//! - **Several codes per register.** 16-, 32- and 64-bit codes are compared 32, 16 and 8 at a
//!   time in 512-bit lanes (AVX-512 `VPOPCNTW/D/Q`), 16, 8 and 4 at a time in 256-bit registers
//!   (AVX2: popcount by nibble lookup, `VPSHUFB`, see `avx2.rs`) or in pairs of 128-bit NEON
//!   registers (aarch64: `CNT` and pairwise adds, see `neon.rs`), or in 64-byte arrays the
//!   compiler vectorises as it can (portable fallback).
//! - **Register blocking.** A block of queries (8 with AVX-512, 4 otherwise) is held in registers
//!   while the database streams past, so each database load serves several queries.
//! - **Top-1 without index bookkeeping in the inner loop.** The inner loop keeps only per-lane
//!   minimum distances over a chunk of [`CHUNK`] codes (XOR, popcount, min). After each chunk
//!   every lane remembers the first chunk in which it reached its minimum; at the end the chunk
//!   holding the overall minimum is re-scanned for the lowest index at that distance. This is
//!   exactly "lowest index among equals".
//! - **Top-k with an exact bound.** A code enters the list only when it is strictly closer than
//!   the current k-th distance, kept exact after every entry by a histogram of the entered
//!   distances; the test is one vector compare per query, and the rare entries (about
//!   `k·(1 + ln(n/k))` per query on random codes) leave the loop for an out-of-line push of a
//!   packed `distance << 32 | index` key, so the final selection keeps the core's tie order.
//! - **Early exit.** A block stops as soon as all its queries have a distance-0 match (top-1) or
//!   `k` of them (top-k): nothing later can beat them.
//! - **Cores.** Query blocks run in parallel on the current rayon pool (install a one-thread pool
//!   to measure one core).
//!
//! The instruction set is chosen at run time ([`Backend::detect`]: AVX-512, else AVX2 on x86-64;
//! NEON on aarch64); [`nearest_all_with`] and [`top_k_all_with`] force one (`lbssd match
//! --backend`, `lbssd bench match --backend`, tests). Wider codes (`[u64; N]`) use the core's
//! scalar scan on every backend. The AVX2 and NEON backends share one generic kernel
//! (`simd.rs`); the AVX-512 one (`avx512.rs`) uses its mask registers instead.
#![deny(missing_docs)]

mod avx2;
mod avx512;
mod neon;
mod portable;
mod simd;

use lbssd_core::{Code, Error, Match};
use rayon::prelude::*;

/// Codes per chunk of the top-1 kernels (a multiple of every lane count).
pub const CHUNK: usize = 512;
/// Codes per segment of the top-1 kernels: chunk ids within a segment fit in 8 bits, so they
/// can live in the lanes of even 16-bit codes.
const SEGMENT: usize = CHUNK * 128;
/// Queries per parallel task.
const TASK: usize = 128;

/// The instruction set a search runs on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Backend {
    /// Plain Rust over 64-byte arrays (whatever the compiler makes of it for the build target).
    Portable,
    /// Hand-written AVX2 kernels (x86-64 with AVX2 and POPCNT): nibble-lookup popcount.
    Avx2,
    /// Hand-written AVX-512 kernels (`F`, `BW`, `VPOPCNTDQ`, `BITALG`).
    Avx512,
    /// Hand-written NEON kernels (aarch64).
    Neon,
}

impl Backend {
    /// Every backend, in the order of [`Backend::name`]'s list.
    pub const ALL: [Backend; 4] = [
        Backend::Portable,
        Backend::Avx2,
        Backend::Avx512,
        Backend::Neon,
    ];

    /// Whether this CPU runs the backend.
    pub fn is_supported(self) -> bool {
        match self {
            Backend::Portable => true,
            #[cfg(target_arch = "x86_64")]
            Backend::Avx2 => avx2::supported(),
            #[cfg(target_arch = "x86_64")]
            Backend::Avx512 => avx512::supported(),
            #[cfg(target_arch = "aarch64")]
            Backend::Neon => true,
            #[allow(unreachable_patterns)]
            _ => false,
        }
    }

    /// Every backend this CPU can run, slowest first.
    pub fn available() -> Vec<Backend> {
        [
            Backend::Portable,
            Backend::Neon,
            Backend::Avx2,
            Backend::Avx512,
        ]
        .into_iter()
        .filter(|b| b.is_supported())
        .collect()
    }

    /// The fastest backend this CPU can run.
    pub fn detect() -> Backend {
        *Backend::available().last().unwrap_or(&Backend::Portable)
    }

    /// A short name (`portable`, `avx2`, `avx512`, `neon`).
    pub fn name(self) -> &'static str {
        match self {
            Backend::Portable => "portable",
            Backend::Avx2 => "avx2",
            Backend::Avx512 => "avx512",
            Backend::Neon => "neon",
        }
    }

    /// The backend called `name` (as [`Backend::name`]), whether or not this CPU runs it.
    ///
    /// # Errors
    /// The list of valid names, for an unknown one.
    pub fn from_name(name: &str) -> Result<Backend, String> {
        Backend::ALL
            .into_iter()
            .find(|b| b.name() == name)
            .ok_or_else(|| {
                format!("unknown matching backend {name:?} (portable, avx2, avx512, neon or auto)")
            })
    }

    /// The backend asked for by a command-line value: `auto` (or nothing) is
    /// [`Backend::detect`], a name must be one this CPU runs.
    ///
    /// # Errors
    /// An unknown name, or a backend this CPU lacks (the message lists those it has).
    pub fn resolve(name: Option<&str>) -> Result<Backend, String> {
        match name {
            None | Some("auto") => Ok(Backend::detect()),
            Some(n) => {
                let b = Backend::from_name(n)?;
                if b.is_supported() {
                    Ok(b)
                } else {
                    let have: Vec<&str> = Backend::available().iter().map(|b| b.name()).collect();
                    Err(format!(
                        "matching backend {n}: this CPU cannot run it (it runs {})",
                        have.join(", ")
                    ))
                }
            }
        }
    }
}

/// A code width with fast kernels. Implemented for `u16`, `u32`, `u64` (SIMD lanes) and
/// `[u64; N]` (portable, through [`Code::distance`]).
pub trait FastCode: Code + Send + Sync {
    /// Top-1 of each query of `queries` (at most a few hundred) into `out` (same length).
    #[doc(hidden)]
    fn top1_task(backend: Backend, queries: &[Self], db: &[Self], out: &mut [Match]);
    /// Top-k of each query, `k` entries per query into `out` (`queries.len() · k` entries);
    /// `k ≤ db.len()`.
    #[doc(hidden)]
    fn topk_task(backend: Backend, queries: &[Self], db: &[Self], k: usize, out: &mut [Match]);
}

macro_rules! lane_code {
    ($t:ty, $lanes:expr) => {
        impl FastCode for $t {
            fn top1_task(backend: Backend, queries: &[Self], db: &[Self], out: &mut [Match]) {
                match backend {
                    #[cfg(target_arch = "x86_64")]
                    Backend::Avx512 if avx512::supported() => {
                        // SAFETY: the CPU supports the instructions (checked just above).
                        unsafe { avx512::top1::<$t>(queries, db, out) }
                    }
                    #[cfg(target_arch = "x86_64")]
                    Backend::Avx2 if avx2::supported() => {
                        // SAFETY: the CPU supports AVX2 and POPCNT (checked just above).
                        unsafe { avx2::top1::<$t>(queries, db, out) }
                    }
                    #[cfg(target_arch = "aarch64")]
                    Backend::Neon => neon::top1::<$t>(queries, db, out),
                    _ => portable::top1::<$t, $lanes>(queries, db, out),
                }
            }
            fn topk_task(
                backend: Backend,
                queries: &[Self],
                db: &[Self],
                k: usize,
                out: &mut [Match],
            ) {
                match backend {
                    #[cfg(target_arch = "x86_64")]
                    Backend::Avx512 if avx512::supported() => {
                        // SAFETY: the CPU supports the instructions (checked just above).
                        unsafe { avx512::topk::<$t>(queries, db, k, out) }
                    }
                    #[cfg(target_arch = "x86_64")]
                    Backend::Avx2 if avx2::supported() => {
                        // SAFETY: the CPU supports AVX2 and POPCNT (checked just above).
                        unsafe { avx2::topk::<$t>(queries, db, k, out) }
                    }
                    #[cfg(target_arch = "aarch64")]
                    Backend::Neon => neon::topk::<$t>(queries, db, k, out),
                    _ => portable::topk::<$t, $lanes>(queries, db, k, out),
                }
            }
        }
    };
}

lane_code!(u16, 32);
lane_code!(u32, 16);
lane_code!(u64, 8);

impl<const N: usize> FastCode for [u64; N] {
    fn top1_task(_: Backend, queries: &[Self], db: &[Self], out: &mut [Match]) {
        // Wide codes have no SIMD kernel: the core's scalar scan (same ties, same early exit).
        for (q, o) in queries.iter().zip(out.iter_mut()) {
            *o = lbssd_core::nearest(q, db).unwrap_or(Match {
                distance: u32::MAX,
                index: 0,
            });
        }
    }
    fn topk_task(_: Backend, queries: &[Self], db: &[Self], k: usize, out: &mut [Match]) {
        for (q, o) in queries.iter().zip(out.chunks_exact_mut(k)) {
            let mut list = TopList::new(k, (64 * N) as u32);
            for (i, c) in db.iter().enumerate() {
                let d = q.distance(c);
                if d < list.bound() {
                    list.insert(d, i as u32);
                }
            }
            list.write(o);
        }
    }
}

/// The `k` best `(distance, index)` pairs of a query. Candidates are appended as packed keys
/// `distance << 32 | index` (so integer order is the core's order: distance, then lowest index)
/// and cut back to the best `k` only when the buffer fills, so the common case is a push instead
/// of an ordered insertion.
///
/// The bound a new entry must beat is exact at every step: a histogram of the accepted
/// distances gives the smallest `D` with `k` accepted entries at distance `≤ D`. A later code at
/// distance `≥ D` has `k` codes before it (lower indices) that are at least as close, so it can
/// never be in the result; every code of the result is therefore accepted, and the final list
/// equals the core's `top_k`.
pub(crate) struct TopList {
    k: usize,
    cap: usize,
    keys: Vec<u64>,
    /// Accepted entries per distance (`0 ..= max_distance`); cuts do not change it.
    hist: Vec<u32>,
    /// Accepted entries strictly closer than `bound`; always `< k`.
    below: usize,
    bound: u32,
}

impl TopList {
    /// An empty list for distances `0 ..= max_distance` (the code width in bits); `k ≥ 1`.
    pub(crate) fn new(k: usize, max_distance: u32) -> Self {
        let cap = (4 * k).max(k + 64);
        TopList {
            k,
            cap,
            keys: Vec::with_capacity(cap),
            hist: vec![0; max_distance as usize + 1],
            below: 0,
            bound: max_distance + 1,
        }
    }
    /// A new entry must be strictly closer than this to get in (`max_distance + 1` until `k`
    /// entries are in).
    #[inline(always)]
    pub(crate) fn bound(&self) -> u32 {
        self.bound
    }
    /// Adds `(distance, index)`; the caller has checked `distance < self.bound()` and that
    /// indices arrive in increasing order.
    #[inline(always)]
    pub(crate) fn insert(&mut self, distance: u32, index: u32) {
        self.keys.push(u64::from(distance) << 32 | u64::from(index));
        self.hist[distance as usize] += 1;
        self.below += 1;
        while self.below >= self.k {
            self.bound -= 1;
            self.below -= self.hist[self.bound as usize] as usize;
        }
        if self.keys.len() >= self.cap {
            self.cut();
        }
    }
    /// Enters the first `dist.len()` database codes at once (`dist[j]`: the distance of code
    /// `j`) into an empty list. The result is the state that entering them one by one in index
    /// order leaves (the same bound, and the same best `k`): a counting pass finds the k-th
    /// smallest distance `D`, then only the codes closer than `D` and the lowest-index ties at
    /// `D` go in, instead of one entry per improvement of the running list, which is where the
    /// many entries of a scan's start come from (about `k·ln(n/k)` of them).
    pub(crate) fn seed(&mut self, dist: &[u32]) {
        debug_assert!(self.keys.is_empty() && self.below == 0);
        let mut hist = [0u32; 65];
        if self.hist.len() > hist.len() || dist.len() > u32::MAX as usize {
            for (j, &d) in dist.iter().enumerate() {
                if d < self.bound {
                    self.insert(d, j as u32);
                }
            }
            return;
        }
        for &d in dist {
            hist[d as usize] += 1;
        }
        // D: the smallest distance with at least k codes at or below it (none: all go in).
        let (mut cum, mut cut) = (0usize, hist.len());
        for (d, &c) in hist.iter().enumerate() {
            if cum + c as usize >= self.k {
                cut = d;
                break;
            }
            cum += c as usize;
        }
        let mut ties = self.k.saturating_sub(cum);
        for (j, &d) in dist.iter().enumerate() {
            let at_cut = d as usize == cut;
            if (d as usize) < cut || (at_cut && ties > 0) {
                ties -= usize::from(at_cut);
                self.insert(d, j as u32);
            }
        }
    }
    #[inline(never)]
    fn cut(&mut self) {
        if self.keys.len() > self.k {
            self.keys.select_nth_unstable(self.k - 1);
            self.keys.truncate(self.k);
        }
    }
    /// Writes the best `min(k, seen)` entries, best first, to the start of `out`.
    pub(crate) fn write(&mut self, out: &mut [Match]) {
        self.cut();
        self.keys.sort_unstable();
        for (o, key) in out.iter_mut().zip(&self.keys) {
            *o = Match {
                distance: (key >> 32) as u32,
                index: *key as u32,
            };
        }
    }
}

fn check_db<C>(db: &[C]) -> Result<(), Error> {
    if db.is_empty() {
        return Err(Error::Empty);
    }
    if u32::try_from(db.len()).is_err() {
        return Err(Error::CapacityExceeded {
            capacity: u32::MAX as usize,
            needed: db.len(),
        });
    }
    Ok(())
}

/// The nearest database code of every query: `out[q] == lbssd_core::nearest(&queries[q], db)`,
/// on the fastest backend of this CPU and every thread of the current rayon pool.
///
/// ```
/// use lbssd_fastmatch::nearest_all;
/// let db = [0b1111u16, 0b0001, 0b0011, 0b0001];
/// let m = nearest_all(&[0u16, 0b0111], &db).unwrap();
/// assert_eq!((m[0].index, m[0].distance), (1, 1)); // index 1 and 3 tie: the lower wins
/// assert_eq!((m[1].index, m[1].distance), (0, 1));
/// ```
///
/// # Errors
/// [`Error::Empty`] for an empty database; [`Error::CapacityExceeded`] for more than
/// `u32::MAX` codes.
pub fn nearest_all<C: FastCode>(queries: &[C], db: &[C]) -> Result<Vec<Match>, Error> {
    nearest_all_with(Backend::detect(), queries, db)
}

/// [`nearest_all`] on a chosen backend (one this CPU lacks falls back to [`Backend::Portable`]).
///
/// # Errors
/// As [`nearest_all`].
pub fn nearest_all_with<C: FastCode>(
    backend: Backend,
    queries: &[C],
    db: &[C],
) -> Result<Vec<Match>, Error> {
    check_db(db)?;
    let mut out = vec![Match::default(); queries.len()];
    queries
        .par_chunks(TASK)
        .zip(out.par_chunks_mut(TASK))
        .for_each(|(q, o)| C::top1_task(backend, q, db, o));
    Ok(out)
}

/// The `k` nearest database codes of every query, best first: entries
/// `out[q·k' .. (q+1)·k']` equal `lbssd_core::top_k::<C, k>(&queries[q], db)`, where
/// `k' = min(k, db.len())`. Returns `(out, k')`.
///
/// ```
/// use lbssd_fastmatch::top_k_all;
/// let db = [0b1111u16, 0b0001, 0b0011, 0b0001];
/// let (m, k) = top_k_all(&[0u16], &db, 3).unwrap();
/// assert_eq!(k, 3);
/// assert_eq!(m.iter().map(|m| m.index).collect::<Vec<_>>(), [1, 3, 2]);
/// ```
///
/// # Errors
/// As [`nearest_all`].
pub fn top_k_all<C: FastCode>(
    queries: &[C],
    db: &[C],
    k: usize,
) -> Result<(Vec<Match>, usize), Error> {
    top_k_all_with(Backend::detect(), queries, db, k)
}

/// [`top_k_all`] on a chosen backend (one this CPU lacks falls back to [`Backend::Portable`]).
///
/// # Errors
/// As [`nearest_all`].
pub fn top_k_all_with<C: FastCode>(
    backend: Backend,
    queries: &[C],
    db: &[C],
    k: usize,
) -> Result<(Vec<Match>, usize), Error> {
    check_db(db)?;
    let k = k.min(db.len());
    if k == 0 {
        return Ok((Vec::new(), 0));
    }
    let mut out = vec![Match::default(); queries.len() * k];
    queries
        .par_chunks(TASK)
        .zip(out.par_chunks_mut(TASK * k))
        .for_each(|(q, o)| C::topk_task(backend, q, db, k, o));
    Ok((out, k))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Random codes with few distinct bit patterns (so distances tie a lot), `n` of them.
    fn codes<C: Code>(seed: u64, n: usize, density: u32) -> Vec<C> {
        let mut rng = lbssd_core::SplitMix64(seed);
        (0..n)
            .map(|_| {
                let mut c = C::ZERO;
                for b in 0..C::BITS {
                    if (rng.next_u64() % 100) < u64::from(density) {
                        c = c.with_bit(b);
                    }
                }
                c
            })
            .collect()
    }

    /// Seeding a list equals entering the same codes one by one: same bound, same best k
    /// (lowest-index ties), for heavy ties, fewer codes than k, and k = 1.
    #[test]
    fn seeding_equals_entering_one_by_one() {
        let mut rng = lbssd_core::SplitMix64(5);
        for (n, k, width) in [
            (256, 10, 64),
            (256, 10, 4),
            (5, 10, 16),
            (256, 1, 2),
            (40, 64, 64),
        ] {
            let dist: Vec<u32> = (0..n)
                .map(|_| (rng.next_u64() % (width as u64 + 1)) as u32)
                .collect();
            let mut seeded = TopList::new(k, 64);
            seeded.seed(&dist);
            let mut plain = TopList::new(k, 64);
            for (j, &d) in dist.iter().enumerate() {
                if d < plain.bound() {
                    plain.insert(d, j as u32);
                }
            }
            assert_eq!(seeded.bound(), plain.bound(), "n {n} k {k} width {width}");
            let (mut a, mut b) = (vec![Match::default(); k], vec![Match::default(); k]);
            seeded.write(&mut a);
            plain.write(&mut b);
            assert_eq!(a, b, "n {n} k {k} width {width}");
        }
    }

    fn check_against_core<C: FastCode>(q: &[C], db: &[C]) {
        let want: Vec<Match> = q
            .iter()
            .map(|x| lbssd_core::nearest(x, db).unwrap())
            .collect();
        let want_k: Vec<Match> = q
            .iter()
            .flat_map(|x| lbssd_core::top_k::<C, 10>(x, db).unwrap())
            .collect();
        for b in Backend::available() {
            assert_eq!(
                nearest_all_with(b, q, db).unwrap(),
                want,
                "top-1, {b:?}, {} bits, {} x {}",
                C::BITS,
                q.len(),
                db.len()
            );
            let (got, k) = top_k_all_with(b, q, db, 10).unwrap();
            assert_eq!(k, 10.min(db.len()));
            assert_eq!(got, want_k, "top-10, {b:?}, {} bits", C::BITS);
        }
    }

    #[test]
    fn every_backend_equals_the_core_at_every_width_with_ties_and_tails() {
        // Sizes straddle lanes, chunks and segments; low densities make many exact ties and
        // duplicate codes (distance 0: early exit), high ones spread the distances.
        for (nq, nd) in [(1, 1), (3, 7), (9, 33), (17, 513), (70, 1500), (13, 70_000)] {
            for density in [3, 50] {
                let seed = (nq * 1000 + nd) as u64 + u64::from(density);
                check_against_core::<u16>(&codes(seed, nq, density), &codes(seed + 1, nd, density));
                check_against_core::<u32>(&codes(seed, nq, density), &codes(seed + 2, nd, density));
                check_against_core::<u64>(&codes(seed, nq, density), &codes(seed + 3, nd, density));
            }
        }
        check_against_core::<[u64; 2]>(&codes(5, 20, 10), &codes(6, 300, 10));
    }

    #[test]
    fn top_k_equals_the_core_for_small_and_large_k() {
        // k = 1 and k = 64 exercise the exact bound at both ends (a bound that drops on every
        // entry, and a list that outgrows its first cut); ties are heavy at density 10.
        fn check<C: FastCode, const K: usize>(q: &[C], db: &[C]) {
            let want: Vec<Match> = q
                .iter()
                .flat_map(|x| lbssd_core::top_k::<C, K>(x, db).unwrap())
                .collect();
            for b in Backend::available() {
                let (got, k) = top_k_all_with(b, q, db, K).unwrap();
                assert_eq!(k, K);
                assert_eq!(got, want, "top-{K}, {b:?}, {} bits", C::BITS);
            }
        }
        for density in [10, 50] {
            let d = u64::from(density);
            check::<u16, 1>(&codes(1 + d, 19, density), &codes(2 + d, 3001, density));
            check::<u32, 64>(&codes(3 + d, 19, density), &codes(4 + d, 3001, density));
            check::<u64, 64>(&codes(5 + d, 19, density), &codes(6 + d, 3001, density));
            check::<u64, 1>(&codes(7 + d, 19, density), &codes(8 + d, 3001, density));
        }
    }

    #[test]
    fn a_shape_against_itself_finds_the_lowest_index_of_each_duplicate() {
        let mut db: Vec<u64> = codes(9, 3000, 50);
        db[2000] = db[17]; // a duplicate later than the original
        for b in Backend::available() {
            let m = nearest_all_with(b, &db, &db).unwrap();
            assert!(m.iter().all(|m| m.distance == 0));
            assert_eq!(m[2000].index, 17, "{b:?}");
            assert_eq!(m[17].index, 17, "{b:?}");
        }
    }

    /// The property tests run over `Backend::available()`: make sure that list really holds the
    /// hand-written backend of the build target (NEON on aarch64, also under qemu-user; AVX2 on
    /// any x86-64 CPU that has it), so a detection bug cannot silently test the portable loop only.
    #[test]
    fn the_tests_cover_the_targets_simd_backend() {
        let have = Backend::available();
        assert_eq!(have[0], Backend::Portable);
        #[cfg(target_arch = "aarch64")]
        assert!(have.contains(&Backend::Neon), "{have:?}");
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            assert!(have.contains(&Backend::Avx2), "{have:?}");
        }
        assert_eq!(Backend::detect(), *have.last().unwrap());
    }

    #[test]
    fn backend_names_resolve_and_unknown_or_missing_ones_are_refused() {
        for b in Backend::ALL {
            assert_eq!(Backend::from_name(b.name()), Ok(b));
        }
        assert_eq!(Backend::resolve(None), Ok(Backend::detect()));
        assert_eq!(Backend::resolve(Some("auto")), Ok(Backend::detect()));
        assert_eq!(Backend::resolve(Some("portable")), Ok(Backend::Portable));
        let e = Backend::resolve(Some("sse9")).unwrap_err();
        assert!(
            e.contains("unknown matching backend") && e.contains("avx2"),
            "{e}"
        );
        // A backend of the other architecture is never runnable here.
        #[cfg(target_arch = "x86_64")]
        let foreign = Backend::Neon;
        #[cfg(not(target_arch = "x86_64"))]
        let foreign = Backend::Avx2;
        let e = Backend::resolve(Some(foreign.name())).unwrap_err();
        assert!(e.contains("cannot run it") && e.contains("portable"), "{e}");
    }

    #[test]
    fn empty_database_is_an_error() {
        assert!(matches!(nearest_all::<u32>(&[1], &[]), Err(Error::Empty)));
        assert!(top_k_all::<u32>(&[1], &[], 3).is_err());
        assert_eq!(nearest_all::<u32>(&[], &[1]).unwrap(), vec![]);
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]
        #[test]
        fn random_sets_agree_with_the_core(
            q in proptest::collection::vec(any::<u16>(), 1..40),
            db in proptest::collection::vec(any::<u16>(), 1..2200),
            mask in any::<u16>(),
        ) {
            // Masking bits out of every code creates heavy ties.
            let q: Vec<u16> = q.iter().map(|c| c & mask).collect();
            let db: Vec<u16> = db.iter().map(|c| c & mask).collect();
            check_against_core(&q, &db);
            let q32: Vec<u32> = q.iter().map(|c| u32::from(*c) * 0x1_0001).collect();
            let db32: Vec<u32> = db.iter().map(|c| u32::from(*c) * 0x1_0001).collect();
            check_against_core(&q32, &db32);
            let q64: Vec<u64> = q.iter().map(|c| u64::from(*c) * 0x0001_0001_0001_0001).collect();
            let db64: Vec<u64> = db.iter().map(|c| u64::from(*c) * 0x0001_0001_0001_0001).collect();
            check_against_core(&q64, &db64);
        }
    }
}
