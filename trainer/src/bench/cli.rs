//! The `lbssd bench` command line: argument definitions (parsed by the `lbssd` binary) and the
//! dispatch that prints each table and writes the CSV files.

use super::matching::MatchOptions;
use super::{BenchError, Record};
use clap::{Args, Subcommand};
use std::path::PathBuf;

/// `lbssd bench`: throughput next to its peers, printed as Markdown.
#[derive(Args, Debug)]
pub struct BenchArgs {
    /// Which benchmark.
    #[command(subcommand)]
    pub what: BenchCommand,
}

/// The benchmarks.
#[derive(Subcommand, Debug)]
pub enum BenchCommand {
    /// All-pairs Hamming matching (top-1 and top-k) against faiss.IndexBinaryFlat.
    Match(MatchArgs),
}

/// Options of `lbssd bench match`.
#[derive(Args, Debug)]
pub struct MatchArgs {
    /// Square sizes n (n queries × n database codes).
    #[arg(long, value_delimiter = ',', default_value = "10000,50000")]
    pub sizes: Vec<usize>,
    /// Code widths (16, 32, 64).
    #[arg(long, value_delimiter = ',', default_value = "16,32,64")]
    pub bits: Vec<usize>,
    /// Neighbours per query.
    #[arg(long = "k", value_delimiter = ',', default_value = "1,10")]
    pub ks: Vec<usize>,
    /// Thread counts (0 = one per core).
    #[arg(long, value_delimiter = ',', default_value = "1,0")]
    pub threads: Vec<usize>,
    /// Timed runs per figure (the best is kept).
    #[arg(long, default_value_t = 3)]
    pub repeat: usize,
    /// A Python interpreter with faiss-cpu (`scripts/bench_match.sh` makes one); without it the
    /// FAISS columns stay empty.
    #[arg(long)]
    pub python: Option<PathBuf>,
    /// The FAISS side's script.
    #[arg(long)]
    pub script: Option<PathBuf>,
    /// Also write the figures to this CSV file.
    #[arg(long)]
    pub csv: Option<PathBuf>,
}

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
            let mut opts = MatchOptions {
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
            let (md, rec) = super::matching::run(&opts, &mut log)?;
            (md, rec, a.csv)
        }
    };
    println!("{md}");
    if let Some(path) = csv {
        super::write_csv(&path, &records)?;
        println!("wrote {}", path.display());
    }
    Ok(())
}
