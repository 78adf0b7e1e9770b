//! The `lbssd` command line: [`args`] (every flag and its help), [`ui`] (progress bar, log
//! lines, the `--log` JSONL), [`error`] (errors and exit codes), [`interrupt`] (SIGINT), one
//! module per subcommand, and [`mod@bench`]. `main.rs` parses the arguments and calls [`run`].
//!
//! May import every other folder of the crate; nothing imports it.

pub mod args;
pub mod bench;
pub mod collection;
pub mod demo;
pub mod encode;
pub mod error;
pub mod eval;
pub mod export_web;
pub mod geodesics;
pub mod inputs;
pub mod inspect;
pub mod interrupt;
pub mod matching;
pub mod outputs;
pub mod quantize;
pub mod spectrum;
pub mod train;
pub mod ui;

use args::{Cli, Command};
use error::{exit_code, message, JobError, EXIT_INTERRUPTED};
use std::process::ExitCode;
use ui::with_ui;

/// Runs one parsed command line and returns the process's exit code, after printing the
/// outputs written (stdout) or the error (stderr, `lbssd: error: …`).
pub fn run(cli: Cli) -> ExitCode {
    match dispatch(cli.command) {
        Ok(()) => ExitCode::SUCCESS,
        Err(_) if crate::geometry::interrupt::requested() => {
            eprintln!("lbssd: interrupted (SIGINT); no output was written");
            ExitCode::from(EXIT_INTERRUPTED)
        }
        Err(e) => {
            eprintln!("lbssd: error: {}", message(&e));
            ExitCode::from(exit_code(&e))
        }
    }
}

fn report_outputs(o: &outputs::DemoOutputs) {
    for p in o.paths() {
        println!("wrote {}", p.display());
    }
}

fn dispatch(command: Command) -> anyhow::Result<()> {
    match command {
        Command::Demo { out, data, ui } => {
            let o = with_ui(&ui, |outputs, log, progress| {
                demo::demo(&out, data.as_deref(), outputs, log, progress)
            })?;
            report_outputs(&o);
        }
        Command::Train {
            data,
            dataset,
            bits,
            recipe,
            pairs,
            epochs,
            cache,
            output,
            int8,
            ui,
        } => {
            let opts = train::TrainOptions {
                data,
                dataset,
                bits,
                recipe,
                pairs,
                epochs,
                output,
                cache: Some(cache),
                int8,
            };
            with_ui(&ui, |outputs, log, progress| {
                train::train(&opts, outputs, log, progress)
            })?;
            println!("wrote {}", opts.output.display());
        }
        Command::Eval {
            data,
            dataset,
            methods,
            bits,
            recipe,
            pairs,
            epochs,
            seeds,
            out,
            ui,
        } => {
            let opts = eval::EvalOptions {
                data,
                dataset,
                methods: eval::parse_methods(&methods).map_err(JobError::from)?,
                bits,
                out,
                recipe,
                pairs,
                epochs,
                seeds,
                command: std::env::args().collect::<Vec<_>>().join(" "),
            };
            let o = with_ui(&ui, |outputs, log, progress| {
                eval::eval(&opts, outputs, log, progress)
            })?;
            report_outputs(&o);
        }
        Command::ExportWeb {
            output,
            subdivisions,
            k,
        } => export_web::run(&output, subdivisions, k)?,
        Command::Encode {
            model,
            input,
            output,
            spectrum,
        } => {
            let c = encode::encode(&model, &input, spectrum.as_deref(), &output)?;
            println!(
                "wrote {} ({} codes of {} bits)",
                output.display(),
                c.len(),
                c.bits()
            );
        }
        Command::Match {
            a,
            b,
            model,
            output,
            ply,
            spectrum_a,
            spectrum_b,
        } => {
            let m = matching::match_meshes(
                &model,
                &a,
                &b,
                [spectrum_a.as_deref(), spectrum_b.as_deref()],
                &output,
                ply.as_deref(),
            )?;
            println!("wrote {} ({} matches)", output.display(), m.len());
        }
        Command::Inspect { model } => inspect::run(&model)?,
        Command::Quantize { model, output } => quantize::run(&model, &output)?,
        Command::Bench(args) => bench::run(args)?,
        Command::Collection(args) => {
            collection::run(&args)?;
        }
        Command::Geodesics {
            mesh,
            sources,
            output,
        } => geodesics::run(&mesh, &sources, &output)?,
        Command::Spectrum {
            mesh,
            k,
            output,
            npz,
            f32,
            shift,
            threads,
            block,
            subspace,
            slices,
            power,
        } => {
            let params = crate::geometry::eigen::EigenParams {
                k,
                shift,
                threads,
                block_size: block,
                subspace_dim: subspace,
                slices,
                power,
                ..Default::default()
            };
            spectrum::run(&mesh, &params, output, npz, f32)?
        }
    }
    Ok(())
}
