//! The evaluation protocols on the real data ([`Protocol`]): their fixed train/test splits,
//! output names and training recipes.
//!
//! **SCAPE** (one class, 12,500 vertices, used at full resolution): test shapes mesh018, mesh021,
//! mesh035, mesh043 and mesh057 — their 10 unordered pairs are the test pairs (the first of each
//! pair is the query shape); training shapes are the 12 poses mesh000, 006, 012, 024, 030, 036,
//! 042, 048, 054, 060, 066 and 070, none of which is a test shape.
//!
//! **TOSCA** (eight classes; every class compatibly decimated to about [`TOSCA_VERTICES`]
//! vertices: the class's first pose is simplified and every pose keeps those vertex ids and that
//! connectivity, so the same-vertex-id ground truth stays exact): test shapes wolf0–2,
//! centaur1–5 and horse5, 6, 10, 14, 17; test pairs are the unordered within-class pairs among
//! them (3 + 10 + 10 = 23). Training shapes are all the other poses: centaur0; horse0, 7, 15;
//! every cat, david, dog, gorilla and michael (wolf has no training pose). No test shape is
//! trained on; pairs and references never cross classes (each class has its own references).

use super::dataset::{load_class, Dataset, DatasetError, Shape, SCAPE_CLASS};
use super::error::ExperimentError;
use super::prepare::prepare;
use crate::geometry::mesh::Mesh;
use crate::geometry::spectrum::PreparedShape;
use crate::learning::recipe::{Recipe, TrainConfig};
use rayon::prelude::*;
use std::path::Path;

/// The real-data protocols.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Protocol {
    /// SCAPE: 12 training poses, 10 test pairs ([`scape`]).
    Scape,
    /// TOSCA: every class decimated to 10k vertices, 23 within-class test pairs ([`tosca`]).
    Tosca,
    /// Generalisation: trained on SCAPE's training poses, tested on TOSCA's humans (david,
    /// michael0–6; 42 within-class pairs; [`scape_to_humans`]).
    Humans,
}

/// A protocol name that is no [`Protocol::stem`].
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{0}: must be scape, tosca or scape-humans")]
pub struct UnknownProtocol(pub String);

impl std::str::FromStr for Protocol {
    type Err = UnknownProtocol;

    /// Parses `scape`, `tosca` or `scape-humans` ([`Protocol::stem`]).
    fn from_str(name: &str) -> Result<Self, UnknownProtocol> {
        Protocol::ALL
            .into_iter()
            .find(|p| p.stem() == name)
            .ok_or_else(|| UnknownProtocol(name.to_string()))
    }
}

impl Protocol {
    /// Every protocol, in report order.
    pub const ALL: [Protocol; 3] = [Protocol::Scape, Protocol::Tosca, Protocol::Humans];

    /// File stem of the outputs and the command-line name.
    pub fn stem(self) -> &'static str {
        match self {
            Protocol::Scape => "scape",
            Protocol::Tosca => "tosca",
            Protocol::Humans => "scape-humans",
        }
    }

    /// Human-readable name.
    pub fn title(self) -> &'static str {
        match self {
            Protocol::Scape => "SCAPE",
            Protocol::Tosca => "TOSCA",
            Protocol::Humans => "SCAPE to TOSCA humans",
        }
    }

    /// Loads the split with 300-eigenpair spectra (cached under `cache`).
    ///
    /// # Errors
    /// [`ProtocolError`].
    pub fn split(self, ds: &Dataset, cache: Option<&Path>) -> Result<Split, ProtocolError> {
        match self {
            Protocol::Scape => scape(ds, 300, cache),
            Protocol::Tosca => tosca(ds, 300, cache, None),
            Protocol::Humans => scape_to_humans(ds, 300, cache),
        }
    }

    /// The training configuration of `recipe` on this protocol at `bits` bits: the default
    /// recipe is [`TrainConfig::tosca_recipe`] on TOSCA, [`TrainConfig::transfer_recipe`] on
    /// SCAPE → TOSCA humans and [`TrainConfig::default_recipe`] on SCAPE; the paper's recipe is
    /// the same everywhere.
    pub fn recipe(self, recipe: Recipe, bits: usize) -> TrainConfig {
        match (recipe, self) {
            (Recipe::Default, Protocol::Tosca) => TrainConfig::tosca_recipe(bits),
            (Recipe::Default, Protocol::Humans) => TrainConfig::transfer_recipe(bits),
            (Recipe::Default, Protocol::Scape) => TrainConfig::default_recipe(bits),
            (Recipe::Paper, _) => TrainConfig::paper_recipe(bits),
        }
    }

    /// One sentence on the split, for the report.
    pub fn describe(self, split: &Split) -> String {
        match self {
            Protocol::Scape => {
                "SCAPE: 12 training poses, the 10 pairs among meshes 018, 021, 035, 043, 057".into()
            }
            Protocol::Tosca => format!(
                "TOSCA, every class compatibly decimated to about {} vertices: {} training shapes, \
                 the {} within-class pairs among wolf0–2, centaur1–5 and horse5, 6, 10, 14, 17",
                TOSCA_VERTICES,
                split.train.len(),
                split.pairs.len()
            ),
            Protocol::Humans => format!(
                "trained on SCAPE's 12 training poses, tested on TOSCA's humans (david0, 1, 6, \
                 10–13 and michael0–6, decimated to about {} vertices): {} within-class pairs",
                TOSCA_VERTICES,
                split.pairs.len()
            ),
        }
    }
}

/// SCAPE test poses.
pub const SCAPE_TEST: [u32; 5] = [18, 21, 35, 43, 57];
/// SCAPE training poses (disjoint from [`SCAPE_TEST`]).
pub const SCAPE_TRAIN: [u32; 12] = [0, 6, 12, 24, 30, 36, 42, 48, 54, 60, 66, 70];

/// TOSCA test poses per class (the rest of each class trains).
pub const TOSCA_TEST: [(&str, &[u32]); 3] = [
    ("wolf", &[0, 1, 2]),
    ("centaur", &[1, 2, 3, 4, 5]),
    ("horse", &[5, 6, 10, 14, 17]),
];

/// TOSCA classes are compatibly decimated to this many vertices (SCAPE's 12,500 is used as is).
pub const TOSCA_VERTICES: usize = 10_000;

/// Errors of loading a protocol split.
#[derive(Debug, thiserror::Error)]
pub enum ProtocolError {
    /// The dataset could not be read.
    #[error(transparent)]
    Dataset(#[from] DatasetError),
    /// A pose the protocol needs is missing.
    #[error("{class} pose {pose} is missing from the dataset")]
    MissingPose {
        /// The class.
        class: String,
        /// The pose number.
        pose: u32,
    },
    /// Preparing a shape failed.
    #[error(transparent)]
    Experiment(#[from] ExperimentError),
}

/// A prepared split: training shapes, test shapes and the test pairs (indices into `test`).
#[derive(Clone, Debug)]
pub struct Split {
    /// Training shapes.
    pub train: Vec<PreparedShape>,
    /// Test shapes.
    pub test: Vec<PreparedShape>,
    /// Test pairs `(a, b)`: every vertex of `test[a]` is a query against all of `test[b]`.
    pub pairs: Vec<(usize, usize)>,
}

fn load_poses(
    ds: &Dataset,
    class: &str,
    poses: &[u32],
    k: usize,
    cache: Option<&Path>,
) -> Result<Vec<PreparedShape>, ProtocolError> {
    let shapes = ds.class(class);
    let chosen = poses
        .iter()
        .map(|&p| {
            shapes
                .iter()
                .find(|s| s.index == p)
                .cloned()
                .ok_or_else(|| ProtocolError::MissingPose {
                    class: class.to_string(),
                    pose: p,
                })
        })
        .collect::<Result<Vec<_>, _>>()?;
    let meshes = load_class(&chosen, None)?;
    let prepared = chosen
        .par_iter()
        .zip(meshes.meshes)
        .map(|(s, m)| prepare(&s.name, class, m, k, cache, 1))
        .collect::<Result<Vec<_>, _>>()?;
    Ok(prepared)
}

/// The TOSCA split ([module docs](self)) with `k`-eigenpair spectra (cached under `cache`):
/// each class is loaded whole, decimated once, then divided into training and test poses.
/// `training_classes` limits the training shapes to those classes (`None`: all of them).
///
/// # Errors
/// [`ProtocolError`] naming the missing pose or the shape that failed.
pub fn tosca(
    ds: &Dataset,
    k: usize,
    cache: Option<&Path>,
    training_classes: Option<&[&str]>,
) -> Result<Split, ProtocolError> {
    let mut train = Vec::new();
    let mut test = Vec::new();
    let mut pairs = Vec::new();
    let test_poses = |class: &str| {
        TOSCA_TEST
            .iter()
            .find(|(c, _)| *c == class)
            .map_or(&[][..], |(_, p)| *p)
    };
    for (class, poses) in TOSCA_TEST {
        for p in poses {
            if !ds.class(class).iter().any(|s| s.index == *p) {
                return Err(ProtocolError::MissingPose {
                    class: class.to_string(),
                    pose: *p,
                });
            }
        }
    }
    for (class, shapes) in &ds.classes {
        if class == SCAPE_CLASS || shapes.is_empty() {
            continue;
        }
        let wanted: Vec<_> = shapes
            .iter()
            .filter(|s| {
                test_poses(class).contains(&s.index)
                    || training_classes.is_none_or(|t| t.contains(&class.as_str()))
            })
            .cloned()
            .collect();
        if wanted.is_empty() {
            continue;
        }
        let prepared = tosca_class(
            shapes,
            class,
            |i| wanted.iter().any(|s| s.index == i),
            k,
            cache,
        )?;
        let first_test = test.len();
        for (index, p) in prepared {
            if test_poses(class).contains(&index) {
                test.push(p);
            } else {
                train.push(p);
            }
        }
        let n = test.len() - first_test;
        pairs.extend(
            unordered_pairs(n)
                .into_iter()
                .map(|(i, j)| (first_test + i, first_test + j)),
        );
    }
    Ok(Split { train, test, pairs })
}

/// Loads the poses of one TOSCA class that `keep` selects (by pose number), decimated as the
/// protocol does: on the class's first pose whichever poses are kept, so every selection of a
/// class shares the same vertex ids (and the same cached spectra). Returns `(pose, shape)` in
/// pose order.
fn tosca_class(
    shapes: &[Shape],
    class: &str,
    keep: impl Fn(u32) -> bool,
    k: usize,
    cache: Option<&Path>,
) -> Result<Vec<(u32, PreparedShape)>, ProtocolError> {
    let mut all = shapes.to_vec();
    all.sort_by_key(|s| s.index);
    let meshes = load_class(&all, Some(TOSCA_VERTICES))?;
    let chosen: Vec<(Shape, Mesh)> = all
        .into_iter()
        .zip(meshes.meshes)
        .filter(|(s, _)| keep(s.index))
        .collect();
    Ok(chosen
        .into_par_iter()
        .map(|(s, m)| prepare(&s.name, class, m, k, cache, 1).map(|p| (s.index, p)))
        .collect::<Result<Vec<_>, _>>()?)
}

/// TOSCA's humans for the generalisation test (trained on SCAPE, [`scape_to_humans`]): all 7
/// david poses and michael0–6, with their within-class pairs (21 + 21).
pub const HUMANS_TEST: [(&str, &[u32]); 2] = [
    ("david", &[0, 1, 6, 10, 11, 12, 13]),
    ("michael", &[0, 1, 2, 3, 4, 5, 6]),
];

/// The SCAPE → TOSCA-humans generalisation split: training shapes are SCAPE's 12 training
/// poses; test shapes are [`HUMANS_TEST`] (other people, other triangulations, decimated to
/// [`TOSCA_VERTICES`] as in [`tosca`]), test pairs their within-class pairs.
///
/// # Errors
/// [`ProtocolError`] naming the missing pose or the shape that failed.
pub fn scape_to_humans(
    ds: &Dataset,
    k: usize,
    cache: Option<&Path>,
) -> Result<Split, ProtocolError> {
    let train = load_poses(ds, SCAPE_CLASS, &SCAPE_TRAIN, k, cache)?;
    let mut test = Vec::new();
    let mut pairs = Vec::new();
    for (class, poses) in HUMANS_TEST {
        if let Some(p) = poses
            .iter()
            .find(|p| !ds.class(class).iter().any(|s| s.index == **p))
        {
            return Err(ProtocolError::MissingPose {
                class: class.to_string(),
                pose: *p,
            });
        }
        let shapes = tosca_class(ds.class(class), class, |i| poses.contains(&i), k, cache)?;
        let first = test.len();
        test.extend(shapes.into_iter().map(|(_, p)| p));
        pairs.extend(
            unordered_pairs(test.len() - first)
                .into_iter()
                .map(|(i, j)| (first + i, first + j)),
        );
    }
    Ok(Split { train, test, pairs })
}

/// Unordered pairs `(i, j)`, `i < j`, of `n` shapes.
pub fn unordered_pairs(n: usize) -> Vec<(usize, usize)> {
    (0..n)
        .flat_map(|i| (i + 1..n).map(move |j| (i, j)))
        .collect()
}

/// The SCAPE split with `k`-eigenpair spectra (cached under `cache` when given).
///
/// # Errors
/// [`ProtocolError`] naming the missing pose or the shape that failed.
pub fn scape(ds: &Dataset, k: usize, cache: Option<&Path>) -> Result<Split, ProtocolError> {
    let train = load_poses(ds, SCAPE_CLASS, &SCAPE_TRAIN, k, cache)?;
    let test = load_poses(ds, SCAPE_CLASS, &SCAPE_TEST, k, cache)?;
    let pairs = unordered_pairs(test.len());
    Ok(Split { train, test, pairs })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splits_are_disjoint_and_pairs_complete() {
        assert!(SCAPE_TRAIN.iter().all(|p| !SCAPE_TEST.contains(p)));
        assert!(!SCAPE_TRAIN.contains(&51), "mesh051 does not exist");
        let p = unordered_pairs(5);
        assert_eq!(p.len(), 10);
        assert!(p.iter().all(|(i, j)| i < j));
        let tosca_pairs: usize = TOSCA_TEST
            .iter()
            .map(|(_, p)| unordered_pairs(p.len()).len())
            .sum();
        assert_eq!(tosca_pairs, 23);
    }

    #[test]
    fn names_parse_to_their_protocol_and_others_are_refused() {
        for (p, name) in Protocol::ALL
            .into_iter()
            .zip(["scape", "tosca", "scape-humans"])
        {
            assert_eq!(p.stem(), name);
            assert_eq!(name.parse::<Protocol>(), Ok(p));
        }
        let err = "faust".parse::<Protocol>().unwrap_err().to_string();
        assert_eq!(err, "faust: must be scape, tosca or scape-humans");
    }

    #[test]
    fn recipes_per_protocol() {
        for bits in [16, 32, 64] {
            assert_eq!(
                Protocol::Humans.recipe(Recipe::Default, bits),
                TrainConfig::transfer_recipe(bits)
            );
            assert_eq!(
                Protocol::Scape.recipe(Recipe::Default, bits),
                TrainConfig::default_recipe(bits)
            );
            assert_eq!(
                Protocol::Tosca.recipe(Recipe::Default, bits),
                TrainConfig::tosca_recipe(bits)
            );
        }
    }
}
