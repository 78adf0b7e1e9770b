//! Measures what quantising the test model's weights to int8 (per-row scales, `i16` layer
//! inputs; see `lbssd_firmware_sim::int8`) costs in descriptor bits and matching quality, and
//! what it saves in weight storage, on the firmware's deterministic test data.
#![deny(missing_docs)]

use lbssd_core::{nearest, rank_of};
use lbssd_firmware_sim::testdata::generate;

fn main() {
    let d = generate();
    let changed =
        |a: &[u64], b: &[u64]| -> u32 { a.iter().zip(b).map(|(x, y)| (x ^ y).count_ones()).sum() };
    let db_bits = changed(&d.db, &d.int8_db);
    let q_bits = changed(&d.codes, &d.int8_codes);
    let hits = |queries: &[u64], db: &[u64]| {
        queries
            .iter()
            .zip(&d.targets)
            .filter(|(q, &t)| nearest(*q, db).expect("non-empty").index == t)
            .count()
    };
    // hit@1 %: the true vertex ranks within the best 1 % of the database (expected rank with
    // ties broken at random).
    let hit1pc = |queries: &[u64], db: &[u64]| {
        queries
            .iter()
            .zip(&d.targets)
            .filter(|(q, &t)| {
                let r = rank_of(*q, db, t as usize).expect("target in range");
                r.expected() <= db.len() as f64 / 100.0
            })
            .count()
    };
    println!(
        "hit@1 % of {} queries: f32 vs f32 {}, int8 vs int8 {}, int8 vs f32 {}",
        d.codes.len(),
        hit1pc(&d.codes, &d.db),
        hit1pc(&d.int8_codes, &d.int8_db),
        hit1pc(&d.int8_codes, &d.db)
    );
    let weights: usize = d.int8.iter().map(|l| l.weights.len()).sum();
    let scales: usize = d.int8.iter().map(|l| l.scales.len()).sum();
    println!(
        "bits that differ from f32: database {db_bits} of {} ({:.3} %), queries {q_bits} of {} ({:.3} %)",
        d.db.len() * 64,
        100.0 * f64::from(db_bits) / (d.db.len() * 64) as f64,
        d.codes.len() * 64,
        100.0 * f64::from(q_bits) / (d.codes.len() * 64) as f64
    );
    println!(
        "true top-1 of {} queries: f32 queries vs f32 database {}, int8 vs int8 {}, int8 vs f32 {}",
        d.codes.len(),
        hits(&d.codes, &d.db),
        hits(&d.int8_codes, &d.int8_db),
        hits(&d.int8_codes, &d.db)
    );
    println!(
        "weights: {weights} values = {} B as f32, {} B as int8 + {} B of row scales; model file {} B -> {} B",
        4 * weights,
        weights,
        4 * scales,
        d.model.len(),
        d.model.len() - 4 * weights + weights + 4 * scales
    );
}
