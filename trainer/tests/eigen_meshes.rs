//! Eigensolver checks on meshes with analytic Laplace–Beltrami spectra, and on real data when
//! `../shared/data` (or `$LBSSD_DATA`) exists.

use lbssd_trainer::geometry::eigen::{self, EigenParams};
use lbssd_trainer::geometry::operators::{self, OperatorParams};
use lbssd_trainer::geometry::shapes;
use std::f64::consts::PI;

/// Unit-area sphere: λ_l = l(l+1)·4π with multiplicity 2l+1.
#[test]
fn icosphere_spectrum_matches_spherical_harmonics() {
    let mesh = shapes::icosphere(5, 1.0);
    // 2,562 vertices (s = 4) give 1.3% error at l = 5; s = 5 is needed for 1%.
    assert_eq!(mesh.vertices.len(), 10242);
    let ops = operators::build(&mesh).unwrap();
    let s = eigen::solve(
        &ops.stiffness,
        &ops.mass,
        &EigenParams {
            k: 40,
            // Multiplicity up to 11 (l = 5): the block must be at least that wide.
            block_size: 16,
            ..Default::default()
        },
    )
    .unwrap();
    eprintln!(
        "icosphere 10242: max residual {:.2e}, orthogonality {:.2e}",
        s.max_residual, s.orthogonality_error
    );
    assert!(s.values[0].abs() < 1e-8);
    let mut worst = 0.0f64;
    for l in 1..=5usize {
        let exact = (l * (l + 1)) as f64 * 4.0 * PI;
        // The 2l+1 copies occupy indices l²..(l+1)².
        for j in l * l..(l + 1) * (l + 1) {
            let rel = (s.values[j] - exact).abs() / exact;
            worst = worst.max(rel);
            assert!(rel < 0.01, "l={l}, pair {j}: {} vs {exact}", s.values[j]);
        }
        // The next eigenvalue belongs to l+1 and is clearly separated.
        let next = s.values[(l + 1) * (l + 1)];
        assert!(next > exact * 1.1, "multiplicity of l={l} exceeds 2l+1");
    }
    eprintln!("icosphere 10242: worst relative error for l ≤ 5: {worst:.2e}");
    assert!(s.max_residual < 1e-8);
    assert!(s.orthogonality_error < 1e-10);
}

/// Flat `w × h` rectangle, natural (Neumann) boundary: λ = π²(a²/w² + b²/h²), a, b ≥ 0.
#[test]
fn rectangle_spectrum_matches_neumann_modes() {
    let (w, h) = (2.0, 1.0);
    let mesh = shapes::rectangle(w, h, 80, 40);
    let ops = operators::build_with(
        &mesh,
        &OperatorParams {
            unit_area: false,
            ..Default::default()
        },
    )
    .unwrap();
    let k = 20;
    let s = eigen::solve(
        &ops.stiffness,
        &ops.mass,
        &EigenParams {
            k,
            ..Default::default()
        },
    )
    .unwrap();
    let mut exact: Vec<f64> = (0..10)
        .flat_map(|a| {
            (0..10).map(move |b| PI * PI * ((a * a) as f64 / (w * w) + (b * b) as f64 / (h * h)))
        })
        .collect();
    exact.sort_by(f64::total_cmp);
    let mut worst = 0.0f64;
    for (j, (v, e)) in s.values.iter().zip(&exact).enumerate().skip(1) {
        let rel = (v - e).abs() / e;
        worst = worst.max(rel);
        assert!(rel < 0.01, "pair {j}: {v} vs {e}");
    }
    eprintln!(
        "rectangle 81x41: worst relative error over 19 modes {worst:.2e}, residual {:.2e}",
        s.max_residual
    );
    assert!(s.values[0].abs() < 1e-8);
}

/// Scaling the mesh by `c` scales the eigenvalues (without unit-area normalisation) by `1/c²`;
/// with unit-area normalisation they do not change.
#[test]
fn eigenvalues_scale_with_inverse_area() {
    let base = shapes::icosphere(3, 1.0);
    let mut big = base.clone();
    for v in &mut big.vertices {
        for x in v.iter_mut() {
            *x *= 10.0;
        }
    }
    let p = EigenParams {
        k: 10,
        ..Default::default()
    };
    let raw = OperatorParams {
        unit_area: false,
        ..Default::default()
    };
    let a = operators::build_with(&base, &raw).unwrap();
    let b = operators::build_with(&big, &raw).unwrap();
    // The shift −0.01 is below 0 for both, so both factorisations are definite.
    let sa = eigen::solve(&a.stiffness, &a.mass, &p).unwrap();
    let sb = eigen::solve(&b.stiffness, &b.mass, &p).unwrap();
    for j in 1..10 {
        let rel = (sb.values[j] * 100.0 - sa.values[j]).abs() / sa.values[j];
        assert!(rel < 1e-9, "pair {j}");
    }
    let ua = operators::build(&base).unwrap();
    let ub = operators::build(&big).unwrap();
    let va = eigen::solve(&ua.stiffness, &ua.mass, &p).unwrap();
    let vb = eigen::solve(&ub.stiffness, &ub.mass, &p).unwrap();
    for j in 1..10 {
        assert!((va.values[j] - vb.values[j]).abs() < 1e-9 * va.values[j]);
    }
}

/// A real SCAPE pose: 100 eigenpairs, residuals and orthogonality at the documented tolerance,
/// λ₁ in the range REFERENCE.md reports (≈ 4.6 at unit area).
#[test]
fn scape_mesh_spectrum_is_accurate() {
    let Some(dir) = lbssd_trainer::evaluation::dataset::data_root() else {
        eprintln!("skipping: no ../shared/data and no $LBSSD_DATA");
        return;
    };
    let path = dir.join("scape/Meshes/mesh000.off");
    if !path.exists() {
        eprintln!("skipping: {} not found", path.display());
        return;
    }
    let mesh = lbssd_trainer::geometry::mesh::read(&path).unwrap().mesh;
    let ops = operators::build(&mesh).unwrap();
    let s = eigen::solve(
        &ops.stiffness,
        &ops.mass,
        &EigenParams {
            k: 100,
            ..Default::default()
        },
    )
    .unwrap();
    eprintln!(
        "SCAPE mesh000 k=100: λ1 {:.4}, λ99 {:.2}, max residual {:.2e}, orthogonality {:.2e}",
        s.values[1], s.values[99], s.max_residual, s.orthogonality_error
    );
    assert!(s.values[0].abs() < 1e-6);
    assert!(s.values[1] > 3.0 && s.values[1] < 6.0);
    assert!(s.max_residual < 1e-8);
    assert!(s.orthogonality_error < 1e-10);
}
