//! Hamming matching: nearest neighbour, top-k, distance counts, ranks, mutual nearest neighbours.
//!
//! Every search scans the database in index order and breaks ties by the **lowest index**, so
//! results are deterministic and identical on every target. Databases are limited to
//! `u32::MAX` entries (indices are `u32`).

use crate::code::Code;
use crate::error::{Error, Result};

/// A database entry found for a query. Orders by `(distance, index)`: the better match first.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Match {
    /// Hamming distance to the query, `0 ..= C::BITS`.
    pub distance: u32,
    /// Index of the entry in the database.
    pub index: u32,
}

/// Hamming distance between two codes (XOR + popcount).
///
/// ```
/// assert_eq!(lbssd_core::hamming(&0b1011u16, &0b0110u16), 3);
/// ```
#[inline(always)]
pub fn hamming<C: Code>(a: &C, b: &C) -> u32 {
    a.distance(b)
}

fn check_db<C>(db: &[C]) -> Result<()> {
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

/// The nearest database entry to `query` (lowest index among equals).
///
/// ```
/// use lbssd_core::{nearest, Match};
/// let db = [0b1111u16, 0b0001, 0b0011, 0b0001];
/// assert_eq!(nearest(&0b0000u16, &db).unwrap(), Match { distance: 1, index: 1 });
/// ```
///
/// # Errors
/// [`Error::Empty`] for an empty database; [`Error::CapacityExceeded`] for more than `u32::MAX`
/// entries.
pub fn nearest<C: Code>(query: &C, db: &[C]) -> Result<Match> {
    check_db(db)?;
    let mut best = Match {
        distance: u32::MAX,
        index: 0,
    };
    for (i, code) in db.iter().enumerate() {
        let d = query.distance(code);
        if d < best.distance {
            best = Match {
                distance: d,
                index: i as u32,
            };
            if d == 0 {
                break; // nothing later can beat an exact match with a lower index
            }
        }
    }
    Ok(best)
}

/// The nearest database entry of every query: `out[q] = nearest(&queries[q], db)`.
///
/// Queries are processed in blocks of 4 so each database code is loaded once per block.
///
/// # Errors
/// [`Error::DimensionMismatch`] when `out.len() != queries.len()`; the errors of [`nearest`].
pub fn nearest_all<C: Code>(queries: &[C], db: &[C], out: &mut [Match]) -> Result<()> {
    check_db(db)?;
    if out.len() != queries.len() {
        return Err(Error::DimensionMismatch {
            expected: queries.len(),
            found: out.len(),
        });
    }
    const BLOCK: usize = 4;
    let mut q_blocks = queries.chunks_exact(BLOCK);
    let mut o_blocks = out.chunks_exact_mut(BLOCK);
    for (qb, ob) in (&mut q_blocks).zip(&mut o_blocks) {
        let mut best = [u32::MAX; BLOCK];
        let mut idx = [0u32; BLOCK];
        for (i, code) in db.iter().enumerate() {
            for ((q, b), x) in qb.iter().zip(best.iter_mut()).zip(idx.iter_mut()) {
                let d = q.distance(code);
                if d < *b {
                    *b = d;
                    *x = i as u32;
                }
            }
        }
        for ((o, b), x) in ob.iter_mut().zip(best).zip(idx) {
            *o = Match {
                distance: b,
                index: x,
            };
        }
    }
    for (q, o) in q_blocks.remainder().iter().zip(o_blocks.into_remainder()) {
        *o = nearest(q, db)?;
    }
    Ok(())
}

/// The `K` nearest database entries to `query`, best first (by distance, then lowest index).
/// Fewer than `K` when the database is smaller.
///
/// ```
/// let db = [0b1111u16, 0b0001, 0b0011, 0b0001];
/// let top = lbssd_core::top_k::<u16, 3>(&0, &db).unwrap();
/// let idx: Vec<u32> = top.iter().map(|m| m.index).collect();
/// assert_eq!(idx, [1, 3, 2]);
/// ```
///
/// # Errors
/// [`Error::Empty`] for an empty database; [`Error::CapacityExceeded`] for more than `u32::MAX`
/// entries.
pub fn top_k<C: Code, const K: usize>(query: &C, db: &[C]) -> Result<heapless::Vec<Match, K>> {
    check_db(db)?;
    let mut top: heapless::Vec<Match, K> = heapless::Vec::new();
    if K == 0 {
        return Ok(top);
    }
    // An entry must be closer than this to get in: the worst kept distance once the list is full.
    let mut bound = u32::MAX;
    for (i, code) in db.iter().enumerate() {
        let distance = query.distance(code);
        if distance >= bound {
            continue;
        }
        if top.is_full() {
            top.pop();
        }
        // Entries arrive in index order, so inserting after every entry with distance <= d keeps
        // ties ordered by index.
        let pos = top
            .iter()
            .position(|t| t.distance > distance)
            .unwrap_or(top.len());
        let m = Match {
            distance,
            index: i as u32,
        };
        // Cannot fail: one slot is free (we popped when full).
        top.insert(pos, m).map_err(|_| Error::CapacityExceeded {
            capacity: K,
            needed: K + 1,
        })?;
        if top.is_full() {
            bound = top.last().map_or(u32::MAX, |worst| worst.distance);
        }
    }
    Ok(top)
}

/// Counts the database entries at each Hamming distance from `query`: `out[d]` = number of
/// entries at distance `d`, for `d = 0 ..= C::BITS`. Returns the used prefix of `out`
/// (`C::BITS + 1` counts). This is what a CMC curve with honest tie handling needs.
///
/// # Errors
/// [`Error::CapacityExceeded`] when `out.len() < C::BITS + 1` or the database has more than
/// `u32::MAX` entries.
pub fn distance_counts<'o, C: Code>(query: &C, db: &[C], out: &'o mut [u32]) -> Result<&'o [u32]> {
    if u32::try_from(db.len()).is_err() {
        return Err(Error::CapacityExceeded {
            capacity: u32::MAX as usize,
            needed: db.len(),
        });
    }
    let capacity = out.len();
    let counts = out.get_mut(..=C::BITS).ok_or(Error::CapacityExceeded {
        capacity,
        needed: C::BITS + 1,
    })?;
    counts.fill(0);
    for code in db {
        if let Some(c) = counts.get_mut(query.distance(code) as usize) {
            *c += 1;
        }
    }
    Ok(counts)
}

/// Where one database entry (the true match) ranks among all entries for a query.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Rank {
    /// Distance from the query to the target entry.
    pub distance: u32,
    /// Entries strictly closer than the target.
    pub closer: u32,
    /// Other entries (target excluded) at exactly the target's distance.
    pub tied: u32,
}

impl Rank {
    /// Best possible 1-based rank (ties broken in the target's favour): `closer + 1`.
    pub fn best(&self) -> u32 {
        self.closer + 1
    }
    /// Worst possible 1-based rank: `closer + tied + 1`.
    pub fn worst(&self) -> u32 {
        self.closer + self.tied + 1
    }
    /// Expected 1-based rank when ties are broken uniformly at random:
    /// `closer + 1 + tied / 2`. The honest rank for CMC curves over Hamming distances.
    pub fn expected(&self) -> f64 {
        f64::from(self.closer) + 1.0 + f64::from(self.tied) / 2.0
    }
}

/// The rank of `db[target]` among all entries of `db` for `query`.
///
/// ```
/// let db = [0b11u16, 0b01, 0b10, 0b00];
/// let r = lbssd_core::rank_of(&0b00u16, &db, 1).unwrap();
/// assert_eq!((r.closer, r.tied, r.expected()), (1, 1, 2.5));
/// ```
///
/// # Errors
/// [`Error::DimensionMismatch`] when `target >= db.len()`; [`Error::CapacityExceeded`] for
/// more than `u32::MAX` entries.
pub fn rank_of<C: Code>(query: &C, db: &[C], target: usize) -> Result<Rank> {
    check_db(db)?;
    let t = db.get(target).ok_or(Error::DimensionMismatch {
        expected: db.len(),
        found: target,
    })?;
    let distance = query.distance(t);
    let (mut closer, mut equal) = (0u32, 0u32);
    for code in db {
        let d = query.distance(code);
        closer += u32::from(d < distance);
        equal += u32::from(d == distance);
    }
    Ok(Rank {
        distance,
        closer,
        tied: equal.saturating_sub(1),
    })
}

/// The mutual nearest neighbours of two nearest-neighbour maps: yields `(a, b)` for every `a`
/// with `ab[a].index == b` and `ba[b].index == a`, in increasing `a`. Entries pointing out of
/// range are skipped.
///
/// ```
/// use lbssd_core::{mutual_pairs, Match};
/// let m = |index| Match { distance: 0, index };
/// let ab = [m(1), m(0), m(1)];
/// let ba = [m(1), m(2)];
/// assert_eq!(mutual_pairs(&ab, &ba).collect::<Vec<_>>(), [(1, 0), (2, 1)]);
/// ```
pub fn mutual_pairs<'x>(ab: &'x [Match], ba: &'x [Match]) -> impl Iterator<Item = (u32, u32)> + 'x {
    ab.iter().enumerate().filter_map(move |(a, m)| {
        let back = ba.get(m.index as usize)?;
        let a32 = u32::try_from(a).ok()?;
        (back.index == a32).then_some((a32, m.index))
    })
}
