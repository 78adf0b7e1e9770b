//! The geometry crate on its own, against analytic results: the unit sphere's spectrum through
//! the sliced solver on two threads (the parallel paths, or their sequential fallbacks when the
//! crate is built without `parallel`, as for wasm32) and heat-method distances against
//! great-circle arcs. `tests/run.sh` runs this file both ways.

use lbssd_geometry::eigen::EigenParams;
use lbssd_geometry::geodesic::HeatGeodesics;
use lbssd_geometry::shapes;
use lbssd_geometry::spectrum::compute;
use std::f64::consts::PI;

/// Unit-area sphere: λ_l = 4π·l(l+1) with multiplicity 2l + 1.
#[test]
fn sliced_sphere_spectrum_matches_spherical_harmonics() {
    let mesh = shapes::icosphere(4, 1.0);
    let params = EigenParams {
        k: 121,
        threads: 2,
        slices: 2,
        ..EigenParams::default()
    };
    let c = compute(&mesh, &params).unwrap();
    let values = &c.record.values;
    assert_eq!(values.len(), 121);
    assert!(values[0].abs() < 1e-8, "λ0 = {}", values[0]);
    for l in 1..=9usize {
        let exact = 4.0 * PI * (l * (l + 1)) as f64;
        for (j, value) in values
            .iter()
            .enumerate()
            .take((l + 1) * (l + 1))
            .skip(l * l)
        {
            let rel = (value - exact).abs() / exact;
            // 2,562 vertices: the discretisation error grows with l (1.3% at l = 5).
            assert!(
                rel < 0.01 * l as f64,
                "l = {l}, pair {j}: {value} vs {exact}"
            );
        }
    }
    assert!(values.windows(2).all(|w| w[0] <= w[1]));
    assert!(c.record.max_residual < 1e-8, "{}", c.record.max_residual);
    assert!(
        c.record.orthogonality_error < 1e-9,
        "{}",
        c.record.orthogonality_error
    );
    assert_eq!(c.stats.slices, 2);
}

/// On the unit sphere the geodesic distance between points `p`, `q` is `acos(p·q)`.
#[test]
fn heat_geodesics_follow_great_circles() {
    let mesh = shapes::icosphere(4, 1.0);
    let solver = HeatGeodesics::new(&mesh).unwrap();
    let sources = [0usize, 7, 400];
    let d = solver.distances(&sources).unwrap();
    for (j, &s) in sources.iter().enumerate() {
        let p = mesh.vertices[s];
        let mut worst = 0.0f64;
        for (v, q) in mesh.vertices.iter().enumerate() {
            let dot = (p[0] * q[0] + p[1] * q[1] + p[2] * q[2]).clamp(-1.0, 1.0);
            let exact = dot.acos();
            worst = worst.max((d[(v, j)] - exact).abs());
        }
        // Heat-method accuracy on 2,562 vertices: measured 0.029–0.032 (1% of the diameter π).
        assert!(worst < 0.02 * PI, "source {s}: worst error {worst}");
        assert_eq!(d[(s, j)], 0.0);
    }
}
