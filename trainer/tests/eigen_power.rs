//! The squared shift-invert operator (`EigenParams::power = 2`, the automatic choice of the plain
//! solve): the same eigenpairs as power 1, its shift rule, the fallback to power 1 and the
//! parameter check.

use lbssd_trainer::geometry::eigen::{self, EigenError, EigenParams, Spectrum};
use lbssd_trainer::geometry::operators::{self, Operators};
use lbssd_trainer::geometry::shapes;
use std::f64::consts::PI;

fn solve(ops: &Operators, params: EigenParams) -> Result<Spectrum, EigenError> {
    eigen::solve(&ops.stiffness, &ops.mass, &params)
}

fn torus() -> Operators {
    // 4,800 vertices, no symmetry that makes the spectrum degenerate beyond pairs.
    operators::build(&shapes::torus(1.0, 0.37, 80, 60)).unwrap()
}

/// `max_j |a_j − b_j| / λ_{k−1}`.
fn max_value_diff(a: &Spectrum, b: &Spectrum) -> f64 {
    let scale = a.values[a.k() - 1];
    a.values
        .iter()
        .zip(&b.values)
        .map(|(x, y)| (x - y).abs() / scale)
        .fold(0.0, f64::max)
}

#[test]
fn squared_operator_gives_the_pairs_of_the_plain_one() {
    let ops = torus();
    let k = 120;
    let plain = solve(
        &ops,
        EigenParams {
            k,
            power: 1,
            ..Default::default()
        },
    )
    .unwrap();
    let auto = solve(
        &ops,
        EigenParams {
            k,
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(plain.stats.power, 1);
    assert_eq!(plain.stats.shift, -0.01);
    assert_eq!(auto.stats.power, 2, "automatic choice on a unit-area mesh");
    // Unit area: the squared run shifts to −4π (Weyl's scale of λ₁), below the default −0.01.
    assert!((auto.stats.shift + 4.0 * PI).abs() < 1e-9 * 4.0 * PI);
    let diff = max_value_diff(&plain, &auto);
    assert!(diff < 1e-10, "eigenvalues differ by {diff:.2e} of λ_max");
    assert!(auto.max_residual < 1e-8 && auto.orthogonality_error < 1e-10);
    // The squared run needs a smaller basis: fewer Lanczos columns before the refinement
    // even though each counts twice (two solves per column).
    let refine = k + 16;
    let plain_basis = plain.stats.operator_columns - refine;
    let squared_basis = (auto.stats.operator_columns - refine) / 2;
    assert!(
        squared_basis < plain_basis,
        "basis {squared_basis} (squared) vs {plain_basis} (plain)"
    );
    // Eigenvectors: the same up to sign inside clusters of (numerically) equal eigenvalues, so
    // compare the M-projections onto the plain solve's eigenspaces: ‖Φ_plainᵀ M φ_auto‖ = 1.
    let n = plain.n();
    let top = plain.values[k - 1];
    for j in 0..k {
        // Skip the last cluster: its eigenspace may continue beyond the k computed pairs.
        if (top - plain.values[j]).abs() <= 1e-6 * top {
            continue;
        }
        let mut norm2 = 0.0;
        for i in 0..k {
            if (plain.values[i] - plain.values[j]).abs() > 1e-6 * plain.values[k - 1] {
                continue;
            }
            let dot: f64 = (0..n)
                .map(|v| plain.vectors[(v, i)] * ops.mass[v] * auto.vectors[(v, j)])
                .sum();
            norm2 += dot * dot;
        }
        assert!(
            (norm2.sqrt() - 1.0).abs() < 1e-7,
            "pair {j}: eigenspace projection {}",
            norm2.sqrt()
        );
    }
}

#[test]
fn a_more_negative_shift_is_kept_by_the_squared_run() {
    let ops = torus();
    let s = solve(
        &ops,
        EigenParams {
            k: 40,
            shift: -50.0,
            power: 2,
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(s.stats.power, 2);
    assert_eq!(s.stats.shift, -50.0);
    assert!(s.max_residual < 1e-8);
}

#[test]
fn automatic_power_falls_back_to_the_plain_operator() {
    // A basis of k + 4 blocks forces restarts (measured: 7 with power 2, 11 with power 1); the
    // automatic squared run gives up after 4 and the plain run (up to 50 restarts) delivers the
    // pairs. An explicit power 2 with 4 restarts reports the failure instead.
    let ops = torus();
    let base = EigenParams {
        k: 40,
        block_size: 8,
        subspace_dim: Some(72),
        ..Default::default()
    };
    let auto = solve(&ops, base.clone()).unwrap();
    assert_eq!(auto.stats.power, 1, "fell back");
    assert!(auto.stats.restarts > 0);
    let explicit = solve(
        &ops,
        EigenParams {
            power: 2,
            max_restarts: 4,
            ..base.clone()
        },
    );
    assert!(
        matches!(explicit, Err(EigenError::NotConverged { .. })),
        "{explicit:?}"
    );
    let plain = solve(&ops, EigenParams { power: 1, ..base }).unwrap();
    assert!(max_value_diff(&plain, &auto) < 1e-12);
}

#[test]
fn power_above_two_is_rejected() {
    let ops = torus();
    let r = solve(
        &ops,
        EigenParams {
            k: 10,
            power: 3,
            ..Default::default()
        },
    );
    assert!(matches!(r, Err(EigenError::BadParams(_))), "{r:?}");
}

#[test]
fn two_threads_and_slices_give_the_same_pairs() {
    // The plain squared solve on two threads (rows of the products and columns of the solves
    // split between the threads), and spectrum slicing (the bottom run on T² unless power 1
    // is asked for), against the sequential plain solve with power 1.
    let ops = torus();
    let k = 160;
    let base = EigenParams {
        k,
        power: 1,
        slices: 1,
        ..Default::default()
    };
    let reference = solve(&ops, base.clone()).unwrap();
    let parallel = solve(
        &ops,
        EigenParams {
            threads: 2,
            power: 0,
            ..base.clone()
        },
    )
    .unwrap();
    assert_eq!((parallel.stats.power, parallel.stats.slices), (2, 1));
    assert!(max_value_diff(&reference, &parallel) < 1e-10);
    for power in [0, 1] {
        let sliced = solve(
            &ops,
            EigenParams {
                threads: 2,
                slices: 2,
                power,
                ..base.clone()
            },
        )
        .unwrap();
        assert_eq!(sliced.stats.slices, 2, "power {power}: slicing fell back");
        let bottom = if power == 1 { 1 } else { 2 };
        assert_eq!(sliced.stats.power, bottom, "power of the bottom run");
        let diff = max_value_diff(&reference, &sliced);
        assert!(diff < 1e-9, "power {power}: {diff:.2e}");
        assert!(sliced.max_residual < 1e-8 && sliced.orthogonality_error < 1e-8);
    }
}
