//! `lbssd bench memory`: peak resident memory of spectrum + encode + match on one mesh (default
//! TOSCA michael0, 52,565 vertices). The work runs in a child process (`lbssd bench memory
//! --child MESH`) so the peak (`VmHWM` of `/proc/self/status`) belongs to this job alone; the
//! child reports the peak after each stage. Matching is the shape against itself (every vertex
//! against all 52,565), which needs the same memory as against a second shape of its size minus
//! that shape's spectrum.

use super::{BenchError, Record, Table};
use crate::encoding::batch::BatchEncoder;
use std::path::{Path, PathBuf};
use std::process::Command;

/// The stages the child reports, in order.
pub const STAGES: [&str; 4] = [
    "mesh read",
    "spectrum (300 pairs)",
    "encode (64 bits)",
    "match (top-1, all vs all)",
];

/// The child side: runs the stages on `mesh` and prints `stage=<i> peak_kib=<k> rss_kib=<r>
/// seconds=<s>` after each.
///
/// # Errors
/// [`BenchError`] naming the mesh.
pub fn child(mesh: &Path, k: usize) -> Result<(), BenchError> {
    let report = |i: usize, t: std::time::Instant| {
        println!(
            "stage={i} peak_kib={} rss_kib={} seconds={:.3}",
            super::peak_rss_bytes().unwrap_or(0) / 1024,
            super::rss_bytes().unwrap_or(0) / 1024,
            t.elapsed().as_secs_f64()
        );
    };
    let t = std::time::Instant::now();
    let m = crate::geometry::mesh::read(mesh)?.mesh;
    report(0, t);
    let t = std::time::Instant::now();
    let params = crate::geometry::eigen::EigenParams {
        k,
        ..Default::default()
    };
    let c =
        crate::geometry::spectrum::compute(&m, &params).map_err(|source| JobError::Compute {
            path: mesh.to_path_buf(),
            source,
        })?;
    let values = c.record.values.clone();
    let vectors = c.record.vectors.clone();
    drop(c);
    report(1, t);
    let t = std::time::Instant::now();
    let model = super::encoding::paper_model(values[values.len().saturating_sub(3)], 3);
    let bytes = model.to_bytes()?;
    let enc = BatchEncoder::from_bytes(&bytes)?;
    let codes = enc.encode(&values, vectors.as_ref())?;
    report(2, t);
    let t = std::time::Instant::now();
    let matches = codes.nearest_in(&codes)?;
    std::hint::black_box(&matches);
    report(3, t);
    Ok(())
}

use crate::cli::error::JobError;

/// Runs the child on `mesh` (default: TOSCA michael0 from the data root) and tabulates its peaks.
///
/// # Errors
/// [`BenchError`] when the child fails.
pub fn run(mesh: Option<PathBuf>, k: usize) -> Result<(String, Vec<Record>), BenchError> {
    let mesh = match mesh {
        Some(m) => m,
        None => match super::data_root() {
            Some(root) => root.join("tosca/Meshes/michael0.off"),
            None => return Ok((
                "Memory: skipped (no data: set LBSSD_DATA or put TOSCA under ../shared/data).\n"
                    .into(),
                Vec::new(),
            )),
        },
    };
    let exe = std::env::current_exe().map_err(BenchError::io(Path::new("lbssd")))?;
    let load = super::load_average()[0];
    let out = Command::new(&exe)
        .args(["bench", "memory", "-k", &k.to_string(), "--child"])
        .arg(&mesh)
        .output()
        .map_err(BenchError::io(&exe))?;
    if !out.status.success() {
        return Err(BenchError::Peer(format!(
            "memory child on {} failed: {}",
            mesh.display(),
            String::from_utf8_lossy(&out.stderr).trim()
        )));
    }
    let stdout = String::from_utf8_lossy(&out.stdout);
    let mut table = Table::new(&[
        "stage",
        "seconds",
        "peak resident so far (MiB)",
        "resident after (MiB)",
    ]);
    let mut records = Vec::new();
    let name = mesh
        .file_stem()
        .map_or("mesh".into(), |s| s.to_string_lossy().into_owned());
    for line in stdout.lines().filter(|l| l.starts_with("stage=")) {
        let num = |key: &str| super::peer_number(line, key);
        let i = num("stage")? as usize;
        let peak = num("peak_kib")? / 1024.0;
        let rss = num("rss_kib")? / 1024.0;
        let secs = num("seconds")?;
        let stage = STAGES.get(i).copied().unwrap_or("?");
        table.row(vec![
            stage.to_string(),
            format!("{secs:.2}"),
            format!("{peak:.0}"),
            format!("{rss:.0}"),
        ]);
        records.push(Record {
            section: "memory",
            case: format!("{name} {stage}"),
            implementation: "lbssd".into(),
            threads: super::num_cores(),
            seconds: secs,
            rate: peak,
            unit: "peak MiB",
            note: format!("resident after the stage {rss:.0} MiB"),
            load,
        });
    }
    if records.len() != STAGES.len() {
        return Err(BenchError::Peer(format!("memory child printed {stdout:?}")));
    }
    let mut md = format!(
        "Peak resident memory (VmHWM) of spectrum + encode + match on {} ({k} eigenpairs, \
         64-bit codes, the shape matched against itself), in a child process:\n\n",
        mesh.display()
    );
    md.push_str(&table.markdown());
    md.push_str(&format!("{}.\n", super::load_line()));
    Ok((md, records))
}
