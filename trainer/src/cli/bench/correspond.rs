//! `lbssd bench correspond`: `lbssd correspond` next to pyFM's full pipeline
//! (`scripts/bench_correspond.py`: WKS descriptors, functional map fit with its orientation term,
//! ZoomOut) on a protocol's test pairs. Both sides read the same mesh files (the protocol's test
//! shapes written out as OFF, TOSCA's decimated), start from the mesh (spectra included), and
//! are scored with the same geodesic metric ([`crate::evaluation::map_eval::score_map`] on the
//! evaluation samples of `lbssd eval`); the two alternate pair by pair so that a slow phase of
//! the machine hits both.

use super::{BenchError, Record, Table};
use crate::cli::correspond::{run as correspond_run, CorrespondJob};
use crate::evaluation::dataset::Dataset;
use crate::evaluation::geodesics::eval_geodesics;
use crate::evaluation::map_eval::{score_map, MapScores};
use crate::evaluation::mapping::CorrespondParams;
use crate::evaluation::protocol::Protocol;
use crate::formats::mesh::write_off;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

/// Options of `lbssd bench correspond`.
#[derive(Clone, Debug)]
pub struct CorrespondBenchOptions {
    /// The data root.
    pub data: PathBuf,
    /// The protocol whose test pairs are run.
    pub dataset: Protocol,
    /// LBSSD models (one row each).
    pub models: Vec<PathBuf>,
    /// At most this many test pairs (in the protocol's order).
    pub pairs: Option<usize>,
    /// The protocol's spectrum cache (for loading the split; both sides compute their own
    /// spectra from the mesh files).
    pub cache: PathBuf,
    /// Scratch folder for the meshes and maps.
    pub out: PathBuf,
    /// A Python with `pyfmaps` (None: pyFM not run).
    pub python: Option<PathBuf>,
    /// The peer script.
    pub script: PathBuf,
}

fn load1() -> f64 {
    super::load_average()[0]
}

fn read_map(path: &Path, n: usize, m: usize) -> Result<Vec<u32>, BenchError> {
    let text = std::fs::read_to_string(path).map_err(BenchError::io(path))?;
    let map: Vec<u32> = text
        .lines()
        .map(|l| l.trim().parse::<u32>())
        .collect::<Result<_, _>>()
        .map_err(|e| BenchError::Peer(format!("{}: {e}", path.display())))?;
    if map.len() != n || map.iter().any(|&j| j as usize >= m) {
        return Err(BenchError::Peer(format!(
            "{}: {} lines (expected {n}) or an index ≥ {m}",
            path.display(),
            map.len()
        )));
    }
    Ok(map)
}

/// One side's results over the pairs.
#[derive(Default)]
struct Side {
    scores: Vec<MapScores>,
    mirrored: usize,
    seconds: Vec<f64>,
}

/// Runs the benchmark; returns the Markdown table and one record per (side, pair).
///
/// # Errors
/// [`BenchError`] for unreadable data, a failing side, or a peer map of the wrong size.
pub fn run(
    opts: &CorrespondBenchOptions,
    log: &mut dyn FnMut(&str),
) -> Result<(String, Vec<Record>), BenchError> {
    let ds = Dataset::open(&opts.data).map_err(|e| BenchError::Job(e.into()))?;
    let split = opts
        .dataset
        .split(&ds, Some(&opts.cache))
        .map_err(|e| BenchError::Job(e.into()))?;
    let pairs: Vec<(usize, usize)> = split
        .pairs
        .iter()
        .copied()
        .take(opts.pairs.unwrap_or(usize::MAX))
        .collect();
    let meshes = opts.out.join("meshes");
    let maps = opts.out.join("maps");
    for d in [&meshes, &maps] {
        std::fs::create_dir_all(d).map_err(BenchError::io(d))?;
    }
    let files: Vec<PathBuf> = split
        .test
        .iter()
        .map(|p| {
            let f = meshes.join(format!("{}.off", p.name));
            write_off(&f, &p.mesh)?;
            Ok(f)
        })
        .collect::<Result<_, BenchError>>()?;
    log("evaluation geodesics of the test shapes");
    let geo = eval_geodesics(&split.test, 1000).map_err(|e| BenchError::Job(e.into()))?;
    let mut sides: Vec<(String, Side)> = opts
        .models
        .iter()
        .map(|m| {
            let stem = m
                .file_stem()
                .map_or("model".into(), |s| s.to_string_lossy().into_owned());
            (format!("lbssd correspond ({stem})"), Side::default())
        })
        .collect();
    let peer = opts.python.is_some();
    if peer {
        sides.push((
            "pyFM (WKS + orientation term + ZoomOut)".into(),
            Side::default(),
        ));
    }
    let mut records = Vec::new();
    let load_start = load1();
    for &(i, j) in &pairs {
        crate::geometry::interrupt::check()?;
        let (a, b) = (&split.test[i], &split.test[j]);
        let case = format!("{} {}", a.name, b.name);
        for (k, model) in opts.models.iter().enumerate() {
            let out = maps.join(format!("lbssd{k}-{}-{}.txt", a.name, b.name));
            let job = CorrespondJob {
                model,
                shapes: [&files[i], &files[j]],
                spectra: [None, None],
                output: &out,
                ply: None,
                params: CorrespondParams::default(),
            };
            let t = Instant::now();
            let r = correspond_run(&job)?;
            let secs = t.elapsed().as_secs_f64();
            let s = score_map(&r.map, &geo[j], &geo[j].samples);
            let side = &mut sides[k].1;
            side.scores.push(s);
            side.mirrored += usize::from(r.orientation.is_mirrored());
            side.seconds.push(secs);
            records.push(record(&sides[k].0, &case, secs, &s));
            log(&format!(
                "{case}: {} {:.4} of the diameter, {secs:.2} s",
                sides[k].0, s.mean_error
            ));
        }
        if let Some(py) = &opts.python {
            let out = maps.join(format!("pyfm-{}-{}.txt", a.name, b.name));
            let output = Command::new(py)
                .arg(&opts.script)
                .arg(&files[i])
                .arg(&files[j])
                .arg(&out)
                .output()
                .map_err(BenchError::io(py))?;
            if !output.status.success() {
                return Err(BenchError::Peer(format!(
                    "{case}: {}",
                    String::from_utf8_lossy(&output.stderr)
                )));
            }
            let stdout = String::from_utf8_lossy(&output.stdout);
            let secs: f64 = stdout
                .lines()
                .find_map(|l| l.strip_prefix("seconds ")?.trim().parse().ok())
                .ok_or_else(|| BenchError::Peer(format!("{case}: no seconds in {stdout:?}")))?;
            let map = read_map(&out, a.mesh.vertices.len(), b.mesh.vertices.len())?;
            let s = score_map(&map, &geo[j], &geo[j].samples);
            let o = crate::geometry::refine::map_orientation(&a.mesh, &b.mesh, &map);
            let last = sides.len() - 1;
            let side = &mut sides[last].1;
            side.scores.push(s);
            side.mirrored += usize::from(o.is_mirrored());
            side.seconds.push(secs);
            records.push(record(&sides[last].0, &case, secs, &s));
            log(&format!(
                "{case}: pyFM {:.4} of the diameter, {secs:.2} s",
                s.mean_error
            ));
        }
    }
    let load_end = load1();
    let mut t = Table::new(&[
        "side",
        "pairs",
        "mean error / diameter",
        "mean error / √area",
        "within 5%",
        "failure rate",
        "mirrored",
        "s per pair (median)",
        "s per pair (mean)",
    ]);
    let median = |v: &[f64]| {
        let mut v = v.to_vec();
        v.sort_by(f64::total_cmp);
        if v.is_empty() {
            f64::NAN
        } else if v.len() % 2 == 1 {
            v[v.len() / 2]
        } else {
            (v[v.len() / 2 - 1] + v[v.len() / 2]) / 2.0
        }
    };
    for (name, side) in &sides {
        let n = side.scores.len().max(1) as f64;
        let mean = |f: &dyn Fn(&MapScores) -> f64| side.scores.iter().map(f).sum::<f64>() / n;
        t.row(vec![
            name.clone(),
            side.scores.len().to_string(),
            format!("{:.4}", mean(&|s| s.mean_error)),
            format!("{:.4}", mean(&|s| s.mean_error_area)),
            format!("{:.1}", 100.0 * mean(&|s| s.within_5)),
            format!(
                "{:.1}% ({} of {})",
                100.0 * mean(&|s| f64::from(u8::from(s.failed()))),
                side.scores.iter().filter(|s| s.failed()).count(),
                side.scores.len()
            ),
            side.mirrored.to_string(),
            format!("{:.2}", median(&side.seconds)),
            format!("{:.2}", side.seconds.iter().sum::<f64>() / n),
        ]);
    }
    let mut md = format!(
        "### `lbssd correspond` vs pyFM, {} ({} pairs; load average {load_start:.1} → {load_end:.1})\n\n",
        opts.dataset.title(),
        pairs.len()
    );
    md.push_str(&t.markdown());
    if peer && !opts.models.is_empty() {
        let py = median(&sides[sides.len() - 1].1.seconds);
        for (name, side) in &sides[..sides.len() - 1] {
            md.push_str(&format!(
                "\n{name}: {:.1}× faster than pyFM per pair (medians).\n",
                py / median(&side.seconds)
            ));
        }
    }
    Ok((md, records))
}

fn record(side: &str, case: &str, seconds: f64, s: &MapScores) -> Record {
    Record {
        section: "correspond",
        case: case.to_string(),
        implementation: side.replace(',', ";"),
        threads: 2,
        seconds,
        rate: s.mean_error,
        unit: "mean error / diameter",
        note: format!(
            "sqrt-area error {:.4}; within 5% {:.3}; failed {}",
            s.mean_error_area,
            s.within_5,
            u8::from(s.failed())
        ),
        load: load1(),
    }
}
