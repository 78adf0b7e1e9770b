//! Model files (`.lbssd`) on disk: [`TrainedModel`]s saved and staged atomically
//! ([`super::atomic`]), read back with the core's checks, and int8 quantisation of a model file
//! ([`quantize_bytes`]). The byte layout is `lbssd_core::model`'s.

use super::atomic::{write_bytes_atomic, Transaction};
use crate::learning::model::{ExportError, TrainedModel};
use lbssd_core::Model;
use std::path::Path;

impl TrainedModel {
    /// Writes the model file atomically.
    ///
    /// # Errors
    /// As [`TrainedModel::to_bytes`], and [`ExportError::Io`].
    pub fn save(&self, path: &Path) -> Result<(), ExportError> {
        let bytes = self.to_bytes()?;
        write_bytes_atomic(path, &bytes).map_err(|source| ExportError::Io {
            path: path.to_path_buf(),
            source,
        })
    }

    /// [`save`](Self::save) staged in `tx`: the file appears when `tx` is committed.
    ///
    /// # Errors
    /// As [`save`](Self::save).
    pub fn stage(&self, tx: &mut Transaction, path: &Path) -> Result<(), ExportError> {
        let bytes = self.to_bytes()?;
        tx.write_bytes(path, &bytes)
            .map_err(|source| ExportError::Io {
                path: path.to_path_buf(),
                source,
            })
    }

    /// [`save_int8`](Self::save_int8) staged in `tx`: the file appears when `tx` is committed.
    ///
    /// # Errors
    /// As [`save_int8`](Self::save_int8).
    pub fn stage_int8(&self, tx: &mut Transaction, path: &Path) -> Result<(), ExportError> {
        let bytes = self.to_bytes_int8()?;
        tx.write_bytes(path, &bytes)
            .map_err(|source| ExportError::Io {
                path: path.to_path_buf(),
                source,
            })
    }

    /// Writes the model file with int8 weights ([`TrainedModel::to_bytes_int8`]) atomically.
    ///
    /// # Errors
    /// As [`TrainedModel::to_bytes`], and [`ExportError::Io`].
    pub fn save_int8(&self, path: &Path) -> Result<(), ExportError> {
        let bytes = self.to_bytes_int8()?;
        write_bytes_atomic(path, &bytes).map_err(|source| ExportError::Io {
            path: path.to_path_buf(),
            source,
        })
    }

    /// Reads a model file.
    ///
    /// # Errors
    /// [`ExportError::Io`] when the file cannot be read; [`ExportError::Invalid`] with the core's
    /// reason (bad magic, truncated, checksum mismatch, …) when it is not a valid model.
    pub fn load(path: &Path) -> Result<Self, ExportError> {
        let bytes = std::fs::read(path).map_err(|source| ExportError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let model = Model::from_bytes(&bytes).map_err(|source| ExportError::Invalid {
            path: path.to_path_buf(),
            source,
        })?;
        Ok(Self::from_core(&model))
    }
}

/// Quantises every `f32` layer of a model file to int8 (format version 2, [`lbssd_core::Weights::Int8`]):
/// per output row `scale = max |w| / 127` and `q = round(w / scale)` (nearest, halves away
/// from zero; `lbssd_core::Model::quantized`, the one quantiser, which the firmware uses too). Biases, spline, WKS block and
/// z-score stay as they are; layers already in int8 are kept. Returns the new file's bytes.
///
/// # Errors
/// [`ExportError::Format`] when `bytes` is not a valid model (the core's reason).
pub fn quantize_bytes(bytes: &[u8]) -> Result<Vec<u8>, ExportError> {
    let model = Model::from_bytes(bytes)?;
    let mut scratch = vec![0u8; model.quantized_scratch_len()];
    let q = model.quantized(&mut scratch)?;
    let mut out = vec![0u8; q.encoded_len()];
    let n = q.write(&mut out)?.len();
    out.truncate(n);
    Ok(out)
}

impl TrainedModel {
    /// The model file with int8 weights: [`quantize_bytes`] of [`TrainedModel::to_bytes`].
    ///
    /// # Errors
    /// As [`TrainedModel::to_bytes`].
    pub fn to_bytes_int8(&self) -> Result<Vec<u8>, ExportError> {
        quantize_bytes(&self.to_bytes()?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::learning::model::fixtures::model;
    use crate::learning::nn::{Act, Mlp};

    #[test]
    fn quantized_export_is_v2_int8_and_stays_close_to_f32() {
        let m = model(6);
        let f = m.to_bytes().unwrap();
        let q = m.to_bytes_int8().unwrap();
        assert_eq!((f[8], q[8]), (1, 2));
        assert!(q.len() * 2 < f.len(), "{} vs {} bytes", q.len(), f.len());
        let (fm, qm) = (
            Model::from_bytes(&f).unwrap(),
            Model::from_bytes(&q).unwrap(),
        );
        assert!(qm.layers().iter().all(|l| l.weights.is_int8()));
        // Quantising twice changes nothing.
        assert_eq!(quantize_bytes(&q).unwrap(), q);
        // Dequantised weights are within half a step of the originals.
        for (a, b) in fm.layers().iter().zip(qm.layers()) {
            let lbssd_core::Weights::Int8 { scales, .. } = b.weights else {
                unreachable!()
            };
            let inputs = usize::from(a.inputs);
            for (k, (x, y)) in a.weights.iter().zip(b.weights.iter()).enumerate() {
                let step = scales.get(k / inputs).unwrap();
                assert!((x - y).abs() <= 0.5 * step + 1e-7, "{x} vs {y}");
            }
        }
        assert!(matches!(
            quantize_bytes(&f[..10]),
            Err(ExportError::Format(lbssd_core::Error::Truncated { .. }))
        ));
        // `save_int8` (`lbssd train --int8`) writes exactly these bytes, atomically: nothing is
        // left beside the file, and a write into a missing folder leaves nothing at all.
        let dir = std::env::temp_dir().join(format!("lbssd-int8-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("m.lbssd");
        m.save_int8(&p).unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), q);
        let names: Vec<_> = std::fs::read_dir(&dir).unwrap().collect();
        assert_eq!(names.len(), 1, "only the model file: {names:?}");
        let missing = dir.join("no-such-dir").join("m.lbssd");
        assert!(matches!(m.save_int8(&missing), Err(ExportError::Io { .. })));
        assert!(!missing.exists());
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn bad_models_are_errors() {
        let mut m = model(1);
        m.mlp.layers[0].w[(0, 0)] = f32::NAN;
        assert!(matches!(
            m.to_bytes(),
            Err(ExportError::Format(lbssd_core::Error::NonFinite))
        ));
        let wide = TrainedModel {
            mlp: Mlp::new(&[12, 300, 32], Act::Tanh, 1),
            ..model(1)
        };
        assert!(wide.to_bytes().is_err());
        let dir = std::env::temp_dir().join(format!("lbssd-export-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("m.lbssd");
        model(2).save(&p).unwrap();
        assert_eq!(TrainedModel::load(&p).unwrap(), model(2));
        let mut bytes = std::fs::read(&p).unwrap();
        bytes[30] ^= 1;
        std::fs::write(&p, &bytes).unwrap();
        let err = TrainedModel::load(&p).unwrap_err().to_string();
        assert!(err.contains("m.lbssd") && err.contains("CRC-32"), "{err}");
        std::fs::remove_dir_all(&dir).ok();
    }
}
