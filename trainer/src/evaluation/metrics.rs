//! Evaluation of correspondences as the paper does it: CMC curves (the rank of each query's true
//! match among all candidates), top-1 matches, and geodesic-error curves.
//!
//! Ranks are 1-based. Hamming distances tie a lot, so a binary method's rank is the **expected
//! rank under random tie-breaking**, `closer + 1 + tied / 2` (see [`lbssd_core::Rank`]): a query
//! whose true match ties with 9 others at the best distance gets rank 5.5, not 1. Real-valued
//! distances are ranked the same way (ties are then rare).
//!
//! Top-1 matches used for geodesic errors (the error curve and the Figure-5 count) follow the same
//! convention: every candidate tied at the minimum distance is found ([`tied_minima_binary`],
//! [`tied_minima_real`]) and the error statistics are **expected over a uniformly random choice
//! among them** ([`expected_error_curve`]). Taking the lowest index instead (what
//! [`Ranks::top1`] and `lbssd match` do) makes the result depend on the vertex order (measured
//! in `docs/results/tosca.md`, "Ties and Figure 5").

use crate::encoding::codes::{Codes, CodesError};
use lbssd_core::Code;
use nalgebra::DMatrix;
use rayon::prelude::*;

/// Per-query results of matching shape A's vertices against all of shape B's.
#[derive(Clone, Debug, PartialEq)]
pub struct Ranks {
    /// Expected 1-based rank of the true match of each query.
    pub expected: Vec<f64>,
    /// The top-1 match of each query (lowest index among equal distances).
    pub top1: Vec<u32>,
    /// Number of candidates (vertices of B).
    pub candidates: usize,
}

/// Ranks of binary codes: for each query `q` of `a`, the rank of `b[truth[q]]` and the nearest
/// entry of `b` by Hamming distance. Parallel over queries.
///
/// # Panics
/// When `b` is empty, `truth.len() != a.len()` or a truth index is out of range.
pub fn ranks_binary<C: Code + Sync>(a: &[C], b: &[C], truth: &[u32]) -> Ranks {
    assert_eq!(a.len(), truth.len(), "one truth index per query");
    let (expected, top1): (Vec<f64>, Vec<u32>) = a
        .par_iter()
        .zip(truth.par_iter())
        .map(|(q, &t)| {
            let r = lbssd_core::rank_of(q, b, t as usize).expect("truth index in range");
            let m = lbssd_core::nearest(q, b).expect("non-empty database");
            (r.expected(), m.index)
        })
        .unzip();
    Ranks {
        expected,
        top1,
        candidates: b.len(),
    }
}

/// Ranks of real-valued descriptors under Euclidean distance: `a` is `dim × #A`, `b` is
/// `dim × #B`. Distances are computed in blocks of queries with one matrix product each
/// (`‖x‖² + ‖y‖² − 2 xᵀy`, in `f32`); ties are ranked like binary ones.
///
/// # Panics
/// When dimensions disagree, `b` is empty, or a truth index is out of range.
pub fn ranks_real(a: &DMatrix<f32>, b: &DMatrix<f32>, truth: &[u32]) -> Ranks {
    assert_eq!(a.nrows(), b.nrows(), "descriptor dimensions differ");
    assert_eq!(a.ncols(), truth.len(), "one truth index per query");
    assert!(b.ncols() > 0, "empty candidate set");
    let nb = b.ncols();
    let bn: Vec<f32> = b.column_iter().map(|c| c.norm_squared()).collect();
    let bt = b.transpose();
    const BLOCK: usize = 512;
    let blocks: Vec<usize> = (0..a.ncols()).step_by(BLOCK).collect();
    let per_block: Vec<Vec<(f64, u32)>> = blocks
        .par_iter()
        .map(|&s| {
            let w = BLOCK.min(a.ncols() - s);
            let qa = a.columns(s, w);
            let dots = &bt * qa; // nb × w
            (0..w)
                .map(|j| {
                    let qn = qa.column(j).norm_squared();
                    let d = |i: usize| (bn[i] + qn - 2.0 * dots[(i, j)]).max(0.0);
                    let t = truth[s + j] as usize;
                    let dt = d(t);
                    let (mut closer, mut equal) = (0u32, 0u32);
                    let (mut best, mut arg) = (f32::INFINITY, 0u32);
                    for i in 0..nb {
                        let di = d(i);
                        closer += u32::from(di < dt);
                        equal += u32::from(di == dt);
                        if di < best {
                            best = di;
                            arg = i as u32;
                        }
                    }
                    let tied = equal.saturating_sub(1);
                    (f64::from(closer) + 1.0 + f64::from(tied) / 2.0, arg)
                })
                .collect()
        })
        .collect();
    let (expected, top1) = per_block.into_iter().flatten().unzip();
    Ranks {
        expected,
        top1,
        candidates: nb,
    }
}

impl Ranks {
    /// The CMC hit rate at `percent` % of the candidates: the fraction of queries whose expected
    /// rank is at most `max(1, percent / 100 · candidates)`. `percent = 0` gives the top-1 rate.
    pub fn hit_rate(&self, percent: f64) -> f64 {
        let limit = (percent / 100.0 * self.candidates as f64).max(1.0);
        let hits = self.expected.iter().filter(|r| **r <= limit).count();
        hits as f64 / self.expected.len().max(1) as f64
    }

    /// The CMC curve at the given percentages of the candidates.
    pub fn cmc(&self, percents: &[f64]) -> Vec<f64> {
        percents.iter().map(|p| self.hit_rate(*p)).collect()
    }
}

/// Every entry of `b` at the minimum Hamming distance from `query` (the candidates a top-1 match
/// ties between), in index order; empty only when `b` is empty.
pub fn tied_minima_binary<C: Code>(query: &C, b: &[C]) -> Vec<u32> {
    let d: Vec<u32> = b.iter().map(|c| query.distance(c)).collect();
    let Some(&m) = d.iter().min() else {
        return Vec::new();
    };
    (0..b.len() as u32)
        .filter(|&i| d[i as usize] == m)
        .collect()
}

/// Every column of `b` (`dim × #B`) at the minimum Euclidean distance from `query` (`dim`), in
/// index order, with distances computed as [`ranks_real`] does (`‖x‖² + ‖y‖² − 2 xᵀy` in `f32`,
/// so the minima agree with its top-1); empty only when `b` has no columns.
///
/// # Panics
/// When the dimensions disagree.
pub fn tied_minima_real(query: &[f32], b: &DMatrix<f32>) -> Vec<u32> {
    assert_eq!(query.len(), b.nrows(), "descriptor dimensions differ");
    let qn: f32 = query.iter().map(|x| x * x).sum();
    let d: Vec<f32> = b
        .column_iter()
        .map(|c| {
            let dot: f32 = c.iter().zip(query).map(|(x, y)| x * y).sum();
            (c.norm_squared() + qn - 2.0 * dot).max(0.0)
        })
        .collect();
    let m = d.iter().copied().fold(f32::INFINITY, f32::min);
    (0..d.len() as u32)
        .filter(|&i| d[i as usize] == m)
        .collect()
}

/// The expected geodesic-error curve of top-1 matches broken **uniformly at random among ties**:
/// `tied_errors[q]` holds the errors (fractions of the diameter) of every candidate tied at
/// query `q`'s minimum distance, and query `q` contributes the fraction of them at or below each
/// threshold. With one candidate per query this is [`error_curve`]. Queries with no candidate
/// count as misses.
pub fn expected_error_curve(tied_errors: &[Vec<f64>], thresholds: &[f64]) -> Vec<f64> {
    let n = tied_errors.len().max(1) as f64;
    thresholds
        .iter()
        .map(|t| {
            tied_errors
                .iter()
                .map(|e| fraction_below(e, *t, true))
                .sum::<f64>()
                / n
        })
        .collect()
}

/// The fraction of `errors` below `t` (`inclusive`: at or below); 0 for no errors.
pub fn fraction_below(errors: &[f64], t: f64, inclusive: bool) -> f64 {
    if errors.is_empty() {
        return 0.0;
    }
    let hits = errors
        .iter()
        .filter(|e| if inclusive { **e <= t } else { **e < t })
        .count();
    hits as f64 / errors.len() as f64
}

/// The fraction of `errors` at or below each threshold (the geodesic-error curve: errors are
/// geodesic distances between matched and true vertex divided by the shape's diameter).
pub fn error_curve(errors: &[f64], thresholds: &[f64]) -> Vec<f64> {
    thresholds
        .iter()
        .map(|t| errors.iter().filter(|e| **e <= *t).count() as f64 / errors.len().max(1) as f64)
        .collect()
}

/// The metrics above on one shape's [`Codes`] against another's (the widths must agree).
impl Codes {
    /// Expected ranks of the true matches (`truth[q]` in `db`) and top-1 matches, for CMC curves
    /// (as [`ranks_binary`], with the top-1 matches from [`crate::encoding::fastmatch`]).
    ///
    /// # Errors
    /// [`CodesError::WidthMismatch`].
    ///
    /// # Panics
    /// When a truth index is out of range or `db` is empty.
    pub fn ranks_in(&self, db: &Codes, truth: &[u32]) -> Result<Ranks, CodesError> {
        fn run<C: crate::encoding::fastmatch::FastCode>(
            q: &[C],
            d: &[C],
            truth: &[u32],
        ) -> Result<Ranks, CodesError> {
            assert_eq!(q.len(), truth.len(), "one truth index per query");
            let top1 = crate::encoding::fastmatch::nearest_all(q, d)?
                .into_iter()
                .map(|m| m.index)
                .collect();
            let expected = q
                .par_iter()
                .zip(truth.par_iter())
                .map(|(x, &t)| {
                    lbssd_core::rank_of(x, d, t as usize)
                        .expect("truth index in range")
                        .expected()
                })
                .collect();
            Ok(Ranks {
                expected,
                top1,
                candidates: d.len(),
            })
        }
        match (self, db) {
            (Codes::B16(q), Codes::B16(d)) => run(q, d, truth),
            (Codes::B32(q), Codes::B32(d)) => run(q, d, truth),
            (Codes::B64(q), Codes::B64(d)) => run(q, d, truth),
            (Codes::B128(q), Codes::B128(d)) => run(q, d, truth),
            (Codes::B192(q), Codes::B192(d)) => run(q, d, truth),
            (Codes::B256(q), Codes::B256(d)) => run(q, d, truth),
            _ => Err(CodesError::WidthMismatch(self.bits(), db.bits())),
        }
    }

    /// Every entry of `db` at the minimum Hamming distance from code `q` of `self`
    /// ([`tied_minima_binary`]); empty when the widths differ or `db` is empty.
    ///
    /// # Panics
    /// When `q` is out of range.
    pub fn tied_minima_in(&self, q: usize, db: &Codes) -> Vec<u32> {
        use self::tied_minima_binary as run;
        match (self, db) {
            (Codes::B16(a), Codes::B16(d)) => run(&a[q], d),
            (Codes::B32(a), Codes::B32(d)) => run(&a[q], d),
            (Codes::B64(a), Codes::B64(d)) => run(&a[q], d),
            (Codes::B128(a), Codes::B128(d)) => run(&a[q], d),
            (Codes::B192(a), Codes::B192(d)) => run(&a[q], d),
            (Codes::B256(a), Codes::B256(d)) => run(&a[q], d),
            _ => Vec::new(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::learning::model::fixtures::setup;

    use faer::Mat;
    use lbssd_core::SplitMix64 as SplitMix;

    #[test]
    fn binary_ranks_count_ties_at_their_expected_rank() {
        // B: four codes; query 0 equals b[0] and b[2] (distance 0), truth is b[2].
        let b = [0b0000u16, 0b0001, 0b0000, 0b1111];
        let a = [0b0000u16, 0b1111, 0b0011];
        // Query 2 (0b0011): b[1] at distance 1, then b[0], b[2], b[3] tied at 2; truth b[2].
        let r = ranks_binary(&a, &b, &[2, 3, 2]);
        assert_eq!(r.expected, vec![1.5, 1.0, 3.0]);
        assert_eq!(r.top1, vec![0, 3, 1]);
        assert_eq!(r.hit_rate(0.0), 1.0 / 3.0);
        assert_eq!(r.hit_rate(50.0), 2.0 / 3.0); // limit 2 ranks
        assert_eq!(r.hit_rate(100.0), 1.0);
    }

    #[test]
    fn real_ranks_agree_with_brute_force() {
        let mut rng = lbssd_core::SplitMix64(4);
        let a = DMatrix::from_fn(3, 700, |_, _| rng.normal() as f32);
        let b = DMatrix::from_fn(3, 650, |_, _| rng.normal() as f32);
        let truth: Vec<u32> = (0..700).map(|j| (j * 31 % 650) as u32).collect();
        let r = ranks_real(&a, &b, &truth);
        for q in (0..700).step_by(37) {
            let d: Vec<f64> = (0..650)
                .map(|i| {
                    (0..3)
                        .map(|k| f64::from(a[(k, q)] - b[(k, i)]).powi(2))
                        .sum::<f64>()
                })
                .collect();
            let dt = d[truth[q] as usize];
            let closer = d.iter().filter(|x| **x < dt - 1e-5).count();
            assert!(
                (r.expected[q] - (closer as f64 + 1.0)).abs() <= 1.0,
                "query {q}"
            );
            let arg = (0..650).min_by(|&x, &y| d[x].total_cmp(&d[y])).unwrap();
            assert!((d[r.top1[q] as usize] - d[arg]).abs() < 1e-5);
        }
        // Identical descriptors: every query ranks its own copy first.
        let same = ranks_real(&a, &a, &(0..700).collect::<Vec<u32>>());
        assert!(same.hit_rate(0.0) > 0.99);
    }

    #[test]
    fn tied_minima_and_expected_curve() {
        let b = [0b0000u16, 0b0001, 0b0000, 0b1111, 0b0000];
        assert_eq!(tied_minima_binary(&0b0000u16, &b), vec![0, 2, 4]);
        assert_eq!(tied_minima_binary(&0b0111u16, &b), vec![3]);
        assert_eq!(tied_minima_binary(&0b1000u16, &b), vec![0, 2, 4]);
        assert!(tied_minima_binary::<u16>(&0, &[]).is_empty());
        let m = DMatrix::from_column_slice(2, 4, &[0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 2.0, 2.0]);
        assert_eq!(tied_minima_real(&[0.5, 0.5], &m), vec![0, 1, 2]);
        assert_eq!(tied_minima_real(&[2.0, 1.9], &m), vec![3]);
        // Query 0 ties between errors 0.0 and 0.2 (half a hit at 0.1), query 1 is exact.
        let tied = vec![vec![0.0, 0.2], vec![0.05]];
        assert_eq!(
            expected_error_curve(&tied, &[0.0, 0.1, 0.2]),
            vec![0.25, 0.75, 1.0]
        );
        // One candidate per query: the plain curve.
        let one: Vec<Vec<f64>> = [0.0, 0.05, 0.5].iter().map(|e| vec![*e]).collect();
        assert_eq!(
            expected_error_curve(&one, &[0.1]),
            error_curve(&[0.0, 0.05, 0.5], &[0.1])
        );
        assert_eq!(fraction_below(&[0.1, 0.05], 0.1, false), 0.5);
        assert_eq!(fraction_below(&[], 0.1, false), 0.0);
    }

    #[test]
    fn error_curve_is_a_cdf() {
        let e = [0.0, 0.05, 0.1, 0.2, 0.5];
        assert_eq!(
            error_curve(&e, &[0.0, 0.1, 0.25, 1.0]),
            vec![0.2, 0.6, 0.8, 1.0]
        );
    }

    #[test]
    fn fast_ranks_and_matches_equal_the_core_ones() {
        for bits in [16, 64] {
            let (model, values, vectors) = setup(bits);
            let a = model.encode_exact(&values, vectors.as_ref()).unwrap();
            let mut rng = SplitMix(7);
            let shuffled = Mat::from_fn(300, 25, |i, j| {
                vectors[((i * 7) % 300, j)] + 0.1 * rng.normal()
            });
            let b = model.encode_exact(&values, shuffled.as_ref()).unwrap();
            let truth: Vec<u32> = (0..300).map(|i| ((i * 7) % 300) as u32).collect();
            let got = a.ranks_in(&b, &truth).unwrap();
            let want = match (&a, &b) {
                (Codes::B16(q), Codes::B16(d)) => ranks_binary(q, d, &truth),
                (Codes::B64(q), Codes::B64(d)) => ranks_binary(q, d, &truth),
                _ => unreachable!(),
            };
            assert_eq!(got, want);
        }
    }
}
