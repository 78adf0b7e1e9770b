//! `lbssd bench encode`: vertices/s of the batched encoder ([`crate::encoding::batch`]) for the
//! paper's 150-100-80-64 network on 300 eigenpairs, next to the core's per-vertex encoder (the
//! microcontroller's code, run on the host) and a numpy peer (`scripts/bench_encode.py`), and
//! descriptor formation per shape end to end (spectrum + encode) next to scipy's `eigsh` + the
//! numpy encoder and the paper's 8.75 s.
//!
//! The model is untrained (random weights, z-scored inputs): encoding cost does not depend on
//! the weights' values.

use super::{best_of, peer_number, run_python, si, BenchError, Record, Table};
use crate::encoding::batch::BatchEncoder;
use crate::encoding::codes::Codes;
use crate::learning::model::TrainedModel;
use crate::learning::nn::{Act, Mlp};
use faer::{Mat, MatRef};
use lbssd_core::SplitMix64 as SplitMix;
use std::path::PathBuf;

/// What `lbssd bench encode` runs.
#[derive(Clone, Debug, PartialEq)]
pub struct EncodeOptions {
    /// Vertices of the synthetic throughput test.
    pub vertices: usize,
    /// Thread counts (0 = one per core).
    pub threads: Vec<usize>,
    /// Timed runs per figure (the best is kept).
    pub repeat: usize,
    /// A Python with numpy and scipy for the peers; `None` skips them.
    pub python: Option<PathBuf>,
    /// Meshes for descriptor formation per shape; empty = SCAPE mesh018 when the data is there.
    pub meshes: Vec<PathBuf>,
    /// Run descriptor formation per shape.
    pub shapes: bool,
}

impl Default for EncodeOptions {
    fn default() -> Self {
        EncodeOptions {
            vertices: 100_000,
            threads: vec![1, 0],
            repeat: 3,
            python: None,
            meshes: Vec::new(),
            shapes: true,
        }
    }
}

/// The paper's network on `s = 300` eigenpairs with a spline over `[0, lambda_max]`.
pub fn paper_model(lambda_max: f64, seed: u64) -> TrainedModel {
    let m = 150usize;
    let spacing = (lambda_max as f32).max(1e-3) / (m as f32 - 3.0);
    TrainedModel {
        eigenpairs: 300,
        spline: lbssd_core::SplineTable {
            bases: m as u16,
            origin: -3.0 * spacing,
            spacing,
        },
        zscore: Some((vec![0.08; m], vec![14.0; m])),
        wks_energies: None,
        mlp: Mlp::new(&[m, 100, 80, 64], Act::Tanh, seed),
    }
}

fn bits_of(c: &Codes) -> Vec<u8> {
    c.to_bytes()[20..].to_vec()
}

/// Runs the benchmark; returns the Markdown report and the records.
///
/// # Errors
/// [`BenchError`].
pub fn run(
    opts: &EncodeOptions,
    log: &mut dyn FnMut(&str),
) -> Result<(String, Vec<Record>), BenchError> {
    let n = opts.vertices.max(1);
    let s = 300;
    log(&format!("encode: {n} random vertices x {s} eigenpairs"));
    let mut rng = SplitMix(8);
    let values: Vec<f64> = (0..s).map(|k| 4.6 + 12.2 * k as f64).collect();
    let vectors = Mat::from_fn(n, s, |_, _| rng.normal() * 0.02);
    let model = paper_model(values[s - 3], 3);
    let bytes = model.to_bytes()?;
    let enc = BatchEncoder::from_bytes(&bytes)?;
    let mut table = Table::new(&[
        "encoder",
        "threads",
        "vertices",
        "seconds",
        "vertices/s",
        "vs 1st thread count",
    ]);
    // Each encoder's rate at the first thread count: the scaling column's reference.
    let mut first_rate: std::collections::HashMap<String, f64> = Default::default();
    let mut records = Vec::new();
    let mut fast_codes = None;
    let mut exact_codes = None;
    let mut push =
        |table: &mut Table, who: &str, t: usize, count: usize, secs: f64, note: String| {
            let rate = count as f64 / secs;
            let first = *first_rate.entry(who.to_string()).or_insert(rate);
            table.row(vec![
                who.to_string(),
                t.to_string(),
                count.to_string(),
                format!("{secs:.3}"),
                si(rate),
                format!("{:.2}×", rate / first),
            ]);
            records.push(Record {
                section: "encode",
                case: format!("150-100-80-64 s=300, {count} vertices"),
                implementation: who.to_string(),
                threads: t,
                seconds: secs,
                rate: count as f64 / secs,
                unit: "vertices/s",
                note,
                load: super::load_average()[0],
            });
        };
    // The core encodes one vertex at a time; a tenth of the vertices is enough to time it.
    let n_core = (n / 10).max(1);
    let core_rows = vectors.as_ref().subrows(0, n_core);
    for &threads in &opts.threads {
        let t = if threads == 0 {
            super::num_cores()
        } else {
            threads
        };
        log(&format!("encode: {t} threads"));
        let pool = rayon::ThreadPoolBuilder::new().num_threads(t).build()?;
        let (secs, codes) =
            pool.install(|| best_of(opts.repeat, || enc.encode(&values, vectors.as_ref())));
        push(
            &mut table,
            "lbssd batched (f32 GEMM)",
            t,
            n,
            secs,
            String::new(),
        );
        fast_codes = Some(codes?);
        let (secs, codes) = pool.install(|| {
            best_of(opts.repeat.min(2), || {
                Codes::encode_exact(&bytes, &values, core_rows)
            })
        });
        push(
            &mut table,
            "lbssd_core per vertex",
            t,
            n_core,
            secs,
            String::new(),
        );
        exact_codes = Some(codes?);
        if let Some(py) = &opts.python {
            let out = run_python(
                py,
                &super::scripts_dir().join("bench_encode.py"),
                &[n, s, 150, 100, 80, 64, opts.repeat].map(|v| v.to_string()),
                t,
            )?;
            let secs = peer_number(&out, "numpy_seconds")?;
            push(
                &mut table,
                "numpy (dense B, BLAS)",
                t,
                n,
                secs,
                out.trim().to_string(),
            );
        }
    }
    let mut md = String::from(
        "Encoding, the 150-100-80-64 network on 300 eigenpairs (random weights and spectrum); \
         best of the runs.\n\n",
    );
    md.push_str(&table.markdown());
    if let (Some(f), Some(e)) = (&fast_codes, &exact_codes) {
        let fb = bits_of(f);
        let eb = bits_of(e);
        let differing: u32 = fb.iter().zip(&eb).map(|(a, b)| (a ^ b).count_ones()).sum();
        let total = eb.len() * 8;
        md.push_str(&format!(
            "\nBatched vs core bits on the first {n_core} vertices: {:.4}% agree ({differing} of \
             {total} differ).\n",
            100.0 * (1.0 - f64::from(differing) / total as f64)
        ));
    }
    md.push_str(&format!("{}.\n\n", super::load_line()));
    let (md2, rec2) = per_shape(opts, log)?;
    md.push_str(&md2);
    records.extend(rec2);
    Ok((md, records))
}

/// Descriptor formation per shape: spectrum (operators + 300 eigenpairs, one thread, as
/// `lbssd spectrum`) + batched encode (all cores), next to scipy eigsh + the numpy encoder.
fn per_shape(
    opts: &EncodeOptions,
    log: &mut dyn FnMut(&str),
) -> Result<(String, Vec<Record>), BenchError> {
    if !opts.shapes {
        return Ok((String::new(), Vec::new()));
    }
    let meshes: Vec<PathBuf> = if opts.meshes.is_empty() {
        match super::data_root() {
            Some(root) => vec![root.join("scape/Meshes/mesh018.off")],
            None => {
                return Ok((
                    "Descriptor formation per shape: skipped (no data: set LBSSD_DATA or put \
                     SCAPE under ../shared/data).\n"
                        .into(),
                    Vec::new(),
                ))
            }
        }
    } else {
        opts.meshes.clone()
    };
    let mut table = Table::new(&[
        "mesh",
        "#V",
        "lbssd spectrum (s)",
        "lbssd encode (s)",
        "lbssd total (s)",
        "scipy eigsh (s)",
        "numpy encode (s)",
        "peer total (s)",
        "paper (s)",
    ]);
    let mut records = Vec::new();
    for path in &meshes {
        crate::geometry::interrupt::check()?;
        log(&format!(
            "encode: descriptor formation for {}",
            path.display()
        ));
        let mesh = crate::geometry::mesh::read(path)?.mesh;
        let nv = mesh.vertices.len();
        let load = super::load_average()[0];
        let params = crate::geometry::eigen::EigenParams {
            k: 300,
            ..Default::default()
        };
        let t0 = std::time::Instant::now();
        let c = crate::geometry::spectrum::compute(&mesh, &params).map_err(|source| {
            crate::cli::error::JobError::Compute {
                path: path.clone(),
                source,
            }
        })?;
        let spectrum_secs = t0.elapsed().as_secs_f64();
        let values = &c.record.values;
        let model = paper_model(values[values.len().saturating_sub(3)], 3);
        let bytes = model.to_bytes()?;
        let t1 = std::time::Instant::now();
        let enc = BatchEncoder::from_bytes(&bytes)?;
        let vectors: MatRef<'_, f64> = c.record.vectors.as_ref();
        enc.encode(values, vectors)?;
        let encode_secs = t1.elapsed().as_secs_f64();
        let total = spectrum_secs + encode_secs;
        let name = path
            .file_stem()
            .map_or("mesh".into(), |s| s.to_string_lossy().into_owned());
        let mut peer = ["–".to_string(), "–".to_string(), "–".to_string()];
        if let Some(py) = &opts.python {
            let dir = std::env::temp_dir().join(format!("lbssd-bench-enc-{}", std::process::id()));
            let scratch =
                crate::formats::atomic::ScratchDir::create(&dir).map_err(BenchError::io(&dir))?;
            let npz = dir.join(format!("{name}.npz"));
            crate::formats::numpy::write_npz(
                &npz,
                &c.operators.stiffness,
                &c.operators.mass,
                Some(&c.record),
                c.operators.area_scale,
                c.record.mesh_checksum,
            )?;
            let cores = super::num_cores();
            let out = run_python(
                py,
                &super::scripts_dir().join("bench_spectrum.py"),
                &[npz.display().to_string(), "300".into()],
                cores,
            )?;
            drop(scratch);
            let scipy = peer_number(&out, "scipy_seconds")?;
            let out = run_python(
                py,
                &super::scripts_dir().join("bench_encode.py"),
                &[nv, 300, 150, 100, 80, 64, 1].map(|v| v.to_string()),
                cores,
            )?;
            let numpy = peer_number(&out, "numpy_seconds")?;
            peer = [
                format!("{scipy:.2}"),
                format!("{numpy:.3}"),
                format!("{:.2}", scipy + numpy),
            ];
            records.push(Record {
                section: "encode",
                case: format!("descriptors per shape {name} ({nv} vertices)"),
                implementation: "scipy-eigsh+numpy".into(),
                threads: cores,
                seconds: scipy + numpy,
                rate: 1.0 / (scipy + numpy),
                unit: "shapes/s",
                note: format!("eigsh {scipy:.3} s, numpy encode {numpy:.3} s"),
                load,
            });
        }
        table.row(vec![
            name.clone(),
            nv.to_string(),
            format!("{spectrum_secs:.2}"),
            format!("{encode_secs:.3}"),
            format!("{total:.2}"),
            peer[0].clone(),
            peer[1].clone(),
            peer[2].clone(),
            "8.75".into(),
        ]);
        records.push(Record {
            section: "encode",
            case: format!("descriptors per shape {name} ({nv} vertices)"),
            implementation: "lbssd".into(),
            threads: super::num_cores(),
            seconds: total,
            rate: 1.0 / total,
            unit: "shapes/s",
            note: format!(
                "spectrum {spectrum_secs:.3} s (one thread), encode {encode_secs:.3} s (all cores); paper 8.75 s"
            ),
            load,
        });
    }
    let mut md = String::from(
        "Descriptor formation per shape (300 eigenpairs + 64-bit codes; lbssd's spectrum on one \
         thread as `lbssd spectrum`, scipy with its default BLAS threads):\n\n",
    );
    md.push_str(&table.markdown());
    md.push_str(&format!("{}.\n", super::load_line()));
    Ok((md, records))
}
