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
    x.extend(reference_wks(owned.wks, eigenvalues, row));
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

/// The WKS (pyFM conventions) written out directly in f64: `E` values.
fn reference_wks(energies: u16, eigenvalues: &[f32], row: &[f32]) -> Vec<f64> {
    if energies == 0 {
        return Vec::new();
    }
    let logs: Vec<Option<f64>> = eigenvalues
        .iter()
        .map(|&l| (f64::from(l) > 1e-5).then(|| f64::from(l).ln()))
        .collect();
    let valid: Vec<f64> = logs.iter().flatten().copied().collect();
    let e_min = valid.iter().copied().fold(f64::INFINITY, f64::min);
    let e_max = valid.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let n = f64::from(energies);
    let sigma = 7.0 * (e_max - e_min) / n;
    (0..energies)
        .map(|f| {
            let a = if energies > 1 {
                f64::from(f) / (n - 1.0)
            } else {
                0.0
            };
            let e = e_min + 2.0 * sigma + a * (e_max - e_min - 4.0 * sigma);
            let (mut num, mut den) = (0.0, 0.0);
            for (lk, phi) in logs.iter().zip(row) {
                if let Some(lk) = lk {
                    let c = (-(e - lk).powi(2) / (2.0 * sigma * sigma)).exp();
                    num += c * f64::from(*phi).powi(2);
                    den += c;
                }
            }
            num / den
        })
        .collect()
}

#[test]
fn wks_inputs_agree_with_the_f64_reference_and_the_encoder_uses_them() {
    // 150 bases + 100 energies → 250 inputs, as the prototype's recipe.
    let owned =
        OwnedModel::random(&[250, 100, 80, 64], 300, 3650.0 / 147.0, true, 43).split_wks(100);
    let model = owned.model().unwrap();
    assert_eq!((model.input_width(), model.wks_energies()), (250, 100));
    assert_eq!(model.wks_weights_len(), 30_000);
    let mut rng = Rng(2);
    let eig = spectrum(300, &mut rng);
    let mut taps = vec![SplineTap::default(); 300];
    let mut wks = vec![0.0f32; model.wks_weights_len()];
    let basis = model.shape_basis(&eig, &mut taps, &mut wks).unwrap();
    let rows = rows(100, 300, &mut rng);
    let (mut checked, mut worst) = (0usize, 0.0f64);
    let mut codes = vec![0u64; 100];
    model.encode_rows(basis, &rows, &mut codes).unwrap();
    for (v, row) in rows.chunks_exact(300).enumerate() {
        let mut x = [0.0f32; 250];
        model.input_vector(basis, row, &mut x).unwrap();
        let want = reference_wks(100, &eig, row);
        for (got, want) in x[150..].iter().zip(&want) {
            let err = (f64::from(*got) - want).abs() / want.abs().max(1.0);
            worst = worst.max(err);
        }
        let pre = reference(&owned, &eig, row);
        for (bit, p) in pre.iter().enumerate() {
            if p.abs() > 1e-3 {
                assert_eq!(codes[v] >> bit & 1 == 1, *p > 0.0, "vertex {v} bit {bit}");
                checked += 1;
            }
        }
    }
    eprintln!("worst relative WKS error {worst:e}");
    assert!(worst < 1e-5, "worst relative WKS error {worst:e}");
    assert!(checked > 6000, "checked {checked}");
    // Without the WKS weights the encoder refuses rather than guess.
    assert!(matches!(
        model.encode::<u64>(basis.taps, &rows[..300]),
        Err(Error::DimensionMismatch { .. })
    ));
    // A spectrum with a single non-zero eigenvalue cannot define the energies.
    let flat = [0.0f32; 300];
    assert_eq!(
        model.shape_basis(&flat, &mut taps, &mut wks).map(|_| ()),
        Err(Error::DegenerateSpectrum)
    );
    let mut short = vec![0.0f32; 29_999];
    assert!(matches!(
        model.shape_basis(&eig, &mut taps, &mut short),
        Err(Error::CapacityExceeded { .. })
    ));
}

#[test]
fn streamed_wks_gives_the_table_s_bits_in_little_memory() {
    // The default recipe's shape (150 bases + 100 energies, s = 300), f32 and int8 weights.
    let make = || OwnedModel::random(&[250, 100, 80, 64], 300, 3650.0 / 147.0, true, 47);
    let owned = make().split_wks(100);
    let quantised = make().split_wks(100).quantised();
    let mut rng = Rng(5);
    let eig = spectrum(300, &mut rng);
    let rows = rows(40, 300, &mut rng);
    for o in [&owned, &quantised] {
        let model = o.model().unwrap();
        assert_eq!(model.wks_stream_len(), 400);
        let mut taps = vec![SplineTap::default(); 300];
        let mut wks = vec![0.0f32; model.wks_weights_len()];
        let table = model.shape_basis(&eig, &mut taps, &mut wks).unwrap();
        let mut taps2 = vec![SplineTap::default(); 300];
        let mut state = vec![0.0f64; model.wks_stream_len()];
        let streamed = model
            .shape_basis_streamed(&eig, &mut taps2, &mut state)
            .unwrap();
        assert!(streamed.wks.is_empty() && streamed.wks_stream.is_some());
        let (mut a, mut b) = (vec![0u64; 40], vec![0u64; 40]);
        model.encode_rows(table, &rows, &mut a).unwrap();
        model.encode_rows(streamed, &rows, &mut b).unwrap();
        assert_eq!(a, b);
        for row in rows.chunks_exact(300).take(5) {
            let (mut x, mut y) = ([0.0f32; 250], [0.0f32; 250]);
            model.input_vector(table, row, &mut x).unwrap();
            model.input_vector(streamed, row, &mut y).unwrap();
            assert_eq!(x.map(f32::to_bits), y.map(f32::to_bits));
        }
        // A short state, or a stream beside a table, is refused.
        let mut short = vec![0.0f64; 399];
        let mut taps3 = vec![SplineTap::default(); 300];
        assert!(matches!(
            model.shape_basis_streamed(&eig, &mut taps3, &mut short),
            Err(Error::CapacityExceeded { .. })
        ));
        let mixed = lbssd_core::ShapeBasis {
            wks: table.wks,
            ..streamed
        };
        assert!(matches!(
            model.encode::<u64>(mixed, &rows[..300]),
            Err(Error::DimensionMismatch { .. })
        ));
    }
    // A model without a WKS block takes an empty state and gives its taps-only bits.
    let plain = OwnedModel::random(&[150, 64], 300, 3650.0 / 147.0, true, 48);
    let model = plain.model().unwrap();
    assert_eq!(model.wks_stream_len(), 0);
    let mut taps = vec![SplineTap::default(); 300];
    let basis = model
        .shape_basis_streamed(&eig, &mut taps, &mut [])
        .unwrap();
    assert!(basis.wks_stream.is_none());
    let code: u64 = model.encode(basis, &rows[..300]).unwrap();
    let mut taps2 = vec![SplineTap::default(); 300];
    let taps2 = model.spectrum_basis(&eig, &mut taps2).unwrap();
    assert_eq!(code, model.encode::<u64>(taps2, &rows[..300]).unwrap());
}

/// The documented int8 arithmetic written out one row at a time: the encoder must match it
/// to the last bit.
fn int8_reference(owned: &OwnedModel, model: &lbssd_core::Model<'_>, x0: &[f32]) -> Vec<f32> {
    let mut x = x0.to_vec();
    if let Some((mean, inv)) = &owned.zscore {
        for ((v, mu), k) in x.iter_mut().zip(mean).zip(inv) {
            *v = (*v - mu) * k;
        }
    }
    let n = model.layers().len();
    for (li, layer) in model.layers().iter().enumerate() {
        let lbssd_core::Weights::Int8 { scales, values } = layer.weights else {
            panic!("int8 expected")
        };
        let i = usize::from(layer.inputs);
        let amax = x.iter().fold(0.0f32, |m, v| m.max(v.abs()));
        let sx = amax / 32767.0;
        let p: Vec<i32> = x
            .iter()
            .map(|v| (v * (32767.0 / amax)).round() as i32)
            .collect();
        let y: Vec<f32> = (0..usize::from(layer.outputs))
            .map(|o| {
                let acc: i32 = (0..i)
                    .map(|c| i32::from(values.get(o * i + c).unwrap()) * p[c])
                    .sum();
                layer.bias.get(o).unwrap() + (scales.get(o).unwrap() * sx) * acc as f32
            })
            .collect();
        x = if li + 1 < n {
            y.iter().map(|v| libm_tanh(*v)).collect()
        } else {
            y
        };
    }
    x
}

fn libm_tanh(v: f32) -> f32 {
    lbssd_core::Activation::Tanh.apply(v)
}

#[test]
fn int8_encoder_follows_its_definition_and_stays_close_to_f32() {
    let f32_owned = OwnedModel::random(&[150, 100, 80, 64], 300, 3650.0 / 147.0, true, 44);
    let owned = OwnedModel::random(&[150, 100, 80, 64], 300, 3650.0 / 147.0, true, 44).quantised();
    let (fm, qm) = (f32_owned.model().unwrap(), owned.model().unwrap());
    assert_eq!(qm.format_version(), 2);
    let mut rng = Rng(3);
    let eig = spectrum(300, &mut rng);
    let mut taps = vec![SplineTap::default(); 300];
    let taps = qm.spectrum_basis(&eig, &mut taps).unwrap();
    let rows = rows(200, 300, &mut rng);
    let mut differing = 0u32;
    for row in rows.chunks_exact(300) {
        let mut g = [0.0f32; 150];
        qm.geometry_vector(taps, row, &mut g).unwrap();
        let want = int8_reference(&owned, &qm, &g);
        let mut h = [0.0f32; 64];
        qm.forward(taps, row, &mut h).unwrap();
        let want_h: Vec<f32> = want.iter().map(|v| libm_tanh(*v)).collect();
        assert_eq!(h.to_vec(), want_h);
        let (a, b): (u64, u64) = (qm.encode(taps, row).unwrap(), fm.encode(taps, row).unwrap());
        differing += (a ^ b).count_ones();
    }
    // Random (untrained) weights; a trained model's figure is in firmware-sim/README.md.
    let frac = f64::from(differing) / (200.0 * 64.0);
    eprintln!("{:.2}% of bits differ from f32", frac * 100.0);
    assert!(frac < 0.03, "{:.2}% of bits differ from f32", frac * 100.0);
    assert!(frac > 0.0, "quantisation changed nothing: suspicious");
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
    assert!(model.encode::<u16>(taps.as_slice(), &row).is_ok());
    assert!(matches!(
        model.encode::<u32>(taps.as_slice(), &row),
        Err(Error::DimensionMismatch {
            expected: 16,
            found: 32
        })
    ));
    assert!(matches!(
        model.encode::<u16>(taps.as_slice(), &row[..7]),
        Err(Error::DimensionMismatch { .. })
    ));
    let mut bad = row;
    bad[2] = f32::INFINITY;
    assert_eq!(
        model.encode::<u16>(taps.as_slice(), &bad),
        Err(Error::NonFinite)
    );
    bad[2] = 1e30; // square overflows f32
    assert_eq!(
        model.encode::<u16>(taps.as_slice(), &bad),
        Err(Error::NonFinite)
    );
    // A hand-made tap pointing outside the bases.
    let mut wild = taps.clone();
    wild[0].first = 60_000;
    assert!(matches!(
        model.encode::<u16>(wild.as_slice(), &row),
        Err(Error::DimensionMismatch { .. })
    ));
    let mut out = [0u16; 3];
    assert!(matches!(
        model.encode_rows(taps.as_slice(), &[0.5; 23], &mut out),
        Err(Error::DimensionMismatch {
            expected: 24,
            found: 23
        })
    ));
    let mut small = [0.0f32; 15];
    assert!(model.forward(taps.as_slice(), &row, &mut small).is_err());
    assert!(model
        .geometry_vector(taps.as_slice(), &row, &mut small)
        .is_err());
    // An all-zero row gives a zero geometry vector, not a NaN.
    let mut g = [1.0f32; 16];
    model
        .geometry_vector(taps.as_slice(), &[0.0; 8], &mut g)
        .unwrap();
    assert!(g.iter().all(|v| *v == 0.0));
}
