//! `lbssd spectrum` run as a real process on a generated mesh.

mod common;

use common::scratch;

use lbssd_trainer::formats::mesh::write_off;
use lbssd_trainer::geometry::spectrum::{mesh_checksum, SpectrumRecord};
use lbssd_trainer::geometry::{mesh, shapes};
use std::process::Command;

#[test]
fn spectrum_command_writes_a_readable_spec_and_npz() {
    let d = scratch("cli_spectrum-spec");
    let m = shapes::icosphere(3, 2.0);
    let off = d.join("sphere.off");
    write_off(&off, &m).unwrap();
    let spec = d.join("sphere.spec");
    let npz = d.join("sphere.npz");
    let out = Command::new(env!("CARGO_BIN_EXE_lbssd"))
        .args(["spectrum", off.to_str().unwrap(), "-k", "12", "-o"])
        .arg(&spec)
        .arg("--npz")
        .arg(&npz)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("eigenpairs: 12 in"), "{stdout}");
    let rec = SpectrumRecord::read(&spec).unwrap();
    assert_eq!(rec.k(), 12);
    assert_eq!(rec.n(), 642);
    // The checksum is of the mesh as read back from the OFF file.
    let reread = mesh::read(&off).unwrap().mesh;
    assert_eq!(rec.mesh_checksum, mesh_checksum(&reread));
    assert!(rec.max_residual < 1e-8);
    // λ₁ of the unit-area sphere ≈ 2·4π (coarse mesh: within 2%).
    assert!((rec.values[1] / (8.0 * std::f64::consts::PI) - 1.0).abs() < 0.02);
    assert!(std::fs::metadata(&npz).unwrap().len() > 642 * 12 * 8);
}

#[test]
fn spectrum_command_maps_errors_to_exit_codes() {
    let d = scratch("cli_spectrum-usage");
    let missing = Command::new(env!("CARGO_BIN_EXE_lbssd"))
        .args(["spectrum", "/nonexistent/mesh.off", "-o"])
        .arg(d.join("x.spec"))
        .output()
        .unwrap();
    assert_eq!(missing.status.code(), Some(1));
    // k ≥ #V is an eigensolver error: exit code 3, no panic.
    let m = shapes::icosphere(0, 1.0);
    let off = d.join("ico.off");
    write_off(&off, &m).unwrap();
    let too_many = Command::new(env!("CARGO_BIN_EXE_lbssd"))
        .args(["spectrum", off.to_str().unwrap(), "-k", "12", "-o"])
        .arg(d.join("y.spec"))
        .output()
        .unwrap();
    assert_eq!(too_many.status.code(), Some(3));
    assert!(String::from_utf8_lossy(&too_many.stderr).contains("need 1 ≤ k < n"));
    let usage = Command::new(env!("CARGO_BIN_EXE_lbssd"))
        .args(["spectrum"])
        .output()
        .unwrap();
    assert_eq!(usage.status.code(), Some(2));
}

#[test]
fn geodesics_command_writes_one_column_per_source() {
    let d = scratch("cli_spectrum-geodesics");
    let m = shapes::icosphere(3, 1.0);
    let off = d.join("geo.off");
    write_off(&off, &m).unwrap();
    let npy = d.join("geo.npy");
    let out = Command::new(env!("CARGO_BIN_EXE_lbssd"))
        .args([
            "geodesics",
            off.to_str().unwrap(),
            "-s",
            "0",
            "-s",
            "5",
            "-o",
        ])
        .arg(&npy)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let bytes = std::fs::read(&npy).unwrap();
    let hlen = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
    let header = std::str::from_utf8(&bytes[10..10 + hlen]).unwrap();
    assert!(header.contains("'shape': (642, 2)"), "{header}");
    // Column 0, row 0 is the first source: distance 0.
    let d00 = f64::from_le_bytes(bytes[10 + hlen..18 + hlen].try_into().unwrap());
    assert_eq!(d00, 0.0);
    let bad = Command::new(env!("CARGO_BIN_EXE_lbssd"))
        .args(["geodesics", off.to_str().unwrap(), "-s", "642", "-o"])
        .arg(d.join("bad.npy"))
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(1));
}
