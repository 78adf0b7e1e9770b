//! `lbssd correspond` through the real binary: the map file's format, `--raw`, `--ply`, and the
//! error cases (each with its exit code, a message naming the file, and no output written).

mod common;

use common::{lbssd, lbssd_in, s, scratch};
use lbssd_trainer::formats::mesh::write_off;
use lbssd_trainer::geometry::shapes::bumpy::{bent_copy, bumpy_sphere};
use lbssd_trainer::learning::model::TrainedModel;
use lbssd_trainer::learning::nn::{Act, Mlp};
use std::path::Path;

/// A small untrained model of 6 eigenpairs (6 spline bases, 16 bits).
fn model() -> Vec<u8> {
    TrainedModel {
        eigenpairs: 6,
        spline: lbssd_core::SplineTable {
            bases: 6,
            origin: -30.0,
            spacing: 20.0,
        },
        wks_energies: None,
        zscore: None,
        mlp: Mlp::new(&[6, 8, 16], Act::Tanh, 7),
    }
    .to_bytes()
    .unwrap()
}

fn fixtures(d: &Path) {
    let a = bumpy_sphere(3);
    let b = bent_copy(&a);
    write_off(d.join("a.off"), &a).unwrap();
    write_off(d.join("b.off"), &b).unwrap();
    let mut bad = a.clone();
    bad.faces[10].swap(1, 2);
    write_off(d.join("bad.off"), &bad).unwrap();
    std::fs::create_dir_all(d.join("other")).unwrap();
    write_off(d.join("other/a.off"), &b).unwrap();
    std::fs::write(d.join("m.lbssd"), model()).unwrap();
    let out = lbssd(&[
        "spectrum",
        s(&d.join("a.off")),
        "-k",
        "30",
        "-o",
        s(&d.join("a30.spec")),
    ]);
    assert!(out.status.success(), "{out:?}");
}

fn lines(p: &Path) -> Vec<u32> {
    std::fs::read_to_string(p)
        .unwrap()
        .lines()
        .map(|l| l.parse().expect("one vertex index per line"))
        .collect()
}

#[test]
fn correspond_writes_one_image_per_vertex_of_a() {
    let d = scratch("cli-correspond-ok");
    fixtures(&d);
    let (code, err) = lbssd_in(
        &d,
        "correspond {d}/a.off {d}/b.off --model {d}/m.lbssd -o {d}/map.txt --k-end 30 --samples 0 --ply {d}/plys",
    );
    assert_eq!(code, Some(0), "{err}");
    let map = lines(&d.join("map.txt"));
    assert_eq!(map.len(), 642);
    assert!(map.iter().all(|&j| j < 642));
    assert!(d.join("plys/a.ply").exists() && d.join("plys/b.ply").exists());
    // The select start (two fitted starts, each both ways): a map of the same shape.
    let (code, err) = lbssd_in(
        &d,
        "correspond {d}/a.off {d}/b.off --model {d}/m.lbssd -o {d}/select.txt --k-end 30 --samples 0 --start select",
    );
    assert_eq!(code, Some(0), "{err}");
    let select = lines(&d.join("select.txt"));
    assert_eq!(select.len(), 642);
    assert!(select.iter().all(|&j| j < 642));
    // The raw map: also one line per vertex of A.
    let (code, err) = lbssd_in(
        &d,
        "correspond {d}/a.off {d}/b.off --model {d}/m.lbssd -o {d}/raw.txt --raw",
    );
    assert_eq!(code, Some(0), "{err}");
    assert_eq!(lines(&d.join("raw.txt")).len(), 642);
    // Without the cue an inconsistently oriented mesh is accepted.
    let (code, err) = lbssd_in(
        &d,
        "correspond {d}/bad.off {d}/b.off --model {d}/m.lbssd -o {d}/plain.txt --k-end 30 --no-orientation",
    );
    assert_eq!(code, Some(0), "{err}");
    assert_eq!(lines(&d.join("plain.txt")).len(), 642);
}

#[test]
fn correspond_errors_name_the_input_and_write_nothing() {
    let d = scratch("cli-correspond-errors");
    fixtures(&d);
    let cases: [(&str, i32, &[&str]); 8] = [
        (
            "correspond {d}/a.off {d}/b.off --model {d}/m.lbssd -o {d}/out.txt --orient-weight=-1",
            2,
            &["--orient-weight -1: must be finite and ≥ 0"],
        ),
        (
            "correspond {d}/bad.off {d}/b.off --model {d}/m.lbssd -o {d}/out.txt --k-end 30",
            1,
            &["bad.off", "faces are not consistently oriented", "--no-orientation"],
        ),
        (
            "correspond {d}/a30.spec {d}/b.off --model {d}/m.lbssd -o {d}/out.txt",
            2,
            &["a30.spec: correspond needs a mesh"],
        ),
        (
            "correspond {d}/a.off {d}/b.off --spectrum-a {d}/a30.spec --model {d}/m.lbssd -o {d}/out.txt --k-end 40",
            2,
            &["a30.spec: --k-end 40 needs 40 eigenpairs, the spectrum has 30"],
        ),
        (
            "correspond {d}/b.off {d}/b.off --spectrum-a {d}/a30.spec --model {d}/m.lbssd -o {d}/out.txt --k-end 30",
            1,
            &["a30.spec: spectrum is for a different mesh"],
        ),
        (
            "correspond {d}/a.off {d}/b.off --model {d}/m.lbssd -o {d}/out.txt --k-start 0",
            2,
            &["--k-start 0 --k-end 120 --step 5: need 1 ≤ k-start ≤ k-end"],
        ),
        (
            "correspond {d}/a.off {d}/other/a.off --model {d}/m.lbssd -o {d}/out.txt --ply {d}/p",
            2,
            &["--ply: both shapes would be written to a.ply"],
        ),
        (
            "correspond {d}/a.off {d}/b.off --model {d}/missing.lbssd -o {d}/out.txt",
            1,
            &["missing.lbssd"],
        ),
    ];
    for (args, want, needles) in cases {
        let (code, err) = lbssd_in(&d, args);
        assert!(
            code == Some(want),
            "lbssd {args}: exit {code:?}, stderr {err}"
        );
        for n in needles {
            assert!(err.contains(n), "lbssd {args}: {err:?} lacks {n:?}");
        }
        assert!(!d.join("out.txt").exists(), "lbssd {args} wrote its output");
        assert!(!d.join("p").exists(), "lbssd {args} wrote PLYs");
    }
}
