//! A user's own collection (`evaluation::manifest`): every manifest and correspondence-file
//! error names the file, the entry or line, and what is wrong; the generated worm collection's
//! `.vts` files are its true correspondence; template ground truth reaches training (per-shape
//! anchors) and evaluation (per-pair queries and truths); `lbssd train|eval --manifest` end to end.

mod common;

use common::{lbssd, s, scratch};
use lbssd_trainer::evaluation::geodesics::eval_geodesics_with;
use lbssd_trainer::evaluation::manifest::{
    export_worms, read_vts, shuffle_vertices, GroundTruth, ManifestError, UserCollection,
};
use lbssd_trainer::evaluation::methods::{Descriptors, MethodKind};
use lbssd_trainer::evaluation::pair::{evaluate_pair, PairTruth};
use lbssd_trainer::evaluation::prepare::prepare;
use lbssd_trainer::formats::atomic::Transaction;
use lbssd_trainer::formats::mesh::write_off;
use lbssd_trainer::geometry::shapes::worm::{worm, WormParams};
use lbssd_trainer::geometry::shapes::{icosphere, torus};
use lbssd_trainer::learning::data::training_data_with;
use lbssd_trainer::learning::recipe::TrainConfig;
use nalgebra::DMatrix;
use std::path::{Path, PathBuf};

/// A folder with three meshes (`a`, `b`: 162-vertex spheres; `c`: a 48-vertex torus) and
/// 1-based identity `.vts` files for `a` and `b` beside them.
fn folder(name: &str) -> PathBuf {
    let d = scratch(name);
    write_off(d.join("a.off"), &icosphere(2, 1.0)).unwrap();
    write_off(d.join("b.off"), &icosphere(2, 1.2)).unwrap();
    write_off(d.join("c.off"), &torus(2.0, 0.5, 8, 6)).unwrap();
    let ids: String = (1..=162).map(|i| format!("{i}\n")).collect();
    std::fs::write(d.join("a.vts"), &ids).unwrap();
    std::fs::write(d.join("b.vts"), &ids).unwrap();
    d
}

/// Writes `manifest.json` into `d` with the given `shapes` entries and lists.
fn manifest(d: &Path, truth: &str, shapes: &str, train: &str, pairs: &str) -> PathBuf {
    let p = d.join("manifest.json");
    std::fs::write(
        &p,
        format!(
            "{{\n  \"ground_truth\": \"{truth}\",\n  \"classes\": [\"ball\", \"ring\"],\n  \
             \"shapes\": [{shapes}],\n  \"train\": [{train}],\n  \"test_pairs\": [{pairs}]\n}}\n"
        ),
    )
    .unwrap();
    p
}

const ABC: &str = r#"{"name": "a", "class": "ball", "mesh": "a.off"},
    {"name": "b", "class": "ball", "mesh": "b.off"},
    {"name": "c", "class": "ring", "mesh": "c.off"},
    {"name": "t", "class": "ball", "mesh": "a.off"}"#;

fn load_err(p: &Path) -> String {
    match UserCollection::load(p) {
        Ok(_) => panic!("{} loaded", p.display()),
        Err(e) => e.to_string(),
    }
}

#[test]
fn a_valid_manifest_loads_with_its_templates() {
    let d = folder("coll-ok");
    let m = manifest(&d, "template", ABC, r#""t""#, r#"["a", "b"], ["b", "a"]"#);
    let c = UserCollection::load(&m).unwrap();
    assert_eq!(c.name, "manifest");
    assert_eq!(c.ground_truth, GroundTruth::Template);
    assert_eq!(
        (c.train.clone(), c.test_pairs.clone()),
        (vec![3], vec![(0, 1), (1, 0)])
    );
    assert_eq!(c.test_shapes(), vec![0, 1]);
    let t = c.shapes[0].template.as_ref().unwrap();
    assert_eq!(
        (t.len(), t[0], t[161]),
        (162, 0, 161),
        "1-based lines, 0-based ids"
    );
    assert!(
        c.shapes[2].template.is_none(),
        "c has no .vts and is never used"
    );
    let same = manifest(&d, "same-vertex-id", ABC, r#""t""#, r#"["a", "b"]"#);
    let c = UserCollection::load(&same).unwrap();
    assert!(c.shapes.iter().all(|s| s.template.is_none()));
}

#[test]
fn a_missing_mesh_is_named() {
    let d = folder("coll-missing");
    let shapes = r#"{"name": "a", "class": "ball", "mesh": "a.off"},
        {"name": "b", "class": "ball", "mesh": "nowhere/b.off"}"#;
    let m = manifest(&d, "template", shapes, r#""a""#, "");
    let e = load_err(&m);
    assert!(
        e.contains("manifest.json: shapes[1] \"b\": mesh ")
            && e.contains("nowhere/b.off does not exist"),
        "{e}"
    );
}

#[test]
fn a_correspondence_file_of_the_wrong_length_is_refused() {
    let d = folder("coll-length");
    let ids: String = (1..=100).map(|i| format!("{i}\n")).collect();
    std::fs::write(d.join("b.vts"), ids).unwrap();
    let m = manifest(&d, "template", ABC, r#""t""#, r#"["a", "b"]"#);
    let e = load_err(&m);
    assert!(
        e.contains("b.vts: 100 template points, but ")
            && e.contains("a.vts (the first \"ball\" shape's) has 162"),
        "{e}"
    );
}

#[test]
fn out_of_range_zero_and_malformed_ids_name_their_line() {
    let d = folder("coll-range");
    let mut lines: Vec<String> = (1..=162).map(|i| i.to_string()).collect();
    lines[6] = "163".into();
    std::fs::write(d.join("b.vts"), lines.join("\n")).unwrap();
    let m = manifest(&d, "template", ABC, r#""t""#, r#"["a", "b"]"#);
    let e = load_err(&m);
    assert!(
        e.contains("b.vts: line 7: vertex id 163 is out of range: the mesh has 162 vertices"),
        "{e}"
    );
    let p = d.join("x.vts");
    for (text, want) in [
        ("1\n0\n", "line 2: vertex id 0: ids are 1-based"),
        ("1\n2.5\n", "line 2: \"2.5\" is not a vertex id"),
        ("1\n\n3\n", "line 2: blank line"),
        ("", "line 1: empty file"),
        ("-4\n", "line 1: \"-4\" is not a vertex id"),
    ] {
        std::fs::write(&p, text).unwrap();
        let e = read_vts(&p, 10).unwrap_err().to_string();
        assert!(e.contains(want) && e.contains("x.vts"), "{text:?}: {e}");
    }
    std::fs::write(&p, " 3 \n10\n1").unwrap();
    assert_eq!(read_vts(&p, 10).unwrap(), vec![2, 9, 0]);
}

#[test]
fn a_test_pair_without_ground_truth_is_refused() {
    let d = folder("coll-truth");
    std::fs::remove_file(d.join("b.vts")).unwrap();
    let m = manifest(&d, "template", ABC, r#""t""#, r#"["a", "b"]"#);
    let e = load_err(&m);
    assert!(
        e.contains(
            "test_pairs[0] [\"a\", \"b\"]: no ground truth: \"b\" has no correspondence file"
        ),
        "{e}"
    );
    // Across classes there is none either, whichever ground truth.
    let m = manifest(&d, "same-vertex-id", ABC, r#""t""#, r#"["a", "c"]"#);
    let e = load_err(&m);
    assert!(
        e.contains(
            "test_pairs[0] [\"a\", \"c\"]: no ground truth: the shapes are of different classes"
        ),
        "{e}"
    );
    // Same-vertex-id needs equal vertex counts within a class.
    let shapes = r#"{"name": "a", "class": "ball", "mesh": "a.off"},
        {"name": "c", "class": "ball", "mesh": "c.off"}"#;
    let m = manifest(&d, "same-vertex-id", shapes, r#""a""#, "");
    let e = load_err(&m);
    assert!(
        e.contains("shapes[1] \"c\": no ground truth") && e.contains("has 48 vertices but a"),
        "{e}"
    );
    // A training shape needs ground truth too.
    let m = manifest(&d, "template", ABC, r#""b""#, r#"["a", "t"]"#);
    let e = load_err(&m);
    assert!(e.contains("train[0] \"b\": no ground truth"), "{e}");
}

#[test]
fn unknown_classes_and_shapes_are_named() {
    let d = folder("coll-unknown");
    let shapes = r#"{"name": "a", "class": "ball", "mesh": "a.off"},
        {"name": "b", "class": "bal", "mesh": "b.off"}"#;
    let m = manifest(&d, "template", shapes, r#""a""#, "");
    let e = load_err(&m);
    assert!(
        e.contains("shapes[1] \"b\": unknown class \"bal\" (the manifest's classes: ball, ring)"),
        "{e}"
    );
    let m = manifest(&d, "template", ABC, r#""t""#, r#"["a", "z"]"#);
    let e = load_err(&m);
    assert!(
        e.contains("test_pairs[0] [\"a\", \"z\"]: unknown shape \"z\""),
        "{e}"
    );
    let m = manifest(&d, "template", ABC, r#""q""#, r#"["a", "b"]"#);
    assert!(load_err(&m).contains("train[0] \"q\": unknown shape \"q\""));
}

#[test]
fn duplicate_names_are_refused() {
    let d = folder("coll-dup");
    let shapes = r#"{"name": "a", "class": "ball", "mesh": "a.off"},
        {"name": "a", "class": "ball", "mesh": "b.off"}"#;
    let m = manifest(&d, "template", shapes, r#""a""#, "");
    let e = load_err(&m);
    assert!(
        e.contains("shapes[1] \"a\": duplicate name (also shapes[0])"),
        "{e}"
    );
    let p = d.join("manifest.json");
    let text = std::fs::read_to_string(&p)
        .unwrap()
        .replace("[\"ball\", \"ring\"]", "[\"ball\", \"ball\"]");
    std::fs::write(&p, text).unwrap();
    assert!(load_err(&p).contains("classes[1] \"ball\": duplicate class"));
    let m = manifest(&d, "template", ABC, r#""t", "t""#, r#"["a", "b"]"#);
    assert!(load_err(&m).contains("train[1] \"t\": listed twice"));
    let m = manifest(&d, "template", ABC, r#""t""#, r#"["a", "b"], ["a", "b"]"#);
    assert!(load_err(&m).contains("test_pairs[1] [\"a\", \"b\"]: listed twice"));
}

#[test]
fn malformed_manifests_and_protocol_breaches_are_refused() {
    let d = folder("coll-json");
    let p = d.join("bad.json");
    std::fs::write(
        &p,
        "{\n  \"ground_truth\": \"template\",\n  \"classes\": [\"ball\"\n}",
    )
    .unwrap();
    let e = load_err(&p);
    assert!(e.contains("bad.json: line 4, column 1:"), "{e}");
    std::fs::write(&p, "{\"ground_truth\": \"same-id\"}").unwrap();
    assert!(load_err(&p).contains("unknown variant `same-id`"));
    // Typos in field names are caught, not ignored.
    let m = manifest(&d, "template", ABC, r#""t""#, r#"["a", "b"]"#);
    let text = std::fs::read_to_string(&m)
        .unwrap()
        .replace("\"mesh\": \"b.off\"", "\"mseh\": \"b.off\"");
    std::fs::write(&m, text).unwrap();
    assert!(load_err(&m).contains("unknown field `mseh`"));
    let m = manifest(&d, "template", ABC, r#""a""#, r#"["a", "b"]"#);
    assert!(load_err(&m).contains("\"a\" is also a training shape"));
    let m = manifest(&d, "template", ABC, r#""t""#, r#"["a", "a"]"#);
    assert!(load_err(&m).contains("a shape paired with itself"));
    let m = manifest(&d, "template", ABC, "", r#"["a", "b"]"#);
    assert!(load_err(&m).contains("train: no training shapes"));
    let m = manifest(&d, "template", ABC, r#""t""#, "");
    assert!(load_err(&m).contains("test_pairs: no test pairs"));
    let shapes = r#"{"name": "a/b", "class": "ball", "mesh": "a.off"}"#;
    let m = manifest(&d, "template", shapes, r#""a/b""#, "");
    assert!(load_err(&m).contains("shapes[0] \"a/b\": a shape name is"));
    let shapes = r#"{"name": "a", "class": "ball", "mesh": "a.off", "correspondence": "a.vts"}"#;
    let m = manifest(&d, "same-vertex-id", shapes, r#""a""#, "");
    assert!(load_err(&m).contains("a correspondence file with"));
    assert!(matches!(
        UserCollection::load(&d.join("none.json")),
        Err(ManifestError::Io { .. })
    ));
}

fn small_worm() -> WormParams {
    WormParams {
        rings: 24,
        around: 12,
        cap_rings: 3,
        ..WormParams::default()
    }
}

/// The exported collection's meshes are the worm poses with shuffled vertices, and each `.vts`
/// line `t` names the vertex at the position generated `t`-th.
#[test]
fn the_exported_worm_collection_carries_its_true_correspondence() {
    let d = scratch("coll-export");
    let mut tx = Transaction::new();
    let e = export_worms(&d, &small_worm(), (3, 2), 7, &mut tx).unwrap();
    tx.commit().unwrap();
    assert_eq!(e.meshes, 5);
    let c = UserCollection::load(&e.manifest).unwrap();
    assert_eq!(
        (c.name.as_str(), c.train.len(), c.test_pairs.len()),
        ("worms", 3, 2)
    );
    let mut moved = 0;
    for (p, shape) in c.shapes.iter().enumerate() {
        let original = worm(&small_worm(), p as u32, 7);
        let t = shape.template.as_ref().unwrap();
        assert_eq!(t.len(), original.vertices.len());
        for (i, &v) in t.iter().enumerate() {
            assert_eq!(shape.mesh.vertices[v as usize], original.vertices[i]);
            moved += usize::from(v as usize != i);
        }
        // Same triangles, renumbered.
        let renumbered: Vec<[u32; 3]> = original
            .faces
            .iter()
            .map(|f| f.map(|v| t[v as usize]))
            .collect();
        assert_eq!(shape.mesh.faces, renumbered);
    }
    assert!(
        moved > 5 * 200,
        "vertex orders are shuffled ({moved} moved)"
    );
}

/// Evaluation with template truth: B is A with its vertices shuffled and B's descriptors are
/// A's, shuffled the same way, so every query's true match is its nearest neighbour — under
/// the template truth the CMC top-1 and Fig5 are perfect; under the (wrong) same-id truth not.
#[test]
fn template_truth_gives_each_pair_its_own_queries_and_truths() {
    let a_mesh = icosphere(2, 1.0);
    let (b_mesh, tb) = shuffle_vertices(&a_mesh, 3);
    let a = prepare("a", "ball", a_mesh, 12, None, 1).unwrap();
    let b = prepare("b", "ball", b_mesh, 12, None, 1).unwrap();
    let n = 162;
    let mut rng = lbssd_core::SplitMix64(5);
    let da = DMatrix::<f32>::from_fn(6, n, |_, _| rng.uniform() as f32);
    let mut db = DMatrix::<f32>::zeros(6, n);
    for (t, &v) in tb.iter().enumerate() {
        db.set_column(v as usize, &da.column(t));
    }
    // A's "template" is its own vertex order, B's where each of A's vertices went.
    let templates = vec![Some((0..n as u32).collect::<Vec<_>>()), Some(tb.clone())];
    let shapes = [a.clone(), b.clone()];
    let geo = eval_geodesics_with(&shapes, &templates, 120).unwrap();
    assert_eq!(
        geo[1].points, geo[0].points,
        "one class, one sample of template points"
    );
    for (j, &t) in geo[1].points.iter().enumerate() {
        assert_eq!(
            geo[1].samples[j], tb[t as usize],
            "B's fields start at B's vertex"
        );
    }
    let (ra, rb) = (Descriptors::Real(da), Descriptors::Real(db));
    let truth =
        PairTruth::between((&a, templates[0].as_deref()), (&b, templates[1].as_deref())).unwrap();
    assert_eq!(truth.truth, tb);
    let r = evaluate_pair(MethodKind::Wks, 0, (&a, &ra), (&b, &rb), &geo[1], &truth).unwrap();
    assert_eq!(r.cmc[0], 1.0);
    assert_eq!(r.fig5, 100.0);
    assert_eq!(r.fig5_lowest_index, 100);
    let wrong = evaluate_pair(
        MethodKind::Wks,
        0,
        (&a, &ra),
        (&b, &rb),
        &geo[1],
        &PairTruth::identity(&a, &b),
    )
    .unwrap();
    assert!(wrong.cmc[0] < 0.1, "{}", wrong.cmc[0]);
    // Mixed ground truth within a pair is refused.
    let e = PairTruth::between((&a, None), (&b, Some(&tb)))
        .unwrap_err()
        .to_string();
    assert!(e.contains("test pair a → b has no ground truth"), "{e}");
}

/// Training with template truth: each shape's references sit at its own vertex of the same
/// template point, and the balls are geodesic balls around them (a shuffled copy of a shape has
/// the shuffled balls).
#[test]
fn template_truth_gives_each_training_shape_its_own_anchors() {
    let a_mesh = worm(&small_worm(), 0, 1);
    let (b_mesh, tb) = shuffle_vertices(&a_mesh, 9);
    let n = a_mesh.vertices.len() as u32;
    let a = prepare("a", "worm", a_mesh, 40, None, 1).unwrap();
    let b = prepare("b", "worm", b_mesh, 40, None, 1).unwrap();
    let cfg = TrainConfig {
        eigenpairs: 40,
        bases: 20,
        references: 30,
        ..TrainConfig::transfer_recipe(32)
    };
    let templates = vec![Some((0..n).collect::<Vec<_>>()), Some(tb.clone())];
    let data = training_data_with(&[a.clone(), b.clone()], &templates, &cfg).unwrap();
    let balls = &data.balls;
    assert_eq!(balls.refs[0].len(), 30);
    for (r, &t) in balls.refs[0].iter().enumerate() {
        assert_eq!(balls.anchor(0, r), t);
        assert_eq!(balls.anchor(1, r), tb[t as usize]);
        let mapped: Vec<u32> = {
            let mut m: Vec<u32> = balls.members[0][r]
                .iter()
                .map(|&v| tb[v as usize])
                .collect();
            m.sort_unstable();
            m
        };
        let same = mapped
            .iter()
            .filter(|v| balls.members[1][r].binary_search(v).is_ok())
            .count();
        assert!(
            same * 10 >= mapped.len() * 9 && balls.members[1][r].contains(&tb[t as usize]),
            "reference {r}: {same} of {} ball vertices agree",
            mapped.len()
        );
    }
    // With the same-vertex-id ground truth the references are vertex ids and no anchors exist.
    let same = training_data_with(&[a.clone(), a], &[None, None], &cfg).unwrap();
    assert!(same.balls.anchors.is_none());
    let e = training_data_with(&[b.clone(), b], &[Some(tb), None], &cfg)
        .unwrap_err()
        .to_string();
    assert!(e.contains("ground truth differs"), "{e}");
}

/// `lbssd demo --export-collection`, then `lbssd train --manifest` and `lbssd eval --manifest`
/// on it (few pairs and epochs), and the usage errors of the new flags.
#[test]
fn train_and_eval_run_on_the_exported_collection() {
    let d = scratch("coll-cli");
    let dir = d.join("worms");
    let out = lbssd(&["demo", "--export-collection", s(&dir), "--quiet"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let manifest = dir.join("manifest.json");
    assert!(String::from_utf8_lossy(&out.stdout).contains("12 meshes"));
    let model = d.join("worms.lbssd");
    // `eval` caches spectra under <out>/cache: train fills it, so eval reuses them.
    let eval_out = d.join("eval");
    let cache = eval_out.join("cache");
    let out = lbssd(&[
        "train",
        "--manifest",
        s(&manifest),
        "--pairs",
        "20000",
        "--epochs",
        "1",
        "--cache",
        s(&cache),
        "-o",
        s(&model),
        "--quiet",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(model.is_file());
    let out = lbssd(&[
        "eval",
        "--manifest",
        s(&manifest),
        "--methods",
        "lbssd,wks",
        "--bits",
        "32",
        "--pairs",
        "20000",
        "--epochs",
        "1",
        "--out",
        s(&eval_out),
        "--quiet",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let summary = std::fs::read_to_string(eval_out.join("worms_summary.csv")).unwrap();
    assert!(summary.lines().count() >= 3, "{summary}");
    let report = std::fs::read_to_string(eval_out.join("worms.md")).unwrap();
    assert!(report.contains("collection worms"), "{report}");
    // Flag errors are usage errors (exit 2); a bad manifest is bad input (exit 1).
    let code = |args: &[&str]| lbssd(args).status.code();
    assert_eq!(code(&["train", "-o", s(&model)]), Some(2));
    assert_eq!(
        code(&[
            "train",
            "--manifest",
            s(&manifest),
            "--data",
            s(&d),
            "-o",
            s(&model)
        ]),
        Some(2)
    );
    assert_eq!(
        code(&["eval", "--manifest", s(&manifest), "--dataset", "tosca"]),
        Some(2)
    );
    let bad = d.join("bad.json");
    std::fs::write(&bad, "{}").unwrap();
    let out = lbssd(&["train", "--manifest", s(&bad), "-o", s(&model)]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("bad.json: line 1"));
}
