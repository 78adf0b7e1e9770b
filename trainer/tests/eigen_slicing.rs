//! Spectrum slicing (`EigenParams::slices ≥ 2`): same eigenpairs as the plain single-shift solve,
//! no eigenvalue missing or duplicated at the slice boundaries (also inside exactly repeated
//! eigenvalues), and output independent of the thread count.

use lbssd_trainer::geometry::eigen::{self, EigenParams, Spectrum};
use lbssd_trainer::geometry::operators::{self, Operators};
use lbssd_trainer::geometry::shapes;

fn solve(ops: &Operators, k: usize, slices: usize, threads: usize) -> Spectrum {
    eigen::solve(
        &ops.stiffness,
        &ops.mass,
        &EigenParams {
            k,
            slices,
            threads,
            ..Default::default()
        },
    )
    .unwrap()
}

/// Compares a sliced solve with the plain one: the slicing really ran (no fallback), every
/// eigenvalue agrees (a missing or duplicated eigenvalue would shift all later ones), and the
/// residual and orthogonality meet the tolerances.
fn assert_same_pairs(plain: &Spectrum, sliced: &Spectrum, slices: usize, what: &str) {
    assert_eq!(plain.stats.slices, 1, "{what}: plain path");
    assert_eq!(sliced.stats.slices, slices, "{what}: slicing fell back");
    assert_eq!(plain.k(), sliced.k());
    let k = plain.k();
    let scale = plain.values[k - 1];
    for j in 0..k {
        let (a, b) = (plain.values[j], sliced.values[j]);
        assert!(
            (a - b).abs() <= 1e-9 * scale,
            "{what}: pair {j}: plain {a} vs sliced {b}"
        );
    }
    assert!(
        sliced.max_residual < 1e-8,
        "{what}: {:.2e}",
        sliced.max_residual
    );
    assert!(
        sliced.orthogonality_error < 1e-8,
        "{what}: {:.2e}",
        sliced.orthogonality_error
    );
}

/// M-inner product `φ_aᵀ M ψ_b`.
fn m_dot(a: &Spectrum, i: usize, b: &Spectrum, j: usize, mass: &[f64]) -> f64 {
    (0..a.n())
        .map(|r| a.vectors[(r, i)] * mass[r] * b.vectors[(r, j)])
        .sum()
}

/// Each sliced vector's projection onto the plain eigenspace of its eigenvalue has unit norm.
fn assert_same_eigenspaces(plain: &Spectrum, sliced: &Spectrum, mass: &[f64], what: &str) {
    let k = plain.k();
    let scale = plain.values[k - 1];
    for j in 0..k {
        let lam = sliced.values[j];
        // The cluster of plain pairs at this eigenvalue; skip clusters cut by k (the plain
        // solve may hold a different part of a repeated eigenvalue than the sliced one).
        let members: Vec<usize> = (0..k)
            .filter(|&i| (plain.values[i] - lam).abs() <= 1e-6 * scale)
            .collect();
        if members.contains(&(k - 1)) {
            continue;
        }
        let proj: f64 = members
            .iter()
            .map(|&i| m_dot(plain, i, sliced, j, mass).powi(2))
            .sum();
        assert!(
            (proj - 1.0).abs() < 1e-6,
            "{what}: sliced vector {j} (λ = {lam}) projects with norm² {proj} onto the plain \
             eigenspace of {} vectors",
            members.len()
        );
    }
}

/// A flat 2 × 1 rectangle: Neumann eigenvalues π²(a²/4 + b²) include exact doubles, e.g.
/// (a, b) = (2, 0) and (0, 1).
#[test]
fn sliced_rectangle_matches_plain_solve() {
    let mesh = shapes::rectangle(2.0, 1.0, 80, 40);
    let ops = operators::build(&mesh).unwrap();
    let k = 150;
    let plain = solve(&ops, k, 1, 1);
    for slices in [2, 3] {
        let sliced = solve(&ops, k, slices, 1);
        let what = format!("rectangle, {slices} slices");
        assert_same_pairs(&plain, &sliced, slices, &what);
        assert_same_eigenspaces(&plain, &sliced, &ops.mass, &what);
    }
}

/// An icosphere: eigenvalues in near-degenerate clusters of 2l+1, so slice boundaries fall
/// inside or next to clusters; the cluster sizes must survive.
#[test]
fn sliced_icosphere_keeps_multiplicities() {
    let mesh = shapes::icosphere(4, 1.0);
    let ops = operators::build(&mesh).unwrap();
    let k = 144; // l ≤ 11
    let plain = solve(&ops, k, 1, 1);
    let sliced = solve(&ops, k, 3, 1);
    assert_same_pairs(&plain, &sliced, 3, "icosphere");
    assert_same_eigenspaces(&plain, &sliced, &ops.mass, "icosphere");
    // Clusters: the 2l+1 values of degree l lie far below the first of degree l+1.
    for l in 1..11usize {
        let last = sliced.values[(l + 1) * (l + 1) - 1];
        let next = sliced.values[(l + 1) * (l + 1)];
        assert!(next > last * 1.02, "l = {l}: {last} then {next}");
    }
}

/// Same input, same thread count ⇒ the same bits; one or two threads ⇒ the same eigenvalues to
/// rounding (the slices are independent runs, each sequential inside).
#[test]
fn sliced_solve_is_deterministic() {
    let mesh = shapes::rectangle(1.5, 1.0, 60, 40);
    let ops = operators::build(&mesh).unwrap();
    let a = solve(&ops, 130, 3, 2);
    let b = solve(&ops, 130, 3, 2);
    let c = solve(&ops, 130, 3, 1);
    assert_eq!(a.stats.slices, 3);
    assert_eq!(a.values, b.values);
    for j in 0..a.k() {
        for i in 0..a.n() {
            assert_eq!(a.vectors[(i, j)].to_bits(), b.vectors[(i, j)].to_bits());
        }
    }
    let scale = a.values[a.k() - 1];
    for (x, y) in a.values.iter().zip(&c.values) {
        assert!((x - y).abs() <= 1e-12 * scale);
    }
}

/// `slices: 0` picks the plain solve on one thread and slicing on two (for k ≥ 120).
#[test]
fn automatic_slice_count() {
    let mesh = shapes::rectangle(1.5, 1.0, 60, 40);
    let ops = operators::build(&mesh).unwrap();
    assert_eq!(solve(&ops, 130, 0, 1).stats.slices, 1);
    assert_eq!(solve(&ops, 130, 0, 2).stats.slices, 2);
    assert_eq!(solve(&ops, 40, 0, 2).stats.slices, 1);
}
