//! The training loop: minibatches of labelled vertex pairs through [`super::loss::Workspace`],
//! with Adam (the default recipe) or plain gradient descent (the paper's Algorithm 1).
//!
//! Inputs are one feature matrix holding every training vertex of every training shape as a
//! column (`dim × N`), and pairs of column indices with a positive/negative label (Section 3.2).

use super::loss::{LossParams, LossTerms, Workspace};
use super::nn::Mlp;
use super::optim::{cosine_lr, sgd_step, Adam};
use lbssd_core::SplitMix64 as SplitMix;
use nalgebra::DMatrix;
use std::time::Instant;

/// A labelled training pair: two columns of the feature matrix.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Pair {
    /// Column of the first vertex.
    pub a: u32,
    /// Column of the second vertex.
    pub b: u32,
    /// `true` for a positive (the same or a nearby point), `false` for a negative.
    pub positive: bool,
}

/// The optimiser.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Optimizer {
    /// Adam with bias correction (β₁ = 0.9, β₂ = 0.999).
    Adam,
    /// Plain gradient descent, as in the paper's Algorithm 1.
    Sgd,
}

/// Training hyper-parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrainParams {
    /// Passes over the pairs.
    pub epochs: usize,
    /// Pairs per minibatch.
    pub batch: usize,
    /// Initial learning rate; decays to 0 along a cosine over all steps when `cosine` is set.
    pub lr: f64,
    /// Cosine learning-rate decay.
    pub cosine: bool,
    /// The loss.
    pub loss: LossParams,
    /// The optimiser.
    pub optimizer: Optimizer,
    /// Seed of the per-epoch shuffles.
    pub seed: u64,
    /// Parallel chunks per batch (about the number of cores).
    pub chunks: usize,
}

/// What the loop reports after every step.
#[derive(Clone, Copy, Debug)]
pub struct Progress {
    /// 0-based epoch.
    pub epoch: usize,
    /// Steps done so far (over all epochs).
    pub step: usize,
    /// Total steps.
    pub total_steps: usize,
    /// The loss terms of this step's batch.
    pub loss: LossTerms,
    /// Learning rate used in this step.
    pub lr: f64,
    /// Pairs processed per second since the start.
    pub pairs_per_second: f64,
}

/// Trains `mlp` in place on `pairs` over the columns of `features` (already normalised), calling
/// `report` after every step. Returns the mean loss terms of the last epoch.
///
/// # Panics
/// When a pair refers to a column outside `features` or the feature dimension differs from the
/// network's inputs (programming errors of the caller).
pub fn fit(
    mlp: &mut Mlp<f32>,
    features: &DMatrix<f32>,
    pairs: &[Pair],
    params: &TrainParams,
    report: &mut dyn FnMut(&Progress),
) -> LossTerms {
    assert_eq!(features.nrows(), mlp.inputs(), "feature dimension");
    let batch = params.batch.max(1);
    let steps_per_epoch = pairs.len().div_ceil(batch);
    let total_steps = steps_per_epoch * params.epochs;
    let mut order: Vec<u32> = (0..pairs.len() as u32).collect();
    let mut rng = SplitMix(params.seed);
    let mut adam = Adam::new(mlp);
    let start = Instant::now();
    let mut step = 0;
    let mut done = 0usize;
    let mut last_epoch = LossTerms::default();
    let d = features.nrows();
    let mut ws = Workspace::new(mlp, params.chunks);
    let mut x = DMatrix::<f32>::zeros(d, 0);
    let mut positive = Vec::with_capacity(batch);
    for epoch in 0..params.epochs {
        // Interrupted (SIGINT): stop early; the caller checks `crate::geometry::interrupt` and discards it.
        if crate::geometry::interrupt::requested() {
            break;
        }
        rng.shuffle(&mut order);
        let mut sum = LossTerms::default();
        for chunk in order.chunks(batch) {
            if crate::geometry::interrupt::requested() {
                break;
            }
            let b = chunk.len();
            if x.ncols() != 2 * b {
                x = DMatrix::<f32>::zeros(d, 2 * b);
            }
            positive.clear();
            {
                let xs = x.as_mut_slice();
                let fs = features.as_slice();
                for (c, &p) in chunk.iter().enumerate() {
                    let pair = pairs[p as usize];
                    let (a, bb) = (pair.a as usize, pair.b as usize);
                    xs[c * d..(c + 1) * d].copy_from_slice(&fs[a * d..(a + 1) * d]);
                    xs[(b + c) * d..(b + c + 1) * d].copy_from_slice(&fs[bb * d..(bb + 1) * d]);
                    positive.push(pair.positive);
                }
            }
            let terms = ws.loss_and_grad(mlp, &x, &positive, &params.loss);
            let grads = &ws.grads;
            let lr = if params.cosine {
                cosine_lr(params.lr, step, total_steps)
            } else {
                params.lr
            };
            match params.optimizer {
                Optimizer::Adam => adam.step(mlp, grads, lr),
                Optimizer::Sgd => sgd_step(mlp, grads, lr),
            }
            step += 1;
            done += b;
            let w = b as f64;
            sum.positive += terms.positive * w;
            sum.negative += terms.negative * w;
            sum.quantization += terms.quantization * w;
            sum.decay += terms.decay * w;
            sum.decorrelation += terms.decorrelation * w;
            report(&Progress {
                epoch,
                step,
                total_steps,
                loss: terms,
                lr,
                pairs_per_second: done as f64 / start.elapsed().as_secs_f64().max(1e-9),
            });
        }
        let n = pairs.len().max(1) as f64;
        last_epoch = LossTerms {
            positive: sum.positive / n,
            negative: sum.negative / n,
            quantization: sum.quantization / n,
            decay: sum.decay / n,
            decorrelation: sum.decorrelation / n,
        };
    }
    last_epoch
}

/// Per-dimension z-score statistics `(mean, 1 / std)` of the columns of `x` (`dim × n`). A
/// dimension with zero spread gets `1 / std = 1` (it is constant, so only the mean matters).
pub fn zscore_stats(x: &DMatrix<f32>) -> (Vec<f32>, Vec<f32>) {
    let n = x.ncols().max(1) as f64;
    let mut mean = Vec::with_capacity(x.nrows());
    let mut inv = Vec::with_capacity(x.nrows());
    for row in x.row_iter() {
        let mu = row.iter().map(|v| f64::from(*v)).sum::<f64>() / n;
        let var = row
            .iter()
            .map(|v| (f64::from(*v) - mu).powi(2))
            .sum::<f64>()
            / n;
        mean.push(mu as f32);
        inv.push(if var > 0.0 {
            (1.0 / var.sqrt()) as f32
        } else {
            1.0
        });
    }
    (mean, inv)
}

/// Replaces the per-dimension scales `inv` (1/σ, from [`zscore_stats`]) inside each of
/// `blocks` by one pooled scale, 1/√(mean σ²) over the block: the inputs are still centred per
/// dimension, but a block keeps its dimensions' relative magnitudes (so the WKS block's weak,
/// noisy high-energy dimensions are not blown up to unit variance).
pub fn pool_scales(inv: &mut [f32], blocks: &[std::ops::Range<usize>]) {
    for b in blocks {
        let vars: Vec<f64> = inv[b.clone()]
            .iter()
            .map(|&i| 1.0 / (f64::from(i) * f64::from(i)))
            .collect();
        if vars.is_empty() {
            continue;
        }
        let pooled = (vars.iter().sum::<f64>() / vars.len() as f64).sqrt();
        for v in &mut inv[b.clone()] {
            *v = (1.0 / pooled) as f32;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::learning::loss::NegativeLoss;
    use crate::learning::nn::Act;

    /// Pooling keeps a block's relative scales: σ = 1 and σ = 3 pool to √5 for both; an empty
    /// block and dimensions outside every block are left alone.
    #[test]
    fn pooled_scales_are_the_root_mean_variance() {
        let mut inv = vec![1.0, 1.0 / 3.0, 0.5];
        pool_scales(&mut inv, &[0..2, 2..2]);
        let want = 1.0 / 5f32.sqrt();
        assert!(
            (inv[0] - want).abs() < 1e-6 && (inv[1] - want).abs() < 1e-6,
            "{inv:?}"
        );
        assert_eq!(inv[2], 0.5);
    }

    /// Points on two noisy rings: positives are neighbours along a ring, negatives are far away.
    /// The learned 8-bit codes must put neighbours closer than strangers.
    #[test]
    fn fit_learns_a_neighbourhood_preserving_code() {
        let n = 400;
        let mut rng = SplitMix(3);
        let angle = |i: usize| i as f64 / n as f64 * std::f64::consts::TAU;
        let features = DMatrix::from_fn(6, n, |k, i| {
            let a = angle(i);
            let v = match k {
                0 => a.cos(),
                1 => a.sin(),
                2 => (2.0 * a).cos(),
                3 => (2.0 * a).sin(),
                _ => 0.0,
            };
            (v + 0.02 * rng.normal()) as f32
        });
        let mut pairs = Vec::new();
        for _ in 0..20_000 {
            let i = rng.below(n);
            let near = (i + 1 + rng.below(4)) % n;
            let far = (i + n / 4 + rng.below(n / 2)) % n;
            pairs.push(Pair {
                a: i as u32,
                b: near as u32,
                positive: true,
            });
            pairs.push(Pair {
                a: i as u32,
                b: far as u32,
                positive: false,
            });
        }
        let params = TrainParams {
            epochs: 4,
            batch: 512,
            lr: 1e-2,
            cosine: true,
            loss: LossParams {
                alpha: 0.25,
                lambda: 0.06,
                gamma: 0.001,
                negative: NegativeLoss::Hinge {
                    margin: 8f64.sqrt(),
                },
                decorrelation: 0.0,
            },
            optimizer: Optimizer::Adam,
            seed: 1,
            chunks: 2,
        };
        let mut mlp = Mlp::<f32>::new(&[6, 16, 8], Act::Tanh, 2);
        let mut steps = 0;
        let last = fit(&mut mlp, &features, &pairs, &params, &mut |p| {
            steps = p.step
        });
        assert_eq!(steps, 4 * 40_000usize.div_ceil(512));
        assert!(last.total().is_finite());
        let codes = crate::encoding::descriptors::pack_u64(&mlp.pre_activation(features.clone()));
        let (mut near, mut far) = (0u32, 0u32);
        for i in 0..n {
            near += (codes[i] ^ codes[(i + 1) % n]).count_ones();
            far += (codes[i] ^ codes[(i + n / 2) % n]).count_ones();
        }
        let (near, far) = (f64::from(near) / n as f64, f64::from(far) / n as f64);
        assert!(
            near < 1.0 && far > 3.0,
            "mean Hamming: neighbours {near}, opposite {far}"
        );
    }

    /// Same seed, one thread or two: bit-identical weights (the chunking is fixed, not the pool).
    #[test]
    fn training_does_not_depend_on_the_thread_count() {
        let mut rng = SplitMix(4);
        let features = DMatrix::from_fn(10, 300, |_, _| rng.normal() as f32);
        let pairs: Vec<Pair> = (0..3000)
            .map(|i| Pair {
                a: rng.below(300) as u32,
                b: rng.below(300) as u32,
                positive: i % 3 == 0,
            })
            .collect();
        let params = TrainParams {
            epochs: 2,
            batch: 256,
            lr: 1e-3,
            cosine: true,
            loss: LossParams {
                alpha: 0.25,
                lambda: 0.06,
                gamma: 0.001,
                negative: NegativeLoss::Hinge { margin: 4.0 },
                decorrelation: 0.05,
            },
            optimizer: Optimizer::Adam,
            seed: 9,
            chunks: 4,
        };
        let train = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .expect("thread pool");
            let mut mlp = Mlp::<f32>::new(&[10, 12, 16], Act::Tanh, 3);
            pool.install(|| fit(&mut mlp, &features, &pairs, &params, &mut |_| {}));
            mlp
        };
        assert_eq!(train(1), train(2));
    }

    #[test]
    fn zscore_statistics() {
        let x = DMatrix::from_row_slice(2, 4, &[1.0, 2.0, 3.0, 4.0, 5.0, 5.0, 5.0, 5.0]);
        let (m, s) = zscore_stats(&x);
        assert_eq!(m, vec![2.5, 5.0]);
        assert!((s[0] - 1.0 / 1.25f32.sqrt()).abs() < 1e-6);
        assert_eq!(s[1], 1.0);
    }
}
