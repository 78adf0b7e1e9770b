//! A trained descriptor model on the host, its fast batched encoder, and its export to (and import
//! from) the `.lbssd` file format that `lbssd-core` reads.

use crate::features::InputSpec;
use crate::nn::{Act, Dense, Mlp};
use faer::MatRef;
use lbssd_core::{F32Le, Layer, Model, Normalization, SplineTable, WksBlock};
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

/// A descriptor model on the host: the input block (spline table, optional WKS), optional
/// z-score statistics, and the network. Its bits are those `lbssd_core::Model::encode` produces
/// from the exported file.
#[derive(Clone, Debug, PartialEq)]
pub struct TrainedModel {
    /// Eigenpairs `s` per shape the model consumes.
    pub eigenpairs: usize,
    /// The spline table of Eq. 5 (fitted on training eigenvalues).
    pub spline: SplineTable,
    /// Number of WKS energies `E` appended to the geometry vector (format version 2), or `None`.
    /// See [`crate::features`]; the network's input width is `m + E`.
    pub wks_energies: Option<u16>,
    /// `(mean, inv_std)` per input dimension (`m + E` each), when inputs are z-scored.
    pub zscore: Option<(Vec<f32>, Vec<f32>)>,
    /// The network, `m + E → … → r`.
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

    /// A model for the input block `spec` (its eigenpairs, spline and WKS energies).
    pub fn new(spec: InputSpec, zscore: Option<(Vec<f32>, Vec<f32>)>, mlp: Mlp<f32>) -> Self {
        TrainedModel {
            eigenpairs: spec.eigenpairs,
            spline: spec.spline,
            wks_energies: spec.wks_energies,
            zscore,
            mlp,
        }
    }

    /// The model's input block.
    pub fn input_spec(&self) -> InputSpec {
        InputSpec {
            eigenpairs: self.eigenpairs,
            spline: self.spline,
            wks_energies: self.wks_energies,
        }
    }

    /// The input vectors (`(m + E) × #V`, not z-scored) of a shape for this model:
    /// [`crate::features::input_vectors`] with [`TrainedModel::input_spec`].
    ///
    /// # Errors
    /// As [`crate::features::input_vectors`].
    pub fn input_vectors(
        &self,
        values: &[f64],
        vectors: MatRef<'_, f64>,
    ) -> Result<DMatrix<f32>, lbssd_core::Error> {
        crate::features::input_vectors(&self.input_spec(), values, vectors)
    }

    /// Applies the z-score (if any) to input vectors `g` (`(m + E) × n`) in place.
    pub fn normalise(&self, g: &mut DMatrix<f32>) {
        if let Some((mean, inv)) = &self.zscore {
            for mut col in g.column_iter_mut() {
                for ((v, mu), k) in col.iter_mut().zip(mean).zip(inv) {
                    *v = (*v - mu) * k;
                }
            }
        }
    }

    /// The last layer's pre-activations (`r × n`) for input vectors `g` (`(m + E) × n` from
    /// [`TrainedModel::input_vectors`], not yet normalised); bits are the positive entries.
    pub fn pre_activation(&self, g: &DMatrix<f32>) -> DMatrix<f32> {
        let mut x = g.clone();
        self.normalise(&mut x);
        self.mlp.pre_activation(x)
    }

    /// The model file bytes (`lbssd-core` format: version 1 without a WKS block, else 2).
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
                    weights: F32Le::new(w)?.into(),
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
        let model = Model::with_wks(
            u16_of(self.bits())?,
            u16_of(self.eigenpairs)?,
            self.spline,
            self.wks_energies.map(|energies| WksBlock { energies }),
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

    /// [`save`](Self::save) staged in `tx`: the file appears when `tx` is committed.
    ///
    /// # Errors
    /// As [`save`](Self::save).
    pub fn stage(
        &self,
        tx: &mut crate::atomic::Transaction,
        path: &Path,
    ) -> Result<(), ExportError> {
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
    pub fn stage_int8(
        &self,
        tx: &mut crate::atomic::Transaction,
        path: &Path,
    ) -> Result<(), ExportError> {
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
            wks_energies: model.wks().map(|w| w.energies),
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
            wks_energies: None,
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

    /// A test shape's real spectrum (the demo worm, 1,682 vertices, 80 eigenpairs), a spline
    /// fitted on it, WKS on, the z-score fitted on its own inputs, and a random network.
    #[test]
    fn host_bits_equal_core_bits_with_wks_on_a_real_spectrum() {
        use crate::codes::Codes;
        use crate::demo_shapes::{worm, WormParams};
        let shape = crate::experiment::prepare(
            "worm",
            "worm",
            worm(&WormParams::default(), 1, 7),
            80,
            None,
            1,
        )
        .unwrap();
        let spline = crate::descriptors::fit_spline(&shape.values, 40, 99.0);
        let spec = InputSpec::new(spline, 80).with_wks(100);
        let x =
            crate::features::input_vectors(&spec, &shape.values, shape.vectors.as_ref()).unwrap();
        assert_eq!(x.nrows(), 140);
        let n = x.ncols() as f32;
        let mean: Vec<f32> = x.row_iter().map(|r| r.sum() / n).collect();
        let inv: Vec<f32> = x
            .row_iter()
            .zip(&mean)
            .map(|(r, mu)| {
                let var = r.iter().map(|v| (v - mu) * (v - mu)).sum::<f32>() / n;
                1.0 / var.sqrt().max(1e-6)
            })
            .collect();
        let m = TrainedModel::new(
            spec,
            Some((mean, inv)),
            Mlp::<f32>::new(&[140, 100, 80, 64], Act::Tanh, 11),
        );
        let bytes = m.to_bytes().unwrap();
        assert_eq!(bytes[8], 2, "a WKS model is format version 2");
        let core = Model::from_bytes(&bytes).unwrap();
        assert_eq!(TrainedModel::from_core(&core), m);
        let host = crate::descriptors::pack_u64(&m.pre_activation(&x));
        let Codes::B64(dev) = Codes::encode(&bytes, &shape.values, shape.vectors.as_ref()).unwrap()
        else {
            panic!("64-bit codes expected")
        };
        let same = host.iter().zip(&dev).filter(|(a, b)| a == b).count();
        assert!(
            same as f64 >= 0.999 * host.len() as f64,
            "{same}/{} vertices with identical bits",
            host.len()
        );
    }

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
