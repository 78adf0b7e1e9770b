//! The batched host encoder against the bit-exact core encoder: bits agree except within
//! rounding of zero (fewer than 0.1%), on the paper's full-size network, on a WKS model and at
//! every width; bad input is an error.

use faer::Mat;
use lbssd_core::{SplineTap, SplitMix64 as SplitMix};
use lbssd_trainer::encoding::batch::BatchEncoder;
use lbssd_trainer::encoding::codes::{Codes, CodesError};
use lbssd_trainer::encoding::tanh::tanh;
use lbssd_trainer::learning::model::TrainedModel;
use lbssd_trainer::learning::nn::{Act, Mlp};

#[test]
fn batched_bits_agree_with_the_core_encoder_on_the_full_size_model() {
    // The 150-100-80-64 network on 300 eigenpairs with z-scored inputs, on a random spectrum.
    let mut rng = SplitMix(3);
    let (n, s, m) = (3000, 300, 150);
    let values: Vec<f64> = (0..s).map(|k| 4.6 + 12.0 * k as f64).collect();
    let vectors = Mat::from_fn(n, s, |_, _| rng.normal() * 0.02);
    let spacing = (values[s - 1] as f32) / (m as f32 - 3.0);
    let model = TrainedModel {
        eigenpairs: s,
        spline: lbssd_core::SplineTable {
            bases: m as u16,
            origin: -3.0 * spacing,
            spacing,
        },
        zscore: Some((vec![0.08; m], vec![14.0; m])),
        wks_energies: None,
        mlp: Mlp::new(&[m, 100, 80, 64], Act::Tanh, 11),
    };
    let bytes = model.to_bytes().unwrap();
    let exact = Codes::encode_exact(&bytes, &values, vectors.as_ref()).unwrap();
    let enc = BatchEncoder::from_bytes(&bytes).unwrap();
    let fast = enc.encode(&values, vectors.as_ref()).unwrap();
    let (Codes::B64(a), Codes::B64(b)) = (&exact, &fast) else {
        panic!("64-bit codes")
    };
    let differing: u32 = a.iter().zip(b).map(|(x, y)| (x ^ y).count_ones()).sum();
    let total = (n * 64) as f64;
    assert!(
        f64::from(differing) / total < 1e-3,
        "{differing} of {total} bits differ"
    );
    // Bits are the signs of the pre-activations, which are close to the core's outputs.
    let h = enc.pre_activations(&values, vectors.as_ref()).unwrap();
    let core = lbssd_core::Model::from_bytes(&bytes).unwrap();
    let eig: Vec<f32> = values.iter().map(|v| *v as f32).collect();
    let mut taps = vec![SplineTap::default(); s];
    core.spectrum_basis(&eig, &mut taps).unwrap();
    let mut out = [0.0f32; 64];
    for v in (0..n).step_by(97) {
        let row: Vec<f32> = (0..s).map(|k| vectors[(v, k)] as f32).collect();
        core.forward(taps.as_slice(), &row, &mut out).unwrap();
        for i in 0..64 {
            // forward applies tanh to the last layer; compare through it.
            assert!(
                (tanh(h[(v, i)]) - out[i]).abs() < 1e-3,
                "vertex {v} bit {i}"
            );
        }
    }
}

#[test]
fn batched_bits_agree_with_the_core_on_a_wks_model() {
    // The default recipe's input block: 150 bases followed by 100 WKS energies (format v2).
    let mut rng = SplitMix(9);
    let (n, s, m, e) = (2000, 300, 150, 100);
    let values: Vec<f64> = (0..s).map(|k| 4.6 + 12.0 * k as f64).collect();
    let vectors = Mat::from_fn(n, s, |_, _| rng.normal() * 0.02);
    let spacing = (values[s - 1] as f32) / (m as f32 - 3.0);
    let mut mean = vec![0.08f32; m];
    let mut inv_std = vec![14.0f32; m];
    mean.extend(std::iter::repeat_n(4e-4, e));
    inv_std.extend(std::iter::repeat_n(2500.0, e));
    let model = TrainedModel {
        eigenpairs: s,
        spline: lbssd_core::SplineTable {
            bases: m as u16,
            origin: -3.0 * spacing,
            spacing,
        },
        zscore: Some((mean, inv_std)),
        wks_energies: Some(e as u16),
        mlp: Mlp::new(&[m + e, 100, 80, 32], Act::Tanh, 13),
    };
    let bytes = model.to_bytes().unwrap();
    let exact = Codes::encode_exact(&bytes, &values, vectors.as_ref()).unwrap();
    let fast = BatchEncoder::from_bytes(&bytes)
        .unwrap()
        .encode(&values, vectors.as_ref())
        .unwrap();
    let (Codes::B32(a), Codes::B32(b)) = (&exact, &fast) else {
        panic!("32-bit codes")
    };
    // Not all codes equal: the WKS inputs must move the bits (a zero WKS would pass trivially).
    assert!(a.iter().collect::<std::collections::HashSet<_>>().len() > n / 2);
    let differing: u32 = a.iter().zip(b).map(|(x, y)| (x ^ y).count_ones()).sum();
    assert!(
        f64::from(differing) / ((n * 32) as f64) < 1e-3,
        "{differing} of {} bits differ",
        n * 32
    );
}

#[test]
fn every_width_and_bad_input() {
    let mut rng = SplitMix(5);
    for bits in [16, 32, 128] {
        let model = TrainedModel {
            eigenpairs: 20,
            spline: lbssd_core::SplineTable {
                bases: 10,
                origin: -15.0,
                spacing: 5.0,
            },
            zscore: None,
            wks_energies: None,
            mlp: Mlp::new(&[10, 16, bits], Act::Tanh, bits as u64),
        };
        let values: Vec<f64> = (0..25).map(|k| 1.5 * k as f64).collect();
        let vectors = Mat::from_fn(2500, 25, |_, _| rng.normal());
        let bytes = model.to_bytes().unwrap();
        let enc = BatchEncoder::from_bytes(&bytes).unwrap();
        let fast = enc.encode(&values, vectors.as_ref()).unwrap();
        let exact = Codes::encode_exact(&bytes, &values, vectors.as_ref()).unwrap();
        assert_eq!((fast.bits(), fast.len()), (bits, 2500));
        let (fb, eb) = (fast.to_bytes(), exact.to_bytes());
        let differing: u32 = fb.iter().zip(&eb).map(|(a, b)| (a ^ b).count_ones()).sum();
        assert!(
            f64::from(differing) < 1e-3 * (2500 * bits) as f64,
            "{differing} bits differ at {bits} bits"
        );
        let mut bad = vectors.clone();
        bad[(7, 3)] = f64::NAN;
        assert!(enc.encode(&values, bad.as_ref()).is_err());
        assert!(matches!(
            enc.encode(&values[..5], vectors.as_ref()),
            Err(CodesError::TooFewEigenpairs {
                needed: 20,
                found: 5
            })
        ));
    }
}
