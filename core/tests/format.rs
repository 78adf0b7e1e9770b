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

/// The smallest model with both version-2 features: 4 bases + a 3-energy WKS block (7 inputs,
/// z-scored), a 7 → 4 `f32` tanh layer and a 4 → 16 int8 identity layer.
fn tiny_v2() -> OwnedModel {
    let w0: Vec<f32> = (0..28).map(|k| (k as f32 - 14.0) * 0.125).collect();
    let b0: Vec<f32> = vec![0.5, -0.5, 0.25, 0.0];
    let w1: Vec<f32> = (0..64).map(|k| ((k * 37) % 19) as f32 - 9.0).collect();
    let b1: Vec<f32> = (0..16).map(|k| k as f32 * 0.25 - 2.0).collect();
    OwnedModel::new(
        16,
        2,
        SplineTable {
            bases: 4,
            origin: -3.0,
            spacing: 1.0,
        },
        Some((
            vec![0.5, 0.25, 0.0, -1.0, 1.0, 2.0, 3.0],
            vec![1.0, 2.0, 4.0, 8.0, 0.5, 0.5, 0.5],
        )),
        vec![
            (7, 4, Activation::Tanh, w0, b0),
            (4, 16, Activation::Identity, w1, b1),
        ],
    )
    .with_wks(3)
    .quantise_layer(1)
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
    // 20-byte header + 28,664 f32 + varint lengths and dimensions (core/README.md quotes this size).
    assert_eq!(file.len(), 114_720);
    // The weights are borrowed from the file buffer, not copied.
    let lbssd_core::Weights::F32(w) = decoded.layers()[0].weights else {
        panic!("f32 weights expected")
    };
    let w = w.bytes();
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
    every_truncation(&tiny().file());
    every_truncation(&tiny_v2().file());
}

#[test]
fn every_single_byte_corruption_is_a_typed_error() {
    every_corruption(&tiny().file());
    every_corruption(&tiny_v2().file());
}

fn every_truncation(file: &[u8]) {
    for n in 0..file.len() {
        match Model::from_bytes(&file[..n]) {
            Err(Error::Truncated { available, .. }) => assert_eq!(available, n),
            other => panic!("prefix of {n} bytes gave {other:?}"),
        }
    }
    assert!(Model::from_bytes(file).is_ok());
}

fn every_corruption(file: &[u8]) {
    for i in 0..file.len() {
        for x in [0x01u8, 0x80, 0xff] {
            let mut bad = file.to_vec();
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
    // A version-3 file.
    let mut v3 = file.clone();
    v3[8] = 3;
    assert_eq!(Model::from_bytes(&v3), Err(Error::UnsupportedVersion(3)));
    let mut v0 = file.clone();
    v0[8] = 0;
    assert_eq!(Model::from_bytes(&v0), Err(Error::UnsupportedVersion(0)));
    // A version-1 payload labelled version 2 does not decode (the layouts differ).
    let mut relabelled = file.clone();
    relabelled[8] = 2;
    assert!(Model::from_bytes(&relabelled).is_err());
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

#[test]
fn golden_bytes_of_a_tiny_v2_model() {
    let owned = tiny_v2();
    let file = owned.file();
    assert_eq!(&file[..8], b"LBSSDMDL");
    // Version 2, flags 0.
    assert_eq!(&file[8..12], &[2, 0, 0, 0]);
    let payload_len = u32::from_le_bytes(file[12..16].try_into().unwrap()) as usize;
    assert_eq!(file.len(), HEADER_LEN + payload_len);
    let p = &file[HEADER_LEN..];
    // bits 16, eigenpairs 2, bases 4, origin -3.0, spacing 1.0 (as in version 1), then the WKS
    // block: Some (tag 1), 3 energies.
    assert_eq!(hex(&p[..13]), "100204000040c00000803f0103");
    // Z-score tag 1, mean as a 28-byte string (7 inputs), inv_std likewise.
    assert_eq!(hex(&p[13..15]), "011c");
    assert_eq!(hex(&p[43..44]), "1c");
    // Two layers. Layer 0: 7 inputs, 4 outputs, tanh (1), weights tag 0 (f32), 112-byte string.
    let l0 = 44 + 28;
    assert_eq!(hex(&p[l0..l0 + 6]), "0207040100 70".replace(' ', ""));
    // Then the 16-byte bias string; layer 1: 4 → 16, identity, weights tag 1 (int8): the
    // 64-byte scale string, then the 64-byte value string.
    let l1 = l0 + 6 + 112 + 1 + 16;
    assert_eq!(hex(&p[l1..l1 + 5]), "0410000140");
    let q = l1 + 5 + 64;
    assert_eq!(p[q], 0x40);
    // Row 0 of layer 1 is (-9, 9, 8, 7) (k·37 mod 19 − 9): scale 9/127, values -127 127 113 99.
    assert_eq!(
        hex(&p[l1 + 5..l1 + 9]),
        hex(&(9.0f32 / 127.0).to_le_bytes())
    );
    assert_eq!(hex(&p[q + 1..q + 5]), "817f7163");
    assert_eq!(payload_len, q + 1 + 64 + 1 + 64);
    let model = Model::from_bytes(&file).unwrap();
    assert_eq!(model.format_version(), 2);
    assert_eq!(model.input_width(), 7);
    assert_eq!(model.wks_energies(), 3);
    assert_eq!(
        model.summary().to_string(),
        "lbssd model v2: 16 bits, 2 eigenpairs, 4 bases (origin -3, spacing 1), WKS 3 energies, \
         z-score, 7-4-16 tanh/identity, int8 weights in 1 of 2 layers"
    );
    // Pinned: a change here is a format change.
    let crc = u32::from_le_bytes(file[16..20].try_into().unwrap());
    assert_eq!(
        crc, 0xb744_7dde,
        "payload CRC changed: format change? ({crc:#010x})"
    );
    assert_eq!(file.len(), 426);
}

#[test]
fn version_1_models_are_written_as_version_1_and_others_as_version_2() {
    let v1 = tiny();
    assert_eq!(v1.model().unwrap().format_version(), 1);
    assert_eq!(v1.file()[8], 1);
    // WKS alone or int8 alone needs version 2.
    let owned = OwnedModel::random(&[20, 16], 10, 5.0, true, 3).quantised();
    assert_eq!(owned.file()[8], 2);
    let bytes = owned.file();
    let again = Model::from_bytes(&bytes).unwrap();
    assert_eq!(again, owned.model().unwrap());
    let wks = OwnedModel::random(&[20, 16], 10, 5.0, true, 3);
    let mut wks = OwnedModel::new(
        wks.bits,
        wks.eigenpairs,
        SplineTable {
            bases: 8,
            ..wks.spline
        },
        wks.zscore.clone(),
        wks.layers.clone(),
    )
    .with_wks(12);
    assert_eq!(wks.file()[8], 2);
    wks.wks = 13;
    assert!(
        matches!(wks.model(), Err(Error::InvalidModel(_))),
        "width mismatch"
    );
}

#[test]
fn version_2_semantic_checks() {
    let file = tiny_v2().file();
    let payload = &file[HEADER_LEN..];
    let resign2 = |p: &[u8]| {
        let mut f = resign(p);
        f[8] = 2;
        f
    };
    assert!(Model::from_bytes(&resign2(payload)).is_ok());
    // WKS with 0 energies.
    let mut p = payload.to_vec();
    p[12] = 0;
    assert!(matches!(
        Model::from_bytes(&resign2(&p)),
        Err(Error::InvalidModel(_))
    ));
    // WKS option tag 2: not an Option.
    let mut p = payload.to_vec();
    p[11] = 2;
    assert_eq!(Model::from_bytes(&resign2(&p)), Err(Error::Malformed));
    // An int8 value of -128.
    let q = 44 + 28 + 6 + 112 + 1 + 16 + 5 + 64 + 1;
    let mut p = payload.to_vec();
    p[q] = 0x80;
    assert!(matches!(
        Model::from_bytes(&resign2(&p)),
        Err(Error::InvalidModel(_))
    ));
    // A negative and a NaN scale.
    let s0 = 44 + 28 + 6 + 112 + 1 + 16 + 5;
    let mut p = payload.to_vec();
    p[s0..s0 + 4].copy_from_slice(&(-1.0f32).to_le_bytes());
    assert!(matches!(
        Model::from_bytes(&resign2(&p)),
        Err(Error::InvalidModel(_))
    ));
    p[s0..s0 + 4].copy_from_slice(&f32::NAN.to_le_bytes());
    assert_eq!(Model::from_bytes(&resign2(&p)), Err(Error::NonFinite));
    // Weights tag 2: not a variant.
    let mut p = payload.to_vec();
    p[s0 - 2] = 2;
    assert_eq!(Model::from_bytes(&resign2(&p)), Err(Error::Malformed));
}

/// Regression (fuzz target `model`, v2): an int8 scale so large that `scale · q` overflows was
/// accepted, so the dequantised weights (and the trainer's import) were infinite.
#[test]
fn regression_fuzz_model_int8_scale_that_overflows_is_non_finite() {
    use lbssd_core::{model::I8s, Activation, F32Le, Layer, Model, SplineTable, Weights};
    let build = |scale: f32| {
        let scales: Vec<u8> = (0..16).flat_map(|_| scale.to_le_bytes()).collect();
        let values = vec![127u8; 16 * 4];
        let bias = vec![0u8; 16 * 4];
        let layer = Layer {
            inputs: 4,
            outputs: 16,
            activation: Activation::Tanh,
            weights: Weights::Int8 {
                scales: F32Le::new(&scales).unwrap(),
                values: I8s::new(&values),
            },
            bias: F32Le::new(&bias).unwrap(),
        };
        let spline = SplineTable {
            bases: 4,
            origin: -3.0,
            spacing: 1.0,
        };
        Model::new(16, 2, spline, lbssd_core::Normalization::None, &[layer]).map(|_| ())
    };
    assert_eq!(build(1.0), Ok(()));
    assert_eq!(build(f32::MAX / 100.0), Err(lbssd_core::Error::NonFinite));
    assert_eq!(build(f32::INFINITY), Err(lbssd_core::Error::NonFinite));
}

#[test]
fn quantized_matches_quantize_row_and_checks_its_scratch() {
    let owned = OwnedModel::random(&[150, 100, 64], 300, 25.0, true, 11);
    let model = owned.model().unwrap();
    let need = model.quantized_scratch_len();
    assert_eq!(need, 150 * 100 + 100 * 64 + 4 * (100 + 64));
    let mut short = vec![0u8; need - 1];
    assert!(matches!(
        model.quantized(&mut short),
        Err(lbssd_core::Error::CapacityExceeded { .. })
    ));
    let mut scratch = vec![0u8; need];
    let q = model.quantized(&mut scratch).unwrap();
    assert_eq!(q.format_version(), 2);
    for (f, l) in model.layers().iter().zip(q.layers()) {
        let lbssd_core::Weights::Int8 { scales, values } = l.weights else {
            panic!("not int8")
        };
        let w: Vec<f32> = f.weights.iter().collect();
        let inputs = usize::from(f.inputs);
        for (o, row) in w.chunks(inputs).enumerate() {
            let mut want = vec![0u8; inputs];
            let scale = lbssd_core::quantize_row(row, &mut want).unwrap();
            assert_eq!(scales.get(o).unwrap().to_bits(), scale.to_bits());
            assert_eq!(&values.bytes()[o * inputs..(o + 1) * inputs], &want[..]);
        }
        assert_eq!(f.bias, l.bias);
    }
    // An all-int8 model needs no scratch and quantises to itself.
    assert_eq!(q.quantized_scratch_len(), 0);
    assert_eq!(q.quantized(&mut []).unwrap(), q);
}
