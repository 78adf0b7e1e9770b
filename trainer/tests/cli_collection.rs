//! `lbssd collection` through the real binary: shards that together cover a manifest exactly
//! once, resuming, a failed mesh recorded without stopping the run (exit code 1 at the end),
//! usage errors, and `--template` (maps byte for byte those of `lbssd correspond`; a mesh with
//! inconsistent faces is a recorded failure; a bad template or model stops the run first).

mod common;

use common::{lbssd, s, scratch};
use lbssd_trainer::encoding::codes::Codes;
use lbssd_trainer::geometry::mesh::write_off_to;
use lbssd_trainer::geometry::shapes;
use lbssd_trainer::learning::model::TrainedModel;
use lbssd_trainer::learning::nn::{Act, Mlp};
use std::path::Path;

fn write_model(path: &Path) {
    write_model_with(path, 20);
}

/// An untrained 32-bit model on `eigenpairs` eigenpairs.
fn write_model_with(path: &Path, eigenpairs: usize) {
    let m = TrainedModel {
        eigenpairs,
        spline: lbssd_core::SplineTable {
            bases: 10,
            origin: -60.0,
            spacing: 20.0,
        },
        wks_energies: None,
        zscore: None,
        mlp: Mlp::new(&[10, 12, 32], Act::Tanh, 4),
    };
    m.save(path).unwrap();
}

/// `lbssd collection INPUT --model MODEL -o OUT EXTRA…`.
fn collection(input: &Path, model: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    let mut args = vec!["collection", s(input), "--model", s(model), "-o", s(out)];
    args.extend_from_slice(extra);
    lbssd(&args)
}

fn write_mesh(path: &Path, subdivisions: u32) {
    write_shape(path, &shapes::icosphere(subdivisions, 1.0));
}

fn write_shape(path: &Path, mesh: &lbssd_trainer::geometry::mesh::Mesh) {
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    let mut bytes = Vec::new();
    write_off_to(&mut bytes, mesh).unwrap();
    std::fs::write(path, bytes).unwrap();
}

/// An icosphere (642 vertices) stretched into an ellipsoid, with its first face turned over
/// when `flip_one` (no longer consistently oriented).
fn ellipsoid(flip_one: bool) -> lbssd_trainer::geometry::mesh::Mesh {
    let mut m = shapes::icosphere(3, 1.0);
    for v in &mut m.vertices {
        v[0] *= 1.6;
        v[2] *= 0.7;
    }
    if flip_one {
        m.faces[0].swap(1, 2);
    }
    m
}

#[test]
fn template_maps_are_those_of_lbssd_correspond_and_bad_meshes_are_recorded() {
    let d = scratch("cli-collection-template");
    let model = d.join("m.lbssd");
    write_model(&model);
    write_shape(&d.join("t.off"), &ellipsoid(false));
    write_mesh(&d.join("in/a.off"), 3);
    write_shape(&d.join("in/b/flipped.off"), &ellipsoid(true));
    let out = d.join("out");
    let t = d.join("t.off");
    let o = collection(&d.join("in"), &model, &out, &["--template", s(&t)]);
    let (stdout, stderr) = (
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr),
    );
    // The flipped mesh failed (recorded, with the hint), the other one was done.
    assert_eq!(o.status.code(), Some(1), "{stderr}");
    assert!(
        stdout.contains("template: ") && stdout.contains("(642 vertices, 120 eigenpairs)"),
        "{stdout}"
    );
    let err = std::fs::read_to_string(out.join("b/flipped.off.error")).unwrap();
    assert!(
        err.contains("flipped.off: ") && err.contains("--no-orientation"),
        "{err}"
    );
    assert!(stderr.contains(err.trim()), "{stderr}");
    assert!(!out.join("b/flipped.off.codes").exists() && !out.join("b/flipped.off.map").exists());
    // The map is `lbssd correspond TEMPLATE MESH`'s file, byte for byte: a line per template
    // vertex.
    let map = std::fs::read(out.join("a.off.map")).unwrap();
    assert_eq!(map.iter().filter(|&&b| b == b'\n').count(), 642);
    let reference = d.join("ref.map");
    let c = lbssd(&[
        "correspond",
        s(&t),
        s(&d.join("in/a.off")),
        "--model",
        s(&model),
        "-o",
        s(&reference),
    ]);
    assert!(c.status.success(), "{}", String::from_utf8_lossy(&c.stderr));
    assert_eq!(map, std::fs::read(&reference).unwrap());
    // Resumed: a.off is skipped, the flipped mesh fails again.
    let o = collection(&d.join("in"), &model, &out, &["--template", s(&t)]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        String::from_utf8_lossy(&o.stdout).contains("0 done, 1 skipped (done before), 1 failed")
    );
    // Without the cue the flipped mesh gets its map, and the earlier failure record goes.
    let o = collection(
        &d.join("in"),
        &model,
        &out,
        &["--template", s(&t), "--no-orientation"],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(out.join("b/flipped.off.map").is_file() && !out.join("b/flipped.off.error").exists());
    // Codes without a template, then a template: the mesh is redone to add its map.
    let out2 = d.join("out2");
    assert!(collection(&d.join("in/b"), &model, &out2, &[])
        .status
        .success());
    assert!(!out2.join("flipped.off.map").exists());
    let o = collection(
        &d.join("in/b"),
        &model,
        &out2,
        &["--template", s(&t), "--no-orientation"],
    );
    assert!(String::from_utf8_lossy(&o.stdout).contains("1 done, 0 skipped"));
    assert!(out2.join("flipped.off.map").is_file());
}

#[test]
fn a_bad_template_or_model_stops_the_run_before_any_mesh() {
    let d = scratch("cli-collection-template-errors");
    let model = d.join("m.lbssd");
    write_model(&model);
    write_mesh(&d.join("in/a.off"), 2);
    write_shape(&d.join("flipped.off"), &ellipsoid(true));
    let nothing_written = |out: &Path| !out.join("a.off.codes").exists();
    let run = |model: &Path, template: &Path, out: &Path| {
        let o = collection(&d.join("in"), model, out, &["--template", s(template)]);
        (
            o.status.code(),
            String::from_utf8_lossy(&o.stderr).into_owned(),
        )
    };
    // Missing.
    let out = d.join("out-missing");
    let (code, err) = run(&model, &d.join("nope.off"), &out);
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains("template: ") && err.contains("nope.off"),
        "{err}"
    );
    assert!(nothing_written(&out));
    // Inconsistently oriented faces (the cue needs them consistent).
    let out = d.join("out-flipped");
    let (code, err) = run(&model, &d.join("flipped.off"), &out);
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains("template ") && err.contains("flipped.off"),
        "{err}"
    );
    assert!(
        err.contains("not consistently oriented") && err.contains("--no-orientation"),
        "{err}"
    );
    assert!(nothing_written(&out));
    // Not a model file.
    let out = d.join("out-model");
    std::fs::write(d.join("bad.lbssd"), b"not a model").unwrap();
    let (code, err) = run(&d.join("bad.lbssd"), &d.join("in/a.off"), &out);
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("bad.lbssd"), "{err}");
    assert!(nothing_written(&out));
    // A model needing more eigenpairs than the template (162 vertices) has.
    let out = d.join("out-big-model");
    write_model_with(&d.join("big.lbssd"), 400);
    let (code, err) = run(&d.join("big.lbssd"), &d.join("in/a.off"), &out);
    assert!(matches!(code, Some(1 | 3)), "{code:?} {err}");
    assert!(err.contains("template ") && err.contains("a.off"), "{err}");
    assert!(nothing_written(&out));
    // --no-orientation needs --template.
    let o = collection(
        &d.join("in"),
        &model,
        &d.join("out-usage"),
        &["--no-orientation"],
    );
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn shards_cover_a_manifest_once_and_a_rerun_skips_everything() {
    let d = scratch("cli-collection-shards");
    write_model(&d.join("m.lbssd"));
    let names = ["a.off", "b/c.off", "d.off", "e.off", "b/f.off"];
    for (i, n) in names.iter().enumerate() {
        write_mesh(&d.join("in").join(n), 1 + (i as u32 % 2));
    }
    std::fs::write(
        d.join("in/list.txt"),
        format!("# scans\n{}\n", names.join("\n")),
    )
    .unwrap();
    let out = d.join("out");
    let mut seen = 0;
    for i in 0..3 {
        let shard = format!("{i}/3");
        let o = collection(
            &d.join("in/list.txt"),
            &d.join("m.lbssd"),
            &out,
            &["--shard", &shard],
        );
        let stdout = String::from_utf8_lossy(&o.stdout);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        seen += stdout.lines().filter(|l| l.starts_with("done ")).count();
    }
    assert_eq!(seen, names.len());
    for n in names {
        let c = Codes::load(&out.join(format!("{n}.codes"))).unwrap();
        assert_eq!(c.bits(), 32);
    }
    let o = collection(&d.join("in/list.txt"), &d.join("m.lbssd"), &out, &[]);
    assert!(o.status.success());
    assert!(
        String::from_utf8_lossy(&o.stdout).contains("0 done, 5 skipped (done before), 0 failed")
    );
}

#[test]
fn a_failed_mesh_is_recorded_and_the_others_are_done() {
    let d = scratch("cli-collection-failure");
    write_model(&d.join("m.lbssd"));
    write_mesh(&d.join("in/good.off"), 2);
    std::fs::write(
        d.join("in/bad.off"),
        "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 9\n",
    )
    .unwrap();
    let out = d.join("out");
    let o = collection(&d.join("in"), &d.join("m.lbssd"), &out, &["--spec"]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("bad.off: line 6: vertex index 9 is out of range"),
        "{stderr}"
    );
    assert!(stderr.contains("1 mesh(es) failed"), "{stderr}");
    assert!(out.join("good.off.codes").is_file() && out.join("good.off.spec").is_file());
    assert!(std::fs::read_to_string(out.join("bad.off.error"))
        .unwrap()
        .contains("line 6"));
    assert!(!out.join("bad.off.codes").exists());
}

#[test]
fn usage_errors() {
    let d = scratch("cli-collection-usage");
    write_model(&d.join("m.lbssd"));
    write_mesh(&d.join("in/a.off"), 1);
    let (input, model, out) = (d.join("in"), d.join("m.lbssd"), d.join("out"));
    let o = collection(&input, &model, &out, &["--shard", "3/3"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("expected i/n with 0 <= i < n"));
    std::fs::write(d.join("bad.lbssd"), b"nope").unwrap();
    let o = collection(&d.join("in"), &d.join("bad.lbssd"), &d.join("out"), &[]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("bad.lbssd"));
    std::fs::write(d.join("list.txt"), "a.off\n../x.off\n").unwrap();
    let o = collection(&d.join("list.txt"), &d.join("m.lbssd"), &d.join("out"), &[]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr)
        .contains("list.txt: line 2: ../x.off: '..' is not allowed"));
}
