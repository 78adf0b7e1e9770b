//! `lbssd bench`: throughput figures printed as Markdown tables next to their peers, measured in
//! the same run, and optionally written to CSV.
//!
//! - [`correspond`]: `lbssd correspond` next to pyFM's full pipeline on a protocol's test pairs
//!   (map quality by the same geodesic metric, wall time per pair);
//! - [`matching`]: all-pairs top-1 / top-k Hamming matching ([`crate::encoding::fastmatch`]) against
//!   `faiss.IndexBinaryFlat` on the same codes, with the fraction of the popcount limit.
//!
//! Timings are the best of `repeat` runs (the least disturbed by other processes on a shared
//! machine); every table states the load average around it.

pub mod clock;
pub mod correspond;
pub mod encoding;
pub mod matching;
pub mod memory;
pub mod training;

use super::args::{BenchArgs, BenchCommand};
use crate::encoding::fastmatch::Backend;
use matching::MatchOptions;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Runs one `lbssd bench` command: prints its table on stdout, progress on stderr.
///
/// # Errors
/// [`BenchError`].
pub fn run(args: BenchArgs) -> Result<(), BenchError> {
    let mut log = |s: &str| eprintln!("{s}");
    let (md, records, csv): (String, Vec<Record>, Option<PathBuf>) = match args.what {
        BenchCommand::Match(a) => {
            if a.sizes.contains(&0) || a.ks.contains(&0) {
                return Err(BenchError::Usage("--sizes and --k must be positive".into()));
            }
            let backends = a
                .backends
                .iter()
                .map(|b| Backend::resolve(Some(b)))
                .collect::<Result<Vec<_>, _>>()
                .map_err(BenchError::Usage)?;
            let mut opts = MatchOptions {
                backends,
                sizes: a.sizes,
                bits: a.bits,
                ks: a.ks,
                threads: a.threads,
                repeat: a.repeat.max(1),
                python: a.python,
                ..MatchOptions::default()
            };
            if let Some(s) = a.script {
                opts.script = s;
            }
            let (md, rec) = matching::run(&opts, &mut log)?;
            (md, rec, a.csv)
        }
        BenchCommand::Encode(a) => {
            let opts = encoding::EncodeOptions {
                vertices: a.vertices,
                threads: a.threads,
                repeat: a.repeat.max(1),
                python: a.python,
                meshes: a.meshes,
                shapes: !a.no_shapes,
            };
            let (md, rec) = encoding::run(&opts, &mut log)?;
            (md, rec, a.csv)
        }
        BenchCommand::Train(a) => {
            crate::cli::eval::check_bits(a.bits).map_err(|e| BenchError::Usage(e.0))?;
            let opts = training::TrainBenchOptions {
                demo: a.demo,
                recipes: a.recipes,
                bits: a.bits,
                pairs: a.pairs,
                epochs: a.epochs,
                cache: a.cache,
            };
            let (md, rec) = training::run(&opts, &mut log)?;
            (md, rec, a.csv)
        }
        BenchCommand::Correspond(a) => {
            let opts = correspond::CorrespondBenchOptions {
                data: a.data,
                dataset: a.dataset,
                models: a.models,
                pairs: a.pairs,
                cache: a.cache,
                out: a.out,
                python: a.python,
                script: a.script,
            };
            let (md, rec) = correspond::run(&opts, &mut log)?;
            (md, rec, a.csv)
        }
        BenchCommand::Memory(a) => {
            if let Some(mesh) = a.child {
                return memory::child(&mesh, a.k);
            }
            let (md, rec) = memory::run(a.mesh, a.k)?;
            (md, rec, a.csv)
        }
    };
    println!("{md}");
    if let Some(path) = csv {
        write_csv(&path, &records)?;
        println!("wrote {}", path.display());
    }
    Ok(())
}

/// Errors of the benchmarks.
#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    /// Reading or writing a file failed.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The Python peer failed or printed something unexpected.
    #[error("python peer: {0}")]
    Peer(String),
    /// The core matcher or encoder rejected the input.
    #[error("{0}")]
    Core(#[from] lbssd_core::Error),
    /// A job (spectrum, training, model loading) failed.
    #[error("{0}")]
    Job(#[from] crate::cli::error::JobError),
    /// A rayon thread pool could not be built.
    #[error("thread pool: {0}")]
    Pool(#[from] rayon::ThreadPoolBuildError),
    /// A model could not be exported.
    #[error("model export: {0}")]
    Export(#[from] crate::learning::model::ExportError),
    /// Encoding or matching failed.
    #[error("{0}")]
    Codes(#[from] crate::encoding::codes::CodesError),
    /// A mesh could not be read.
    #[error(transparent)]
    Mesh(#[from] crate::geometry::mesh::MeshError),
    /// A NumPy file for a peer could not be written.
    #[error(transparent)]
    Npz(#[from] crate::geometry::spectrum::SpectrumFileError),
    /// An option is out of range; the text says which. Exit code 1, not 2: `lbssd bench`
    /// checks its options itself and has always reported them so (`tests/cli_bench.rs`).
    #[error("{0}")]
    Usage(String),
    /// Interrupted by [`crate::geometry::interrupt::request`] (SIGINT in `lbssd`) between
    /// measurements.
    #[error(transparent)]
    Interrupted(#[from] crate::geometry::interrupt::Interrupted),
}

impl BenchError {
    pub(crate) fn io(path: &Path) -> impl FnOnce(std::io::Error) -> BenchError + '_ {
        move |source| BenchError::Io {
            path: path.to_path_buf(),
            source,
        }
    }
}

/// One measured figure: a row of the CSV files (`docs/bench/*.csv`).
#[derive(Clone, Debug, PartialEq)]
pub struct Record {
    /// `match`, `encode`, `train` or `memory`.
    pub section: &'static str,
    /// What was measured (e.g. `top1 10000x10000`).
    pub case: String,
    /// Who did it (e.g. `lbssd-avx512`, `faiss`).
    pub implementation: String,
    /// Threads used.
    pub threads: usize,
    /// Wall seconds (best of the repeats).
    pub seconds: f64,
    /// Throughput in [`Record::unit`].
    pub rate: f64,
    /// Unit of [`Record::rate`] (e.g. `comparisons/s`).
    pub unit: &'static str,
    /// Free-form remark (fraction of a limit, agreement with the peer, …).
    pub note: String,
    /// The 1-minute load average when the figure was taken.
    pub load: f64,
}

/// The CSV header of [`Record`]s.
pub const CSV_HEADER: &str = "section,case,implementation,threads,seconds,rate,unit,load1,note";

/// Writes records as CSV (header + one line each) atomically.
///
/// # Errors
/// [`BenchError::Io`].
pub fn write_csv(path: &Path, records: &[Record]) -> Result<(), BenchError> {
    let mut s = String::from(CSV_HEADER);
    s.push('\n');
    for r in records {
        let _ = writeln!(
            s,
            "{},{},{},{},{:.6},{:.4e},{},{:.2},\"{}\"",
            r.section,
            r.case,
            r.implementation,
            r.threads,
            r.seconds,
            r.rate,
            r.unit,
            r.load,
            r.note.replace('"', "'")
        );
    }
    crate::formats::atomic::write_bytes_atomic(path, s.as_bytes()).map_err(BenchError::io(path))
}

/// A Markdown table under construction.
#[derive(Clone, Debug, Default)]
pub struct Table {
    header: Vec<String>,
    rows: Vec<Vec<String>>,
}

impl Table {
    /// A table with these column names.
    pub fn new(header: &[&str]) -> Table {
        Table {
            header: header.iter().map(|s| s.to_string()).collect(),
            rows: Vec::new(),
        }
    }
    /// Appends a row (one cell per column).
    pub fn row(&mut self, cells: Vec<String>) {
        self.rows.push(cells);
    }
    /// The table as Markdown.
    pub fn markdown(&self) -> String {
        let mut s = format!("| {} |\n", self.header.join(" | "));
        let _ = writeln!(s, "|{}", "---|".repeat(self.header.len()));
        for r in &self.rows {
            let _ = writeln!(s, "| {} |", r.join(" | "));
        }
        s
    }
}

/// The 1-, 5- and 15-minute load averages (zeros where `/proc/loadavg` is unreadable).
pub fn load_average() -> [f64; 3] {
    let text = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    let mut v = text.split_whitespace().map(|x| x.parse().unwrap_or(0.0));
    [
        v.next().unwrap_or(0.0),
        v.next().unwrap_or(0.0),
        v.next().unwrap_or(0.0),
    ]
}

/// One line stating the load and the number of cores.
pub fn load_line() -> String {
    let [a, b, c] = load_average();
    format!(
        "load average {a:.2} {b:.2} {c:.2} on {} cores",
        rayon::current_num_threads().max(num_cores())
    )
}

/// Cores available to this process.
pub fn num_cores() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// Runs `f` on a rayon pool of `threads` threads (0 = one per core).
///
/// # Errors
/// [`BenchError::Pool`].
pub fn with_threads<T: Send>(
    threads: usize,
    f: impl FnOnce() -> T + Send,
) -> Result<T, BenchError> {
    let n = if threads == 0 { num_cores() } else { threads };
    let pool = rayon::ThreadPoolBuilder::new().num_threads(n).build()?;
    Ok(pool.install(f))
}

/// The best wall time of `repeat` (≥ 1) runs of `f`, and the last run's result.
pub fn best_of<T>(repeat: usize, mut f: impl FnMut() -> T) -> (f64, T) {
    let mut best = f64::INFINITY;
    let mut out = None;
    for _ in 0..repeat.max(1) {
        let t = Instant::now();
        let v = f();
        best = best.min(t.elapsed().as_secs_f64());
        out = Some(v);
    }
    (best, out.expect("at least one run"))
}

/// Peak resident memory of this process so far (`VmHWM` of `/proc/self/status`), in bytes.
pub fn peak_rss_bytes() -> Option<u64> {
    status_kib("VmHWM:").map(|k| k * 1024)
}

/// Current resident memory (`VmRSS`), in bytes.
pub fn rss_bytes() -> Option<u64> {
    status_kib("VmRSS:").map(|k| k * 1024)
}

fn status_kib(key: &str) -> Option<u64> {
    let text = std::fs::read_to_string("/proc/self/status").ok()?;
    text.lines()
        .find(|l| l.starts_with(key))?
        .split_whitespace()
        .nth(1)?
        .parse()
        .ok()
}

/// The data root: `$LBSSD_DATA`, else `../shared/data` relative to the working directory, when
/// it exists.
pub fn data_root() -> Option<PathBuf> {
    crate::evaluation::dataset::data_root()
}

/// A number with an SI suffix and three significant digits (`1.23e9` → `1.23 G`).
pub fn si(x: f64) -> String {
    let (v, s) = if x >= 1e9 {
        (x / 1e9, "G")
    } else if x >= 1e6 {
        (x / 1e6, "M")
    } else if x >= 1e3 {
        (x / 1e3, "k")
    } else {
        (x, "")
    };
    if v >= 100.0 {
        format!("{v:.0} {s}")
    } else if v >= 10.0 {
        format!("{v:.1} {s}")
    } else {
        format!("{v:.2} {s}")
    }
    .trim_end()
    .to_string()
}

/// Runs a Python peer script with `threads` BLAS/OpenMP threads (and without the
/// `OPENBLAS_CORETYPE` / `OPENBLAS_L2_SIZE` overrides, which slow a current numpy); returns its
/// standard output.
///
/// # Errors
/// [`BenchError::Io`] when it cannot start; [`BenchError::Peer`] when it fails.
pub fn run_python(
    python: &Path,
    script: &Path,
    args: &[String],
    threads: usize,
) -> Result<String, BenchError> {
    let t = threads.to_string();
    let output = std::process::Command::new(python)
        .arg(script)
        .args(args)
        .env_remove("OPENBLAS_CORETYPE")
        .env_remove("OPENBLAS_L2_SIZE")
        .env("OPENBLAS_NUM_THREADS", &t)
        .env("OMP_NUM_THREADS", &t)
        .env("MKL_NUM_THREADS", &t)
        .output()
        .map_err(io_at(python))?;
    if !output.status.success() {
        return Err(BenchError::Peer(format!(
            "{} {} failed ({}): {}",
            python.display(),
            script.display(),
            output.status,
            String::from_utf8_lossy(&output.stderr).trim()
        )));
    }
    Ok(String::from_utf8_lossy(&output.stdout).into_owned())
}

fn io_at(path: &Path) -> impl FnOnce(std::io::Error) -> BenchError + '_ {
    BenchError::io(path)
}

/// The value of `name=value` in a peer's output.
///
/// # Errors
/// [`BenchError::Peer`] when it is missing or not a number.
pub fn peer_number(stdout: &str, name: &str) -> Result<f64, BenchError> {
    stdout
        .split_whitespace()
        .find_map(|w| w.strip_prefix(name)?.strip_prefix('='))
        .ok_or_else(|| BenchError::Peer(format!("no {name}= in {stdout:?}")))?
        .parse()
        .map_err(|e| BenchError::Peer(format!("{name}: {e}")))
}

/// The `scripts/` folder of the source tree (the peers' scripts).
pub fn scripts_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../scripts")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn si_and_tables_format_as_documented() {
        assert_eq!(si(1.234e9), "1.23 G");
        assert_eq!(si(56_700.0), "56.7 k");
        assert_eq!(si(999.0), "999");
        let mut t = Table::new(&["a", "b"]);
        t.row(vec!["1".into(), "2".into()]);
        assert_eq!(t.markdown(), "| a | b |\n|---|---|\n| 1 | 2 |\n");
        let (s, v) = best_of(3, || 7);
        assert!(s >= 0.0 && v == 7);
        assert!(peak_rss_bytes().is_none_or(|b| b > 0));
    }
}
