//! `lbssd encode`: per-vertex codes of one shape in a `.codes` file, from the fast batched host
//! encoder (fewer than 0.1% of the bits may differ from `lbssd-core`'s bit-exact encoder).

use super::error::JobError;
use super::inputs::{load_spectrum, LoadedSpectrum};
use crate::encoding::codes::Codes;
use crate::learning::model::TrainedModel;
use std::path::Path;

/// `lbssd encode`: the codes of every vertex of `input` (a mesh or a `.spec`; a mesh with its
/// precomputed `spectrum`) under `model`, from the batched encoder
/// ([`TrainedModel::encode_batched`]), written to `output`.
///
/// # Errors
/// [`JobError`] naming the file.
pub fn encode(
    model: &Path,
    input: &Path,
    spectrum: Option<&Path>,
    output: &Path,
) -> Result<Codes, JobError> {
    let m = TrainedModel::load(model)?;
    let s = load_spectrum(input, spectrum, m.eigenpairs)?;
    let codes = encode_shape(&m, &s, spectrum.unwrap_or(input))?;
    crate::geometry::interrupt::check()?;
    codes.save(output)?;
    Ok(codes)
}

/// Encodes one loaded shape with the batched encoder ([`TrainedModel::encode_batched`]); errors
/// name `path` (the spectrum's source).
pub(crate) fn encode_shape(
    m: &TrainedModel,
    s: &LoadedSpectrum,
    path: &Path,
) -> Result<Codes, JobError> {
    m.encode_batched(&s.values, s.vectors.as_ref())
        .map_err(|source| JobError::Encode {
            path: path.to_path_buf(),
            source,
        })
}
