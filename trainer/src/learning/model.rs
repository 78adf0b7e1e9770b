//! A trained descriptor model on the host ([`TrainedModel`]): its input block, z-score and
//! network, its `lbssd-core` form (the `.lbssd` bytes, [`TrainedModel::to_bytes`] and
//! [`TrainedModel::from_core`]), and its two encoders: [`TrainedModel::encode_exact`] (bit for
//! bit the core's) and [`TrainedModel::encode_batched`] (the fast batched one). Files on disk
//! (save, load, int8) are `crate::formats::model`'s.

use super::nn::{Act, Dense, Mlp};
use crate::encoding::batch::BatchEncoder;
use crate::encoding::codes::{Codes, CodesError};
use crate::encoding::features::InputSpec;
use faer::MatRef;
use lbssd_core::{F32Le, Layer, Model, Normalization, SplineTable, WksBlock};
use nalgebra::{DMatrix, DVector};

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
    /// See [`crate::encoding::features`]; the network's input width is `m + E`.
    pub wks_energies: Option<u16>,
    /// `(mean, inv_std)` per input dimension (`m + E` each), when inputs are z-scored.
    pub zscore: Option<(Vec<f32>, Vec<f32>)>,
    /// The network, `m + E → … → r`.
    pub mlp: Mlp<f32>,
}

fn u16_of(v: usize) -> Result<u16, ExportError> {
    u16::try_from(v).map_err(|_| ExportError::TooLarge(v))
}

/// The little-endian bytes of `values`: the layout of `lbssd_core::F32Le`.
pub fn f32_le_bytes(values: &[f32]) -> Vec<u8> {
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
    /// [`crate::encoding::features::input_vectors`] with [`TrainedModel::input_spec`].
    ///
    /// # Errors
    /// As [`crate::encoding::features::input_vectors`].
    pub fn input_vectors(
        &self,
        values: &[f64],
        vectors: MatRef<'_, f64>,
    ) -> Result<DMatrix<f32>, lbssd_core::Error> {
        crate::encoding::features::input_vectors(&self.input_spec(), values, vectors)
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
                (f32_le_bytes(&row_major), f32_le_bytes(l.b.as_slice()))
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
        let norm_bytes = self
            .zscore
            .as_ref()
            .map(|(m, s)| (f32_le_bytes(m), f32_le_bytes(s)));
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

    /// Every vertex's code, **bit for bit what `lbssd-core` computes** on a microcontroller or in
    /// the browser from this model's file ([`Codes::encode_exact`] of [`TrainedModel::to_bytes`]).
    /// `values`: the shape's unit-area eigenvalues; `vectors`: its `#V × k` M-orthonormal
    /// eigenvectors (`k ≥ s`). What evaluation and `lbssd demo` run.
    ///
    /// # Errors
    /// As [`Codes::encode_exact`]; the export's format errors as [`CodesError::Invalid`].
    pub fn encode_exact(
        &self,
        values: &[f64],
        vectors: MatRef<'_, f64>,
    ) -> Result<Codes, CodesError> {
        Codes::encode_exact(&self.core_bytes()?, values, vectors)
    }

    /// Every vertex's code through the fast batched encoder ([`BatchEncoder`], about 20× the
    /// core's speed): a bit whose pre-activation is within rounding of zero may differ from
    /// [`TrainedModel::encode_exact`]'s (fewer than 0.1% of bits, tested). What `lbssd encode`
    /// and `lbssd match` run.
    ///
    /// # Errors
    /// As [`BatchEncoder::encode`]; the export's format errors as [`CodesError::Invalid`].
    pub fn encode_batched(
        &self,
        values: &[f64],
        vectors: MatRef<'_, f64>,
    ) -> Result<Codes, CodesError> {
        BatchEncoder::from_bytes(&self.core_bytes()?)?.encode(values, vectors)
    }

    /// [`TrainedModel::to_bytes`] with its error as a [`CodesError`].
    fn core_bytes(&self) -> Result<Vec<u8>, CodesError> {
        self.to_bytes().map_err(|e| CodesError::Invalid {
            path: std::path::PathBuf::from("<model>"),
            what: e.to_string(),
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
}

/// Small models and spectra for the unit tests of this folder and the folders above it.
#[cfg(test)]
pub(crate) mod fixtures {
    use super::TrainedModel;
    use crate::learning::nn::{Act, Mlp};
    use faer::Mat;
    use lbssd_core::{SplineTable, SplitMix64 as SplitMix};

    /// A 12-10-8-32 model over 30 eigenpairs with z-scored inputs and random biases.
    pub(crate) fn model(seed: u64) -> TrainedModel {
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

    /// A 10-16-`bits` model over 20 eigenpairs and a random 300-vertex, 25-pair "spectrum".
    pub(crate) fn setup(bits: usize) -> (TrainedModel, Vec<f64>, Mat<f64>) {
        let model = TrainedModel {
            eigenpairs: 20,
            spline: lbssd_core::SplineTable {
                bases: 10,
                origin: -15.0,
                spacing: 5.0,
            },
            wks_energies: None,
            zscore: None,
            mlp: Mlp::new(&[10, 16, bits], Act::Tanh, bits as u64),
        };
        let mut rng = SplitMix(1);
        let values: Vec<f64> = (0..25).map(|k| 1.5 * k as f64).collect();
        let vectors = Mat::from_fn(300, 25, |_, _| rng.normal());
        (model, values, vectors)
    }
}

#[cfg(test)]
mod tests {
    use super::fixtures::model;
    use super::*;
    use lbssd_core::SplitMix64 as SplitMix;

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
        let host = crate::encoding::descriptors::pack_u64(&s);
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
        use crate::geometry::eigen::EigenParams;
        use crate::geometry::shapes::worm::{worm, WormParams};
        let params = EigenParams {
            k: 80,
            threads: 1,
            ..EigenParams::default()
        };
        let shape =
            crate::geometry::spectrum::compute(&worm(&WormParams::default(), 1, 7), &params)
                .unwrap()
                .record;
        let spline = crate::encoding::descriptors::fit_spline(&shape.values, 40, 99.0);
        let spec = InputSpec::new(spline, 80).with_wks(100);
        let x =
            crate::encoding::features::input_vectors(&spec, &shape.values, shape.vectors.as_ref())
                .unwrap();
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
        let host = crate::encoding::descriptors::pack_u64(&m.pre_activation(&x));
        let Codes::B64(dev) =
            Codes::encode_exact(&bytes, &shape.values, shape.vectors.as_ref()).unwrap()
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
}
