//! Evaluation of correspondences as the paper does it: CMC curves (the rank of each query's true
//! match among all candidates), top-1 matches, and geodesic-error curves.
//!
//! Ranks are 1-based. Hamming distances tie a lot, so a binary method's rank is the **expected
//! rank under random tie-breaking**, `closer + 1 + tied / 2` (see [`lbssd_core::Rank`]): a query
//! whose true match ties with 9 others at the best distance gets rank 5.5, not 1. Real-valued
//! distances are ranked the same way (ties are then rare).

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

/// The fraction of `errors` at or below each threshold (the geodesic-error curve: errors are
/// geodesic distances between matched and true vertex divided by the shape's diameter).
pub fn error_curve(errors: &[f64], thresholds: &[f64]) -> Vec<f64> {
    thresholds
        .iter()
        .map(|t| errors.iter().filter(|e| **e <= *t).count() as f64 / errors.len().max(1) as f64)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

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
        let mut rng = crate::nn::SplitMix(4);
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
    fn error_curve_is_a_cdf() {
        let e = [0.0, 0.05, 0.1, 0.2, 0.5];
        assert_eq!(
            error_curve(&e, &[0.0, 0.1, 0.25, 1.0]),
            vec![0.2, 0.6, 0.8, 1.0]
        );
    }
}
