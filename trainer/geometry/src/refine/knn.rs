//! Nearest neighbours between two point sets in a low-dimensional embedding (the rows of two
//! matrices), by blocked brute force on faer's GEMM: `‖q − y‖² = ‖q‖² − 2 q·y + ‖y‖²`, where the
//! `q·y` of a block of queries against a block of points is one matrix product in `f32`.
//!
//! Chosen over a k-d tree by measurement (`trainer/examples/knn_bench.rs`, figures in
//! `docs/correspondence.md`, "Nearest neighbours"): on ZoomOut's searches a k-d tree is faster
//! only for a nearly exact map in at most about 56 dimensions, and 4–28× slower for a partly
//! wrong map or in the last steps' 126 dimensions, while the products run at GEMM speed.
//!
//! Ties (equal `f32` scores) go to the lowest point index, whatever the block split or the
//! number of threads, so results are deterministic.

use faer::linalg::matmul::matmul;
use faer::{Accum, Mat, MatMut, MatRef, Par};

/// Queries per block: one block's product is `QUERY_BLOCK × POINT_BLOCK` `f32` (512 KiB).
const QUERY_BLOCK: usize = 256;
/// Points per block.
const POINT_BLOCK: usize = 512;

/// Points prepared for repeated queries: the rows of an `n × d` matrix, stored transposed in
/// `f32` with their squared norms.
#[derive(Clone, Debug)]
pub struct PointSet {
    /// `d × n`, one column per point.
    points: Mat<f32>,
    /// `‖y_j‖²`, computed in `f64`.
    norms: Vec<f32>,
}

impl PointSet {
    /// The rows of `rows` (`n × d`) as points.
    pub fn new(rows: MatRef<'_, f64>) -> PointSet {
        let points = Mat::from_fn(rows.ncols(), rows.nrows(), |k, j| rows[(j, k)] as f32);
        let norms = (0..rows.nrows())
            .map(|j| {
                (0..rows.ncols())
                    .map(|k| rows[(j, k)] * rows[(j, k)])
                    .sum::<f64>() as f32
            })
            .collect();
        PointSet { points, norms }
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.norms.len()
    }

    /// `true` when there are no points.
    pub fn is_empty(&self) -> bool {
        self.norms.is_empty()
    }

    /// Dimension of the points.
    pub fn dim(&self) -> usize {
        self.points.nrows()
    }

    /// For each row of `queries` (`q × d`, `d` = [`PointSet::dim`]), the index of the nearest
    /// point (Euclidean; ties to the lowest index). Query blocks run in parallel where threads
    /// are available (the crate's `parallel` feature).
    ///
    /// # Panics
    /// When `queries.ncols() != self.dim()` or the set is empty.
    pub fn nearest(&self, queries: MatRef<'_, f64>) -> Vec<u32> {
        assert_eq!(queries.ncols(), self.dim(), "query dimension");
        assert!(!self.is_empty(), "no points to search");
        let blocks = queries.nrows().div_ceil(QUERY_BLOCK);
        let per_block = crate::par::map_range(blocks, |b| {
            let q0 = b * QUERY_BLOCK;
            let rows = QUERY_BLOCK.min(queries.nrows() - q0);
            self.nearest_block(queries.subrows(q0, rows))
        });
        per_block.into_iter().flatten().collect()
    }

    /// [`PointSet::nearest`] of one block of queries, on the calling thread.
    fn nearest_block(&self, queries: MatRef<'_, f64>) -> Vec<u32> {
        let q = queries.nrows();
        let qf = Mat::from_fn(q, queries.ncols(), |i, k| queries[(i, k)] as f32);
        let mut best = vec![f32::INFINITY; q];
        let mut arg = vec![0u32; q];
        // The block's products, column-major without padding (column `j` at `j · q`).
        let mut dots = vec![0.0f32; q * POINT_BLOCK];
        let n = self.len();
        let mut p0 = 0;
        while p0 < n {
            let w = POINT_BLOCK.min(n - p0);
            matmul(
                MatMut::from_column_major_slice_mut(&mut dots[..q * w], q, w),
                Accum::Replace,
                qf.as_ref(),
                self.points.as_ref().subcols(p0, w),
                1.0f32,
                Par::Seq,
            );
            let block = Scores {
                dots: &dots[..q * w],
                norms: &self.norms[p0..p0 + w],
                first: p0 as u32,
            };
            block.scan(&mut best, &mut arg);
            p0 += w;
        }
        arg
    }
}

/// One block's products `q·y` (`q × w`, column-major: one column of `q` per point) and its
/// points' squared norms (`w`).
struct Scores<'s> {
    dots: &'s [f32],
    norms: &'s [f32],
    /// The index of the block's first point.
    first: u32,
}

impl Scores<'_> {
    /// For every query `i` and point `j` of the block, in increasing `j`: the score `s = ‖y_j‖²
    /// − 2 q_i·y_j` (`‖q‖²` is the same for every point, so it is left out); where `s` is
    /// strictly below `best[i]`, `j` replaces the query's best (so ties keep the lowest index).
    /// [`LANES`] queries at a time, their bests held in registers over the block's points; the
    /// loop is compiled for AVX2 as well (`pulp`'s runtime dispatch, as the eigensolver's
    /// sweeps) and picked where the CPU has it. Every build gives the same result, since each
    /// score is the same one rounding of the same two numbers and the order over `j` is the
    /// same.
    fn scan(&self, best: &mut [f32], arg: &mut [u32]) {
        assert!(best.len() == arg.len() && self.dots.len() == best.len() * self.norms.len());
        #[cfg(target_arch = "x86_64")]
        if let Some(v3) = pulp::x86::V3::try_new() {
            return pulp::Simd::vectorize(
                v3,
                Scan {
                    scores: self,
                    best,
                    arg,
                },
            );
        }
        self.scan_lanes(best, arg);
    }

    /// [`Scores::scan`], written so that the compiler keeps each group of [`LANES`] queries in
    /// vector registers (a compare and two selects per score).
    #[inline(always)]
    fn scan_lanes(&self, best: &mut [f32], arg: &mut [u32]) {
        let q = best.len();
        let full = q - q % LANES;
        for i0 in (0..full).step_by(LANES) {
            let mut b: [f32; LANES] = best[i0..i0 + LANES].try_into().expect("LANES scores");
            let mut a: [u32; LANES] = arg[i0..i0 + LANES].try_into().expect("LANES indices");
            for (j, &norm) in self.norms.iter().enumerate() {
                let id = self.first + j as u32;
                let d: &[f32; LANES] = self.dots[j * q + i0..j * q + i0 + LANES]
                    .try_into()
                    .expect("LANES products");
                for l in 0..LANES {
                    let s = norm - 2.0 * d[l];
                    let below = s < b[l];
                    b[l] = if below { s } else { b[l] };
                    a[l] = if below { id } else { a[l] };
                }
            }
            best[i0..i0 + LANES].copy_from_slice(&b);
            arg[i0..i0 + LANES].copy_from_slice(&a);
        }
        self.scan_rows(best, arg, full);
    }

    /// [`Scores::scan`] of queries `from..` one at a time.
    fn scan_rows(&self, best: &mut [f32], arg: &mut [u32], from: usize) {
        for (j, &norm) in self.norms.iter().enumerate() {
            let col = &self.dots[j * best.len()..];
            let index = self.first + j as u32;
            for i in from..best.len() {
                let s = norm - 2.0 * col[i];
                if s < best[i] {
                    best[i] = s;
                    arg[i] = index;
                }
            }
        }
    }
}

/// Queries per group of [`Scores::scan_lanes`]: one AVX2 register of `f32`.
const LANES: usize = 8;

/// [`Scores::scan`] as `pulp` runs it under a target feature set.
#[cfg(target_arch = "x86_64")]
struct Scan<'a, 's> {
    scores: &'a Scores<'s>,
    best: &'a mut [f32],
    arg: &'a mut [u32],
}

#[cfg(target_arch = "x86_64")]
impl pulp::WithSimd for Scan<'_, '_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) {
        self.scores.scan_lanes(self.best, self.arg);
    }
}

/// For each row of `queries` (`q × d`), the index of the nearest row of `points` (`n × d`)
/// ([`PointSet::nearest`]; ties to the lowest index).
///
/// # Panics
/// When the column counts differ or `points` has no rows.
///
/// ```
/// use faer::mat;
/// use lbssd_geometry::refine::nearest_rows;
/// let points = mat![[0.0, 0.0], [1.0, 0.0], [0.0, 2.0]];
/// let queries = mat![[0.9, 0.1], [0.1, 1.5], [-1.0, -1.0]];
/// assert_eq!(nearest_rows(queries.as_ref(), points.as_ref()), vec![1, 2, 0]);
/// ```
pub fn nearest_rows(queries: MatRef<'_, f64>, points: MatRef<'_, f64>) -> Vec<u32> {
    PointSet::new(points).nearest(queries)
}

#[cfg(test)]
mod tests {
    use super::*;
    use lbssd_core::SplitMix64;

    #[test]
    fn blocked_search_equals_a_plain_scan() {
        let mut rng = SplitMix64(3);
        // Sizes that are not multiples of the blocks.
        let points = Mat::from_fn(1_337, 7, |_, _| rng.normal());
        let queries = Mat::from_fn(601, 7, |_, _| rng.normal());
        let got = nearest_rows(queries.as_ref(), points.as_ref());
        for i in 0..queries.nrows() {
            let d = |j: usize| {
                (0..7)
                    .map(|k| (queries[(i, k)] - points[(j, k)]).powi(2))
                    .sum::<f64>()
            };
            let best = (0..points.nrows())
                .min_by(|&x, &y| d(x).total_cmp(&d(y)))
                .unwrap();
            // f32 products: the found point is the nearest up to rounding.
            assert!(d(got[i] as usize) <= d(best) + 1e-4, "query {i}");
        }
    }

    #[test]
    fn the_vector_scan_equals_the_scalar_one_bit_for_bit() {
        // Queries not a multiple of 8 (the scalar tail), scores from a few values (many ties),
        // bests carried over from an earlier block.
        let mut rng = SplitMix64(5);
        for q in [1usize, 7, 8, 13, 256] {
            let w = 37;
            let dots: Vec<f32> = (0..q * w)
                .map(|_| (rng.next_u64() % 5) as f32 * 0.25)
                .collect();
            let norms: Vec<f32> = (0..w).map(|_| (rng.next_u64() % 3) as f32 * 0.5).collect();
            let block = Scores {
                dots: &dots,
                norms: &norms,
                first: 1_000,
            };
            let start: Vec<f32> = (0..q)
                .map(|i| if i % 3 == 0 { f32::INFINITY } else { -0.5 })
                .collect();
            let (mut best, mut arg) = (start.clone(), vec![7u32; q]);
            block.scan(&mut best, &mut arg);
            // The lanes as built without the dispatch (the wasm and non-AVX2 path).
            let (mut best_l, mut arg_l) = (start.clone(), vec![7u32; q]);
            block.scan_lanes(&mut best_l, &mut arg_l);
            let (mut best_s, mut arg_s) = (start, vec![7u32; q]);
            block.scan_rows(&mut best_s, &mut arg_s, 0);
            for (b, a) in [(&best, &arg), (&best_l, &arg_l)] {
                assert_eq!(a, &arg_s, "q = {q}");
                assert!(b
                    .iter()
                    .zip(&best_s)
                    .all(|(x, y)| x.to_bits() == y.to_bits()));
            }
        }
    }

    #[test]
    fn ties_go_to_the_lowest_index_and_points_find_themselves() {
        let points = Mat::from_fn(1_000, 3, |j, k| ((j / 2) * 3 + k) as f64 * 0.01);
        // Every point appears twice (rows 2m and 2m + 1): the first copy wins.
        let got = nearest_rows(points.as_ref(), points.as_ref());
        assert!(got.iter().enumerate().all(|(i, &j)| j as usize == i & !1));
    }
}
