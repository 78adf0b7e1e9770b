//! The `lbssd` command line: [`args`] (every flag and its help), [`ui`] (progress bar, log
//! lines, the `--log` JSONL), [`error`] (errors and exit codes), [`interrupt`] (SIGINT), one
//! module per subcommand, and [`mod@bench`]. `main.rs` parses the arguments and calls [`run`].
//!
//! May import every other folder of the crate; nothing imports it.

pub mod args;
pub mod bench;
pub mod collection;
pub mod correspond;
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
        Command::Demo {
            export_collection: Some(dir),
            ui,
            ..
        } => {
            let (manifest, meshes) =
                with_ui(&ui, |outputs, _, _| demo::export_collection(&dir, outputs))?;
            println!(
                "wrote {} ({meshes} meshes with their .vts files)",
                manifest.display()
            );
        }
        Command::Demo { out, data, ui, .. } => {
            let o = with_ui(&ui, |outputs, log, progress| {
                demo::demo(&out, data.as_deref(), outputs, log, progress)
            })?;
            report_outputs(&o);
        }
        Command::Train {
            data,
            dataset,
            manifest,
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
                source: train::DataSource::from_args(data, dataset, manifest)?,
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
            manifest,
            methods,
            bits,
            recipe,
            pairs,
            epochs,
            seeds,
            out,
            no_maps,
            ui,
        } => {
            let opts = eval::EvalOptions {
                source: train::DataSource::from_args(data, dataset, manifest)?,
                methods: eval::parse_methods(&methods).map_err(JobError::from)?,
                bits,
                out,
                recipe,
                pairs,
                epochs,
                seeds,
                command: std::env::args().collect::<Vec<_>>().join(" "),
                maps: (!no_maps).then(crate::evaluation::runner::MapPlan::default),
            };
            let o = with_ui(&ui, |outputs, log, progress| {
                eval::eval(&opts, outputs, log, progress)
            })?;
            report_outputs(&o);
        }
        Command::ExportWeb {
            output,
            data,
            bits,
            ui,
        } => with_ui(&ui, |_, log, progress| {
            export_web::run(&output, data.as_deref(), bits, log, progress)
        })?,
        Command::Encode {
            model,
            input,
            output,
            spectrum,
            pre_activations,
        } => {
            let c = encode::encode(
                &model,
                &input,
                spectrum.as_deref(),
                &output,
                pre_activations.as_deref(),
            )?;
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
            backend,
        } => {
            let backend = crate::encoding::fastmatch::Backend::resolve(Some(&backend))
                .map_err(|e| error::UsageError(format!("--backend: {e}")))?;
            let m = matching::match_meshes(
                &model,
                &a,
                &b,
                [spectrum_a.as_deref(), spectrum_b.as_deref()],
                &output,
                ply.as_deref(),
                backend,
            )?;
            println!("wrote {} ({} matches)", output.display(), m.len());
        }
        Command::Correspond {
            a,
            b,
            model,
            output,
            ply,
            raw,
            no_orientation,
            start,
            orient_weight,
            k_start,
            k_end,
            step,
            samples,
            local_from,
            spectrum_a,
            spectrum_b,
        } => {
            let params = crate::evaluation::mapping::CorrespondParams {
                refine: (!raw).then_some(crate::geometry::refine::ZoomOutParams {
                    k_start,
                    k_end,
                    step,
                    samples,
                    local_from,
                    ..Default::default()
                }),
                cue: (!raw && !no_orientation)
                    .then(crate::evaluation::mapping::OrientationCue::default),
                start: start
                    .as_deref()
                    .and_then(crate::evaluation::mapping::RefineStart::from_name)
                    .unwrap_or_default()
                    .with_orient_weight(orient_weight),
            };
            let job = correspond::CorrespondJob {
                model: &model,
                shapes: [&a, &b],
                spectra: [spectrum_a.as_deref(), spectrum_b.as_deref()],
                output: &output,
                ply: ply.as_deref(),
                params,
            };
            let r = correspond::run(&job)?;
            let o = r.orientation;
            println!(
                "wrote {} ({} lines, one per vertex of A; mapped triangles: {:.1}% of A's area \
                 keeps its orientation, {:.1}% is turned over)",
                output.display(),
                r.map.len(),
                100.0 * o.preserved,
                100.0 * o.reversed
            );
            if o.is_mirrored() {
                eprintln!(
                    "lbssd: warning: the map turns most of A's triangles over: it is a mirror \
                     (left/right) map{}",
                    if params.cue.is_none() {
                        "; run without --raw/--no-orientation to use the orientation cue"
                    } else {
                        "; check that both meshes' faces point outward"
                    }
                );
            }
            if let Some(dir) = &ply {
                println!("wrote {}", dir.display());
            }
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
