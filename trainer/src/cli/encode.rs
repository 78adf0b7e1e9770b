//! `lbssd encode`: per-vertex codes of one shape in a `.codes` file, from the fast batched host
//! encoder (fewer than 0.1% of the bits may differ from `lbssd-core`'s bit-exact encoder).

use super::error::JobError;
use super::inputs::{load_spectrum, LoadedSpectrum};
use crate::encoding::codes::Codes;
use crate::learning::model::TrainedModel;
use std::path::Path;

/// `lbssd encode`: the codes of every vertex of `input` (a mesh or a `.spec`; a mesh with its
/// precomputed `spectrum`) under `model`, from the batched encoder
/// ([`TrainedModel::encode_batched`]), written to `output`; with `pre_activations`, also the
/// batched encoder's last-layer pre-activations (`#V × r` float64 `.npy`, the values whose signs
/// are the bits), committed together with the codes.
///
/// # Errors
/// [`JobError`] naming the file.
pub fn encode(
    model: &Path,
    input: &Path,
    spectrum: Option<&Path>,
    output: &Path,
    pre_activations: Option<&Path>,
) -> Result<Codes, JobError> {
    let m = TrainedModel::load(model)?;
    let s = load_spectrum(input, spectrum, m.eigenpairs)?;
    let codes = encode_shape(&m, &s, spectrum.unwrap_or(input))?;
    let pre = match pre_activations {
        Some(_) => {
            let bytes = m.to_bytes().map_err(|e| JobError::Encode {
                path: model.to_path_buf(),
                source: crate::encoding::codes::CodesError::Invalid {
                    path: model.to_path_buf(),
                    what: e.to_string(),
                },
            })?;
            let enc = crate::encoding::batch::BatchEncoder::from_bytes(&bytes).map_err(|e| {
                JobError::Encode {
                    path: model.to_path_buf(),
                    source: e.into(),
                }
            })?;
            let z = enc
                .pre_activations(&s.values, s.vectors.as_ref())
                .map_err(|source| JobError::Encode {
                    path: spectrum.unwrap_or(input).to_path_buf(),
                    source,
                })?;
            Some(faer::Mat::<f64>::from_fn(z.nrows(), z.ncols(), |i, j| {
                f64::from(z[(i, j)])
            }))
        }
        None => None,
    };
    crate::geometry::interrupt::check()?;
    let mut tx = crate::formats::atomic::Transaction::new();
    tx.write_bytes(output, &codes.to_bytes())
        .map_err(super::error::io(output))?;
    if let (Some(path), Some(z)) = (pre_activations, &pre) {
        crate::formats::numpy::stage_npy(&mut tx, path, z).map_err(super::error::io(path))?;
    }
    tx.commit()?;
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
