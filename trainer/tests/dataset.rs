//! The benchmark layout on the real data, when `../shared/data` or `$LBSSD_DATA` is present.

use lbssd_trainer::evaluation::dataset::{
    data_root, ground_truth, load_class, Collection, Dataset, GroundTruth,
};
use lbssd_trainer::geometry::mesh;

#[test]
fn real_data_classes_counts_and_feature_points() {
    let Some(root) = data_root() else {
        println!("skipping: no benchmark data (set LBSSD_DATA or provide ../shared/data)");
        return;
    };
    let ds = Dataset::open(&root).unwrap();
    // Counts from shared/data/README.md.
    let expected = [
        ("cat", 11, 27894),
        ("centaur", 6, 15768),
        ("david", 7, 52565),
        ("dog", 9, 25290),
        ("gorilla", 4, 25438),
        ("horse", 8, 19248),
        ("michael", 20, 52565),
        ("scape", 71, 12500),
        ("wolf", 3, 4344),
    ];
    let classes: Vec<&str> = ds.classes.keys().map(String::as_str).collect();
    assert_eq!(classes, expected.iter().map(|e| e.0).collect::<Vec<_>>());
    for (class, count, nv) in expected {
        let shapes = ds.class(class);
        assert_eq!(shapes.len(), count, "{class}");
        assert!(
            shapes.windows(2).all(|w| w[0].index < w[1].index),
            "{class}: order"
        );
        // The smallest pose of each class: vertex count and feature points in range. Only the
        // small classes are parsed in full, to keep the test fast.
        let features = ds.feature_points(class).unwrap();
        assert!(!features.is_empty(), "{class}");
        if nv <= 27894 {
            let m = mesh::read(&shapes[0].path).unwrap();
            assert_eq!(m.mesh.vertices.len(), nv, "{class}");
            assert!(features.iter().all(|&v| (v as usize) < nv), "{class}");
        }
    }
    let scape = ds.class("scape");
    assert!(scape.iter().all(|s| s.collection == Collection::Scape));
    assert_eq!(scape[0].name, "mesh000");
    assert!(ds.find("mesh051").is_none());
    assert_eq!(
        ground_truth(&scape[0], &scape[70]),
        GroundTruth::SameVertexIds
    );
    let (d, m) = (ds.find("david0").unwrap(), ds.find("michael0").unwrap());
    assert_eq!(ground_truth(d, m), GroundTruth::None);
    assert_eq!(ds.find("horse5").unwrap().class, "horse");
}

#[test]
fn real_data_wolf_class_decimates_compatibly() {
    let Some(root) = data_root() else {
        println!("skipping: no benchmark data (set LBSSD_DATA or provide ../shared/data)");
        return;
    };
    let ds = Dataset::open(&root).unwrap();
    let wolves = ds.class("wolf");
    let full = load_class(wolves, None).unwrap();
    let small = load_class(wolves, Some(2000)).unwrap();
    let d = small.decimation.as_ref().unwrap();
    assert_eq!(d.kept.len(), 2000);
    for (m, f) in small.meshes.iter().zip(&full.meshes) {
        assert_eq!(m.faces, d.faces);
        // Decimated vertex i is original vertex kept[i] in every pose.
        for (i, &v) in d.kept.iter().enumerate() {
            assert_eq!(m.vertices[i], f.vertices[v as usize]);
        }
        let (a0, a1) = (f.area(), m.area());
        assert!((a1 - a0).abs() < 0.03 * a0, "area {a1} vs {a0}");
        let r = mesh::MeshReport::analyze(m);
        assert!(r.non_manifold_edges.is_empty() && r.non_manifold_vertices.is_empty());
    }
}
