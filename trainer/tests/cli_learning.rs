//! The learning subcommands of the real `lbssd` binary: encode, match (with coloured PLYs), and
//! their errors and exit codes.

mod common;

use common::{lbssd, s, scratch};

use lbssd_core::SplineTable;
use lbssd_trainer::geometry::shapes::worm::{worm, WormParams};
use lbssd_trainer::learning::model::TrainedModel;
use lbssd_trainer::learning::nn::{Act, Mlp};

#[test]
fn encode_and_match_write_their_outputs() {
    let d = scratch("cli-ok");
    let model = TrainedModel {
        eigenpairs: 20,
        spline: SplineTable {
            bases: 12,
            origin: -30.0,
            spacing: 10.0,
        },
        wks_energies: None,
        zscore: None,
        mlp: Mlp::new(&[12, 16, 32], Act::Tanh, 4),
    };
    let mp = d.join("m.lbssd");
    model.save(&mp).unwrap();
    let p = WormParams {
        rings: 20,
        around: 10,
        cap_rings: 2,
        ..WormParams::default()
    };
    let (a, b) = (d.join("a.off"), d.join("b.off"));
    lbssd_trainer::formats::mesh::write_off(&a, &worm(&p, 0, 1)).unwrap();
    lbssd_trainer::formats::mesh::write_off(&b, &worm(&p, 1, 1)).unwrap();
    let n = lbssd_trainer::geometry::shapes::worm::worm_vertex_count(&p);

    let codes = d.join("a.codes");
    let out = lbssd(&["encode", "--model", s(&mp), s(&a), "-o", s(&codes)]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let c = lbssd_trainer::encoding::codes::Codes::load(&codes).unwrap();
    assert_eq!((c.len(), c.bits()), (n, 32));

    let corr = d.join("corr.txt");
    let ply = d.join("ply");
    let out = lbssd(&[
        "match",
        s(&a),
        s(&b),
        "--model",
        s(&mp),
        "-o",
        s(&corr),
        "--ply",
        s(&ply),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(&corr).unwrap();
    assert_eq!(text.lines().count(), n);
    for line in text.lines() {
        let f: Vec<u32> = line.split(' ').map(|x| x.parse().unwrap()).collect();
        assert!(f[0] < n as u32 && f[1] <= 32, "{line}");
    }
    for name in ["a.ply", "b.ply"] {
        let m = lbssd_trainer::geometry::mesh::read(ply.join(name)).unwrap();
        assert_eq!(m.mesh.vertices.len(), n);
    }
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn bad_arguments_and_files_give_clear_errors_and_exit_codes() {
    let d = scratch("cli-bad");
    let out = lbssd(&[
        "train",
        "--data",
        s(&d),
        "--bits",
        "24",
        "-o",
        s(&d.join("m.lbssd")),
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--bits 24"));
    // `--int8` is accepted; without a dataset nothing is trained or written.
    let out = lbssd(&[
        "train",
        "--data",
        s(&d),
        "--int8",
        "-o",
        s(&d.join("q.lbssd")),
    ]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("no scape/Meshes"));
    assert!(!d.join("q.lbssd").exists());
    let out = lbssd(&["eval", "--data", s(&d), "--methods", "lbssd,sift"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("sift"));
    // Zero seeds: refused before anything is read.
    let out = lbssd(&["eval", "--data", s(&d), "--seeds", "0"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("--seeds 0") && err.contains("at least 1"),
        "{err}"
    );
    // Not a dataset folder.
    let out = lbssd(&["eval", "--data", s(&d), "--out", s(&d.join("o"))]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("no scape/Meshes"));
    // A corrupted model: the message names the file and the CRC.
    let mp = d.join("broken.lbssd");
    std::fs::write(
        &mp,
        b"LBSSDMDL\x01\x00\x00\x00\x04\x00\x00\x00\x00\x00\x00\x00abcd",
    )
    .unwrap();
    let mesh = d.join("x.off");
    lbssd_trainer::formats::mesh::write_off(
        &mesh,
        &lbssd_trainer::geometry::shapes::icosphere(2, 1.0),
    )
    .unwrap();
    let out = lbssd(&[
        "encode",
        "--model",
        s(&mp),
        s(&mesh),
        "-o",
        s(&d.join("x.codes")),
    ]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("broken.lbssd") && err.contains("CRC-32"),
        "{err}"
    );
    assert!(!d.join("x.codes").exists(), "no output on failure");
    std::fs::remove_dir_all(&d).ok();
}
