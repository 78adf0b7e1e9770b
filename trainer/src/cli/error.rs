//! Errors of the `lbssd` subcommands and the exit code each maps to.
//!
//! | code | meaning |
//! |---|---|
//! | 0 | success |
//! | 1 | bad input or I/O error: the message names the file and the problem |
//! | 2 | usage error: bad arguments, from the parser or a [`UsageError`] checked before anything runs |
//! | 3 | eigensolver failure (an [`EigenError`] anywhere in the error's chain) |
//! | 130 | interrupted by SIGINT ([`EXIT_INTERRUPTED`]) |
//!
//! The code is chosen by the *types* in the error's source chain ([`exit_code`]), never by its text.

use crate::encoding::codes::CodesError;
use crate::evaluation::dataset::DatasetError;
use crate::evaluation::protocol::ProtocolError;
use crate::evaluation::ExperimentError;
use crate::formats::atomic::CommitError;
use crate::geometry::eigen::EigenError;
use crate::geometry::interrupt::Interrupted;
use crate::geometry::mesh::MeshError;
use crate::geometry::spectrum::{ComputeError, SpectrumFileError};
use crate::learning::model::ExportError;
use std::path::{Path, PathBuf};

/// Exit code of a run stopped by SIGINT (128 + 2, the shell convention).
pub const EXIT_INTERRUPTED: u8 = 130;

/// An argument is unusable; the text names the flag and what is accepted (exit code 2).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct UsageError(pub String);

/// Errors of a subcommand; each names the file or shape concerned.
#[derive(Debug, thiserror::Error)]
pub enum JobError {
    /// The pipeline failed.
    #[error(transparent)]
    Experiment(#[from] ExperimentError),
    /// The training data could not be built.
    #[error(transparent)]
    TrainingData(#[from] crate::learning::data::TrainingDataError),
    /// The real-data split could not be loaded.
    #[error(transparent)]
    Protocol(#[from] ProtocolError),
    /// The dataset folder is unusable.
    #[error(transparent)]
    Dataset(#[from] DatasetError),
    /// A user's collection (`--manifest`) is unusable.
    #[error(transparent)]
    Manifest(#[from] crate::evaluation::manifest::ManifestError),
    /// A model could not be written or read.
    #[error(transparent)]
    Export(#[from] ExportError),
    /// Encoding or matching failed.
    #[error(transparent)]
    Codes(#[from] CodesError),
    /// Encoding one input failed (too few eigenpairs for the model, non-finite values, …).
    #[error("{path}: {source}")]
    Encode {
        /// The input (mesh or spectrum file).
        path: PathBuf,
        /// Why.
        source: CodesError,
    },
    /// A mesh could not be read or written.
    #[error(transparent)]
    Mesh(#[from] MeshError),
    /// A spectrum file could not be read.
    #[error(transparent)]
    Spectrum(#[from] SpectrumFileError),
    /// Computing a spectrum failed.
    #[error("{path}: {source}")]
    Compute {
        /// The mesh.
        path: PathBuf,
        /// Why.
        source: ComputeError,
    },
    /// Geodesic distances on a mesh failed.
    #[error("{path}: {source}")]
    Geodesic {
        /// The mesh.
        path: PathBuf,
        /// Why.
        source: crate::geometry::geodesic::GeodesicError,
    },
    /// A correspondence could not be computed (`lbssd correspond`).
    #[error("{path}: {source}")]
    Correspond {
        /// Shape A's file (the map's queries).
        path: PathBuf,
        /// Why.
        source: crate::evaluation::mapping::MapError,
    },
    /// A mesh's faces are not consistently oriented (needed by the orientation cue).
    #[error("{path}: {source}; `lbssd correspond --no-orientation` runs without the cue")]
    Orientation {
        /// The mesh.
        path: PathBuf,
        /// What is wrong.
        source: crate::geometry::refine::OrientationError,
    },
    /// The browser demo's pack could not be built.
    #[error(transparent)]
    WebDemo(#[from] crate::evaluation::web_demo::DemoError),
    /// Writing an output failed.
    #[error("{path}: {source}")]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// A collection could not be listed, or some of its meshes failed (`lbssd collection`).
    #[error(transparent)]
    Collection(super::collection::CollectionFailed),
    /// An argument is unusable (exit code 2).
    #[error("{0}")]
    Usage(#[from] UsageError),
    /// Interrupted by [`crate::geometry::interrupt::request`] (SIGINT in `lbssd`) before any
    /// output was written.
    #[error(transparent)]
    Interrupted(#[from] Interrupted),
}

impl From<CommitError> for JobError {
    fn from(e: CommitError) -> Self {
        match e {
            CommitError::Interrupted => JobError::Interrupted(Interrupted),
            CommitError::Io { path, source } => JobError::Io { path, source },
        }
    }
}

/// `JobError::Io` naming `path`, for `map_err`.
pub(crate) fn io(path: &Path) -> impl FnOnce(std::io::Error) -> JobError + '_ {
    move |source| JobError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// The exit code of a failed run (see the module docs): 2 when a [`UsageError`] is in the
/// error's source chain, 3 when an [`EigenError`] is, else 1.
pub fn exit_code(e: &anyhow::Error) -> u8 {
    if e.chain().any(|c| c.is::<UsageError>()) {
        2
    } else if e.chain().any(|c| c.is::<EigenError>()) {
        3
    } else {
        1
    }
}

/// The error and its causes joined by `: `, leaving out a cause whose text the message already
/// holds (most of our errors print their source inside their own message).
pub fn message(e: &anyhow::Error) -> String {
    let mut out = String::new();
    for cause in e.chain() {
        let text = cause.to_string();
        if !out.contains(&text) {
            if !out.is_empty() {
                out.push_str(": ");
            }
            out.push_str(&text);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exit_codes_follow_the_error_types_not_their_text() {
        let usage = anyhow::Error::from(JobError::from(UsageError("--bits 17: no".into())));
        assert_eq!(exit_code(&usage), 2);
        assert_eq!(message(&usage), "--bits 17: no");
        // A message that merely starts like a flag is not a usage error.
        let io = anyhow::Error::from(JobError::Io {
            path: "--methods".into(),
            source: std::io::Error::other("disk full"),
        });
        assert_eq!(exit_code(&io), 1);
        let eigen = anyhow::Error::from(JobError::Compute {
            path: "a.off".into(),
            source: ComputeError::Eigen(EigenError::BadParams("k must be positive")),
        });
        assert_eq!(exit_code(&eigen), 3);
        let nested = anyhow::Error::from(JobError::Experiment(ExperimentError::Spectrum {
            shape: "mesh000".into(),
            source: ComputeError::Eigen(EigenError::BadParams("x")),
        }));
        assert_eq!(exit_code(&nested), 3);
    }
}
