//! The model file format: golden bytes, round trips, and a typed error for every truncation and
//! every single-byte corruption.

mod common;

use common::OwnedModel;
use lbssd_core::{Activation, Error, Model, Normalization, SplineTable, HEADER_LEN, MAGIC};

/// The smallest useful model: 4 bases, 2 eigenpairs, one 4 → 16 identity layer.
fn tiny() -> OwnedModel {
    let w: Vec<f32> = (0..64).map(|k| (k as f32 - 32.0) * 0.25).collect();
    let b: Vec<f32> = (0..16).map(|k| k as f32 * -0.5).collect();
    OwnedModel::new(
        16,
        2,
        SplineTable {
            bases: 4,
            origin: -3.0,
            spacing: 1.0,
        },
        Some((vec![0.5, 0.25, 0.0, -1.0], vec![1.0, 2.0, 4.0, 8.0])),
        vec![(4, 16, Activation::Identity, w, b)],
    )
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

#[test]
fn golden_bytes_of_a_tiny_model() {
    let file = tiny().file();
    // Header: magic, version 1, flags 0, payload length, CRC-32.
    assert_eq!(&file[..8], b"LBSSDMDL");
    assert_eq!(&file[8..12], &[1, 0, 0, 0]);
    let payload_len = u32::from_le_bytes(file[12..16].try_into().unwrap()) as usize;
    assert_eq!(file.len(), HEADER_LEN + payload_len);
    let crc = u32::from_le_bytes(file[16..20].try_into().unwrap());
    assert_eq!(crc, lbssd_core::crc32(&file[HEADER_LEN..]));
    let p = &file[HEADER_LEN..];
    // bits 16, eigenpairs 2, bases 4 (varints), origin -3.0f32, spacing 1.0f32 (LE).
    assert_eq!(hex(&p[..11]), "100204000040c00000803f");
    // Normalisation tag 1 (z-score), mean: 16-byte string.
    assert_eq!(hex(&p[11..13]), "0110");
    assert_eq!(hex(&p[13..17]), hex(&0.5f32.to_le_bytes()));
    // After mean (16) and inv_std (1 + 16): layer count 1, inputs 4, outputs 16, identity (0),
    // then the 256-byte weight string (varint 0x80 0x02).
    let l = 13 + 16 + 17;
    assert_eq!(hex(&p[l..l + 6]), "0104100080 02".replace(' ', ""));
    assert_eq!(payload_len, l + 6 + 256 + 1 + 64);
    // The whole file, pinned: a change here is a format change and needs a version bump.
    let golden_crc = 0x0452_53fd;
    assert_eq!(
        crc, golden_crc,
        "payload CRC changed: format change? ({crc:#010x})"
    );
    assert_eq!(file.len(), 393);
}

#[test]
fn round_trip_is_exact_and_zero_copy() {
    let owned = OwnedModel::random(&[150, 100, 80, 64], 300, 25.0, true, 7);
    let file = owned.file();
    let decoded = Model::from_bytes(&file).unwrap();
    assert_eq!(decoded, owned.model().unwrap());
    assert_eq!(decoded.bits(), 64);
    assert_eq!(decoded.eigenpairs(), 300);
    assert_eq!(decoded.max_width(), 150);
    // 20-byte header + 28,664 f32 + varint lengths and dimensions (the README quotes this size).
    assert_eq!(file.len(), 114_720);
    // The weights are borrowed from the file buffer, not copied.
    let w = decoded.layers()[0].weights.bytes();
    let range = file.as_ptr_range();
    assert!(range.contains(&w.as_ptr()));
    assert_eq!(
        decoded.summary().to_string(),
        "lbssd model v1: 64 bits, 300 eigenpairs, 150 bases (origin -75, spacing 25), z-score, \
         150-100-80-64 tanh/tanh/tanh"
    );
    // Writing the decoded model reproduces the file byte for byte.
    let mut again = vec![0u8; decoded.encoded_len()];
    decoded.write(&mut again).unwrap();
    assert_eq!(again, file);
}

#[test]
fn write_into_a_short_buffer_is_an_error() {
    let owned = tiny();
    let model = owned.model().unwrap();
    let mut out = vec![0u8; model.encoded_len() - 1];
    assert!(matches!(
        model.write(&mut out),
        Err(Error::CapacityExceeded { .. })
    ));
}

#[test]
fn every_truncation_is_a_typed_error() {
    let file = tiny().file();
    for n in 0..file.len() {
        match Model::from_bytes(&file[..n]) {
            Err(Error::Truncated { available, .. }) => assert_eq!(available, n),
            other => panic!("prefix of {n} bytes gave {other:?}"),
        }
    }
    assert!(Model::from_bytes(&file).is_ok());
}

#[test]
fn every_single_byte_corruption_is_a_typed_error() {
    let file = tiny().file();
    for i in 0..file.len() {
        for x in [0x01u8, 0x80, 0xff] {
            let mut bad = file.clone();
            bad[i] ^= x;
            let err = Model::from_bytes(&bad).expect_err("corruption accepted");
            let expected_kind = match i {
                0..=7 => matches!(err, Error::BadMagic),
                8..=9 => matches!(err, Error::UnsupportedVersion(_)),
                10..=11 => matches!(err, Error::InvalidModel(_)),
                12..=15 => matches!(
                    err,
                    Error::Truncated { .. } | Error::Malformed | Error::ChecksumMismatch { .. }
                ),
                _ => matches!(err, Error::ChecksumMismatch { .. }),
            };
            assert!(expected_kind, "byte {i} ^ {x:#04x}: {err:?}");
            // Every error has a message.
            assert!(!err.to_string().is_empty());
        }
    }
}

#[test]
fn trailing_bytes_are_rejected() {
    let mut file = tiny().file();
    file.push(0);
    assert_eq!(Model::from_bytes(&file), Err(Error::Malformed));
}

/// Re-signs a payload so only the semantic checks can reject it.
fn resign(payload: &[u8]) -> Vec<u8> {
    let mut f = Vec::from(MAGIC);
    f.extend_from_slice(&1u16.to_le_bytes());
    f.extend_from_slice(&0u16.to_le_bytes());
    f.extend_from_slice(&(payload.len() as u32).to_le_bytes());
    f.extend_from_slice(&lbssd_core::crc32(payload).to_le_bytes());
    f.extend_from_slice(payload);
    f
}

#[test]
fn semantic_checks_run_on_decoded_files() {
    let file = tiny().file();
    let payload = &file[HEADER_LEN..];
    // bits = 17 (varint 0x11): decodes, then fails validation.
    let mut p = payload.to_vec();
    p[0] = 0x11;
    assert!(matches!(
        Model::from_bytes(&resign(&p)),
        Err(Error::InvalidModel(_))
    ));
    // Normalisation tag 7: not a variant.
    let mut p = payload.to_vec();
    p[11] = 7;
    assert_eq!(Model::from_bytes(&resign(&p)), Err(Error::Malformed));
    // A NaN weight.
    let mut p = payload.to_vec();
    let w0 = 13 + 16 + 17 + 6;
    p[w0..w0 + 4].copy_from_slice(&f32::NAN.to_le_bytes());
    assert_eq!(Model::from_bytes(&resign(&p)), Err(Error::NonFinite));
    // The payload cut short but re-signed: the postcard decoder reports it.
    assert_eq!(
        Model::from_bytes(&resign(&payload[..payload.len() - 3])),
        Err(Error::Malformed)
    );
    // A version-2 file.
    let mut v2 = file.clone();
    v2[8] = 2;
    assert_eq!(Model::from_bytes(&v2), Err(Error::UnsupportedVersion(2)));
}

#[test]
fn constructor_rejects_inconsistent_parts() {
    let spline = SplineTable {
        bases: 4,
        origin: -3.0,
        spacing: 1.0,
    };
    let mk = |bits: u16, s: u16, spline: SplineTable, layers: Vec<(u16, u16)>| {
        let l = layers
            .into_iter()
            .map(|(i, o)| {
                (
                    i,
                    o,
                    Activation::Tanh,
                    vec![0.1; usize::from(i) * usize::from(o)],
                    vec![0.0; usize::from(o)],
                )
            })
            .collect();
        OwnedModel::new(bits, s, spline, None, l)
            .model()
            .map(|_| ())
    };
    assert!(mk(16, 2, spline, vec![(4, 16)]).is_ok());
    assert!(mk(24, 2, spline, vec![(4, 24)]).is_err(), "24 bits");
    assert!(mk(16, 0, spline, vec![(4, 16)]).is_err(), "s = 0");
    assert!(mk(16, 2, spline, vec![(5, 16)]).is_err(), "inputs != m");
    assert!(mk(16, 2, spline, vec![(4, 8), (9, 16)]).is_err(), "chain");
    assert!(mk(32, 2, spline, vec![(4, 16)]).is_err(), "outputs != bits");
    assert!(mk(16, 2, spline, vec![]).is_err(), "no layers");
    assert!(
        mk(16, 2, spline, vec![(4, 4), (4, 4), (4, 4), (4, 4), (4, 16)]).is_err(),
        "5 layers"
    );
    let bad = SplineTable {
        spacing: 0.0,
        ..spline
    };
    assert!(mk(16, 2, bad, vec![(4, 16)]).is_err(), "spacing 0");
    let bad = SplineTable {
        origin: f32::NAN,
        ..spline
    };
    assert_eq!(mk(16, 2, bad, vec![(4, 16)]), Err(Error::NonFinite));
    let bad = SplineTable { bases: 3, ..spline };
    assert!(mk(16, 2, bad, vec![(3, 16)]).is_err(), "m < 4");
    // Wrong weight count.
    let l = vec![(4, 16, Activation::Tanh, vec![0.0; 63], vec![0.0; 16])];
    assert!(OwnedModel::new(16, 2, spline, None, l).model().is_err());
    // Normalisation of the wrong length.
    let l = vec![(4, 16, Activation::Tanh, vec![0.0; 64], vec![0.0; 16])];
    let z = Some((vec![0.0; 3], vec![1.0; 3]));
    assert!(OwnedModel::new(16, 2, spline, z, l).model().is_err());
    let _ = Normalization::None;
}
