//! `lbssd quantize`: a copy of a model with int8 weights (format v2), written atomically.

use super::error::{io, JobError};
use crate::formats::atomic::write_bytes_atomic;
use crate::formats::model::quantize_bytes;
use crate::learning::model::ExportError;
use std::path::Path;

/// Quantises the model at `input` into `output` and prints the new summary and sizes.
///
/// # Errors
/// [`JobError::Io`]; [`ExportError::Invalid`] naming the file the core rejected.
pub fn run(input: &Path, output: &Path) -> Result<(), JobError> {
    let invalid = |path: &Path| {
        let path = path.to_path_buf();
        move |e: ExportError| match e {
            ExportError::Format(source) => ExportError::Invalid { path, source },
            other => other,
        }
    };
    let bytes = std::fs::read(input).map_err(io(input))?;
    let q = quantize_bytes(&bytes).map_err(invalid(input))?;
    write_bytes_atomic(output, &q).map_err(io(output))?;
    let model = lbssd_core::Model::from_bytes(&q)
        .map_err(ExportError::Format)
        .map_err(invalid(output))?;
    println!("{} ({} -> {} bytes)", model.summary(), bytes.len(), q.len());
    Ok(())
}
