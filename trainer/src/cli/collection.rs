//! `lbssd collection`: one shard of a scan collection, mesh by mesh, through
//! [`crate::evaluation::collection`] (the same per-mesh job the Python package's Dask workers
//! run), with `--template` the template's spectrum and codes computed once before the first
//! mesh. Prints one line per mesh and a summary; exit code 1 when any mesh failed.

use super::error::{JobError, UsageError};
use crate::encoding::batch::BatchEncoder;
use crate::evaluation::collection::{
    remove_stale_temporaries, Collection, MeshStatus, OutputPaths, ProcessOptions, Shard, Template,
    TemplateError,
};
use crate::evaluation::mapping::CorrespondParams;
use crate::geometry::eigen::EigenParams;
use crate::geometry::interrupt::Interrupted;
use crate::learning::model::ExportError;
use std::path::Path;

/// Meshes of one `lbssd collection` run, by outcome.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Summary {
    /// Processed now.
    pub done: usize,
    /// Already done before.
    pub skipped: usize,
    /// Failed (each has its `.error` file).
    pub failed: usize,
}

/// Runs `lbssd collection` (see [`super::args::CollectionArgs`]).
///
/// # Errors
/// [`JobError::Usage`] for a bad `--shard`; the model's, the collection's and the template's
/// errors (all before any mesh is processed); [`JobError::Interrupted`]; a
/// [`JobError::Usage`]-free failure summary (exit code 1) when any mesh failed.
pub fn run(args: &super::args::CollectionArgs) -> Result<Summary, JobError> {
    let shard: Shard = args
        .shard
        .parse()
        .map_err(|e: crate::evaluation::collection::BadShard| UsageError(format!("--{e}")))?;
    if args.threads == 0 {
        return Err(UsageError("--threads must be at least 1".into()).into());
    }
    let encoder = load_encoder(&args.model)?;
    let collection = Collection::open(&args.input).map_err(CollectionFailed::List)?;
    let opts = ProcessOptions {
        spec: args.spec,
        k: args.k,
        eigen: EigenParams {
            threads: args.threads,
            ..EigenParams::default()
        },
        ..ProcessOptions::default()
    };
    let entries = collection.shard(shard);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads)
        .build()
        .map_err(|e| JobError::Io {
            path: args.output.clone(),
            source: std::io::Error::other(e),
        })?;
    let template = match &args.template {
        Some(path) => {
            let params = CorrespondParams {
                cue: (!args.no_orientation)
                    .then(crate::evaluation::mapping::OrientationCue::default),
                ..CorrespondParams::default()
            };
            let t = pool
                .install(|| Template::load(path, &encoder, params, args.k, &opts.eigen))
                .map_err(CollectionFailed::Template)?;
            println!(
                "template: {} ({} vertices, {} eigenpairs)",
                path.display(),
                t.mesh.vertices.len(),
                t.values.len()
            );
            Some(t)
        }
        None => None,
    };
    println!(
        "collection: {} ({} meshes, shard {}/{}: {})",
        args.input.display(),
        collection.entries.len(),
        shard.index,
        shard.count,
        entries.len()
    );
    let mut summary = Summary::default();
    for entry in entries {
        let out = OutputPaths::new(&args.output, entry);
        let status = pool.install(|| {
            crate::evaluation::collection::process(
                &collection.mesh_path(entry),
                &out,
                &encoder,
                &opts,
                template.as_ref(),
            )
        });
        match status {
            MeshStatus::Done {
                vertices, seconds, ..
            } => {
                summary.done += 1;
                println!("done {entry} ({vertices} vertices, {seconds:.2} s)");
            }
            MeshStatus::Skipped => summary.skipped += 1,
            MeshStatus::Failed(message) => {
                summary.failed += 1;
                eprintln!("lbssd: error: {message}");
            }
            MeshStatus::Interrupted => return Err(Interrupted.into()),
        }
    }
    let _ = remove_stale_temporaries(&args.output);
    println!(
        "collection: {} done, {} skipped (done before), {} failed",
        summary.done, summary.skipped, summary.failed
    );
    if summary.failed > 0 {
        return Err(CollectionFailed::Meshes(summary.failed).into());
    }
    Ok(summary)
}

/// A model file as the batched encoder.
fn load_encoder(path: &Path) -> Result<BatchEncoder, JobError> {
    let bytes = std::fs::read(path).map_err(|source| {
        JobError::Export(ExportError::Io {
            path: path.to_path_buf(),
            source,
        })
    })?;
    BatchEncoder::from_bytes(&bytes).map_err(|source| {
        JobError::Export(ExportError::Invalid {
            path: path.to_path_buf(),
            source,
        })
    })
}

/// Why `lbssd collection` did not succeed as a whole.
#[derive(Debug, thiserror::Error)]
pub enum CollectionFailed {
    /// The collection could not be listed.
    #[error(transparent)]
    List(#[from] crate::evaluation::collection::CollectionError),
    /// The template could not be prepared.
    #[error(transparent)]
    Template(#[from] TemplateError),
    /// Some meshes failed (their `.error` files say why).
    #[error("{0} mesh(es) failed; their .error files under the output folder say why")]
    Meshes(usize),
}

impl From<CollectionFailed> for JobError {
    fn from(e: CollectionFailed) -> Self {
        JobError::Collection(e)
    }
}
