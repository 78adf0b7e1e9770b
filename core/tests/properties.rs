//! Property tests: Hamming is a metric, matching agrees with brute force, the model format
//! round-trips for arbitrary dimensions, and no input bytes make the decoder panic.

mod common;

use common::OwnedModel;
use lbssd_core::{
    distance_counts, hamming, mutual_pairs, nearest, nearest_all, rank_of, top_k, Activation, Code,
    Match, Model, SplineTable, SplineTap,
};
use proptest::prelude::*;

fn metric_laws<C: Code>(a: C, b: C, c: C) {
    assert_eq!(hamming(&a, &a), 0);
    assert_eq!(hamming(&a, &b), hamming(&b, &a));
    assert!(hamming(&a, &c) <= hamming(&a, &b) + hamming(&b, &c));
    assert_eq!(hamming(&a, &b) == 0, a == b);
    assert!(hamming(&a, &b) as usize <= C::BITS);
}

fn brute_sorted<C: Code>(q: &C, db: &[C]) -> Vec<Match> {
    let mut all: Vec<Match> = db
        .iter()
        .enumerate()
        .map(|(i, c)| Match {
            distance: hamming(q, c),
            index: i as u32,
        })
        .collect();
    all.sort();
    all
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, rng_seed: proptest::test_runner::RngSeed::Fixed(0x1b55d), ..ProptestConfig::default() })]

    #[test]
    fn hamming_is_a_metric(a: u64, b: u64, c: u64, wa: [u64; 4], wb: [u64; 4], wc: [u64; 4]) {
        metric_laws(a as u16, b as u16, c as u16);
        metric_laws(a as u32, b as u32, c as u32);
        metric_laws(a, b, c);
        metric_laws(wa, wb, wc);
        // The wide distance is the sum of the word distances.
        prop_assert_eq!(hamming(&wa, &wb), (0..4).map(|i| hamming(&wa[i], &wb[i])).sum::<u32>());
    }

    #[test]
    fn matching_agrees_with_brute_force(
        db in proptest::collection::vec(any::<u16>(), 1..200),
        queries in proptest::collection::vec(any::<u16>(), 0..20),
    ) {
        // Few distinct distances on 16 bits: ties are common, which is the point.
        let db: Vec<u16> = db.iter().map(|v| v & 0x0f0f).collect();
        let mut out = vec![Match::default(); queries.len()];
        nearest_all(&queries, &db, &mut out).unwrap();
        for (q, got) in queries.iter().zip(&out) {
            let sorted = brute_sorted(q, &db);
            prop_assert_eq!(*got, sorted[0]);
            prop_assert_eq!(nearest(q, &db).unwrap(), sorted[0]);
            let top = top_k::<u16, 5>(q, &db).unwrap();
            prop_assert_eq!(&top[..], &sorted[..sorted.len().min(5)]);
            let mut counts = [0u32; 17];
            let counts = distance_counts(q, &db, &mut counts).unwrap();
            prop_assert_eq!(counts.iter().sum::<u32>() as usize, db.len());
            for t in [0, db.len() / 2, db.len() - 1] {
                let r = rank_of(q, &db, t).unwrap();
                let d = r.distance as usize;
                prop_assert_eq!(r.closer, counts[..d].iter().sum::<u32>());
                prop_assert_eq!(r.tied + 1, counts[d]);
                // The target's position in the (distance, index) order lies within [best, worst].
                let pos = sorted.iter().position(|m| m.index as usize == t).unwrap() as u32 + 1;
                prop_assert!(r.best() <= pos && pos <= r.worst());
            }
        }
    }

    #[test]
    fn mutual_pairs_are_mutual(a in proptest::collection::vec(any::<u32>(), 1..60),
                               b in proptest::collection::vec(any::<u32>(), 1..60)) {
        let a: Vec<u32> = a.iter().map(|v| v & 0xff).collect();
        let b: Vec<u32> = b.iter().map(|v| v & 0xff).collect();
        let mut ab = vec![Match::default(); a.len()];
        let mut ba = vec![Match::default(); b.len()];
        nearest_all(&a, &b, &mut ab).unwrap();
        nearest_all(&b, &a, &mut ba).unwrap();
        let pairs: Vec<(u32, u32)> = mutual_pairs(&ab, &ba).collect();
        for (i, j) in &pairs {
            prop_assert_eq!(ab[*i as usize].index, *j);
            prop_assert_eq!(ba[*j as usize].index, *i);
        }
        let expected = (0..a.len()).filter(|&i| ba[ab[i].index as usize].index as usize == i).count();
        prop_assert_eq!(pairs.len(), expected);
    }

    #[test]
    fn format_round_trips_for_arbitrary_dimensions(
        m in 4u16..40, hidden in 1u16..40, bits_sel in 0usize..4, s in 1u16..50,
        spacing in 0.01f32..100.0, zscore: bool, seed: u64,
    ) {
        let bits = [16u16, 32, 64, 128][bits_sel];
        let owned = OwnedModel::random(&[m, hidden, bits], s, spacing, zscore, seed);
        let file = owned.file();
        let model = Model::from_bytes(&file).unwrap();
        assert_eq!(model, owned.model().unwrap());
        assert_eq!(model.encoded_len(), file.len());
    }

    #[test]
    fn v2_format_round_trips_for_arbitrary_dimensions(
        m in 4u16..40, energies in 1u16..30, hidden in 1u16..40, bits_sel in 0usize..4,
        s in 1u16..50, spacing in 0.01f32..100.0, zscore: bool, int8: bool, seed: u64,
    ) {
        let bits = [16u16, 32, 64, 128][bits_sel];
        let mut owned = OwnedModel::random(&[m + energies, hidden, bits], s, spacing, zscore, seed)
            .split_wks(energies);
        if int8 {
            owned = owned.quantised();
        }
        let file = owned.file();
        prop_assert_eq!(file[8], 2);
        let model = Model::from_bytes(&file).unwrap();
        prop_assert_eq!(&model, &owned.model().unwrap());
        prop_assert_eq!(model.encoded_len(), file.len());
        prop_assert_eq!(model.input_width(), usize::from(m + energies));
        let mut again = vec![0u8; model.encoded_len()];
        model.write(&mut again).unwrap();
        prop_assert_eq!(&again, &file);
    }

    #[test]
    fn decoder_never_panics_on_mutated_v2_models(pos in 20usize..2000, val: u8) {
        let mut rng = common::Rng(9);
        let owned = OwnedModel::random(&[9, 5, 16], 6, 3.0, true, 4).split_wks(3).quantised();
        let mut file = owned.file();
        let pos = pos % file.len();
        file[pos] = val;
        let payload = file[20..].to_vec();
        file[16..20].copy_from_slice(&lbssd_core::crc32(&payload).to_le_bytes());
        if let Ok(model) = Model::from_bytes(&file) {
            let eig = common::spectrum(6, &mut rng);
            let mut taps = [SplineTap::default(); 6];
            let mut wks = vec![0.0f32; model.wks_weights_len()];
            if let Ok(basis) = model.shape_basis(&eig, &mut taps, &mut wks) {
                let _ = model.encode::<u16>(basis, &common::rows(1, 6, &mut rng));
            }
        };
    }

    #[test]
    fn encode_is_deterministic(seed: u64, rowseed: u64) {
        let owned = OwnedModel::random(&[8, 12, 16], 10, 4.0, true, seed);
        let model = owned.model().unwrap();
        let mut rng = common::Rng(rowseed);
        let eig = common::spectrum(10, &mut rng);
        let mut taps = [SplineTap::default(); 10];
        let taps = model.spectrum_basis(&eig, &mut taps).unwrap();
        let row = common::rows(1, 10, &mut rng);
        let a: u16 = model.encode(taps, &row).unwrap();
        let b: u16 = model.encode(taps, &row).unwrap();
        prop_assert_eq!(a, b);
    }

    #[test]
    fn decoder_never_panics_on_arbitrary_bytes(bytes in proptest::collection::vec(any::<u8>(), 0..600)) {
        let _ = Model::from_bytes(&bytes);
        // Same with a valid header in front, so the payload decoder sees the bytes too.
        let mut f = Vec::from(lbssd_core::MAGIC);
        f.extend_from_slice(&[1, 0, 0, 0]);
        f.extend_from_slice(&(bytes.len() as u32).to_le_bytes());
        f.extend_from_slice(&lbssd_core::crc32(&bytes).to_le_bytes());
        f.extend_from_slice(&bytes);
        let _ = Model::from_bytes(&f);
    }

    #[test]
    fn decoder_never_panics_on_mutated_models(pos in 20usize..393, val: u8) {
        let owned = OwnedModel::new(16, 2, SplineTable { bases: 4, origin: -3.0, spacing: 1.0 }, None,
            vec![(4, 16, Activation::Tanh, vec![0.25; 64], vec![0.0; 16])]);
        let mut file = owned.file();
        let pos = pos % file.len();
        file[pos] = val;
        let payload = file[20..].to_vec();
        file[16..20].copy_from_slice(&lbssd_core::crc32(&payload).to_le_bytes());
        if let Ok(model) = Model::from_bytes(&file) {
            // Whatever decodes is a consistent model the encoder can run.
            let mut taps = [SplineTap::default(); 2];
            if let Ok(taps) = model.spectrum_basis(&[0.0, 1.0], &mut taps) {
                let _ = model.encode::<u16>(taps, &[0.1, 0.2]);
            }
        };
    }
}

#[test]
fn empty_database_is_an_error_not_a_panic() {
    let db: [u64; 0] = [];
    assert_eq!(nearest(&0u64, &db), Err(lbssd_core::Error::Empty));
    assert!(top_k::<u64, 3>(&0, &db).is_err());
    assert!(rank_of(&0u64, &db, 0).is_err());
    assert!(nearest_all(&[1u64], &db, &mut [Match::default()]).is_err());
    let mut counts = [0u32; 65];
    assert_eq!(distance_counts(&0u64, &db, &mut counts).unwrap()[0], 0);
    assert!(distance_counts(&0u64, &[1u64], &mut [0u32; 64]).is_err());
    assert!(rank_of(&0u64, &[1u64], 1).is_err());
    assert!(nearest_all(&[1u64, 2], &[1u64], &mut [Match::default()]).is_err());
    assert!(top_k::<u64, 0>(&0, &[1u64]).unwrap().is_empty());
}
