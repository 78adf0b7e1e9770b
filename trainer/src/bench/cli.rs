//! The `lbssd bench` command line: argument definitions (parsed by the `lbssd` binary) and the
//! dispatch that prints each table and writes the CSV files.

use super::matching::MatchOptions;
use super::{BenchError, Record};
use crate::experiment::Recipe;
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
    /// Encoding throughput (batched vs core vs numpy) and descriptor formation per shape.
    Encode(EncodeArgs),
    /// Training pairs/s and wall time of the default and paper recipes.
    Train(TrainArgs),
    /// Peak resident memory of spectrum + encode + match on one mesh (default TOSCA michael0).
    Memory(MemoryArgs),
}

/// Options of `lbssd bench train`.
#[derive(Args, Debug)]
pub struct TrainArgs {
    /// Time on the procedural worm demo even when SCAPE is there.
    #[arg(long)]
    pub demo: bool,
    /// Recipes to time.
    #[arg(long, value_delimiter = ',', default_value = "default,paper", value_parser = ["default", "paper"])]
    pub recipes: Vec<String>,
    /// Descriptor bits.
    #[arg(long, default_value_t = 32)]
    pub bits: usize,
    /// Override the recipes' pair count.
    #[arg(long)]
    pub pairs: Option<usize>,
    /// Override the recipes' epochs.
    #[arg(long)]
    pub epochs: Option<usize>,
    /// Spectrum cache folder (SCAPE).
    #[arg(long, default_value = "out/cache")]
    pub cache: PathBuf,
    /// Also write the figures to this CSV file.
    #[arg(long)]
    pub csv: Option<PathBuf>,
}

/// Options of `lbssd bench memory`.
#[derive(Args, Debug)]
pub struct MemoryArgs {
    /// The mesh (default: TOSCA michael0 from the data folder).
    #[arg(long)]
    pub mesh: Option<PathBuf>,
    /// Eigenpairs.
    #[arg(short, default_value_t = 300)]
    pub k: usize,
    /// Internal: run the stages in this process on this mesh and print their peaks.
    #[arg(long, hide = true)]
    pub child: Option<PathBuf>,
    /// Also write the figures to this CSV file.
    #[arg(long)]
    pub csv: Option<PathBuf>,
}

/// Options of `lbssd bench encode`.
#[derive(Args, Debug)]
pub struct EncodeArgs {
    /// Vertices of the synthetic throughput test.
    #[arg(long, default_value_t = 100_000)]
    pub vertices: usize,
    /// Thread counts (0 = one per core).
    #[arg(long, value_delimiter = ',', default_value = "1,0")]
    pub threads: Vec<usize>,
    /// Timed runs per figure (the best is kept).
    #[arg(long, default_value_t = 3)]
    pub repeat: usize,
    /// A Python interpreter with numpy and scipy for the peers.
    #[arg(long)]
    pub python: Option<PathBuf>,
    /// Meshes for descriptor formation (default: SCAPE mesh018 when the data is there).
    #[arg(long = "mesh")]
    pub meshes: Vec<PathBuf>,
    /// Skip descriptor formation per shape.
    #[arg(long)]
    pub no_shapes: bool,
    /// Also write the figures to this CSV file.
    #[arg(long)]
    pub csv: Option<PathBuf>,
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
        BenchCommand::Encode(a) => {
            let opts = super::encoding::EncodeOptions {
                vertices: a.vertices,
                threads: a.threads,
                repeat: a.repeat.max(1),
                python: a.python,
                meshes: a.meshes,
                shapes: !a.no_shapes,
            };
            let (md, rec) = super::encoding::run(&opts, &mut log)?;
            (md, rec, a.csv)
        }
        BenchCommand::Train(a) => {
            if !lbssd_core::SUPPORTED_BITS.contains(&(a.bits as u16)) {
                return Err(BenchError::Usage(format!(
                    "--bits {}: must be 16, 32, 64, 128, 192 or 256",
                    a.bits
                )));
            }
            let opts = super::training::TrainBenchOptions {
                demo: a.demo,
                recipes: a
                    .recipes
                    .iter()
                    .map(|r| {
                        if r == "paper" {
                            Recipe::Paper
                        } else {
                            Recipe::Default
                        }
                    })
                    .collect(),
                bits: a.bits,
                pairs: a.pairs,
                epochs: a.epochs,
                cache: a.cache,
            };
            let (md, rec) = super::training::run(&opts, &mut log)?;
            (md, rec, a.csv)
        }
        BenchCommand::Memory(a) => {
            if let Some(mesh) = a.child {
                return super::memory::child(&mesh, a.k);
            }
            let (md, rec) = super::memory::run(a.mesh, a.k)?;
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
