//! The nearest-neighbour searches of the refinement (`lbssd_geometry::refine::knn`, blocked
//! brute force on faer's `f32` GEMM) against a k-d tree crate (`kiddo`'s `ImmutableKdTree`,
//! exact `nearest_one`), on the searches ZoomOut makes, in the same run:
//!
//! ```text
//! cargo run --release -p lbssd-trainer --example knn_bench [-- --repeat N]
//! ```
//!
//! The data: the browser demo's pair (`shapes::bumpy_sphere(5)`, 10,242 vertices, and its bent
//! copy, same vertex ids), 126 eigenpairs each; the points are B's spectral embedding
//! `Φ_B[:, :d]`, the queries A's embedding pushed through the functional map `C` fitted to a
//! pointwise map `π`, `Φ_A[:, :d] C` with `C = Φ_Aᵀ M_A Π Φ_B` (`d × d`), as in a ZoomOut step:
//! `π` is the true (identity) map (a step close to convergence) or the identity with 30% of
//! the vertices sent to random vertices (an early step; fixed seed). `d` is 26, 56 and 126: the first, a middle and the last
//! step's basis (20, 50, 120 eigenfunctions) plus the 6 columns of the orientation cue, which
//! here are 6 more eigenfunctions. Queries: 2,000 (the sampled steps; every 5th vertex) and
//! all 10,242 (the final map).
//!
//! Per case it prints the medians over `--repeat` alternating runs (default 5) of each side's
//! wall time on one thread and on two (the tree's build included, since every ZoomOut step has
//! new points; its query time alone next to it), and how many queries got a different point,
//! with the largest relative difference of their squared distances (both searches are exact, so
//! only `f32` rounding of near ties may differ).

use faer::Mat;
use kiddo::{ImmutableKdTree, SquaredEuclidean};
use lbssd_geometry::eigen::{solve, EigenParams};
use lbssd_geometry::operators::build;
use lbssd_geometry::refine::knn::PointSet;
use lbssd_geometry::shapes::bumpy::{bent_copy, bumpy_sphere};
use rayon::prelude::*;
use std::time::Instant;

/// Eigenpairs computed per shape: the largest `d` measured.
const EIGENPAIRS: usize = 126;

struct Embedding {
    /// `Φ_B[:, :EIGENPAIRS]`, one row per vertex of B.
    points: Mat<f64>,
    /// `Φ_A[:, :EIGENPAIRS] C`, one row per vertex of A.
    queries: Mat<f64>,
}

/// Both shapes' embeddings; `wrong` is the share of vertices the pointwise map sends to a random
/// vertex instead of their own.
fn embedding(wrong: f64) -> Result<Embedding, Box<dyn std::error::Error>> {
    let a = bumpy_sphere(5);
    let b = bent_copy(&a);
    let params = EigenParams {
        k: EIGENPAIRS,
        ..EigenParams::default()
    };
    let (oa, ob) = (build(&a)?, build(&b)?);
    let sa = solve(&oa.stiffness, &oa.mass, &params)?;
    let sb = solve(&ob.stiffness, &ob.mass, &params)?;
    let n = a.vertices.len();
    let mut rng = lbssd_core::SplitMix64(7);
    let map: Vec<usize> = (0..n)
        .map(|v| {
            let u = (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
            if u < wrong {
                (rng.next_u64() % n as u64) as usize
            } else {
                v
            }
        })
        .collect();
    // C = Φ_Aᵀ M_A Π Φ_B: B's eigenfunctions in A's basis through the vertex map π.
    let c = Mat::from_fn(EIGENPAIRS, EIGENPAIRS, |i, j| {
        (0..n)
            .map(|v| sa.vectors[(v, i)] * oa.mass[v] * sb.vectors[(map[v], j)])
            .sum::<f64>()
    });
    let queries = &sa.vectors * &c;
    Ok(Embedding {
        points: sb.vectors.clone(),
        queries,
    })
}

/// The first `d` columns of the rows `rows` of `m`, as fixed-size `f32` rows for the tree.
fn rows_f32<const D: usize>(m: &Mat<f64>, rows: &[usize]) -> Vec<[f32; D]> {
    rows.iter()
        .map(|&r| std::array::from_fn(|c| m[(r, c)] as f32))
        .collect()
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn squared(a: &[f32], b: &[f32]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (f64::from(*x) - f64::from(*y)).powi(2))
        .sum()
}

fn case<const D: usize>(
    e: &Embedding,
    wrong: f64,
    n_queries: usize,
    threads: usize,
    repeat: usize,
) -> Result<(), Box<dyn std::error::Error>> {
    let n = e.points.nrows();
    let step = n / n_queries.min(n);
    let query_rows: Vec<usize> = (0..n).step_by(step.max(1)).take(n_queries).collect();
    let all: Vec<usize> = (0..n).collect();
    let pts = e.points.subcols(0, D).to_owned();
    let qs = Mat::from_fn(query_rows.len(), D, |i, c| e.queries[(query_rows[i], c)]);
    let tree_pts: Vec<[f32; D]> = rows_f32(&e.points, &all);
    let tree_qs: Vec<[f32; D]> = rows_f32(&e.queries, &query_rows);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()?;
    let (mut brute_s, mut tree_s, mut query_s) = (Vec::new(), Vec::new(), Vec::new());
    let (mut brute, mut tree) = (Vec::new(), Vec::new());
    for _ in 0..repeat {
        pool.install(|| {
            let t = Instant::now();
            brute = PointSet::new(pts.as_ref()).nearest(qs.as_ref());
            brute_s.push(t.elapsed().as_secs_f64());
            let t = Instant::now();
            let kd: ImmutableKdTree<f32, D> = ImmutableKdTree::new_from_slice(&tree_pts);
            let tq = Instant::now();
            tree = tree_qs
                .par_iter()
                .map(|q| kd.nearest_one::<SquaredEuclidean>(q).item as u32)
                .collect::<Vec<u32>>();
            query_s.push(tq.elapsed().as_secs_f64());
            tree_s.push(t.elapsed().as_secs_f64());
        });
    }
    let mut differ = 0usize;
    let mut worst = 0.0f64;
    for (i, (&g, &k)) in brute.iter().zip(&tree).enumerate() {
        if g != k {
            differ += 1;
            let dg = squared(&tree_qs[i], &tree_pts[g as usize]);
            let dk = squared(&tree_qs[i], &tree_pts[k as usize]);
            worst = worst.max((dg - dk).abs() / dg.max(dk).max(f64::MIN_POSITIVE));
        }
    }
    let (b, t, q) = (median(brute_s), median(tree_s), median(query_s));
    println!(
        "| {:.0}% | {D} | {} × {n} | {threads} | {b:.4} | {t:.4} | {q:.4} | {:.2}× | {differ} | {worst:.1e} |",
        100.0 * wrong,
        query_rows.len(),
        t / b,
    );
    Ok(())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let repeat = match args.iter().position(|a| a == "--repeat") {
        Some(i) => args
            .get(i + 1)
            .and_then(|v| v.parse::<usize>().ok())
            .filter(|&r| r >= 1)
            .ok_or("--repeat needs a positive integer")?,
        None => 5,
    };
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    println!(
        "knn_bench: brute force (faer f32 GEMM) vs kiddo ImmutableKdTree, medians of {repeat}; load {}",
        load.split_whitespace().take(3).collect::<Vec<_>>().join(" ")
    );
    println!();
    println!("| map wrong | d | queries × points | threads | brute force (s) | k-d tree, build + queries (s) | of it queries (s) | tree / brute | different points | max rel. d² difference |");
    println!("|---|---|---|---|---|---|---|---|---|---|");
    for wrong in [0.0, 0.3] {
        let e = embedding(wrong)?;
        for threads in [1, 2] {
            for n_queries in [2000, usize::MAX] {
                case::<26>(&e, wrong, n_queries, threads, repeat)?;
                case::<56>(&e, wrong, n_queries, threads, repeat)?;
                case::<126>(&e, wrong, n_queries, threads, repeat)?;
            }
        }
    }
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    println!(
        "\nload after: {}",
        load.split_whitespace()
            .take(3)
            .collect::<Vec<_>>()
            .join(" ")
    );
    Ok(())
}
