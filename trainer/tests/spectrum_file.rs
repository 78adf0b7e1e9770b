//! `.spec` round trips, corruption detection and the `.npz` export.

mod common;

use faer::Mat;
use lbssd_trainer::formats::numpy::write_npz;
use lbssd_trainer::formats::spec;
use lbssd_trainer::geometry::spectrum::file::{HEADER_LEN, MAGIC};
use lbssd_trainer::geometry::spectrum::{
    mesh_checksum, Precision, SpectrumFileError, SpectrumRecord,
};
use lbssd_trainer::geometry::{eigen, operators, shapes};
use std::path::{Path, PathBuf};

fn record(n: usize, k: usize) -> SpectrumRecord {
    SpectrumRecord {
        values: (0..k).map(|j| j as f64 * 1.5).collect(),
        residuals: (0..k).map(|j| 1e-12 * (j + 1) as f64).collect(),
        vectors: Mat::from_fn(n, k, |i, j| ((i * 31 + j * 7) % 13) as f64 / 13.0 - 0.5),
        area_scale: 0.25,
        mesh_checksum: 0xDEAD_BEEF_0123_4567,
        shift: -0.01,
        max_residual: 3e-11,
        orthogonality_error: 2e-15,
    }
}

/// A path `name` in this file's scratch folder (one folder per test: `name`'s stem).
fn tmp(name: &str) -> PathBuf {
    let stem = Path::new(name).file_stem().unwrap().to_str().unwrap();
    common::scratch(&format!("spectrum_file-{stem}")).join(name)
}

#[test]
fn f64_round_trip_is_exact() {
    let r = record(9, 4);
    let path = tmp("exact.spec");
    spec::write(&r, &path, Precision::F64).unwrap();
    let back = SpectrumRecord::read(&path).unwrap();
    assert_eq!(back, r);
    let len = std::fs::metadata(&path).unwrap().len() as usize;
    assert_eq!(len, HEADER_LEN + 16 * 4 + 8 * 9 * 4 + 8);
}

#[test]
fn f32_round_trip_is_close_and_half_size() {
    let r = record(20, 3);
    let bytes = r.to_bytes(Precision::F32).unwrap();
    assert_eq!(bytes.len(), HEADER_LEN + 16 * 3 + 4 * 20 * 3 + 8);
    let back = SpectrumRecord::from_bytes(&bytes, Path::new("mem")).unwrap();
    assert_eq!(back.values, r.values);
    for j in 0..3 {
        for i in 0..20 {
            assert!((back.vectors[(i, j)] - r.vectors[(i, j)]).abs() < 1e-7);
        }
    }
}

/// Pins the header layout (golden bytes).
#[test]
fn header_layout_is_stable() {
    let bytes = record(3, 1).to_bytes(Precision::F64).unwrap();
    assert_eq!(&bytes[..8], &MAGIC);
    assert_eq!(&bytes[8..12], &[1, 0, 0, 0]); // version
    assert_eq!(&bytes[12..16], &[0, 0, 0, 0]); // flags: f64
    assert_eq!(&bytes[16..24], &3u64.to_le_bytes());
    assert_eq!(&bytes[24..32], &1u64.to_le_bytes());
    assert_eq!(&bytes[32..40], &0.25f64.to_le_bytes());
    assert_eq!(&bytes[40..48], &0xDEAD_BEEF_0123_4567u64.to_le_bytes());
    assert_eq!(&bytes[48..56], &(-0.01f64).to_le_bytes());
    assert_eq!(&bytes[80..88], &0.0f64.to_le_bytes()); // λ₀
}

#[test]
fn corruption_is_detected() {
    let bytes = record(10, 2).to_bytes(Precision::F64).unwrap();
    let p = Path::new("x.spec");
    let mut bad = bytes.clone();
    bad[0] = b'X';
    assert!(matches!(
        SpectrumRecord::from_bytes(&bad, p),
        Err(SpectrumFileError::BadMagic { .. })
    ));
    assert!(matches!(
        SpectrumRecord::from_bytes(&bytes[..bytes.len() - 1], p),
        Err(SpectrumFileError::Truncated { .. })
    ));
    assert!(matches!(
        SpectrumRecord::from_bytes(&bytes[..40], p),
        Err(SpectrumFileError::Truncated { .. })
    ));
    let mut flipped = bytes.clone();
    flipped[HEADER_LEN + 100] ^= 1;
    assert!(matches!(
        SpectrumRecord::from_bytes(&flipped, p),
        Err(SpectrumFileError::ChecksumMismatch { .. })
    ));
    let mut version = bytes.clone();
    version[8] = 2;
    assert!(matches!(
        SpectrumRecord::from_bytes(&version, p),
        Err(SpectrumFileError::UnsupportedVersion { version: 2, .. })
    ));
    // A header claiming a huge k must not allocate: it is rejected by size first.
    let mut huge = bytes.clone();
    huge[24..32].copy_from_slice(&(u64::MAX / 2).to_le_bytes());
    huge[16..24].copy_from_slice(&u64::MAX.to_le_bytes());
    assert!(matches!(
        SpectrumRecord::from_bytes(&huge, p),
        Err(SpectrumFileError::BadHeader { .. })
    ));
    assert!(matches!(
        SpectrumRecord::read(Path::new("/nonexistent/dir/x.spec")),
        Err(SpectrumFileError::Io { .. })
    ));
}

#[test]
fn mesh_checksum_changes_with_geometry_and_faces() {
    let a = shapes::icosphere(1, 1.0);
    let mut b = a.clone();
    b.vertices[5][1] += 1e-12;
    let mut c = a.clone();
    c.faces.swap(0, 1);
    assert_eq!(mesh_checksum(&a), mesh_checksum(&a.clone()));
    assert_ne!(mesh_checksum(&a), mesh_checksum(&b));
    assert_ne!(mesh_checksum(&a), mesh_checksum(&c));
}

/// Reads the stored members of a zip written by `write_npz` (only what these tests need).
fn zip_members(bytes: &[u8]) -> Vec<(String, Vec<u8>)> {
    let mut out = Vec::new();
    let mut o = 0;
    while bytes[o..o + 4] == [0x50, 0x4b, 0x03, 0x04] {
        let method = u16::from_le_bytes([bytes[o + 8], bytes[o + 9]]);
        assert_eq!(method, 0, "members must be stored");
        let size = u32::from_le_bytes(bytes[o + 18..o + 22].try_into().unwrap()) as usize;
        let name_len = u16::from_le_bytes([bytes[o + 26], bytes[o + 27]]) as usize;
        let name = String::from_utf8(bytes[o + 30..o + 30 + name_len].to_vec()).unwrap();
        let start = o + 30 + name_len;
        out.push((name, bytes[start..start + size].to_vec()));
        o = start + size;
    }
    assert_eq!(
        &bytes[bytes.len() - 22..bytes.len() - 18],
        &[0x50, 0x4b, 0x05, 0x06]
    );
    out
}

#[test]
fn npz_export_holds_operators_and_spectrum() {
    let mesh = shapes::icosphere(2, 1.0);
    let ops = operators::build(&mesh).unwrap();
    let spec = eigen::solve(
        &ops.stiffness,
        &ops.mass,
        &eigen::EigenParams {
            k: 5,
            ..Default::default()
        },
    )
    .unwrap();
    let rec = SpectrumRecord::new(&spec, mesh_checksum(&mesh), ops.area_scale, -0.01);
    let path = tmp("ico.npz");
    write_npz(
        &path,
        &ops.stiffness,
        &ops.mass,
        Some(&rec),
        ops.area_scale,
        rec.mesh_checksum,
    )
    .unwrap();
    let bytes = std::fs::read(&path).unwrap();
    let members = zip_members(&bytes);
    let names: Vec<&str> = members.iter().map(|m| m.0.as_str()).collect();
    for want in [
        "L_data.npy",
        "L_indices.npy",
        "L_indptr.npy",
        "L_shape.npy",
        "M_diag.npy",
        "eigenvalues.npy",
        "eigenvectors.npy",
    ] {
        assert!(names.contains(&want), "missing {want}");
    }
    let (_, ev) = members.iter().find(|m| m.0 == "eigenvectors.npy").unwrap();
    assert_eq!(&ev[..6], b"\x93NUMPY");
    let hlen = u16::from_le_bytes([ev[8], ev[9]]) as usize;
    assert_eq!((10 + hlen) % 64, 0);
    let header = std::str::from_utf8(&ev[10..10 + hlen]).unwrap();
    assert!(header.contains("'fortran_order': True"));
    assert!(header.contains(&format!("'shape': ({}, 5)", mesh.vertices.len())));
    assert_eq!(ev.len() - 10 - hlen, 8 * 5 * mesh.vertices.len());
    // First entry of column 1 round-trips.
    let first = f64::from_le_bytes(
        ev[10 + hlen + 8 * mesh.vertices.len()..][..8]
            .try_into()
            .unwrap(),
    );
    assert_eq!(first, spec.vectors[(0, 1)]);
    let (_, data) = members.iter().find(|m| m.0 == "L_data.npy").unwrap();
    let hlen = u16::from_le_bytes([data[8], data[9]]) as usize;
    assert_eq!(data.len() - 10 - hlen, 8 * ops.stiffness.nnz());
}

/// Re-signs `bytes` (the trailing CRC-64/XZ), as a file written with these values would be.
fn resigned(mut bytes: Vec<u8>) -> Vec<u8> {
    const CRC64: crc::Crc<u64> = crc::Crc::<u64>::new(&crc::CRC_64_XZ);
    let end = bytes.len() - 8;
    let crc = CRC64.checksum(&bytes[..end]);
    bytes[end..].copy_from_slice(&crc.to_le_bytes());
    bytes
}

/// Regression (fuzz target `spectrum`, stable harness): a file with a non-zero reserved field
/// was accepted and did not round-trip; NaN values behind a valid CRC were accepted too.
#[test]
fn regression_fuzz_spectrum_reserved_bytes_and_bad_values_are_refused() {
    let p = Path::new("v.spec");
    let good = record(6, 3).to_bytes(Precision::F64).unwrap();
    let err = |bytes: Vec<u8>| {
        SpectrumRecord::from_bytes(&resigned(bytes), p)
            .unwrap_err()
            .to_string()
    };
    let mut reserved = good.clone();
    reserved[75] = 1;
    assert_eq!(
        err(reserved),
        "v.spec: bad header: reserved bytes 72..80 are not zero"
    );
    let mut bad = record(6, 3);
    bad.values[2] = f64::NAN;
    assert_eq!(
        err(bad.to_bytes(Precision::F64).unwrap()),
        "v.spec: eigenvalue 2 is NaN"
    );
    let mut bad = record(6, 3);
    bad.values.swap(0, 1);
    assert!(err(bad.to_bytes(Precision::F64).unwrap()).contains("eigenvalues not ascending"));
    let mut bad = record(6, 3);
    bad.vectors[(4, 1)] = f64::INFINITY;
    assert_eq!(
        err(bad.to_bytes(Precision::F32).unwrap()),
        "v.spec: eigenvector 1 is non-finite at vertex 4"
    );
    let mut bad = record(6, 3);
    bad.area_scale = 0.0;
    assert!(err(bad.to_bytes(Precision::F64).unwrap()).contains("area scale is 0"));
    let mut bad = record(6, 3);
    bad.residuals[0] = f64::NEG_INFINITY;
    assert_eq!(
        err(bad.to_bytes(Precision::F64).unwrap()),
        "v.spec: residual 0 is -inf"
    );
}

#[test]
fn a_spectrum_is_checked_against_its_mesh() {
    let m = shapes::icosphere(1, 1.0);
    let mut rec = record(m.vertices.len(), 3);
    rec.mesh_checksum = mesh_checksum(&m);
    rec.check_mesh(&m, Path::new("s.spec")).unwrap();
    let other = shapes::icosphere(1, 2.0);
    let e = rec.check_mesh(&other, Path::new("s.spec")).unwrap_err();
    assert!(matches!(
        e,
        SpectrumFileError::MeshMismatch {
            n: 42,
            mesh_n: 42,
            ..
        }
    ));
    assert!(e
        .to_string()
        .starts_with("s.spec: spectrum is for a different mesh"));
    let small = shapes::icosphere(0, 1.0);
    assert!(rec.check_mesh(&small, Path::new("s.spec")).is_err());
}
