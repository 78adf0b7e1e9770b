//! Training throughput of the default recipe's network shape on synthetic inputs:
//!
//! ```text
//! cargo run --release -p lbssd-trainer --example train_speed -- [PAIRS] [BITS] [INPUTS] [HIDDEN]
//! ```
//!
//! Trains `INPUTS`-`HIDDEN`-`BITS` (defaults: 150 inputs, hidden `100,80`, 32 bits) with the default recipe's loss,
//! batch 2048, Adam, for one epoch over `PAIRS` random pairs (default 262144) of 60,000 random
//! unit-variance feature columns, once on one thread and once on all of rayon's threads, and
//! prints pairs per second for both, the load average beside them, and whether the two runs
//! produced bit-identical weights. The default recipe trains 8 epochs over 1M pairs, so its time
//! is about `8 · 2^20 / (pairs per second)`.

use lbssd_core::SplitMix64 as SplitMix;
use lbssd_trainer::learning::loss::{LossParams, NegativeLoss};
use lbssd_trainer::learning::nn::{Act, Mlp};
use lbssd_trainer::learning::train::{fit, Optimizer, Pair, TrainParams};
use nalgebra::DMatrix;
use std::time::Instant;

fn run(
    threads: usize,
    features: &DMatrix<f32>,
    pairs: &[Pair],
    bits: usize,
    hidden: &[usize],
) -> Result<(f64, Mlp<f32>), Box<dyn std::error::Error>> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()?;
    let params = TrainParams {
        epochs: 1,
        batch: 2048,
        lr: 1e-3,
        cosine: true,
        loss: LossParams {
            alpha: 0.25,
            lambda: 0.06,
            gamma: 0.001,
            negative: NegativeLoss::Hinge {
                margin: (bits as f64).sqrt(),
            },
            decorrelation: if bits >= 64 { 0.05 } else { 0.0 },
        },
        optimizer: Optimizer::Adam,
        seed: 1,
        chunks: 4,
    };
    let mut sizes = vec![features.nrows()];
    sizes.extend(hidden);
    sizes.push(bits);
    let mut mlp = Mlp::<f32>::new(&sizes, Act::Tanh, 7);
    let t = Instant::now();
    pool.install(|| fit(&mut mlp, features, pairs, &params, &mut |_| {}));
    Ok((pairs.len() as f64 / t.elapsed().as_secs_f64(), mlp))
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let arg = |i: usize, default: usize| -> Result<usize, Box<dyn std::error::Error>> {
        Ok(match std::env::args().nth(i) {
            Some(s) => s.parse()?,
            None => default,
        })
    };
    let n_pairs = arg(1, 262_144)?;
    let bits = arg(2, 32)?;
    let inputs = arg(3, 150)?;
    let hidden: Vec<usize> = match std::env::args().nth(4) {
        Some(h) => h.split(',').map(str::parse).collect::<Result<_, _>>()?,
        None => vec![100, 80],
    };
    let columns = 60_000;
    let mut rng = SplitMix(5);
    let features = DMatrix::from_fn(inputs, columns, |_, _| rng.normal() as f32);
    let pairs: Vec<Pair> = (0..n_pairs)
        .map(|i| Pair {
            a: rng.below(columns) as u32,
            b: rng.below(columns) as u32,
            positive: i % 2 == 0,
        })
        .collect();
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    let (one, m1) = run(1, &features, &pairs, bits, &hidden)?;
    let all = rayon::current_num_threads();
    let (many, m2) = run(all, &features, &pairs, bits, &hidden)?;
    println!(
        "{inputs}-{}-{bits}, batch 2048, {n_pairs} pairs: 1 thread {one:.0} pairs/s, \
         {all} threads {many:.0} pairs/s; default recipe (8 x 1M pairs) ~ {:.0} s; \
         weights identical across thread counts: {}; load {}",
        hidden
            .iter()
            .map(usize::to_string)
            .collect::<Vec<_>>()
            .join("-"),
        8.0 * 1_048_576.0 / many,
        m1 == m2,
        load.split_whitespace()
            .take(3)
            .collect::<Vec<_>>()
            .join(" ")
    );
    Ok(())
}
