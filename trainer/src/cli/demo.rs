//! `lbssd demo`: without data, the procedural demo (worm poses); with `--data`, the SCAPE and
//! TOSCA protocols with the default recipe. Everything it writes is staged and committed together.

use super::error::{io, JobError};
use super::eval::{eval, EvalOptions};
use super::outputs::{save_outputs, DemoOutputs, RunOutputs};
use super::train::DataSource;
use crate::evaluation::demo::{run as run_demo, DemoConfig};
use crate::evaluation::methods::MethodKind;
use crate::evaluation::protocol::Protocol;
use crate::formats::atomic::Transaction;
use crate::learning::recipe::Recipe;
use crate::learning::train::Progress;
use std::path::Path;

/// `lbssd demo`: stages the report, plots, models and one correspondence (per protocol) for
/// `out` in `outputs`: nothing appears until the caller commits it, so the whole demo is
/// written or nothing is.
///
/// # Errors
/// Any [`JobError`].
pub fn demo(
    out: &Path,
    data: Option<&Path>,
    outputs: &mut Transaction,
    log: &mut dyn FnMut(&str),
    progress: &mut dyn FnMut(&Progress),
) -> Result<DemoOutputs, JobError> {
    outputs.create_dir_all(out).map_err(io(out))?;
    match data {
        None => {
            let cfg = DemoConfig::standard();
            let r = run_demo(&cfg, log)?;
            let preamble = format!(
                "Produced by `lbssd demo` (procedural worm poses: {} train, {} test, {} ordered test pairs; {} eigenpairs; {} training pairs).",
                cfg.train,
                cfg.test,
                cfg.test * (cfg.test - 1),
                cfg.eigenpairs,
                cfg.train_config.pairs
            );
            save_outputs(
                outputs,
                (out, "demo"),
                &RunOutputs {
                    title: "Procedural worms",
                    preamble: &preamble,
                    results: &r.pairs,
                    maps: &[],
                    fitted: &r.fitted,
                    pair: (&r.test[0], &r.test[1]),
                },
            )
        }
        Some(root) => {
            let options = |dataset| EvalOptions {
                source: DataSource::Protocol {
                    data: root.to_path_buf(),
                    dataset,
                },
                methods: MethodKind::ALL.to_vec(),
                bits: vec![16, 32, 64],
                out: out.to_path_buf(),
                recipe: Recipe::Default,
                pairs: None,
                epochs: None,
                seeds: 1,
                command: "lbssd demo --data DIR".into(),
                maps: Some(crate::evaluation::runner::MapPlan::default()),
            };
            let scape = eval(&options(Protocol::Scape), outputs, log, progress)?;
            if !root.join("tosca").is_dir() {
                log("no tosca/ under the data root: TOSCA protocol skipped");
                return Ok(scape);
            }
            let tosca = eval(&options(Protocol::Tosca), outputs, log, progress)?;
            Ok(scape.and(tosca))
        }
    }
}

/// `lbssd demo --export-collection DIR`: stages the generated worm collection (the demo's worm
/// family: 8 training and 4 test poses, vertices shuffled per pose, `.vts` correspondences to the
/// template, `manifest.json`; [`crate::evaluation::manifest::export_worms`]) in `outputs`.
/// Returns the manifest path and the number of meshes.
///
/// # Errors
/// [`JobError::Io`] naming `dir`.
pub fn export_collection(
    dir: &Path,
    outputs: &mut Transaction,
) -> Result<(std::path::PathBuf, usize), JobError> {
    let cfg = DemoConfig::standard();
    let e = crate::evaluation::manifest::export_worms(
        dir,
        &cfg.worm,
        (cfg.train, cfg.test),
        cfg.seed,
        outputs,
    )
    .map_err(io(dir))?;
    Ok((e.manifest, e.meshes))
}
