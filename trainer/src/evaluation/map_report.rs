//! The map rows of an evaluation report ([`stage_maps`]): `<stem>_maps.csv` (one row per map
//! and pair), `<stem>_maps_summary.csv` (per map kind and width) and a markdown section that
//! [`super::report::stage_report_with`] appends to `<stem>.md`. The descriptor files and
//! tables are not changed by it.

use super::map_eval::{map_label, paired_difference, summarise_maps, MapKind, MapResult};
use super::methods::MethodKind;
use super::pair::PairResult;
use crate::formats::atomic::Transaction;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Per-pair CSV: `map,bits,shape_a,shape_b,seed,mean_error_diameter,mean_error_sqrt_area,
/// within_5pct,within_10pct,fig5,failed,mirrored,seconds`.
fn csv_pairs(maps: &[MapResult]) -> String {
    let mut out = String::from(
        "map,bits,shape_a,shape_b,seed,mean_error_diameter,mean_error_sqrt_area,within_5pct,\
         within_10pct,fig5,failed,mirrored,seconds\n",
    );
    for r in maps {
        let s = &r.scores;
        let _ = writeln!(
            out,
            "{},{},{},{},{},{:.6},{:.6},{:.6},{:.6},{:.1},{},{},{:.3}",
            r.kind.name(),
            r.bits,
            r.pair.0,
            r.pair.1,
            r.seed.map_or(String::new(), |v| v.to_string()),
            s.mean_error,
            s.mean_error_area,
            s.within_5,
            s.within_10,
            s.fig5,
            u8::from(s.failed()),
            u8::from(r.mirrored),
            r.seconds
        );
    }
    out
}

/// Summary CSV: `map,bits,rows,mean_error_diameter,mean_error_sqrt_area,within_5pct,
/// within_10pct,fig5,failure_rate,mirrored_rate,seconds`.
fn csv_summary(maps: &[MapResult]) -> String {
    let mut out = String::from(
        "map,bits,rows,mean_error_diameter,mean_error_sqrt_area,within_5pct,within_10pct,fig5,\
         failure_rate,mirrored_rate,seconds\n",
    );
    for s in summarise_maps(maps) {
        let _ = writeln!(
            out,
            "{},{},{},{:.6},{:.6},{:.6},{:.6},{:.3},{:.6},{:.6},{:.3}",
            s.kind.name(),
            s.bits,
            s.rows,
            s.mean_error,
            s.mean_error_area,
            s.within_5,
            s.within_10,
            s.fig5,
            s.failure_rate,
            s.mirrored_rate,
            s.seconds
        );
    }
    out
}

/// The markdown section of the map rows: the summary table, then for each LBSSD map kind the
/// Fig5 difference to WKS-LSH at the same width paired over (pair, seed), with its standard
/// error, where the descriptor results hold WKS-LSH.
pub fn markdown_maps(maps: &[MapResult], descriptors: &[PairResult]) -> String {
    let mut md = String::from(
        "\n## Maps\n\nDense maps A → B scored on the evaluation samples: mean geodesic error as \
         a fraction of B's diameter and of √area, the share of samples within 5% and 10% of the \
         diameter, Fig5 (of the first 100 samples, within 10%), the failure rate (share of \
         (pair, seed) rows whose mean error exceeds 10% of the diameter) and the share of maps \
         that turn most of A's triangles over (mirrored). Files: `*_maps.csv`, \
         `*_maps_summary.csv`.\n\n",
    );
    md.push_str(
        "| map | rows | mean error / diameter | mean error / √area | within 5% | within 10% | \
         Fig5 | failure rate | mirrored | s per map |\n|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for s in summarise_maps(maps) {
        let _ = writeln!(
            md,
            "| {} | {} | {:.4} | {:.4} | {:.1} | {:.1} | {:.1} | {:.1}% | {:.1}% | {:.2} |",
            map_label(s.kind, s.bits),
            s.rows,
            s.mean_error,
            s.mean_error_area,
            100.0 * s.within_5,
            100.0 * s.within_10,
            s.fig5,
            100.0 * s.failure_rate,
            100.0 * s.mirrored_rate,
            s.seconds
        );
    }
    let mut widths: Vec<usize> = maps.iter().filter(|r| r.bits > 0).map(|r| r.bits).collect();
    widths.sort_unstable();
    widths.dedup();
    let mut paired = String::new();
    for bits in widths {
        for kind in [MapKind::LbssdRefined, MapKind::LbssdOriented] {
            let (mut x, mut y) = (Vec::new(), Vec::new());
            for r in maps.iter().filter(|r| r.kind == kind && r.bits == bits) {
                if let Some(d) = descriptors.iter().find(|d| {
                    d.method == MethodKind::WksLsh
                        && d.bits == bits
                        && d.pair == r.pair
                        && d.seed == r.seed
                }) {
                    x.push(r.scores.fig5);
                    y.push(d.fig5);
                }
            }
            if x.len() >= 2 {
                let (m, se) = paired_difference(&x, &y);
                let _ = writeln!(
                    paired,
                    "- {} minus wks-lsh-{bits}: {m:+.1} ± {se:.1} (standard error, {} paired (pair, seed) rows)",
                    map_label(kind, bits),
                    x.len()
                );
            }
        }
    }
    if !paired.is_empty() {
        let _ = write!(
            md,
            "\nFig5 of the refined maps against the WKS-LSH descriptor's at the same width:\n\n{paired}"
        );
    }
    md
}

/// Stages `<dir>/<stem>_maps.csv` and `<stem>_maps_summary.csv` in `tx` and returns their paths
/// and the markdown section ([`markdown_maps`]). Nothing is staged for no map rows.
///
/// # Errors
/// The I/O error of staging a file.
pub fn stage_maps(
    tx: &mut Transaction,
    dir: &Path,
    stem: &str,
    maps: &[MapResult],
    descriptors: &[PairResult],
) -> std::io::Result<(Vec<PathBuf>, String)> {
    if maps.is_empty() {
        return Ok((Vec::new(), String::new()));
    }
    let pairs = dir.join(format!("{stem}_maps.csv"));
    let summary = dir.join(format!("{stem}_maps_summary.csv"));
    tx.write_bytes(&pairs, csv_pairs(maps).as_bytes())?;
    tx.write_bytes(&summary, csv_summary(maps).as_bytes())?;
    Ok((vec![pairs, summary], markdown_maps(maps, descriptors)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::evaluation::map_eval::MapScores;

    #[test]
    fn map_rows_are_summarised_and_paired_against_wks_lsh() {
        let row = |kind, pair: &str, err: f64, fig5: f64| MapResult {
            kind,
            bits: 32,
            pair: (pair.into(), "b".into()),
            seed: Some(1),
            scores: MapScores {
                mean_error: err,
                mean_error_area: err * 2.0,
                within_5: 0.5,
                within_10: 0.8,
                fig5,
            },
            mirrored: err > 0.1,
            seconds: 1.0,
        };
        let maps = vec![
            row(MapKind::LbssdOriented, "a1", 0.02, 90.0),
            row(MapKind::LbssdOriented, "a2", 0.2, 40.0),
        ];
        let csv = csv_summary(&maps);
        assert!(
            csv.contains("lbssd + zoomout + orientation,32,2,0.110000,0.220000,0.500000,0.800000,65.000,0.500000,0.500000,1.000"),
            "{csv}"
        );
        assert_eq!(csv_pairs(&maps).lines().count(), 3);
        let d = |pair: &str, fig5: f64| PairResult {
            method: MethodKind::WksLsh,
            bits: 32,
            pair: (pair.into(), "b".into()),
            cmc: vec![],
            cmc_curve: vec![],
            errors: vec![],
            fig5,
            fig5_lowest_index: 0,
            match_seconds: 0.0,
            seed: Some(1),
        };
        let md = markdown_maps(&maps, &[d("a1", 50.0), d("a2", 50.0)]);
        // Differences +40 and −10: mean +15, standard error 25.
        assert!(
            md.contains("lbssd-32 + zoomout + orientation minus wks-lsh-32: +15.0 ± 25.0"),
            "{md}"
        );
        assert!(md.contains("| lbssd-32 + zoomout + orientation | 2 | 0.1100 | 0.2200 |"));
    }
}
