//! Training recipes: which loss, optimiser, pair sampling and schedule train a model
//! ([`TrainConfig`]), with the named recipes [`TrainConfig::default_recipe`] (SCAPE),
//! [`TrainConfig::tosca_recipe`], [`TrainConfig::transfer_recipe`] and
//! [`TrainConfig::paper_recipe`]. How each was chosen, with its validation numbers, is in
//! `docs/training.md` and `docs/results/`.

use super::loss::{LossParams, NegativeLoss};

/// Which loss and optimiser to train with.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Recipe {
    /// What works: hinge on negatives (margin 1.4·√r), z-scored inputs (geometry vector and
    /// WKS), Adam with cosine decay from lr 3e-3 (chosen on a validation split of SCAPE
    /// training poses, `examples/tune`).
    Default,
    /// The paper's Eq. 9 as written (unbounded negative term), raw inputs, plain gradient descent.
    Paper,
}

/// A recipe name that is neither `default` nor `paper`.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{0}: must be default or paper")]
pub struct UnknownRecipe(pub String);

impl std::str::FromStr for Recipe {
    type Err = UnknownRecipe;

    /// `default` or `paper`.
    fn from_str(name: &str) -> Result<Self, UnknownRecipe> {
        match name {
            "default" => Ok(Recipe::Default),
            "paper" => Ok(Recipe::Paper),
            other => Err(UnknownRecipe(other.to_string())),
        }
    }
}

/// Training configuration (defaults: the working recipe of the learning issue).
#[derive(Clone, Debug, PartialEq)]
pub struct TrainConfig {
    /// Descriptor bits `r`.
    pub bits: usize,
    /// The recipe.
    pub recipe: Recipe,
    /// Eigenpairs `s` per shape fed to the model.
    pub eigenpairs: usize,
    /// Spline bases `m`.
    pub bases: u16,
    /// Hidden layer widths (paper: 100, 80).
    pub hidden: Vec<usize>,
    /// Reference points per class (geodesic FPS on the first training shape).
    pub references: usize,
    /// Ball radius as a fraction of the mean geodesic diameter (paper: 0.02).
    pub radius_fraction: f64,
    /// Training pairs to draw.
    pub pairs: usize,
    /// Epochs.
    pub epochs: usize,
    /// Pairs per batch.
    pub batch: usize,
    /// Initial learning rate.
    pub lr: f64,
    /// Output decorrelation weight below 64 bits (0 = off).
    pub decorrelation: f64,
    /// The decorrelation weight used instead of `decorrelation` at 64 bits and more (the default
    /// recipe: 0.05, which helped SCAPE at 64 bits; TOSCA's: 8; the paper's: 0). A separate
    /// field, like [`TrainConfig::wide_margin_scale`], so that one configuration serves every
    /// bit count.
    pub wide_decorrelation: f64,
    /// The hinge margin on negatives is `margin_scale · √r` (default recipe only; 1 gives m² = r,
    /// the prototype; the default is 1.4).
    pub margin_scale: f64,
    /// The margin scale used instead of `margin_scale` at 64 bits and more (the default recipe:
    /// the same value; TOSCA's: 1.2). A separate field so that one configuration serves every
    /// bit count of an evaluation.
    pub wide_margin_scale: f64,
    /// WKS energies `E` appended to the geometry vector as extra inputs (format version 2;
    /// 0 = geometry vector only, as in the paper).
    pub wks_energies: u16,
    /// Of the 25 negatives per side of each draw, how many come from the annulus between the
    /// ball and `near_factor ×` its radius ("near negatives", [`super::pairs::PairMix::near_negatives`]);
    /// 0 = all uniform over the rest of the shape, as in the paper.
    pub near_negatives: usize,
    /// Outer radius of the near-negative annulus, in ball radii (≥ 1).
    pub near_factor: f64,
    /// Of the 25 negatives per side, how many (after the near ones) are "hard negatives":
    /// drawn from the `hard_pool` vertices outside the near annulus whose z-scored inputs are
    /// closest to the reference's own on that shape ([`crate::learning::pairs::hard_pool`]), the places
    /// an input-space nearest neighbour would wrongly match (the mirror side, a twin limb).
    /// 0 = none.
    pub hard_negatives: usize,
    /// Size of each reference's hard-negative pool (per shape).
    pub hard_pool: usize,
    /// Scale the geometry-vector block and the WKS block by one pooled σ each instead of one σ
    /// per dimension ([`crate::learning::train::pool_scales`]; default recipe only).
    pub pooled_zscore: bool,
    /// Seed of initialisation, pair sampling and shuffling.
    pub seed: u64,
}

impl TrainConfig {
    /// The default recipe at `bits` bits.
    pub fn default_recipe(bits: usize) -> Self {
        TrainConfig {
            bits,
            recipe: Recipe::Default,
            eigenpairs: 300,
            bases: 150,
            hidden: vec![100, 80],
            references: 1000,
            radius_fraction: 0.02,
            pairs: 1_000_000,
            epochs: 8,
            batch: 2048,
            lr: 3e-3,
            decorrelation: 0.0,
            wide_decorrelation: 0.05,
            margin_scale: 1.4,
            wide_margin_scale: 1.4,
            wks_energies: crate::encoding::features::DEFAULT_WKS_ENERGIES,
            near_negatives: 0,
            near_factor: 5.0,
            hard_negatives: 0,
            hard_pool: 32,
            pooled_zscore: false,
            seed: 1,
        }
    }

    /// The default recipe adapted to TOSCA at `bits` bits (what `lbssd train|eval --dataset
    /// tosca` use): 4 spline bases instead of 150 (a full Eq. 5 block is class-specific and
    /// TOSCA's test classes are barely in its training set), 10 of each side's 25 negatives from
    /// the annulus out to 5 ball radii, 2 epochs; from 64 bits a hinge margin of `1.2·√r`
    /// ([`TrainConfig::wide_margin_scale`]) and a decorrelation weight of 8
    /// ([`TrainConfig::wide_decorrelation`]). Chosen on a validation split of TOSCA's
    /// *training* shapes (dog and horse7/15 held out, `examples/tune.rs --tosca`); the
    /// validation numbers of every step are in `docs/results/tosca.md`.
    pub fn tosca_recipe(bits: usize) -> Self {
        TrainConfig {
            bases: 4,
            near_negatives: 10,
            near_factor: 5.0,
            epochs: 2,
            wide_margin_scale: 1.2,
            wide_decorrelation: 8.0,
            ..TrainConfig::default_recipe(bits)
        }
    }

    /// The recipe for models meant to transfer to other people and triangulations (what `lbssd
    /// train|eval --dataset scape-humans` use): [`TrainConfig::tosca_recipe`] with the default
    /// recipe's 8 epochs and its decorrelation weight 8 at every width — 4 spline bases, 10 near
    /// negatives per side, at 64 bits the hinge margin `1.2·√r`. Chosen on a validation split of
    /// shapes outside that protocol's test set (`examples/tune.rs --humans`: trained on SCAPE's
    /// 12 training poses, evaluated on gorilla1, 5, 8, 14 and michael7–10); of nine variants
    /// tried, the only one above WKS-LSH on all three metrics in both groups
    /// (`docs/results/scape-humans.md` has the numbers).
    pub fn transfer_recipe(bits: usize) -> Self {
        let tosca = TrainConfig::tosca_recipe(bits);
        TrainConfig {
            epochs: TrainConfig::default_recipe(bits).epochs,
            decorrelation: tosca.wide_decorrelation,
            ..tosca
        }
    }

    /// The paper's setup at `bits` bits: Eq. 9, ~100k pairs, plain gradient descent.
    pub fn paper_recipe(bits: usize) -> Self {
        TrainConfig {
            recipe: Recipe::Paper,
            pairs: 100_000,
            epochs: 80,
            lr: 0.05,
            decorrelation: 0.0,
            wide_decorrelation: 0.0,
            wks_energies: 0,
            ..TrainConfig::default_recipe(bits)
        }
    }

    /// The loss of this configuration at its [`TrainConfig::bits`]: α = 0.25, λ = 0.06,
    /// γ = 0.001 (the paper's), the recipe's negative term, and the decorrelation and margin of
    /// its width (the `wide_*` fields from 64 bits).
    pub fn loss(&self) -> LossParams {
        LossParams {
            alpha: 0.25,
            lambda: 0.06,
            gamma: 0.001,
            negative: match self.recipe {
                Recipe::Default => NegativeLoss::Hinge {
                    margin: if self.bits >= 64 {
                        self.wide_margin_scale
                    } else {
                        self.margin_scale
                    } * (self.bits as f64).sqrt(),
                },
                Recipe::Paper => NegativeLoss::Paper,
            },
            decorrelation: if self.bits >= 64 {
                self.wide_decorrelation
            } else {
                self.decorrelation
            },
        }
    }
}

/// Spline bases of OSSD's geometry vectors under `cfg`: the recipe's `m`, but at least half the
/// eigenpairs (the paper's ratio, `m = 150` for `s = 300`). The TOSCA and transfer recipes give
/// LBSSD only 4 bases next to its WKS block; a 4-dimensional input would cripple OSSD, a linear
/// map that sees nothing else. SCAPE (150 of 300) and the demo (50 of 50) keep the recipe's.
pub fn ossd_bases(cfg: &TrainConfig) -> u16 {
    let half = u16::try_from(cfg.eigenpairs / 2).unwrap_or(u16::MAX);
    cfg.bases.max(half).max(4)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recipe_names_parse() {
        assert_eq!("default".parse::<Recipe>(), Ok(Recipe::Default));
        assert_eq!("paper".parse::<Recipe>(), Ok(Recipe::Paper));
        assert_eq!(
            "fast".parse::<Recipe>().unwrap_err().to_string(),
            "fast: must be default or paper"
        );
    }

    fn margin(p: &LossParams) -> f64 {
        match p.negative {
            NegativeLoss::Hinge { margin } => margin,
            NegativeLoss::Paper => f64::NAN,
        }
    }

    #[test]
    fn wide_fields_apply_from_64_bits_on_one_config() {
        // One configuration serves every width of an evaluation: the width is set per fit.
        let cfg = TrainConfig {
            decorrelation: 0.01,
            wide_decorrelation: 0.3,
            margin_scale: 1.4,
            wide_margin_scale: 1.2,
            ..TrainConfig::default_recipe(16)
        };
        let at = |bits| {
            TrainConfig {
                bits,
                ..cfg.clone()
            }
            .loss()
        };
        for bits in [16, 32] {
            assert_eq!(at(bits).decorrelation, 0.01);
            assert!((margin(&at(bits)) - 1.4 * (bits as f64).sqrt()).abs() < 1e-12);
        }
        for bits in [64, 128] {
            assert_eq!(at(bits).decorrelation, 0.3);
            assert!((margin(&at(bits)) - 1.2 * (bits as f64).sqrt()).abs() < 1e-12);
        }
    }

    #[test]
    fn recipes_keep_their_decorrelation_weights() {
        // Default: off below 64 bits, 0.05 from 64 (what fit_method used to force); paper: off.
        for bits in [16, 32, 64] {
            let d = TrainConfig::default_recipe(32);
            let w = TrainConfig { bits, ..d }.loss().decorrelation;
            assert_eq!(w, if bits >= 64 { 0.05 } else { 0.0 });
            let p = TrainConfig::paper_recipe(32);
            assert_eq!(TrainConfig { bits, ..p }.loss().decorrelation, 0.0);
        }
    }

    #[test]
    fn transfer_recipe_is_the_tosca_recipe_for_eight_epochs_decorrelated_at_every_width() {
        for bits in [16, 32, 64] {
            let t = TrainConfig::transfer_recipe(bits);
            assert_eq!(t.epochs, 8);
            assert_eq!(t.epochs, TrainConfig::default_recipe(bits).epochs);
            assert_eq!((t.bases, t.near_negatives), (4, 10));
            assert_eq!(
                TrainConfig {
                    epochs: 2,
                    decorrelation: 0.0,
                    ..t.clone()
                },
                TrainConfig::tosca_recipe(bits)
            );
            let loss = t.loss();
            let scale = if bits >= 64 { 1.2 } else { 1.4 };
            assert!((margin(&loss) - scale * (bits as f64).sqrt()).abs() < 1e-12);
            assert_eq!(loss.decorrelation, 8.0);
        }
    }

    #[test]
    fn ossd_keeps_the_papers_share_of_spline_bases() {
        let at = |bases, eigenpairs| {
            ossd_bases(&TrainConfig {
                bases,
                eigenpairs,
                ..TrainConfig::default_recipe(32)
            })
        };
        assert_eq!(at(4, 300), 150, "TOSCA recipe: OSSD still gets m = 150");
        assert_eq!(at(150, 300), 150, "SCAPE recipe: unchanged");
        assert_eq!(at(50, 50), 50, "demo: unchanged");
        assert_eq!(at(200, 300), 200);
        assert_eq!(at(4, 6), 4, "a cubic table needs 4 bases");
    }
}
