//! `lbssd`: the command-line front end. Parses the arguments, installs the SIGINT handler and
//! runs the command; everything else is in `lbssd_trainer::cli` (the subcommands, their exit
//! codes: 0 success, 1 bad input or I/O, 2 usage, 3 eigensolver failure, 130 interrupted).
//! `LBSSD_ISA` is applied first, before anything reads the CPU's features
//! (`lbssd_trainer::encoding::isa`).

use clap::Parser;
use lbssd_trainer::cli::{self, args::Cli, interrupt::install_sigint_handler};
use lbssd_trainer::encoding::isa;
use std::process::ExitCode;

fn main() -> ExitCode {
    if let Err(e) = isa::apply_from_env() {
        eprintln!("lbssd: error: {e}");
        return ExitCode::from(2);
    }
    let args = Cli::parse();
    install_sigint_handler();
    cli::run(args)
}
