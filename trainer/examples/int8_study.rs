//! What int8 weights cost and save on a **trained** model (issue: firmware-sim item 6):
//!
//! ```text
//! cargo run --release -p lbssd-trainer --example int8_study -- DATA CACHE OUT [PAIRS EPOCHS]
//! cargo run --release -p lbssd-trainer --example int8_study -- DATA CACHE OUT MODEL.lbssd
//! ```
//!
//! Trains a 64-bit default-recipe model on the SCAPE training poses (`PAIRS` pairs, `EPOCHS`
//! epochs; default 1,000,000 and 8, the recipe's; about 8 minutes on 2 loaded cores), or takes
//! the `f32` model `MODEL.lbssd` (for example `OUT/scape64.lbssd` of an earlier run), quantises it with `lbssd quantize`'s quantiser
//! (`export::quantize_bytes`), encodes the five SCAPE test poses with **both** model files through
//! `lbssd-core`'s per-vertex encoder (`Codes::encode`, the code the firmware runs, so these are the
//! bits a microcontroller would compute), and prints: the fraction of bits that differ from the
//! `f32` model, top-1 and hit@1% (every vertex of A against all of B, ties at their expected rank)
//! on the first test pair (mesh018 → mesh021) and as the mean over the 10 test pairs, and
//! both model files' sizes. Writes the models to `OUT/scape64.lbssd` and
//! `OUT/scape64-int8.lbssd`; `firmware-sim/int8-study.sh` then runs the f32 model and its int8
//! twin under QEMU for the instruction counts.

use lbssd_trainer::encoding::codes::Codes;
use lbssd_trainer::evaluation::dataset::Dataset;
use lbssd_trainer::learning::data::training_data;
use lbssd_trainer::learning::fit::train_lbssd;
use lbssd_trainer::learning::recipe::TrainConfig;
use std::path::Path;
use std::time::Instant;

type Error = Box<dyn std::error::Error>;

/// `(top-1 %, hit@1 %)` of every vertex of `a` against `b` (identity ground truth).
fn scores(a: &Codes, b: &Codes) -> Result<(f64, f64), Error> {
    let truth: Vec<u32> = (0..a.len() as u32).collect();
    let c = a.ranks_in(b, &truth)?.cmc(&[0.0, 1.0]);
    Ok((100.0 * c[0], 100.0 * c[1]))
}

/// Bits in which two shapes' codes differ, and the bits compared (the `.codes` payloads, past
/// their 20-byte headers).
fn differing_bits(a: &Codes, b: &Codes) -> (u64, u64) {
    let (x, y) = (a.to_bytes(), b.to_bytes());
    let payload = a.len() * a.bits() / 8;
    let (x, y) = (&x[x.len() - payload..], &y[y.len() - payload..]);
    let diff = x
        .iter()
        .zip(y)
        .map(|(p, q)| u64::from((p ^ q).count_ones()))
        .sum();
    (diff, 8 * payload as u64)
}

fn main() -> Result<(), Error> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.len() < 3 {
        return Err("usage: int8_study DATA CACHE OUT [PAIRS EPOCHS]".into());
    }
    let ds = Dataset::open(&args[0])?;
    let cache = Path::new(&args[1]);
    let out = Path::new(&args[2]);
    let mut cfg = TrainConfig::default_recipe(64);
    let given = args.get(3).filter(|a| a.ends_with(".lbssd"));
    if given.is_none() {
        if let Some(p) = args.get(3) {
            cfg.pairs = p.parse()?;
        }
        if let Some(e) = args.get(4) {
            cfg.epochs = e.parse()?;
        }
    }
    let split = lbssd_trainer::evaluation::protocol::scape(&ds, 300, Some(cache))?;
    let f32_bytes = match given {
        Some(path) => {
            println!("model: {path}");
            std::fs::read(path)?
        }
        None => {
            let t = Instant::now();
            let data = training_data(&split.train, &cfg)?;
            let (model, summary) = train_lbssd(&data, &cfg, &mut |_| {});
            println!(
                "trained: {} pairs, {} epochs, {:.0} s (with training data {:.0} s)",
                summary.pairs,
                cfg.epochs,
                summary.seconds,
                t.elapsed().as_secs_f64()
            );
            model.to_bytes()?
        }
    };
    let int8_bytes = lbssd_trainer::formats::model::quantize_bytes(&f32_bytes)?;
    std::fs::create_dir_all(out)?;
    for (name, bytes) in [
        ("scape64.lbssd", &f32_bytes),
        ("scape64-int8.lbssd", &int8_bytes),
    ] {
        lbssd_trainer::formats::atomic::write_bytes_atomic(&out.join(name), bytes)?;
    }
    let summary_line = lbssd_core::Model::from_bytes(&f32_bytes)?
        .summary()
        .to_string();
    println!("model: {summary_line}");

    let encode = |bytes: &[u8]| -> Result<Vec<Codes>, Error> {
        split
            .test
            .iter()
            .map(|s| Ok(Codes::encode_exact(bytes, &s.values, s.vectors.as_ref())?))
            .collect()
    };
    let (cf, ci) = (encode(&f32_bytes)?, encode(&int8_bytes)?);
    let (mut diff, mut total) = (0, 0);
    for (a, b) in cf.iter().zip(&ci) {
        let (d, t) = differing_bits(a, b);
        diff += d;
        total += t;
    }
    let (a, b) = split.pairs[0];
    let names = (&split.test[a].name, &split.test[b].name);
    let first = (scores(&cf[a], &cf[b])?, scores(&ci[a], &ci[b])?);
    let (mut mf, mut mi) = ((0.0, 0.0), (0.0, 0.0));
    for &(a, b) in &split.pairs {
        let (f, i) = (scores(&cf[a], &cf[b])?, scores(&ci[a], &ci[b])?);
        mf = (mf.0 + f.0, mf.1 + f.1);
        mi = (mi.0 + i.0, mi.1 + i.1);
    }
    let n = split.pairs.len() as f64;
    println!();
    println!("| | f32 | int8 |");
    println!("|---|---|---|");
    println!(
        "| bits that differ from f32 (all vertices of the {} test poses) | — | {diff} of {total} ({:.3} %) |",
        split.test.len(),
        100.0 * diff as f64 / total as f64
    );
    println!(
        "| top-1 / hit@1%, {} → {} | {:.2} / {:.1} | {:.2} / {:.1} |",
        names.0, names.1, first.0 .0, first.0 .1, first.1 .0, first.1 .1
    );
    println!(
        "| top-1 / hit@1%, mean of the {} test pairs | {:.2} / {:.1} | {:.2} / {:.1} |",
        split.pairs.len(),
        mf.0 / n,
        mf.1 / n,
        mi.0 / n,
        mi.1 / n
    );
    println!(
        "| model file (flash) | {} B | {} B ({:+.1} %) |",
        f32_bytes.len(),
        int8_bytes.len(),
        100.0 * (int8_bytes.len() as f64 / f32_bytes.len() as f64 - 1.0)
    );
    Ok(())
}
