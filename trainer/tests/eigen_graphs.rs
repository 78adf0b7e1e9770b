//! Eigensolver checks on graph Laplacians with known spectra (no mesh code involved).

use lbssd_trainer::geometry::eigen::{self, EigenError, EigenParams};
use sprs::{CsMat, TriMat};
use std::f64::consts::PI;

/// Laplacian of the grid graph `nx × ny` (path graph when `ny = 1`), PSD sign convention.
fn grid_laplacian(nx: usize, ny: usize) -> CsMat<f64> {
    let n = nx * ny;
    let mut t = TriMat::new((n, n));
    let id = |i: usize, j: usize| i + nx * j;
    for j in 0..ny {
        for i in 0..nx {
            let mut add_edge = |a: usize, b: usize| {
                t.add_triplet(a, b, -1.0);
                t.add_triplet(b, a, -1.0);
                t.add_triplet(a, a, 1.0);
                t.add_triplet(b, b, 1.0);
            };
            if i + 1 < nx {
                add_edge(id(i, j), id(i + 1, j));
            }
            if j + 1 < ny {
                add_edge(id(i, j), id(i, j + 1));
            }
        }
    }
    t.to_csr()
}

fn path_eigenvalue(n: usize, k: usize) -> f64 {
    2.0 - 2.0 * (PI * k as f64 / n as f64).cos()
}

fn params(k: usize) -> EigenParams {
    EigenParams {
        k,
        ..Default::default()
    }
}

#[test]
fn path_graph_with_scalar_mass_matches_closed_form() {
    let n = 3000;
    let l = grid_laplacian(n, 1);
    let c = 2.5;
    let mass = vec![c; n];
    let k = 40;
    let s = eigen::solve(&l, &mass, &params(k)).expect("solve");
    assert!(!s.stats.dense);
    eprintln!(
        "path n={n} k={k}: max residual {:.2e}, orthogonality {:.2e}, restarts {}, columns {}",
        s.max_residual, s.orthogonality_error, s.stats.restarts, s.stats.operator_columns
    );
    let mut worst = 0.0f64;
    for (j, &v) in s.values.iter().enumerate() {
        let exact = path_eigenvalue(n, j) / c;
        let err = (v - exact).abs() / exact.max(path_eigenvalue(n, 1) / c);
        worst = worst.max(err);
    }
    eprintln!("path: worst relative eigenvalue error {worst:.2e}");
    assert!(worst < 1e-9, "worst relative error {worst}");
    assert!(s.max_residual < 1e-8);
    assert!(s.orthogonality_error < 1e-10);
    // Null vector: constant, M-normalised, positive by the sign rule.
    let expect = 1.0 / (c * n as f64).sqrt();
    for i in 0..n {
        assert!((s.vectors[(i, 0)] - expect).abs() < 1e-8 * expect);
    }
}

#[test]
fn grid_graph_eigenvalues_are_sums_of_path_eigenvalues() {
    let (nx, ny) = (60, 45);
    let l = grid_laplacian(nx, ny);
    let mass = vec![1.0; nx * ny];
    let k = 60;
    let s = eigen::solve(&l, &mass, &params(k)).expect("solve");
    let mut exact: Vec<f64> = (0..nx)
        .flat_map(|i| (0..ny).map(move |j| path_eigenvalue(nx, i) + path_eigenvalue(ny, j)))
        .collect();
    exact.sort_by(f64::total_cmp);
    let mut worst = 0.0f64;
    for (v, e) in s.values.iter().zip(&exact) {
        worst = worst.max((v - e).abs() / e.max(exact[1]));
    }
    eprintln!(
        "grid {nx}x{ny}: worst relative eigenvalue error {worst:.2e}, residual {:.2e}, orth {:.2e}",
        s.max_residual, s.orthogonality_error
    );
    assert!(worst < 1e-9);
    // Ascending order.
    assert!(s.values.windows(2).all(|w| w[0] <= w[1]));
}

/// A non-uniform mass: compare the Lanczos path with the dense path on the same pencil.
#[test]
fn lanczos_agrees_with_dense_solver_on_nonuniform_mass() {
    let (nx, ny) = (40, 30);
    let n = nx * ny;
    let l = grid_laplacian(nx, ny);
    let mass: Vec<f64> = (0..n)
        .map(|i| 0.5 + ((i * 7919) % 97) as f64 / 97.0)
        .collect();
    let k = 30;
    let lanczos = eigen::solve(&l, &mass, &params(k)).expect("lanczos");
    let dense = eigen::solve(
        &l,
        &mass,
        &EigenParams {
            k,
            subspace_dim: Some(n),
            ..Default::default()
        },
    )
    .expect("dense");
    assert!(!lanczos.stats.dense && dense.stats.dense);
    for j in 1..k {
        let rel = (lanczos.values[j] - dense.values[j]).abs() / dense.values[j];
        assert!(
            rel < 1e-9,
            "pair {j}: {} vs {}",
            lanczos.values[j],
            dense.values[j]
        );
    }
    // Simple eigenvalues ⇒ same vectors after the sign rule.
    for j in 0..k {
        let gap_ok = (j == 0 || dense.values[j] - dense.values[j - 1] > 1e-6)
            && (j + 1 == k || dense.values[j + 1] - dense.values[j] > 1e-6);
        if !gap_ok {
            continue;
        }
        let diff = (0..n)
            .map(|i| (lanczos.vectors[(i, j)] - dense.vectors[(i, j)]).abs())
            .fold(0.0, f64::max);
        assert!(diff < 1e-6, "vector {j} differs by {diff}");
    }
    // M-orthonormality of both.
    assert!(lanczos.orthogonality_error < 1e-10);
    assert!(dense.orthogonality_error < 1e-10);
}

#[test]
fn solve_is_deterministic() {
    let l = grid_laplacian(50, 40);
    let mass = vec![1.0; 2000];
    let a = eigen::solve(&l, &mass, &params(20)).unwrap();
    let b = eigen::solve(&l, &mass, &params(20)).unwrap();
    assert_eq!(a.values, b.values);
    assert_eq!(a.vectors, b.vectors);
}

#[test]
fn sign_rule_makes_largest_entry_positive() {
    let l = grid_laplacian(500, 1);
    let mass = vec![1.0; 500];
    let s = eigen::solve(&l, &mass, &params(10)).unwrap();
    for j in 0..10 {
        let col: Vec<f64> = (0..500).map(|i| s.vectors[(i, j)]).collect();
        let max = col.iter().fold(0.0f64, |a, x| a.max(x.abs()));
        let first = col.iter().find(|x| x.abs() >= max * (1.0 - 1e-9)).unwrap();
        assert!(*first > 0.0);
    }
}

#[test]
fn bad_inputs_are_errors_not_panics() {
    let l = grid_laplacian(10, 10);
    let mass = vec![1.0; 100];
    assert!(matches!(
        eigen::solve(&l, &mass, &params(100)),
        Err(EigenError::BadK { k: 100, n: 100 })
    ));
    assert!(matches!(
        eigen::solve(&l, &mass, &params(0)),
        Err(EigenError::BadK { .. })
    ));
    assert!(matches!(
        eigen::solve(&l, &mass[..99], &params(5)),
        Err(EigenError::ShapeMismatch { .. })
    ));
    let mut bad = mass.clone();
    bad[7] = 0.0;
    assert!(matches!(
        eigen::solve(&l, &bad, &params(5)),
        Err(EigenError::BadMass { index: 7, .. })
    ));
    let p = EigenParams {
        k: 5,
        shift: 0.5,
        ..Default::default()
    };
    assert!(matches!(
        eigen::solve(&l, &mass, &p),
        Err(EigenError::BadParams(_))
    ));
    // An indefinite "stiffness" cannot be factored with a negative shift.
    let big = grid_laplacian(100, 30);
    let neg = &big * -1.0;
    assert!(matches!(
        eigen::solve(&neg, &vec![1.0; 3000], &params(5)),
        Err(EigenError::Factor(_))
    ));
    let mut nan = big.clone();
    nan.data_mut()[3] = f64::NAN;
    assert!(eigen::solve(&nan, &vec![1.0; 3000], &params(5)).is_err());
}

#[test]
fn k_at_least_n_minus_one_uses_dense_path() {
    let l = grid_laplacian(7, 3);
    let mass = vec![1.0; 21];
    let s = eigen::solve(&l, &mass, &params(20)).unwrap();
    assert!(s.stats.dense);
    assert_eq!(s.values.len(), 20);
    assert!(s.values[0].abs() < 1e-12);
}
