//! Fitting the learned models on [`super::data::TrainingData`]: LBSSD ([`train_lbssd`]: the
//! recipe's network, z-scored inputs, Adam or gradient descent) and OSSD's linear map
//! ([`train_ossd`]: the geometry vectors only, metric loss only).

use super::data::TrainingData;
use super::loss::{LossParams, NegativeLoss};
use super::model::TrainedModel;
use super::nn::{Act, Mlp};
use super::pairs::{sample_pairs, PairMix};
use super::recipe::{Recipe, TrainConfig};
use super::train::{fit, zscore_stats, Optimizer, Pair, Progress, TrainParams};
use crate::encoding::features::InputSpec;
use nalgebra::DMatrix;
use std::time::Instant;

/// Summary of one training run.
#[derive(Clone, Debug)]
pub struct TrainSummary {
    /// Pairs trained on.
    pub pairs: usize,
    /// Mean loss terms of the last epoch.
    pub final_loss: super::loss::LossTerms,
    /// Wall time of the optimisation, seconds.
    pub seconds: f64,
}

/// Trains an LBSSD model (`m + E → hidden… → bits`, tanh) on the training data.
pub fn train_lbssd(
    data: &TrainingData,
    cfg: &TrainConfig,
    report: &mut dyn FnMut(&Progress),
) -> (TrainedModel, TrainSummary) {
    let x = data.features.clone();
    let zscore = (cfg.recipe == Recipe::Default).then(|| {
        let (mean, mut inv) = zscore_stats(&x);
        if cfg.pooled_zscore {
            let m = data.spec.bases();
            super::train::pool_scales(&mut inv, &[0..m, m..x.nrows()]);
        }
        (mean, inv)
    });
    let mut sizes = vec![data.spec.width()];
    sizes.extend(&cfg.hidden);
    sizes.push(cfg.bits);
    let mlp = Mlp::<f32>::new(&sizes, Act::Tanh, cfg.seed);
    let optimizer = match cfg.recipe {
        Recipe::Default => Optimizer::Adam,
        Recipe::Paper => Optimizer::Sgd,
    };
    let model = TrainedModel::new(data.spec, zscore, mlp);
    let (model, summary, _) = fit_model(data, x, cfg, model, cfg.loss(), optimizer, report);
    (model, summary)
}

/// OSSD's raw input, the `ossd_bases × Σ#V` geometry vectors of the training shapes.
fn geometry_rows(data: &TrainingData) -> DMatrix<f32> {
    match &data.ossd_geometry {
        Some(g) => g.clone(),
        None => data.features.rows(0, data.spec.bases()).into_owned(),
    }
}

/// Trains the OSSD map: geometry vectors (z-scored) through one linear layer to `dims`
/// outputs, with the metric part of the loss only (positives pulled, negatives hinged, no
/// quantisation), as Litman & Bronstein's optimal spectral descriptor. It never sees the WKS
/// block.
pub fn train_ossd(
    data: &TrainingData,
    cfg: &TrainConfig,
    dims: usize,
    report: &mut dyn FnMut(&Progress),
) -> (TrainedModel, TrainSummary) {
    let (model, summary, _) = fit_ossd(data, cfg, dims, report);
    (model, summary)
}

/// [`train_ossd`], also returning its z-scored training inputs (`ossd_bases × Σ#V`), so that
/// fitting the LSH on the map's outputs does not copy the geometry vectors a second time
/// (about 330 MB each on TOSCA).
pub fn fit_ossd(
    data: &TrainingData,
    cfg: &TrainConfig,
    dims: usize,
    report: &mut dyn FnMut(&Progress),
) -> (TrainedModel, TrainSummary, DMatrix<f32>) {
    let x = geometry_rows(data);
    let zscore = Some(zscore_stats(&x));
    let mlp = Mlp::<f32>::new(&[x.nrows(), dims], Act::Identity, cfg.seed ^ 0x055d);
    let loss = LossParams {
        alpha: 0.25,
        lambda: 0.0,
        gamma: 0.001,
        negative: NegativeLoss::Hinge {
            margin: (dims as f64).sqrt(),
        },
        decorrelation: 0.0,
    };
    let model = TrainedModel::new(
        InputSpec::new(data.ossd_spline, data.eigenpairs),
        zscore,
        mlp,
    );
    fit_model(data, x, cfg, model, loss, Optimizer::Adam, report)
}

/// Trains `model`'s network on the columns of `x` (raw inputs; normalised here with the
/// model's z-score). Returns the trained model, its summary and `x` normalised.
fn fit_model(
    data: &TrainingData,
    mut x: DMatrix<f32>,
    cfg: &TrainConfig,
    mut model: TrainedModel,
    loss: LossParams,
    optimizer: Optimizer,
    report: &mut dyn FnMut(&Progress),
) -> (TrainedModel, TrainSummary, DMatrix<f32>) {
    model.normalise(&mut x);
    let mut mlp = model.mlp.clone();
    let mix = PairMix {
        near_negatives: cfg.near_negatives,
        hard_negatives: cfg.hard_negatives,
        ..PairMix::PAPER
    };
    let pairs: Vec<Pair> = sample_pairs(&data.balls, cfg.pairs, mix, cfg.seed);
    let params = TrainParams {
        epochs: cfg.epochs,
        batch: cfg.batch,
        lr: cfg.lr,
        cosine: optimizer == Optimizer::Adam,
        loss,
        optimizer,
        seed: cfg.seed,
        // Fixed, not the thread count: results must not depend on the machine.
        chunks: 4,
    };
    let t = Instant::now();
    let final_loss = fit(&mut mlp, &x, &pairs, &params, report);
    model.mlp = mlp;
    (
        model,
        TrainSummary {
            pairs: pairs.len(),
            final_loss,
            seconds: t.elapsed().as_secs_f64(),
        },
        x,
    )
}
