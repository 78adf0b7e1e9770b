//! The benchmark layout on the real data, when `../shared/data` or `$LBSSD_DATA` is present.

use lbssd_trainer::dataset::{data_root, ground_truth, Collection, Dataset, GroundTruth};
use lbssd_trainer::mesh;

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
