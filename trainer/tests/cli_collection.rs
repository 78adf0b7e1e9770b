//! `lbssd collection` through the real binary: shards that together cover a manifest exactly
//! once, resuming, a failed mesh recorded without stopping the run (exit code 1 at the end),
//! and usage errors.

mod common;

use common::{lbssd, s, scratch};
use lbssd_trainer::encoding::codes::Codes;
use lbssd_trainer::geometry::mesh::write_off_to;
use lbssd_trainer::geometry::shapes;
use lbssd_trainer::learning::model::TrainedModel;
use lbssd_trainer::learning::nn::{Act, Mlp};
use std::path::Path;

fn write_model(path: &Path) {
    let m = TrainedModel {
        eigenpairs: 20,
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
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    let mut bytes = Vec::new();
    write_off_to(&mut bytes, &shapes::icosphere(subdivisions, 1.0)).unwrap();
    std::fs::write(path, bytes).unwrap();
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
