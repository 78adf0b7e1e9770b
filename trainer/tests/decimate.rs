//! Compatible decimation: topology and shape are kept, every pose gets the same connectivity,
//! and vertex ids map back to the originals.

use lbssd_trainer::geometry::mesh::decimate::{decimate, DecimateError};
use lbssd_trainer::geometry::mesh::{Mesh, MeshReport};
use lbssd_trainer::geometry::{operators, shapes};

fn euler(m: &Mesh) -> i64 {
    let mut edges: Vec<(u32, u32)> = m
        .faces
        .iter()
        .flat_map(|f| (0..3).map(move |k| (f[k].min(f[(k + 1) % 3]), f[k].max(f[(k + 1) % 3]))))
        .collect();
    edges.sort_unstable();
    edges.dedup();
    m.vertices.len() as i64 - edges.len() as i64 + m.faces.len() as i64
}

fn assert_clean_manifold(m: &Mesh, boundary: bool) {
    let r = MeshReport::analyze(m);
    assert!(r.non_manifold_edges.is_empty(), "{r:?}");
    assert!(r.non_manifold_vertices.is_empty(), "{r:?}");
    assert!(r.unreferenced_vertices.is_empty(), "{r:?}");
    assert!(r.zero_area_faces.is_empty(), "{r:?}");
    assert_eq!(r.boundary_edges > 0, boundary);
}

#[test]
fn sphere_keeps_topology_and_roughly_its_area() {
    let m = shapes::icosphere(4, 1.0);
    let d = decimate(&m, 600).unwrap();
    assert_eq!(d.kept.len(), 600);
    assert!(d.kept.windows(2).all(|w| w[0] < w[1]));
    let small = d.apply(&m).unwrap();
    assert_clean_manifold(&small, false);
    assert_eq!(euler(&small), 2);
    let (a0, a1) = (m.area(), small.area());
    assert!((a1 - a0).abs() < 0.02 * a0, "area {a1} vs {a0}");
    // Kept vertices are original vertices, unmoved.
    for (i, &v) in d.kept.iter().enumerate() {
        assert_eq!(small.vertices[i], m.vertices[v as usize]);
    }
    // Deterministic.
    assert_eq!(decimate(&m, 600).unwrap(), d);
    // And the operators are well-behaved on it.
    let ops = operators::build(&small).unwrap();
    assert!(ops.isolated_vertices.is_empty() && ops.degenerate_faces.is_empty());
}

#[test]
fn torus_keeps_genus_one() {
    let m = shapes::torus(2.0, 0.7, 48, 24);
    let d = decimate(&m, 300).unwrap();
    let small = d.apply(&m).unwrap();
    assert_eq!(small.vertices.len(), 300);
    assert_clean_manifold(&small, false);
    assert_eq!(euler(&small), 0);
}

#[test]
fn flat_rectangle_keeps_its_corners_and_exact_area() {
    let m = shapes::rectangle(3.0, 2.0, 30, 20);
    let d = decimate(&m, 120).unwrap();
    let small = d.apply(&m).unwrap();
    assert_eq!(small.vertices.len(), 120);
    assert_clean_manifold(&small, true);
    assert_eq!(euler(&small), 1);
    for corner in [0u32, 30, 20 * 31, 20 * 31 + 30] {
        assert!(
            d.kept.binary_search(&corner).is_ok(),
            "corner {corner} removed"
        );
    }
    // Planar with a straight boundary: the area is exactly preserved.
    assert!((small.area() - 6.0).abs() < 1e-12, "{}", small.area());
}

#[test]
fn other_poses_reuse_ids_and_connectivity() {
    let m = shapes::icosphere(3, 1.0);
    let d = decimate(&m, 200).unwrap();
    // A "pose": the same vertex ids, moved (stretched and bent), with its own (here, reversed)
    // face list, which apply() must ignore.
    let mut pose = m.clone();
    for p in &mut pose.vertices {
        *p = [2.0 * p[0], p[1] + 0.3 * p[0] * p[0], 0.5 * p[2]];
    }
    pose.faces.reverse();
    let small = d.apply(&pose).unwrap();
    assert_eq!(small.faces, d.faces);
    for (i, &v) in d.kept.iter().enumerate() {
        assert_eq!(small.vertices[i], pose.vertices[v as usize]);
    }
    let wrong = shapes::icosphere(2, 1.0);
    assert_eq!(
        d.apply(&wrong).unwrap_err(),
        DecimateError::VertexCountMismatch {
            expected: 642,
            found: 162
        }
    );
}

#[test]
fn bad_arguments_are_errors_and_large_targets_change_nothing() {
    let m = shapes::icosphere(1, 1.0);
    assert_eq!(
        decimate(&m, 3).unwrap_err(),
        DecimateError::TargetTooSmall(3)
    );
    let mut bad = m.clone();
    bad.faces[5][1] = 42;
    assert!(matches!(
        decimate(&bad, 10),
        Err(DecimateError::IndexOutOfRange { face: 5, .. })
    ));
    let same = decimate(&m, 1000).unwrap();
    assert_eq!(same.apply(&m).unwrap(), m);
}

#[test]
fn pinched_vertex_is_locked() {
    // Two spheres touching at one shared vertex: that vertex must survive and stay pinched.
    let a = shapes::icosphere(2, 1.0);
    let n = a.vertices.len() as u32;
    let mut m = a.clone();
    // Second sphere: the point reflection of the first through vertex 0, so the two touch
    // only there (tangent spheres sharing one vertex, no edge).
    let p0 = a.vertices[0];
    for p in &a.vertices[1..] {
        m.vertices
            .push([2.0 * p0[0] - p[0], 2.0 * p0[1] - p[1], 2.0 * p0[2] - p[2]]);
    }
    let map = |i: u32| if i == 0 { 0 } else { n + i - 1 };
    for f in &a.faces {
        // A point reflection flips orientation; swap two corners to keep it outward.
        m.faces.push([map(f[0]), map(f[2]), map(f[1])]);
    }
    assert_eq!(MeshReport::analyze(&m).non_manifold_vertices, vec![0]);
    let d = decimate(&m, 100).unwrap();
    assert_eq!(d.kept[0], 0);
    let small = d.apply(&m).unwrap();
    assert_eq!(MeshReport::analyze(&small).non_manifold_vertices, vec![0]);
}

#[test]
fn real_data_scape_decimates_compatibly() {
    let Some(root) = lbssd_trainer::evaluation::dataset::data_root() else {
        println!("skipping: no benchmark data (set LBSSD_DATA or provide ../shared/data)");
        return;
    };
    let a = lbssd_trainer::geometry::mesh::read(root.join("scape/Meshes/mesh000.off")).unwrap();
    let b = lbssd_trainer::geometry::mesh::read(root.join("scape/Meshes/mesh001.off")).unwrap();
    let d = decimate(&a.mesh, 4000).unwrap();
    assert_eq!(d.kept.len(), 4000);
    assert!(
        d.kept.binary_search(&419).is_ok(),
        "pinched vertex 419 removed"
    );
    for pose in [&a.mesh, &b.mesh] {
        let small = d.apply(pose).unwrap();
        let r = MeshReport::analyze(&small);
        assert!(r.non_manifold_edges.is_empty() && r.unreferenced_vertices.is_empty());
        assert_eq!(r.boundary_edges, 0);
        let (a0, a1) = (pose.area(), small.area());
        assert!((a1 - a0).abs() < 0.03 * a0, "area {a1} vs {a0}");
        operators::build(&small).unwrap();
    }
}
