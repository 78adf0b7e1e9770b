//! `lbssd inspect`: a model file's header (bits, eigenpairs, spline table, layer sizes).

use super::error::{io, JobError};
use crate::learning::model::ExportError;
use std::path::Path;

/// Prints the summary of the model file at `path`.
///
/// # Errors
/// [`JobError::Io`] when it cannot be read; [`ExportError::Invalid`] with the core's reason.
pub fn run(path: &Path) -> Result<(), JobError> {
    let bytes = std::fs::read(path).map_err(io(path))?;
    let model = lbssd_core::Model::from_bytes(&bytes).map_err(|source| ExportError::Invalid {
        path: path.to_path_buf(),
        source,
    })?;
    println!("{}", model.summary());
    Ok(())
}
