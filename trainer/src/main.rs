//! `lbssd`: the command-line front end. Parses arguments, calls the library, maps errors to exit
//! codes. All logic lives in the `lbssd_trainer` library.

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// Learned binary spectral shape descriptors.
#[derive(Parser)]
#[command(name = "lbssd", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Print a model file's header: bits, eigenpairs, spline table, layer sizes.
    Inspect {
        /// Path of a `.lbssd` model file.
        model: std::path::PathBuf,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Inspect { model } => inspect(&model),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("lbssd: error: {e:#}");
            ExitCode::from(1)
        }
    }
}

fn inspect(path: &std::path::Path) -> anyhow::Result<()> {
    use anyhow::Context;
    let bytes = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    let model = lbssd_core::Model::from_bytes(&bytes)
        .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    println!("{}", model.summary());
    Ok(())
}
