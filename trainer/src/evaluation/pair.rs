//! One method on one test pair, as the paper evaluates it: the CMC (expected ranks of the true
//! matches), the geodesic-error curve of the top-1 matches and the Figure-5 count, with ties at
//! their expectation ([`evaluate_pair`]), against the pair's ground truth ([`PairTruth`]).

use super::error::ExperimentError;
use super::geodesics::EvalGeodesics;
use super::methods::{Descriptors, MethodKind};
use super::metrics::{expected_error_curve, fraction_below, ranks_real, tied_minima_real, Ranks};
use crate::geometry::spectrum::PreparedShape;
use rayon::prelude::*;
use std::time::Instant;

/// CMC percentages reported (0 = top-1).
pub const CMC_PERCENTS: [f64; 6] = [0.0, 0.1, 1.0, 5.0, 10.0, 25.0];

/// Geodesic-error thresholds of the error curve (fractions of the diameter).
pub fn error_thresholds() -> Vec<f64> {
    (0..=50).map(|i| i as f64 * 0.005).collect()
}

/// The result of one method on one test pair.
#[derive(Clone, Debug)]
pub struct PairResult {
    /// Method.
    pub method: MethodKind,
    /// Bits (0 for real-valued methods).
    pub bits: usize,
    /// Shape A (queries) and B (candidates).
    pub pair: (String, String),
    /// Hit rates at [`CMC_PERCENTS`].
    pub cmc: Vec<f64>,
    /// A dense CMC curve: hit rate at 0, 0.5, …, 25 % of the candidates.
    pub cmc_curve: Vec<f64>,
    /// Error curve of the sampled top-1 matches at [`error_thresholds`], ties at the minimum
    /// distance broken uniformly at random (each sample contributes the fraction of its tied
    /// candidates within a threshold; see [`crate::evaluation::metrics::expected_error_curve`]).
    pub errors: Vec<f64>,
    /// The paper's Figure-5 count: of the first 100 samples on A, top-1 matches with geodesic
    /// error below 10% of B's diameter, **expected under uniform random tie-breaking** (a sample
    /// whose minimum distance is shared by k candidates, j of them within 10%, counts j/k), the
    /// convention the CMC ranks use. Fractional for binary codes; real-valued distances rarely tie.
    pub fig5: f64,
    /// The same count with the lowest-index candidate among the ties taken as the match (the rule
    /// before 2026-12-12; biased by the vertex order, kept for comparison with older tables).
    pub fig5_lowest_index: usize,
    /// Seconds to match every vertex of A against B (top-1), descriptors given.
    pub match_seconds: f64,
    /// The seed the method was trained or fitted with ([`crate::learning::recipe::TrainConfig::seed`]: LBSSD's training,
    /// the LSH hyperplanes; see [`super::runner::run_benchmark`]); `None` for the deterministic real-valued
    /// methods (HKS, WKS).
    pub seed: Option<u64>,
}

/// The ground truth of one test pair `(A, B)`, indexed by template point: query `t` is vertex
/// `queries[t]` of A (vertex `t` when `queries` is `None`: the same-vertex-id ground truth) and
/// its true match is vertex `truth[t]` of B.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PairTruth {
    /// A's vertex at each template point; `None`: every vertex of A, in order.
    pub queries: Option<Vec<u32>>,
    /// B's vertex at each template point.
    pub truth: Vec<u32>,
}

impl PairTruth {
    /// "Same vertex id": vertex `i` of A matches vertex `i` of B, `i < min(#A, #B)`.
    pub fn identity(a: &PreparedShape, b: &PreparedShape) -> Self {
        let n = a.mesh.vertices.len().min(b.mesh.vertices.len());
        PairTruth {
            queries: None,
            truth: (0..n as u32).collect(),
        }
    }

    /// The truth of `(a, b)` from each shape's template correspondence (`None`: same vertex
    /// ids; see [`crate::learning::data::Templates`]).
    ///
    /// # Errors
    /// [`ExperimentError::Config`] when one shape has a template correspondence and the other
    /// not, the two have different template sizes, or a template vertex is out of range.
    pub fn between(
        (a, ta): (&PreparedShape, Option<&[u32]>),
        (b, tb): (&PreparedShape, Option<&[u32]>),
    ) -> Result<Self, ExperimentError> {
        let no_truth = |why: String| {
            ExperimentError::Config(format!(
                "test pair {} → {} has no ground truth: {why}",
                a.name, b.name
            ))
        };
        match (ta, tb) {
            (None, None) => Ok(PairTruth::identity(a, b)),
            (Some(ta), Some(tb)) => {
                if ta.len() != tb.len() {
                    return Err(no_truth(format!(
                        "{} and {} template points",
                        ta.len(),
                        tb.len()
                    )));
                }
                for (shape, t) in [(a, ta), (b, tb)] {
                    let n = shape.mesh.vertices.len();
                    if let Some(v) = t.iter().find(|&&v| v as usize >= n) {
                        return Err(no_truth(format!(
                            "{} has no vertex {v} ({n} vertices)",
                            shape.name
                        )));
                    }
                }
                Ok(PairTruth {
                    queries: Some(ta.to_vec()),
                    truth: tb.to_vec(),
                })
            }
            _ => Err(no_truth(
                "one shape has a template correspondence, the other not".into(),
            )),
        }
    }

    /// A's vertex of query `t`.
    pub fn query(&self, t: usize) -> u32 {
        self.queries.as_ref().map_or(t as u32, |q| q[t])
    }
}

/// Evaluates one method on a test pair `(a, b)` against `truth` ([`PairTruth::identity`] for
/// the same-vertex-id ground truth), given both shapes' descriptors under `method`
/// ([`super::methods::describe_all`]); `geo_b` holds B's distance fields from the evaluation
/// samples (template points [`EvalGeodesics::points`]; the sample's query on A is
/// [`PairTruth::query`] of its template point).
///
/// # Errors
/// [`ExperimentError::Codes`] when the two descriptor sets cannot be compared.
///
/// # Panics
/// When `da` and `db` are not of the same kind (one binary, one real-valued).
pub fn evaluate_pair(
    method: MethodKind,
    bits: usize,
    (a, da): (&PreparedShape, &Descriptors),
    (b, db): (&PreparedShape, &Descriptors),
    geo_b: &EvalGeodesics,
    pair_truth: &PairTruth,
) -> Result<PairResult, ExperimentError> {
    let truth = &pair_truth.truth;
    let n = truth.len();
    let t = Instant::now();
    let ranks: Ranks = match (da, db) {
        (Descriptors::Binary(ca), Descriptors::Binary(cb)) => match &pair_truth.queries {
            None => ca.ranks_in(cb, truth),
            Some(q) => ca.select(q).ranks_in(cb, truth),
        }
        .map_err(|source| ExperimentError::Codes {
            shape: a.name.clone(),
            source,
        })?,
        (Descriptors::Real(ra), Descriptors::Real(rb)) => match &pair_truth.queries {
            None => ranks_real(&ra.columns(0, n).into_owned(), rb, truth),
            Some(q) => {
                let columns: Vec<usize> = q.iter().map(|&v| v as usize).collect();
                ranks_real(&ra.select_columns(&columns), rb, truth)
            }
        },
        _ => unreachable!("both shapes are described by the same method"),
    };
    // Time top-1 matching alone (ranks also counts every candidate for the CMC).
    let match_seconds = match (da, db) {
        (Descriptors::Binary(ca), Descriptors::Binary(cb)) => {
            let t = Instant::now();
            let _ = ca.nearest_in(cb);
            t.elapsed().as_secs_f64()
        }
        _ => t.elapsed().as_secs_f64(),
    };
    // Every candidate tied at each sample's minimum distance, and their errors.
    let tied: Vec<Vec<u32>> = geo_b
        .points
        .par_iter()
        .map(|&t| pair_truth.query(t as usize))
        .map(|s| match (da, db) {
            (Descriptors::Binary(ca), Descriptors::Binary(cb)) => ca.tied_minima_in(s as usize, cb),
            (Descriptors::Real(ra), Descriptors::Real(rb)) => {
                tied_minima_real(ra.column(s as usize).as_slice(), rb)
            }
            _ => unreachable!("both shapes are described by the same method"),
        })
        .collect();
    let tied_errors: Vec<Vec<f64>> = tied
        .iter()
        .enumerate()
        .map(|(j, c)| {
            c.iter()
                .map(|&m| f64::from(geo_b.fields[(m as usize, j)]) / geo_b.diameter)
                .collect()
        })
        .collect();
    let fig5 = tied_errors
        .iter()
        .take(100)
        .map(|e| fraction_below(e, 0.1, false))
        .sum();
    let fig5_lowest_index = geo_b
        .points
        .iter()
        .enumerate()
        .take(100)
        .filter(|(j, &t)| {
            let m = ranks.top1[t as usize] as usize;
            f64::from(geo_b.fields[(m, *j)]) / geo_b.diameter < 0.1
        })
        .count();
    let curve_points: Vec<f64> = (0..=50).map(|i| i as f64 * 0.5).collect();
    Ok(PairResult {
        method,
        bits: if method.is_binary() { bits } else { 0 },
        pair: (a.name.clone(), b.name.clone()),
        cmc: ranks.cmc(&CMC_PERCENTS),
        cmc_curve: ranks.cmc(&curve_points),
        errors: expected_error_curve(&tied_errors, &error_thresholds()),
        fig5,
        fig5_lowest_index,
        match_seconds,
        seed: None,
    })
}
