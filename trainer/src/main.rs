//! `lbssd`: the command-line front end. Parses the arguments, installs the SIGINT handler and
//! runs the command; everything else is in `lbssd_trainer::cli` (the subcommands, their exit
//! codes: 0 success, 1 bad input or I/O, 2 usage, 3 eigensolver failure, 130 interrupted).

use clap::Parser;
use lbssd_trainer::cli::{self, args::Cli, interrupt::install_sigint_handler};
use std::process::ExitCode;

fn main() -> ExitCode {
    let args = Cli::parse();
    install_sigint_handler();
    cli::run(args)
}
