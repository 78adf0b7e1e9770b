//! Evaluation of maps, not only of descriptors: a dense map `A → B` scored on the evaluation
//! samples by geodesic error on B ([`score_map`]), for the map rows of `lbssd eval`
//! ([`MapKind`]: raw LBSSD, refined LBSSD with and without the orientation cue, refined WKS).
//!
//! Per pair (`EvalGeodesics` of B: distance fields from the samples, unit-area units):
//!
//! - the mean geodesic error of the sampled vertices' images, as a fraction of B's geodesic
//!   diameter and of √area (the shapes are at unit area, so the second is the distance itself);
//! - the fraction of samples within 0.05 and 0.10 of the diameter;
//! - Fig5: of the first 100 samples, those within 0.10 of the diameter (strictly below, as the
//!   descriptor rows count it; a map has no ties to expect over);
//! - failure: the pair's mean error exceeds [`FAILURE_THRESHOLD`] of the diameter.
//!
//! Ground truth is a per-sample vertex of B (`truth`; "same vertex id" for SCAPE and TOSCA).

use super::geodesics::EvalGeodesics;

/// A pair fails when its mean geodesic error exceeds this fraction of B's diameter.
pub const FAILURE_THRESHOLD: f64 = 0.10;

/// The map rows of the evaluation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum MapKind {
    /// LBSSD's raw Hamming top-1 map (what `lbssd match` writes).
    LbssdRaw,
    /// LBSSD's map refined by ZoomOut, intrinsic only.
    LbssdRefined,
    /// LBSSD's map refined by ZoomOut with the orientation cue (what `lbssd correspond` writes).
    LbssdOriented,
    /// Real-valued WKS (100 × f32) nearest neighbours refined by ZoomOut.
    WksRefined,
    /// The same with the orientation cue.
    WksOriented,
}

impl MapKind {
    /// Every kind, in report order.
    pub const ALL: [MapKind; 5] = [
        MapKind::LbssdRaw,
        MapKind::LbssdRefined,
        MapKind::LbssdOriented,
        MapKind::WksRefined,
        MapKind::WksOriented,
    ];

    /// The name in reports and CSV files.
    pub fn name(self) -> &'static str {
        match self {
            MapKind::LbssdRaw => "lbssd raw",
            MapKind::LbssdRefined => "lbssd + zoomout",
            MapKind::LbssdOriented => "lbssd + zoomout + orientation",
            MapKind::WksRefined => "wks + zoomout",
            MapKind::WksOriented => "wks + zoomout + orientation",
        }
    }

    /// `true` for the kinds that start from LBSSD codes (reported per width).
    pub fn is_lbssd(self) -> bool {
        matches!(
            self,
            MapKind::LbssdRaw | MapKind::LbssdRefined | MapKind::LbssdOriented
        )
    }
}

/// The scores of one map on one pair ([`score_map`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MapScores {
    /// Mean geodesic error, fraction of B's diameter.
    pub mean_error: f64,
    /// Mean geodesic error, fraction of √area.
    pub mean_error_area: f64,
    /// Fraction of samples within 0.05 of the diameter.
    pub within_5: f64,
    /// Fraction of samples within 0.10 of the diameter.
    pub within_10: f64,
    /// Of the first 100 samples, those with an error below 0.10 of the diameter.
    pub fig5: f64,
}

impl MapScores {
    /// Mean error above [`FAILURE_THRESHOLD`].
    pub fn failed(&self) -> bool {
        self.mean_error > FAILURE_THRESHOLD
    }
}

/// Scores `map` (`A → B`, one vertex of B per vertex of A) on B's evaluation geodesics: sample
/// `j` is vertex `queries[j]` of A, whose true image on B is `geo_b.samples[j]`; its error is
/// `geo_b.fields[(map[queries[j]], j)]`, the distance on B from the true image to the found one.
/// With the same-vertex-id ground truth `queries` is `geo_b.samples`; with template ground truth
/// it is A's vertex at each sample's template point ([`queries_of`]).
///
/// # Panics
/// When a query or an image is out of range, or `queries` is not one entry per sample.
pub fn score_map(map: &[u32], geo_b: &EvalGeodesics, queries: &[u32]) -> MapScores {
    assert_eq!(
        queries.len(),
        geo_b.samples.len(),
        "one query vertex per sample"
    );
    let diam = geo_b.diameter;
    let errors: Vec<f64> = queries
        .iter()
        .enumerate()
        .map(|(j, &q)| f64::from(geo_b.fields[(map[q as usize] as usize, j)]))
        .collect();
    let n = errors.len().max(1) as f64;
    let mean = errors.iter().sum::<f64>() / n;
    let share = |t: f64| errors.iter().filter(|e| **e / diam <= t).count() as f64 / n;
    MapScores {
        mean_error: mean / diam,
        mean_error_area: mean,
        within_5: share(0.05),
        within_10: share(0.10),
        fig5: errors.iter().take(100).filter(|e| **e / diam < 0.1).count() as f64,
    }
}

/// A's query vertex for each evaluation sample of B: `geo_b.samples` itself under the
/// same-vertex-id truth, else A's vertex at each sample's template point
/// ([`EvalGeodesics::points`] indexes [`super::pair::PairTruth::queries`]).
pub fn queries_of(geo_b: &EvalGeodesics, truth: &super::pair::PairTruth) -> Vec<u32> {
    match &truth.queries {
        None => geo_b.samples.clone(),
        Some(q) => geo_b.points.iter().map(|&p| q[p as usize]).collect(),
    }
}

/// One map of one pair, for the report.
#[derive(Clone, Debug, PartialEq)]
pub struct MapResult {
    /// Which map.
    pub kind: MapKind,
    /// Bits of the LBSSD codes it starts from (0 for WKS).
    pub bits: usize,
    /// Shapes A (queries) and B.
    pub pair: (String, String),
    /// The seed of the LBSSD model (`None` for WKS).
    pub seed: Option<u64>,
    /// The scores.
    pub scores: MapScores,
    /// Whether the map turns most of A's triangles over ([`crate::geometry::refine::MapOrientation::is_mirrored`]).
    pub mirrored: bool,
    /// Seconds for the map (descriptors given; initial map and refinement).
    pub seconds: f64,
}

/// Mean results of one map kind at one width over all pairs and seeds.
#[derive(Clone, Debug, PartialEq)]
pub struct MapSummary {
    /// Which map.
    pub kind: MapKind,
    /// Bits (0 for WKS).
    pub bits: usize,
    /// (pair, seed) rows averaged.
    pub rows: usize,
    /// Mean of the per-pair mean errors (fraction of the diameter).
    pub mean_error: f64,
    /// The same as a fraction of √area.
    pub mean_error_area: f64,
    /// Mean fraction within 0.05 of the diameter.
    pub within_5: f64,
    /// Mean fraction within 0.10.
    pub within_10: f64,
    /// Mean Fig5.
    pub fig5: f64,
    /// Share of rows that fail ([`MapScores::failed`]).
    pub failure_rate: f64,
    /// Share of rows whose map is mirrored.
    pub mirrored_rate: f64,
    /// Mean seconds per map.
    pub seconds: f64,
}

/// Averages map results by (kind, bits), in kind then bit order.
pub fn summarise_maps(results: &[MapResult]) -> Vec<MapSummary> {
    let mut groups: std::collections::BTreeMap<(MapKind, usize), Vec<&MapResult>> =
        Default::default();
    for r in results {
        groups.entry((r.kind, r.bits)).or_default().push(r);
    }
    groups
        .into_iter()
        .map(|((kind, bits), rows)| {
            let n = rows.len() as f64;
            let mean = |f: &dyn Fn(&MapResult) -> f64| rows.iter().map(|r| f(r)).sum::<f64>() / n;
            MapSummary {
                kind,
                bits,
                rows: rows.len(),
                mean_error: mean(&|r| r.scores.mean_error),
                mean_error_area: mean(&|r| r.scores.mean_error_area),
                within_5: mean(&|r| r.scores.within_5),
                within_10: mean(&|r| r.scores.within_10),
                fig5: mean(&|r| r.scores.fig5),
                failure_rate: mean(&|r| f64::from(u8::from(r.scores.failed()))),
                mirrored_rate: mean(&|r| f64::from(u8::from(r.mirrored))),
                seconds: mean(&|r| r.seconds),
            }
        })
        .collect()
}

/// The label of a map row: `lbssd-32 + zoomout`, `wks + zoomout`, ….
pub fn map_label(kind: MapKind, bits: usize) -> String {
    if kind.is_lbssd() {
        kind.name().replacen("lbssd", &format!("lbssd-{bits}"), 1)
    } else {
        kind.name().to_string()
    }
}

/// Mean and standard error of paired differences `x[i] − y[i]`.
pub fn paired_difference(x: &[f64], y: &[f64]) -> (f64, f64) {
    let d: Vec<f64> = x.iter().zip(y).map(|(a, b)| a - b).collect();
    let n = d.len() as f64;
    if d.is_empty() {
        return (0.0, 0.0);
    }
    let mean = d.iter().sum::<f64>() / n;
    if d.len() < 2 {
        return (mean, f64::INFINITY);
    }
    let var = d.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, (var / n).sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DMatrix;

    #[test]
    fn scores_of_an_exact_and_an_offset_map() {
        // Three vertices on a line at 0, 1, 2 (diameter 2); samples 0 and 2.
        let fields = DMatrix::from_column_slice(3, 2, &[0.0, 1.0, 2.0, 2.0, 1.0, 0.0]);
        let geo = EvalGeodesics {
            samples: vec![0, 2],
            points: vec![0, 2],
            fields,
            diameter: 2.0,
        };
        let exact = score_map(&[0, 1, 2], &geo, &[0, 2]);
        assert_eq!(exact.mean_error, 0.0);
        assert_eq!((exact.within_5, exact.fig5), (1.0, 2.0));
        // Sample 0 lands on vertex 1 (error 1 = half the diameter), sample 2 exact.
        let off = score_map(&[1, 1, 2], &geo, &[0, 2]);
        assert_eq!(off.mean_error_area, 0.5);
        assert_eq!(off.mean_error, 0.25);
        assert_eq!((off.within_10, off.fig5), (0.5, 1.0));
        assert!(off.failed() && !exact.failed());
        let (m, se) = paired_difference(&[3.0, 5.0, 7.0], &[1.0, 2.0, 3.0]);
        assert_eq!(m, 3.0);
        assert!((se - (1.0f64 / 3.0).sqrt()).abs() < 1e-12);
        assert_eq!(
            map_label(MapKind::LbssdOriented, 64),
            "lbssd-64 + zoomout + orientation"
        );
    }

    #[test]
    fn template_truth_scores_a_shuffled_copy_through_the_queries() {
        // B is A with its vertices in reverse order (A's v is B's 2 − v); template points 0 and 1
        // land on A's vertices 2 and 0, so on B's 0 and 2 (the samples, distances from them).
        let fields = DMatrix::from_column_slice(3, 2, &[0.0, 1.0, 2.0, 2.0, 1.0, 0.0]);
        let geo = EvalGeodesics {
            samples: vec![0, 2],
            points: vec![0, 1],
            fields,
            diameter: 2.0,
        };
        let truth = crate::evaluation::pair::PairTruth {
            queries: Some(vec![2, 0]),
            truth: vec![0, 2],
        };
        let q = queries_of(&geo, &truth);
        assert_eq!(q, vec![2, 0]);
        let reverse = score_map(&[2, 1, 0], &geo, &q);
        assert_eq!(reverse.mean_error, 0.0);
        // The identity map is wrong by the whole diameter on both samples.
        let identity = score_map(&[0, 1, 2], &geo, &q);
        assert_eq!(identity.mean_error, 1.0);
    }
}
