//! The encoder against an independent f64 reference, plus its error paths.

mod common;

use common::{rows, spectrum, OwnedModel, Rng};
use lbssd_core::{cubic_bspline, Error, SplineTap};

/// Independent f64 implementation of Eqs. 5–8: dense spline matrix, no taps, no f32.
/// Returns the last layer's pre-activations.
fn reference(owned: &OwnedModel, eigenvalues: &[f32], row: &[f32]) -> Vec<f64> {
    let m = usize::from(owned.spline.bases);
    let (o, h) = (
        f64::from(owned.spline.origin),
        f64::from(owned.spline.spacing),
    );
    let mut g = vec![0.0f64; m];
    for (lambda, phi) in eigenvalues.iter().zip(row) {
        for (j, gj) in g.iter_mut().enumerate() {
            let u = (f64::from(*lambda) - o) / h - j as f64;
            *gj += cubic_bspline(u) * f64::from(*phi) * f64::from(*phi);
        }
    }
    let norm = g.iter().map(|v| v * v).sum::<f64>().sqrt();
    let mut x: Vec<f64> = g.iter().map(|v| v / norm).collect();
    if let Some((mean, inv)) = &owned.zscore {
        for ((v, mu), k) in x.iter_mut().zip(mean).zip(inv) {
            *v = (*v - f64::from(*mu)) * f64::from(*k);
        }
    }
    let n = owned.layers.len();
    for (li, (i, o, _act, w, b)) in owned.layers.iter().enumerate() {
        let (i, o) = (usize::from(*i), usize::from(*o));
        let mut y = vec![0.0f64; o];
        for (r, yr) in y.iter_mut().enumerate() {
            *yr = f64::from(b[r]) + (0..i).map(|c| f64::from(w[r * i + c]) * x[c]).sum::<f64>();
        }
        x = if li + 1 < n {
            y.iter().map(|v| v.tanh()).collect()
        } else {
            y
        };
    }
    x
}

#[test]
fn f32_encoder_agrees_with_f64_reference_on_every_confident_bit() {
    let owned = OwnedModel::random(&[150, 100, 80, 64], 300, 3650.0 / 147.0, true, 42);
    let model = owned.model().unwrap();
    let mut rng = Rng(1);
    let (mut checked, mut skipped) = (0usize, 0usize);
    for _shape in 0..3 {
        let eig = spectrum(300, &mut rng);
        let mut taps = vec![SplineTap::default(); 300];
        let taps = model.spectrum_basis(&eig, &mut taps).unwrap();
        let rows = rows(200, 300, &mut rng);
        let mut codes = vec![0u64; 200];
        model.encode_rows(taps, &rows, &mut codes).unwrap();
        for (v, row) in rows.chunks_exact(300).enumerate() {
            let pre = reference(&owned, &eig, row);
            // The real-valued forward pass is tanh of the same pre-activations.
            let mut h = [0.0f32; 64];
            model.forward(taps, row, &mut h).unwrap();
            for (bit, p) in pre.iter().enumerate() {
                assert!((f64::from(h[bit]) - p.tanh()).abs() < 1e-4);
                if p.abs() > 1e-4 {
                    assert_eq!(codes[v] >> bit & 1 == 1, *p > 0.0, "vertex {v} bit {bit}");
                    checked += 1;
                } else {
                    skipped += 1;
                }
            }
        }
    }
    assert!(checked > 38_000, "checked {checked}, skipped {skipped}");
}

#[test]
fn geometry_vector_is_unit_length_and_uses_squares() {
    let owned = OwnedModel::random(&[16, 16], 40, 40.0, false, 3);
    let model = owned.model().unwrap();
    let mut rng = Rng(9);
    let eig: Vec<f32> = spectrum(40, &mut rng).iter().map(|v| v * 0.5).collect();
    let mut taps = vec![SplineTap::default(); 40];
    let taps = model.spectrum_basis(&eig, &mut taps).unwrap();
    let row = rows(1, 40, &mut rng);
    let flipped: Vec<f32> = row
        .iter()
        .enumerate()
        .map(|(k, v)| if k % 3 == 0 { -v } else { *v })
        .collect();
    let mut g1 = [0.0f32; 16];
    let mut g2 = [0.0f32; 16];
    model.geometry_vector(taps, &row, &mut g1).unwrap();
    model.geometry_vector(taps, &flipped, &mut g2).unwrap();
    assert_eq!(g1, g2, "eigenvector signs must not matter");
    let norm: f32 = g1.iter().map(|v| v * v).sum::<f32>().sqrt();
    assert!((norm - 1.0).abs() < 1e-6);
    assert!(g1.iter().all(|v| *v >= 0.0));
    // Scaling a row does not change the normalised geometry vector.
    let scaled: Vec<f32> = row.iter().map(|v| v * 3.0).collect();
    let mut g3 = [0.0f32; 16];
    model.geometry_vector(taps, &scaled, &mut g3).unwrap();
    for (a, b) in g1.iter().zip(g3) {
        assert!((a - b).abs() < 1e-6);
    }
}

#[test]
fn encode_is_deterministic_and_batch_equals_single() {
    let owned = OwnedModel::random(&[150, 100, 80, 32], 300, 25.0, true, 5);
    let model = owned.model().unwrap();
    let mut rng = Rng(77);
    let eig = spectrum(300, &mut rng);
    let mut taps = vec![SplineTap::default(); 300];
    let taps = model.spectrum_basis(&eig, &mut taps).unwrap();
    let rows = rows(50, 300, &mut rng);
    let mut batch = vec![0u32; 50];
    model.encode_rows(taps, &rows, &mut batch).unwrap();
    for (v, row) in rows.chunks_exact(300).enumerate() {
        assert_eq!(model.encode::<u32>(taps, row).unwrap(), batch[v]);
        assert_eq!(model.encode::<u32>(taps, row).unwrap(), batch[v]);
    }
    // Codes are not degenerate: a random net gives varied bits.
    let distinct: std::collections::HashSet<u32> = batch.iter().copied().collect();
    assert!(distinct.len() > 40);
}

#[test]
fn wide_codes_encode_the_same_bits() {
    let owned = OwnedModel::random(&[20, 30, 128], 24, 10.0, false, 11);
    let model = owned.model().unwrap();
    let mut rng = Rng(2);
    let eig = spectrum(24, &mut rng);
    let mut taps = vec![SplineTap::default(); 24];
    let taps = model.spectrum_basis(&eig, &mut taps).unwrap();
    let row = rows(1, 24, &mut rng);
    let wide: [u64; 2] = model.encode(taps, &row).unwrap();
    let mut h = [0.0f32; 128];
    model.forward(taps, &row, &mut h).unwrap();
    for (i, v) in h.iter().enumerate() {
        assert_eq!(wide[i / 64] >> (i % 64) & 1 == 1, *v > 0.0);
    }
}

#[test]
fn encoder_errors_are_typed() {
    let owned = OwnedModel::random(&[16, 16], 8, 5.0, false, 1);
    let model = owned.model().unwrap();
    let mut taps = [SplineTap::default(); 8];
    let eig = [0.0f32, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0];
    assert!(matches!(
        model.spectrum_basis(&eig[..7], &mut taps),
        Err(Error::DimensionMismatch {
            expected: 8,
            found: 7
        })
    ));
    assert!(matches!(
        model.spectrum_basis(&eig, &mut taps[..7]),
        Err(Error::CapacityExceeded { .. })
    ));
    let mut nan = eig;
    nan[3] = f32::NAN;
    assert_eq!(
        model.spectrum_basis(&nan, &mut taps).map(|_| ()),
        Err(Error::NonFinite)
    );
    let taps = model.spectrum_basis(&eig, &mut taps).unwrap().to_vec();
    let row = [0.5f32; 8];
    assert!(model.encode::<u16>(&taps, &row).is_ok());
    assert!(matches!(
        model.encode::<u32>(&taps, &row),
        Err(Error::DimensionMismatch {
            expected: 16,
            found: 32
        })
    ));
    assert!(matches!(
        model.encode::<u16>(&taps, &row[..7]),
        Err(Error::DimensionMismatch { .. })
    ));
    let mut bad = row;
    bad[2] = f32::INFINITY;
    assert_eq!(model.encode::<u16>(&taps, &bad), Err(Error::NonFinite));
    bad[2] = 1e30; // square overflows f32
    assert_eq!(model.encode::<u16>(&taps, &bad), Err(Error::NonFinite));
    // A hand-made tap pointing outside the bases.
    let mut wild = taps.clone();
    wild[0].first = 60_000;
    assert!(matches!(
        model.encode::<u16>(&wild, &row),
        Err(Error::DimensionMismatch { .. })
    ));
    let mut out = [0u16; 3];
    assert!(matches!(
        model.encode_rows(&taps, &[0.5; 23], &mut out),
        Err(Error::DimensionMismatch {
            expected: 24,
            found: 23
        })
    ));
    let mut small = [0.0f32; 15];
    assert!(model.forward(&taps, &row, &mut small).is_err());
    assert!(model.geometry_vector(&taps, &row, &mut small).is_err());
    // An all-zero row gives a zero geometry vector, not a NaN.
    let mut g = [1.0f32; 16];
    model.geometry_vector(&taps, &[0.0; 8], &mut g).unwrap();
    assert!(g.iter().all(|v| *v == 0.0));
}
