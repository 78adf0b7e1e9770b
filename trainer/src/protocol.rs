//! The fixed train/test splits of the evaluation protocol on the real data.
//!
//! **SCAPE** (one class, 12,500 vertices, used at full resolution): test shapes mesh018, mesh021,
//! mesh035, mesh043 and mesh057 — their 10 unordered pairs are the test pairs (the first of each
//! pair is the query shape); training shapes are the 12 poses mesh000, 006, 012, 024, 030, 036,
//! 042, 048, 054, 060, 066 and 070, none of which is a test shape.

use crate::dataset::{load_class, Dataset, DatasetError, SCAPE_CLASS};
use crate::experiment::{prepare, ExperimentError, PreparedShape};
use rayon::prelude::*;
use std::path::Path;

/// SCAPE test poses.
pub const SCAPE_TEST: [u32; 5] = [18, 21, 35, 43, 57];
/// SCAPE training poses (disjoint from [`SCAPE_TEST`]).
pub const SCAPE_TRAIN: [u32; 12] = [0, 6, 12, 24, 30, 36, 42, 48, 54, 60, 66, 70];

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
    }
}
