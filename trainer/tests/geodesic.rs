//! Heat-method geodesics against great-circle distances, and sanity bounds on real data.

use lbssd_trainer::geometry::geodesic::{edge_dijkstra, GeodesicError, HeatGeodesics};
use lbssd_trainer::geometry::mesh::Mesh;
use lbssd_trainer::geometry::shapes;
use std::f64::consts::PI;

fn great_circle(a: [f64; 3], b: [f64; 3], r: f64) -> f64 {
    let c = (a[0] * b[0] + a[1] * b[1] + a[2] * b[2]) / (r * r);
    r * c.clamp(-1.0, 1.0).acos()
}

/// Max error relative to πr over all vertices, for a few sources.
fn sphere_error(mesh: &Mesh, solver: &HeatGeodesics, r: f64, sources: &[usize]) -> f64 {
    let d = solver.distances(sources).unwrap();
    let mut worst = 0.0f64;
    for (j, &s) in sources.iter().enumerate() {
        for (i, v) in mesh.vertices.iter().enumerate() {
            let exact = great_circle(mesh.vertices[s], *v, r);
            worst = worst.max((d[(i, j)] - exact).abs() / (PI * r));
        }
    }
    worst
}

#[test]
fn icosphere_distances_match_great_circles_within_two_percent() {
    for r in [1.0, 7.5] {
        let mesh = shapes::icosphere(5, r);
        let solver = HeatGeodesics::new(&mesh).unwrap();
        let worst = sphere_error(&mesh, &solver, r, &[0, 17, 5000]);
        eprintln!(
            "icosphere 10242, r = {r}: max |d − great circle| / πr = {worst:.2e} (h = {:.4})",
            solver.mean_edge_length()
        );
        assert!(worst < 0.02, "r = {r}: {worst}");
    }
}

#[test]
fn multi_source_batches_equal_single_source_queries() {
    let mesh = shapes::icosphere(3, 1.0);
    let solver = HeatGeodesics::new(&mesh).unwrap();
    let sources: Vec<usize> = (0..40).map(|i| (i * 13) % 642).collect();
    let all = solver.distances(&sources).unwrap();
    for (j, &s) in sources.iter().enumerate().step_by(7) {
        let one = solver.distance_from(s).unwrap();
        for i in 0..642 {
            assert!((all[(i, j)] - one[i]).abs() < 1e-12);
        }
        assert_eq!(one[s], 0.0);
    }
}

#[test]
fn farthest_point_sampling_spreads_samples() {
    let r = 2.0;
    let mesh = shapes::icosphere(4, r);
    let solver = HeatGeodesics::new(&mesh).unwrap();
    let (samples, radii) = solver.farthest_point_sampling(6, 0).unwrap();
    assert_eq!(samples[0], 0);
    let mut uniq = samples.clone();
    uniq.sort_unstable();
    uniq.dedup();
    assert_eq!(uniq.len(), 6);
    // The second sample is (nearly) antipodal to the first.
    let gc = great_circle(mesh.vertices[0], mesh.vertices[samples[1]], r);
    assert!(gc > 0.97 * PI * r, "second sample at {gc}");
    // Covering radii do not increase.
    assert!(radii.windows(2).all(|w| w[1] <= w[0] * (1.0 + 1e-9)));
    // Octahedral layout: after 6 samples every vertex is within ~πr/2·(1 + 3%) of one.
    assert!(radii[5] < 0.5 * PI * r * 1.03);
    let (a, b, len) = solver.diameter().unwrap();
    assert!((len - PI * r).abs() < 0.02 * PI * r, "diameter {len}");
    assert!(a != b);
    assert!(matches!(
        solver.farthest_point_sampling(3000, 0),
        Err(GeodesicError::TooManySamples { .. })
    ));
    assert!(matches!(
        solver.distances(&[2562]),
        Err(GeodesicError::VertexOutOfRange { .. })
    ));
}

#[test]
fn flat_rectangle_distances_are_euclidean() {
    let mesh = shapes::rectangle(2.0, 1.0, 80, 40);
    let solver = HeatGeodesics::new(&mesh).unwrap();
    let src = 20 * 81 + 40; // centre
    let d = solver.distance_from(src).unwrap();
    let c = mesh.vertices[src];
    let mut worst = 0.0f64;
    for (i, v) in mesh.vertices.iter().enumerate() {
        let e = ((v[0] - c[0]).powi(2) + (v[1] - c[1]).powi(2)).sqrt();
        worst = worst.max((d[i] - e).abs());
    }
    eprintln!("rectangle 2×1: max |d − euclidean| = {worst:.3e} (diagonal 1.118)");
    // Neumann-only boundary handling is the heat method's weak spot: 2.1% of the diagonal was
    // measured, at the far corners.
    assert!(worst < 0.03 * 1.118);
}

/// Real SCAPE pose: Euclidean distance ≤ geodesic ≤ shortest edge path (both bounds hold for the
/// exact geodesic), checked for the heat method with a small tolerance, plus the median ratio to
/// the edge path (edge paths overestimate by a few percent on triangle meshes).
#[test]
fn scape_distances_lie_between_euclidean_and_edge_path_bounds() {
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
    let solver = HeatGeodesics::new(&mesh).unwrap();
    let (_, _, diam) = solver.diameter().unwrap();
    for src in [0usize, 4321, 9000] {
        let heat = solver.distance_from(src).unwrap();
        let dij = edge_dijkstra(&mesh, src).unwrap();
        let mut ratios = Vec::new();
        let (mut below, mut above) = (0.0f64, 0.0f64);
        for (i, v) in mesh.vertices.iter().enumerate() {
            let p = mesh.vertices[src];
            let e = ((v[0] - p[0]).powi(2) + (v[1] - p[1]).powi(2) + (v[2] - p[2]).powi(2)).sqrt();
            below = below.max((e - heat[i]) / diam);
            above = above.max((heat[i] - dij[i]) / diam);
            if dij[i] > 0.05 * diam {
                ratios.push(heat[i] / dij[i]);
            }
        }
        ratios.sort_by(f64::total_cmp);
        let median = ratios[ratios.len() / 2];
        eprintln!(
            "SCAPE mesh000 source {src}: diameter {diam:.3}, max (euclid − heat)/diam {below:.2e}, \
             max (heat − edge path)/diam {above:.2e}, median heat/edge-path {median:.4}"
        );
        assert!(below < 0.01);
        assert!(above < 0.01);
        assert!(median > 0.85 && median < 1.0);
    }
}

/// Regression (hostile inputs, disconnected components): distances to another component used to
/// be finite numbers (the Poisson solution's arbitrary shift there); they are `+∞`, and each
/// component's own distances are those of the component alone.
#[test]
fn regression_disconnected_components_are_unreachable() {
    let a = shapes::icosphere(2, 1.0);
    let mut two = a.clone();
    let n = a.vertices.len();
    two.vertices
        .extend(a.vertices.iter().map(|p| [p[0] + 5.0, p[1], p[2]]));
    two.faces
        .extend(a.faces.iter().map(|f| f.map(|i| i + n as u32)));
    let alone = HeatGeodesics::new(&a).unwrap().distances(&[0]).unwrap();
    let d = HeatGeodesics::new(&two)
        .unwrap()
        .distances(&[0, n])
        .unwrap();
    for i in 0..n {
        assert!((d[(i, 0)] - alone[(i, 0)]).abs() < 1e-6 * PI, "vertex {i}");
        assert_eq!(d[(n + i, 0)], f64::INFINITY);
        assert_eq!(d[(i, 1)], f64::INFINITY);
        assert!((d[(n + i, 1)] - alone[(i, 0)]).abs() < 1e-6 * PI);
    }
}
