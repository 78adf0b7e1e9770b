//! A trained descriptor model on the host, its fast batched encoder, and its export to (and import
//! from) the `.lbssd` file format that `lbssd-core` reads.

use crate::nn::{Act, Dense, Mlp};
use lbssd_core::{F32Le, Layer, Model, Normalization, SplineTable};
use nalgebra::{DMatrix, DVector};
use std::path::Path;

/// Errors of exporting or importing a model.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    /// The model does not fit the core's format (a dimension out of range, a NaN weight, …).
    #[error("model does not fit the .lbssd format: {0}")]
    Format(#[from] lbssd_core::Error),
    /// A dimension exceeds the format's `u16` fields.
    #[error("dimension {0} exceeds the .lbssd format's limits")]
    TooLarge(usize),
    /// Writing or reading the file failed.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: std::path::PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// Reading: the file is not a valid model.
    #[error("{path}: {source}")]
    Invalid {
        /// The file.
        path: std::path::PathBuf,
        /// What the core's decoder reported.
        source: lbssd_core::Error,
    },
}

/// A descriptor model on the host: the spline table, optional z-score statistics, and the
/// network. Its bits are those `lbssd_core::Model::encode` produces from the exported file.
#[derive(Clone, Debug, PartialEq)]
pub struct TrainedModel {
    /// Eigenpairs `s` per shape the model consumes.
    pub eigenpairs: usize,
    /// The spline table of Eq. 5 (fitted on training eigenvalues).
    pub spline: SplineTable,
    /// `(mean, inv_std)` per geometry-vector dimension, when inputs are z-scored.
    pub zscore: Option<(Vec<f32>, Vec<f32>)>,
    /// The network, `m → … → r`.
    pub mlp: Mlp<f32>,
}

fn u16_of(v: usize) -> Result<u16, ExportError> {
    u16::try_from(v).map_err(|_| ExportError::TooLarge(v))
}

fn le(values: &[f32]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}

impl TrainedModel {
    /// Descriptor bits `r`.
    pub fn bits(&self) -> usize {
        self.mlp.outputs()
    }

    /// Applies the z-score (if any) to geometry vectors `g` (`m × n`) in place.
    pub fn normalise(&self, g: &mut DMatrix<f32>) {
        if let Some((mean, inv)) = &self.zscore {
            for mut col in g.column_iter_mut() {
                for ((v, mu), k) in col.iter_mut().zip(mean).zip(inv) {
                    *v = (*v - mu) * k;
                }
            }
        }
    }

    /// The last layer's pre-activations (`r × n`) for geometry vectors `g` (`m × n`, not yet
    /// normalised); bits are the positive entries.
    pub fn pre_activation(&self, g: &DMatrix<f32>) -> DMatrix<f32> {
        let mut x = g.clone();
        self.normalise(&mut x);
        self.mlp.pre_activation(x)
    }

    /// The model file bytes (`lbssd-core` format, current version).
    ///
    /// # Errors
    /// [`ExportError::Format`] when the core rejects the model (for example a width above 256,
    /// an unsupported bit count, or a non-finite weight); [`ExportError::TooLarge`].
    pub fn to_bytes(&self) -> Result<Vec<u8>, ExportError> {
        let weights: Vec<(Vec<u8>, Vec<u8>)> = self
            .mlp
            .layers
            .iter()
            .map(|l| {
                // nalgebra is column-major; the format is row-major (row o feeds output o).
                let row_major: Vec<f32> = l.w.transpose().iter().copied().collect();
                (le(&row_major), le(l.b.as_slice()))
            })
            .collect();
        let layers = self
            .mlp
            .layers
            .iter()
            .zip(&weights)
            .map(|(l, (w, b))| {
                Ok(Layer {
                    inputs: u16_of(l.w.ncols())?,
                    outputs: u16_of(l.w.nrows())?,
                    activation: l.act.to_core(),
                    weights: F32Le::new(w)?,
                    bias: F32Le::new(b)?,
                })
            })
            .collect::<Result<Vec<_>, ExportError>>()?;
        let norm_bytes = self.zscore.as_ref().map(|(m, s)| (le(m), le(s)));
        let normalization = match &norm_bytes {
            None => Normalization::None,
            Some((m, s)) => Normalization::ZScore {
                mean: F32Le::new(m)?,
                inv_std: F32Le::new(s)?,
            },
        };
        let model = Model::new(
            u16_of(self.bits())?,
            u16_of(self.eigenpairs)?,
            self.spline,
            normalization,
            &layers,
        )?;
        let mut out = vec![0u8; model.encoded_len()];
        let n = model.write(&mut out)?.len();
        out.truncate(n);
        Ok(out)
    }

    /// Writes the model file atomically.
    ///
    /// # Errors
    /// As [`TrainedModel::to_bytes`], and [`ExportError::Io`].
    pub fn save(&self, path: &Path) -> Result<(), ExportError> {
        let bytes = self.to_bytes()?;
        crate::atomic::write_bytes_atomic(path, &bytes).map_err(|source| ExportError::Io {
            path: path.to_path_buf(),
            source,
        })
    }

    /// Rebuilds a host model from a decoded core model.
    pub fn from_core(model: &Model<'_>) -> Self {
        let layers = model
            .layers()
            .iter()
            .map(|l| {
                let (i, o) = (usize::from(l.inputs), usize::from(l.outputs));
                let w: Vec<f32> = l.weights.iter().collect();
                Dense {
                    w: DMatrix::from_row_slice(o, i, &w),
                    b: DVector::from_iterator(o, l.bias.iter()),
                    act: match l.activation {
                        lbssd_core::Activation::Identity => Act::Identity,
                        lbssd_core::Activation::Tanh => Act::Tanh,
                        lbssd_core::Activation::Relu => Act::Relu,
                    },
                }
            })
            .collect();
        let zscore = match model.normalization() {
            Normalization::None => None,
            Normalization::ZScore { mean, inv_std } => {
                Some((mean.iter().collect(), inv_std.iter().collect()))
            }
        };
        TrainedModel {
            eigenpairs: model.eigenpairs(),
            spline: model.spline(),
            zscore,
            mlp: Mlp { layers },
        }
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nn::SplitMix;

    fn model(seed: u64) -> TrainedModel {
        let mut rng = SplitMix(seed);
        let mut mlp = Mlp::<f32>::new(&[12, 10, 8, 32], Act::Tanh, seed);
        for l in &mut mlp.layers {
            l.b.iter_mut()
                .for_each(|b| *b = (rng.normal() * 0.1) as f32);
        }
        TrainedModel {
            eigenpairs: 30,
            spline: SplineTable {
                bases: 12,
                origin: -30.0,
                spacing: 10.0,
            },
            zscore: Some((
                (0..12).map(|i| 0.01 * i as f32).collect(),
                (0..12).map(|i| 1.0 + i as f32).collect(),
            )),
            mlp,
        }
    }

    #[test]
    fn export_import_round_trip_is_exact() {
        let m = model(3);
        let bytes = m.to_bytes().unwrap();
        let core = Model::from_bytes(&bytes).unwrap();
        assert_eq!(core.bits(), 32);
        assert_eq!(TrainedModel::from_core(&core), m);
    }

    #[test]
    fn host_bits_equal_core_bits() {
        let m = model(5);
        let bytes = m.to_bytes().unwrap();
        let core = Model::from_bytes(&bytes).unwrap();
        let mut rng = SplitMix(8);
        let eig: Vec<f32> = (0..30).map(|k| 4.0 * k as f32).collect();
        let mut taps = vec![lbssd_core::SplineTap::default(); 30];
        let taps = core.spectrum_basis(&eig, &mut taps).unwrap();
        let rows: Vec<f32> = (0..200 * 30).map(|_| rng.normal() as f32).collect();
        let mut g = DMatrix::<f32>::zeros(12, 200);
        for (v, row) in rows.chunks_exact(30).enumerate() {
            let mut buf = [0.0f32; 12];
            core.geometry_vector(taps, row, &mut buf).unwrap();
            g.column_mut(v).copy_from_slice(&buf);
        }
        let s = m.pre_activation(&g);
        let host = crate::descriptors::pack_u64(&s);
        let mut same = 0;
        for (v, row) in rows.chunks_exact(30).enumerate() {
            let c: u32 = core.encode(taps, row).unwrap();
            same += usize::from(u64::from(c) == host[v]);
        }
        // Different summation order can flip a bit whose pre-activation is within rounding of 0.
        assert!(same >= 199, "{same}/200 identical");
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
