//! Spectrum files (`.spec`) on disk: [`fn@write`] and [`stage`] put a
//! [`SpectrumRecord`] in place atomically ([`super::atomic`]); the byte layout, the encoder and the
//! checked reader are `lbssd_geometry::spectrum::file`'s.

use super::atomic::{write_bytes_atomic, Transaction};
use lbssd_geometry::spectrum::{Precision, SpectrumFileError, SpectrumRecord};
use std::path::Path;

/// Writes `record` to `path` atomically (temporary file in the same directory + rename).
///
/// # Errors
/// [`SpectrumFileError::Io`] and those of [`SpectrumRecord::to_bytes`].
pub fn write(
    record: &SpectrumRecord,
    path: &Path,
    precision: Precision,
) -> Result<(), SpectrumFileError> {
    let bytes = record.to_bytes(precision)?;
    write_bytes_atomic(path, &bytes).map_err(|source| SpectrumFileError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// [`fn@write`] staged in `tx`: the file appears when `tx` is committed.
///
/// # Errors
/// As [`fn@write`].
pub fn stage(
    tx: &mut Transaction,
    record: &SpectrumRecord,
    path: &Path,
    precision: Precision,
) -> Result<(), SpectrumFileError> {
    let bytes = record.to_bytes(precision)?;
    tx.write_bytes(path, &bytes)
        .map_err(|source| SpectrumFileError::Io {
            path: path.to_path_buf(),
            source,
        })
}
