//! Evaluation reports: a per-pair CSV, a summary CSV, a markdown table, and SVG plots of the CMC
//! curves (the paper's Figs. 3–4) and geodesic-error curves. Every file is written atomically.

use super::methods::MethodKind;
use super::pair::{error_thresholds, PairResult, CMC_PERCENTS};
use crate::formats::atomic::Transaction;
use plotters::prelude::*;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Mean results of one method at one bit count over all test pairs.
#[derive(Clone, Debug, PartialEq)]
pub struct Summary {
    /// Method.
    pub method: MethodKind,
    /// Bits (0 for real-valued methods).
    pub bits: usize,
    /// Test pairs averaged.
    pub pairs: usize,
    /// Mean hit rates at [`CMC_PERCENTS`].
    pub cmc: Vec<f64>,
    /// Mean dense CMC curve (0, 0.5, …, 25 % of the candidates).
    pub cmc_curve: Vec<f64>,
    /// Mean error curve at [`error_thresholds`].
    pub errors: Vec<f64>,
    /// Mean Figure-5 count (ties expected, [`PairResult::fig5`]).
    pub fig5: f64,
    /// Mean Figure-5 count with the lowest-index tie rule ([`PairResult::fig5_lowest_index`]).
    pub fig5_lowest_index: f64,
    /// Storage bytes per vertex.
    pub bytes_per_vertex: usize,
    /// Mean seconds to match all vertices of A against B (top-1).
    pub match_seconds: f64,
    /// The seeds averaged ([`PairResult::seed`]), ascending: one for a single-seed run or a
    /// [`summarise_per_seed`] row, none for a deterministic (real-valued) method.
    pub seeds: Vec<u64>,
}

fn mean_vec<T>(rows: &[&T], f: impl Fn(&T) -> &Vec<f64>) -> Vec<f64> {
    let len = rows.first().map_or(0, |r| f(r).len());
    (0..len)
        .map(|i| rows.iter().map(|r| f(r)[i]).sum::<f64>() / rows.len() as f64)
        .collect()
}

fn mean_of<T>(rows: &[&T], f: impl Fn(&T) -> f64) -> f64 {
    rows.iter().map(|r| f(r)).sum::<f64>() / rows.len() as f64
}

/// Averages per-pair results by (method, bits, seed), in method, bit then seed order: one row
/// per seed of each randomised method (`seeds` holds that seed), one per deterministic method.
pub fn summarise_per_seed(results: &[PairResult]) -> Vec<Summary> {
    let mut groups: BTreeMap<(MethodKind, usize, Option<u64>), Vec<&PairResult>> = BTreeMap::new();
    for r in results {
        groups
            .entry((r.method, r.bits, r.seed))
            .or_default()
            .push(r);
    }
    groups
        .into_iter()
        .map(|((method, bits, seed), rows)| Summary {
            method,
            bits,
            pairs: rows.len(),
            cmc: mean_vec(&rows, |r| &r.cmc),
            cmc_curve: mean_vec(&rows, |r| &r.cmc_curve),
            errors: mean_vec(&rows, |r| &r.errors),
            fig5: mean_of(&rows, |r| r.fig5),
            fig5_lowest_index: mean_of(&rows, |r| r.fig5_lowest_index as f64),
            bytes_per_vertex: method.bytes_per_vertex(bits),
            match_seconds: mean_of(&rows, |r| r.match_seconds),
            seeds: seed.into_iter().collect(),
        })
        .collect()
}

/// Averages per-pair results by (method, bits), in method then bit order: each metric is the
/// mean over the seeds of the per-seed means over the test pairs ([`summarise_per_seed`]; every
/// seed has the same pairs, so this is also the mean over all (seed, pair) rows). `pairs` is the
/// number of test pairs (per seed). With one seed per method these are the per-seed rows.
pub fn summarise(results: &[PairResult]) -> Vec<Summary> {
    summarise_seeds(&summarise_per_seed(results))
}

/// [`summarise`] from the per-seed rows of [`summarise_per_seed`].
fn summarise_seeds(per_seed: &[Summary]) -> Vec<Summary> {
    let mut groups: BTreeMap<(MethodKind, usize), Vec<&Summary>> = BTreeMap::new();
    for s in per_seed {
        groups.entry((s.method, s.bits)).or_default().push(s);
    }
    groups
        .into_iter()
        .map(|((method, bits), rows)| Summary {
            method,
            bits,
            pairs: rows.iter().map(|r| r.pairs).max().unwrap_or(0),
            cmc: mean_vec(&rows, |r| &r.cmc),
            cmc_curve: mean_vec(&rows, |r| &r.cmc_curve),
            errors: mean_vec(&rows, |r| &r.errors),
            fig5: mean_of(&rows, |r| r.fig5),
            fig5_lowest_index: mean_of(&rows, |r| r.fig5_lowest_index),
            bytes_per_vertex: method.bytes_per_vertex(bits),
            match_seconds: mean_of(&rows, |r| r.match_seconds),
            seeds: rows.iter().flat_map(|r| r.seeds.iter().copied()).collect(),
        })
        .collect()
}

/// The seed-spread table of a multi-seed run: per method and width, the mean over seeds and
/// the min–max of the per-seed values of top-1, hit@1%, hit@5% and Fig5 (`per_seed` as from
/// [`summarise_per_seed`]).
pub fn markdown_seeds(per_seed: &[Summary]) -> String {
    let mut groups: BTreeMap<(MethodKind, usize), Vec<&Summary>> = BTreeMap::new();
    for s in per_seed {
        groups.entry((s.method, s.bits)).or_default().push(s);
    }
    let mut seeds: Vec<u64> = per_seed.iter().flat_map(|s| s.seeds.clone()).collect();
    seeds.sort_unstable();
    seeds.dedup();
    let mut md = String::new();
    let _ = writeln!(
        md,
        "### Over seeds {}: mean (min–max of the per-seed means)\n",
        seeds
            .iter()
            .map(u64::to_string)
            .collect::<Vec<_>>()
            .join(", ")
    );
    let _ = writeln!(
        md,
        "| method | seeds | top-1 % | hit@1% | hit@5% | Fig5 (of 100) |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|");
    for ((method, bits), rows) in groups {
        let name = if method.is_binary() {
            format!("{}-{bits}", method.name())
        } else {
            format!("{} (f32x100)", method.name())
        };
        let seeds = if method.is_binary() {
            rows.len().to_string()
        } else {
            "— (deterministic)".into()
        };
        let _ = write!(md, "| {name} | {seeds} |");
        let cells: [&dyn Fn(&Summary) -> f64; 4] = [
            &|s| 100.0 * s.cmc[0],
            &|s| 100.0 * s.cmc[2],
            &|s| 100.0 * s.cmc[3],
            &|s| s.fig5,
        ];
        for f in cells {
            let v: Vec<f64> = rows.iter().map(|s| f(s)).collect();
            let mean = v.iter().sum::<f64>() / v.len() as f64;
            let (lo, hi) = v
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), x| {
                    (l.min(*x), h.max(*x))
                });
            if v.len() > 1 {
                let _ = write!(md, " {mean:.1} ({lo:.1}–{hi:.1}) |");
            } else {
                let _ = write!(md, " {mean:.1} |");
            }
        }
        md.push('\n');
    }
    md
}

fn label(s: &Summary) -> String {
    if s.method.is_binary() {
        format!("{}-{}", s.method.name(), s.bits)
    } else {
        format!("{} (f32x100)", s.method.name())
    }
}

/// The git commit this binary was built from (`+dirty` with uncommitted edits to tracked files;
/// `unknown` outside a git checkout), recorded by the build script.
pub const COMMIT: &str = env!("LBSSD_GIT_COMMIT");

/// One line naming where a results table came from: the lbssd version and [`COMMIT`], the CPU
/// and SIMD level ([`crate::encoding::isa::describe`]), the matching backend
/// ([`crate::encoding::fastmatch::Backend::detect`]) and the dense kernels (faer's, built for
/// AVX2 + FMA at most: its AVX-512 kernels need its `nightly` feature, which lbssd does not
/// enable). What is reproducible across machines: `docs/results/reproducibility.md`.
pub fn provenance() -> String {
    format!(
        "Produced by lbssd {} (commit {COMMIT}) on {}; matching backend {}; dense kernels faer \
         (AVX2 + FMA at most).",
        env!("CARGO_PKG_VERSION"),
        crate::encoding::isa::describe(),
        crate::encoding::fastmatch::Backend::detect().name()
    )
}

/// The markdown summary table: one row per method and width.
pub fn markdown(title: &str, summaries: &[Summary]) -> String {
    let mut md = String::new();
    let _ = writeln!(md, "## {title}\n");
    let _ = writeln!(
        md,
        "| method | bytes/vertex | top-1 % | hit@0.1% | hit@1% | hit@5% | hit@10% | hit@25% | Fig5 (of 100) | error<5% | match s | Fig5 lowest-index |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|---|---|");
    let at = error_thresholds()
        .iter()
        .position(|t| (*t - 0.05).abs() < 1e-9)
        .unwrap_or(0);
    for s in summaries {
        let _ = write!(md, "| {} | {} |", label(s), s.bytes_per_vertex);
        for v in &s.cmc {
            let _ = write!(md, " {:.1} |", 100.0 * v);
        }
        let _ = writeln!(
            md,
            " {:.1} | {:.1} | {:.4} | {:.1} |",
            s.fig5,
            100.0 * s.errors.get(at).copied().unwrap_or(0.0),
            s.match_seconds,
            s.fig5_lowest_index
        );
    }
    md
}

fn csv_per_pair(results: &[PairResult]) -> String {
    let mut out = String::from("method,bits,shape_a,shape_b");
    for p in CMC_PERCENTS {
        let _ = write!(out, ",hit_at_{p}pct");
    }
    out.push_str(",fig5,match_seconds,fig5_lowest_index,seed\n");
    for r in results {
        let _ = write!(
            out,
            "{},{},{},{}",
            r.method.name(),
            r.bits,
            r.pair.0,
            r.pair.1
        );
        for v in &r.cmc {
            let _ = write!(out, ",{v:.6}");
        }
        let _ = writeln!(
            out,
            ",{:.3},{:.6},{},{}",
            r.fig5,
            r.match_seconds,
            r.fig5_lowest_index,
            r.seed.map_or(String::new(), |s| s.to_string())
        );
    }
    out
}

/// One summary CSV row after `lead` (the leading columns, comma-terminated).
fn csv_summary_row(out: &mut String, lead: &str, s: &Summary) {
    let _ = write!(
        out,
        "{},{},{lead}{},{}",
        s.method.name(),
        s.bits,
        s.pairs,
        s.bytes_per_vertex
    );
    for v in &s.cmc {
        let _ = write!(out, ",{v:.6}");
    }
    let _ = writeln!(
        out,
        ",{:.3},{:.6},{:.3}",
        s.fig5, s.match_seconds, s.fig5_lowest_index
    );
}

fn csv_header(lead: &str) -> String {
    let mut out = format!("method,bits,{lead}pairs,bytes_per_vertex");
    for p in CMC_PERCENTS {
        let _ = write!(out, ",hit_at_{p}pct");
    }
    out.push_str(",fig5,match_seconds,fig5_lowest_index\n");
    out
}

fn csv_summary(summaries: &[Summary]) -> String {
    let mut out = csv_header("");
    for s in summaries {
        csv_summary_row(&mut out, "", s);
    }
    out
}

/// The per-seed CSV of a multi-seed run: the summary columns with `seed` third; for each
/// randomised method and width one row per seed, then a `mean` row (the [`summarise`] values);
/// deterministic methods one row with an empty seed.
fn csv_seeds(per_seed: &[Summary], means: &[Summary]) -> String {
    let mut out = csv_header("seed,");
    for m in means {
        for s in per_seed
            .iter()
            .filter(|s| s.method == m.method && s.bits == m.bits)
        {
            let seed = s.seeds.first().map_or(String::new(), |v| v.to_string());
            csv_summary_row(&mut out, &format!("{seed},"), s);
        }
        if m.method.is_binary() {
            csv_summary_row(&mut out, "mean,", m);
        }
    }
    out
}

const COLORS: [RGBColor; 6] = [
    RGBColor(214, 39, 40),
    RGBColor(31, 119, 180),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(127, 127, 127),
];

fn color_of(m: MethodKind) -> RGBColor {
    let i = MethodKind::ALL.iter().position(|x| *x == m).unwrap_or(0);
    COLORS[i % COLORS.len()]
}

/// Renders one line chart to an SVG string.
fn chart(
    title: &str,
    x_label: &str,
    y_label: &str,
    x: &[f64],
    series: &[(String, RGBColor, Vec<f64>)],
) -> Result<String, String> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (640, 420)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let x_max = x.last().copied().unwrap_or(1.0);
        let mut c = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(36)
            .y_label_area_size(48)
            .build_cartesian_2d(0.0..x_max, 0.0..100.0)
            .map_err(|e| e.to_string())?;
        c.configure_mesh()
            .x_desc(x_label)
            .y_desc(y_label)
            .draw()
            .map_err(|e| e.to_string())?;
        for (name, color, ys) in series {
            let color = *color;
            c.draw_series(LineSeries::new(
                x.iter().zip(ys).map(|(a, b)| (*a, 100.0 * b)),
                color.stroke_width(2),
            ))
            .map_err(|e| e.to_string())?
            .label(name.clone())
            .legend(move |(lx, ly)| {
                PathElement::new([(lx, ly), (lx + 18, ly)], color.stroke_width(2))
            });
        }
        c.configure_series_labels()
            .position(SeriesLabelPosition::LowerRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(|e| e.to_string())?;
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(svg)
}

/// Files written by [`write_report`].
#[derive(Clone, Debug, Default)]
pub struct ReportFiles {
    /// All paths written, in order.
    pub paths: Vec<PathBuf>,
}

fn write_text(
    tx: &mut Transaction,
    path: &Path,
    text: &str,
    files: &mut ReportFiles,
) -> std::io::Result<()> {
    tx.write_bytes(path, text.as_bytes())?;
    files.paths.push(path.to_path_buf());
    Ok(())
}

/// Writes `<dir>/<stem>_pairs.csv`, `<stem>_summary.csv`, `<stem>.md`, and per bit count
/// `<stem>_cmc_<r>.svg` and `<stem>_errors_<r>.svg` (real-valued methods appear in every plot as
/// references). `preamble` goes at the top of the markdown (the command that produced it, …).
///
/// CSV columns: `method`, `bits` (0 for real-valued methods), then in `_pairs.csv` `shape_a`,
/// `shape_b` and in `_summary.csv` `pairs` (test pairs averaged) and `bytes_per_vertex`; then
/// `hit_at_<p>pct` for each of [`CMC_PERCENTS`] (fractions), `fig5` (of 100, ties expected),
/// `match_seconds`, `fig5_lowest_index`; `_pairs.csv` ends with `seed` ([`PairResult::seed`],
/// empty for deterministic methods).
///
/// When the results hold more than one seed ([`super::runner::run_benchmark`] with
/// `seeds > 1`), `_summary.csv`, the markdown table and the plots give the **mean over seeds**
/// ([`summarise`]); `<stem>_seeds.csv` (the summary columns with `seed` after `bits`: one row per
/// seed, then a `mean` row) is added, and the markdown gets the min–max table of
/// [`markdown_seeds`].
///
/// All files appear together or none does (a [`Transaction`]).
///
/// # Errors
/// The I/O error of the first file that could not be written, or a plotting error as
/// `io::ErrorKind::Other`.
pub fn write_report(
    dir: &Path,
    stem: &str,
    title: &str,
    preamble: &str,
    results: &[PairResult],
) -> std::io::Result<ReportFiles> {
    let mut tx = Transaction::new();
    let files = stage_report(&mut tx, dir, stem, title, preamble, results)?;
    tx.commit()?;
    Ok(files)
}

/// [`write_report`] staged in `tx` (creating `dir` through it): the files appear when `tx` is
/// committed.
///
/// # Errors
/// As [`write_report`].
pub fn stage_report(
    tx: &mut Transaction,
    dir: &Path,
    stem: &str,
    title: &str,
    preamble: &str,
    results: &[PairResult],
) -> std::io::Result<ReportFiles> {
    stage_report_with(tx, dir, stem, (title, preamble), results, &[])
}

/// [`stage_report`] plus the map rows of [`super::runner::Benchmark::maps`]:
/// `<stem>_maps.csv`, `<stem>_maps_summary.csv` and a "Maps" section at the end of the markdown
/// ([`super::map_report::stage_maps`]). Without map rows it is [`stage_report`] exactly.
///
/// # Errors
/// As [`write_report`].
pub fn stage_report_with(
    tx: &mut Transaction,
    dir: &Path,
    stem: &str,
    (title, preamble): (&str, &str),
    results: &[PairResult],
    maps: &[super::map_eval::MapResult],
) -> std::io::Result<ReportFiles> {
    tx.create_dir_all(dir)?;
    let per_seed = summarise_per_seed(results);
    let summaries = summarise_seeds(&per_seed);
    let multi_seed = summaries.iter().any(|s| s.seeds.len() > 1);
    let mut files = ReportFiles::default();
    write_text(
        tx,
        &dir.join(format!("{stem}_pairs.csv")),
        &csv_per_pair(results),
        &mut files,
    )?;
    write_text(
        tx,
        &dir.join(format!("{stem}_summary.csv")),
        &csv_summary(&summaries),
        &mut files,
    )?;
    let mut md = format!(
        "{preamble}\n\n{}\n\n{}",
        provenance(),
        markdown(title, &summaries)
    );
    if multi_seed {
        write_text(
            tx,
            &dir.join(format!("{stem}_seeds.csv")),
            &csv_seeds(&per_seed, &summaries),
            &mut files,
        )?;
        let _ = write!(
            md,
            "\nEach randomised method's row above is the mean over seeds (and the test pairs); \
             so are the plots below. Per seed: `{stem}_seeds.csv`.\n\n{}",
            markdown_seeds(&per_seed)
        );
    }
    let mut widths: Vec<usize> = summaries
        .iter()
        .filter(|s| s.bits > 0)
        .map(|s| s.bits)
        .collect();
    widths.sort_unstable();
    widths.dedup();
    let cmc_x: Vec<f64> = (0..=50).map(|i| i as f64 * 0.5).collect();
    let err_x = error_thresholds();
    for r in widths {
        let chosen: Vec<&Summary> = summaries
            .iter()
            .filter(|s| s.bits == r || s.bits == 0)
            .collect();
        let cmc: Vec<(String, RGBColor, Vec<f64>)> = chosen
            .iter()
            .map(|s| (label(s), color_of(s.method), s.cmc_curve.clone()))
            .collect();
        let svg = chart(
            &format!("{title}: CMC, {r} bits"),
            "% of candidates",
            "hit rate (%)",
            &cmc_x,
            &cmc,
        )
        .map_err(std::io::Error::other)?;
        let name = format!("{stem}_cmc_{r}.svg");
        write_text(tx, &dir.join(&name), &svg, &mut files)?;
        let errs: Vec<(String, RGBColor, Vec<f64>)> = chosen
            .iter()
            .map(|s| (label(s), color_of(s.method), s.errors.clone()))
            .collect();
        let x: Vec<f64> = err_x.iter().map(|e| e * 100.0).collect();
        let svg = chart(
            &format!("{title}: geodesic error of top-1 matches, {r} bits"),
            "geodesic error (% of diameter)",
            "% of matches",
            &x,
            &errs,
        )
        .map_err(std::io::Error::other)?;
        let ename = format!("{stem}_errors_{r}.svg");
        write_text(tx, &dir.join(&ename), &svg, &mut files)?;
        let _ = writeln!(md, "\n![CMC {r} bits]({name}) ![errors {r} bits]({ename})");
    }
    let (map_files, map_md) = super::map_report::stage_maps(tx, dir, stem, maps, results)?;
    files.paths.extend(map_files);
    md.push_str(&map_md);
    write_text(tx, &dir.join(format!("{stem}.md")), &md, &mut files)?;
    Ok(files)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn result(method: MethodKind, bits: usize, hit: f64) -> PairResult {
        PairResult {
            method,
            bits,
            pair: ("a".into(), "b".into()),
            cmc: vec![hit; CMC_PERCENTS.len()],
            cmc_curve: vec![hit; 51],
            errors: vec![hit; error_thresholds().len()],
            fig5: hit * 100.0,
            fig5_lowest_index: (hit * 100.0) as usize,
            match_seconds: 0.01,
            seed: method.is_binary().then_some(1),
        }
    }

    #[test]
    fn summaries_average_pairs_and_reports_are_written() {
        let rs = vec![
            result(MethodKind::Lbssd, 32, 0.5),
            result(MethodKind::Lbssd, 32, 0.7),
            result(MethodKind::WksLsh, 32, 0.3),
            result(MethodKind::Wks, 0, 0.4),
        ];
        // Regression: widths of several methods are plotted once each.
        let mut two = rs.clone();
        two.push(result(MethodKind::HksLsh, 32, 0.2));
        let dir2 = std::env::temp_dir().join(format!("lbssd-report2-{}", std::process::id()));
        assert_eq!(
            write_report(&dir2, "y", "T", "", &two).unwrap().paths.len(),
            5
        );
        std::fs::remove_dir_all(&dir2).ok();
        let s = summarise(&rs);
        assert_eq!(s.len(), 3);
        assert_eq!(s[0].method, MethodKind::Lbssd);
        assert!((s[0].cmc[0] - 0.6).abs() < 1e-12);
        assert_eq!(s[0].fig5, 60.0);
        assert_eq!(s[0].bytes_per_vertex, 4);
        let md = markdown("t", &s);
        assert!(md.contains("| lbssd-32 | 4 | 60.0 |"), "{md}");
        let dir = std::env::temp_dir().join(format!("lbssd-report-{}", std::process::id()));
        let files = write_report(&dir, "x", "Test", "preamble", &rs).unwrap();
        assert_eq!(files.paths.len(), 5);
        let svg = std::fs::read_to_string(dir.join("x_cmc_32.svg")).unwrap();
        assert!(svg.starts_with("<svg") && svg.contains("lbssd-32") && svg.contains("polyline"));
        // The table names its commit, CPU and matching backend.
        let md = std::fs::read_to_string(dir.join("x.md")).unwrap();
        let line = md
            .lines()
            .find(|l| l.starts_with("Produced by lbssd"))
            .unwrap();
        assert!(line.contains(&format!("(commit {COMMIT})")), "{line}");
        assert!(line.contains(&crate::encoding::isa::describe()), "{line}");
        assert!(
            line.contains(crate::encoding::fastmatch::Backend::detect().name()),
            "{line}"
        );
        assert!(!COMMIT.is_empty());
        std::fs::remove_dir_all(&dir).ok();
    }
}
