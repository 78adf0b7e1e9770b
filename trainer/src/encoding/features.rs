//! The model's input vectors: the one definition of what the network sees, shared by training,
//! export, evaluation and the tests, so the trainer and `lbssd-core` cannot drift apart.
//!
//! A model's input for vertex `x` is the L2-normalised geometry vector `g(x)` (Eq. 5, `m`
//! values, [`super::descriptors::geometry_vectors`]) followed, when the model has a WKS block,
//! by the `E` WKS values of the same `s` eigenpairs ([`super::descriptors::wks`], pyFM
//! conventions). The z-score (training-set statistics) then applies to all `m + E` values. This
//! is format version 2's input block; `lbssd_core::Model::input_vector` computes the same
//! vector on the device (agreement to 1e-5 is tested).
//!
//! ```
//! use lbssd_trainer::encoding::features::{input_vectors, InputSpec};
//! use lbssd_core::SplineTable;
//! let spline = SplineTable { bases: 8, origin: -15.0, spacing: 5.0 };
//! let spec = InputSpec::new(spline, 20).with_wks(10);
//! assert_eq!(spec.width(), 18);
//! let values: Vec<f64> = (0..20).map(|k| 1.5 * k as f64).collect();
//! let vectors = faer::Mat::from_fn(50, 20, |i, k| ((i * 7 + k * 3) % 11) as f64 - 5.0);
//! let x = input_vectors(&spec, &values, vectors.as_ref())?;
//! assert_eq!((x.nrows(), x.ncols()), (18, 50));
//! # Ok::<(), lbssd_core::Error>(())
//! ```

use super::descriptors::{geometry_vectors, wks};
use faer::MatRef;
use lbssd_core::{Model, SplineTable, WksBlock, WKS_MIN_EIGENVALUE};
use nalgebra::DMatrix;

/// The energies the prototype used for the WKS input block (issue 7: "the WKS (100 energies)").
pub const DEFAULT_WKS_ENERGIES: u16 = 100;

/// What a model takes as input: `s` eigenpairs, the spline table of the `m`-dimensional geometry
/// vector, and an optional WKS block of `E` energies. Build it with [`InputSpec::new`] (and
/// [`InputSpec::with_wks`]) when training, or [`InputSpec::of_model`] from a decoded model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InputSpec {
    /// Eigenpairs `s` per shape (the first `s` of the spectrum are used).
    pub eigenpairs: usize,
    /// The spline table of Eq. 5 (`m = spline.bases`).
    pub spline: SplineTable,
    /// Number of WKS energies `E` appended to the geometry vector, or `None`.
    pub wks_energies: Option<u16>,
}

impl InputSpec {
    /// Geometry vector only (the version-1 input).
    pub fn new(spline: SplineTable, eigenpairs: usize) -> Self {
        InputSpec {
            eigenpairs,
            spline,
            wks_energies: None,
        }
    }

    /// Appends a WKS block of `energies` (`0` removes it).
    pub fn with_wks(self, energies: u16) -> Self {
        InputSpec {
            wks_energies: (energies > 0).then_some(energies),
            ..self
        }
    }

    /// The input of a decoded core model.
    pub fn of_model(model: &Model<'_>) -> Self {
        InputSpec {
            eigenpairs: model.eigenpairs(),
            spline: model.spline(),
            wks_energies: model.wks().map(|w| w.energies),
        }
    }

    /// Number of geometry-vector dimensions `m`.
    pub fn bases(&self) -> usize {
        usize::from(self.spline.bases)
    }

    /// Number of WKS values `E` (0 without a WKS block).
    pub fn wks_len(&self) -> usize {
        self.wks_energies.map_or(0, usize::from)
    }

    /// Input width `m + E`: the first layer's input count and the z-score's length.
    pub fn width(&self) -> usize {
        self.bases() + self.wks_len()
    }

    /// The core's WKS block, if any.
    pub fn wks_block(&self) -> Option<WksBlock> {
        self.wks_energies.map(|energies| WksBlock { energies })
    }
}

/// The input vectors of every vertex of a shape, `(m + E) × #V` (column per vertex, not
/// z-scored): rows `0..m` the geometry vectors, rows `m..m+E` the WKS. `values` are the
/// unit-area eigenvalues (ascending) and `vectors` the `#V × k` M-orthonormal eigenvectors; the
/// first `s = spec.eigenpairs` eigenpairs are used (the WKS's energy range is that of these `s`
/// eigenvalues above `1e-5`, as in `lbssd_core::wks`).
///
/// # Errors
/// [`lbssd_core::Error::DimensionMismatch`] when the spectrum has fewer than `s` eigenpairs;
/// [`lbssd_core::Error::NonFinite`] for a non-finite eigenvalue;
/// [`lbssd_core::Error::DegenerateSpectrum`] when a WKS is asked for and fewer than two distinct
/// eigenvalues exceed `1e-5` (the core refuses the same spectrum).
pub fn input_vectors(
    spec: &InputSpec,
    values: &[f64],
    vectors: MatRef<'_, f64>,
) -> Result<DMatrix<f32>, lbssd_core::Error> {
    let s = spec.eigenpairs;
    let found = values.len().min(vectors.ncols());
    if found < s {
        return Err(lbssd_core::Error::DimensionMismatch { expected: s, found });
    }
    let (values, vectors) = (&values[..s], vectors.subcols(0, s));
    let g = geometry_vectors(&spec.spline, values, vectors)?;
    let Some(energies) = spec.wks_energies else {
        return Ok(g);
    };
    if values.iter().any(|v| !v.is_finite()) {
        return Err(lbssd_core::Error::NonFinite);
    }
    let mut above = values.iter().filter(|v| **v > WKS_MIN_EIGENVALUE);
    let first = above.next().copied();
    if !above.any(|v| Some(*v) != first) {
        return Err(lbssd_core::Error::DegenerateSpectrum);
    }
    let w = wks(values, vectors, usize::from(energies));
    let (m, n) = (g.nrows(), g.ncols());
    let mut out = DMatrix::<f32>::zeros(m + w.nrows(), n);
    out.rows_mut(0, m).copy_from(&g);
    out.rows_mut(m, w.nrows()).copy_from(&w);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use faer::Mat;
    use lbssd_core::SplitMix64 as SplitMix;
    use lbssd_core::{Activation, F32Le, Layer, Normalization, SplineTap};

    /// A plausible unit-area spectrum and random eigenvector rows.
    fn spectrum(s: usize, n: usize, seed: u64) -> (Vec<f64>, Mat<f64>) {
        let mut rng = SplitMix(seed);
        let values: Vec<f64> = (0..s)
            .map(|k| 12.0 * k as f64 * (1.0 + 0.1 * (rng.uniform() - 0.5)))
            .collect();
        let vectors = Mat::from_fn(n, s, |_, _| rng.normal());
        (values, vectors)
    }

    #[test]
    fn core_input_vector_agrees_with_the_trainer_to_1e5() {
        let (values, vectors) = spectrum(300, 200, 3);
        let spline = SplineTable {
            bases: 150,
            origin: -3.0 * 24.8,
            spacing: 24.8,
        };
        let spec = InputSpec::new(spline, 300).with_wks(100);
        let host = input_vectors(&spec, &values, vectors.as_ref()).unwrap();
        assert_eq!(host.nrows(), 250);
        // A core model with this input block (weights irrelevant here).
        let w = vec![0u8; 250 * 16 * 4];
        let b = vec![0u8; 16 * 4];
        let layer = Layer {
            inputs: 250,
            outputs: 16,
            activation: Activation::Tanh,
            weights: F32Le::new(&w).unwrap().into(),
            bias: F32Le::new(&b).unwrap(),
        };
        let model = Model::with_wks(
            16,
            300,
            spline,
            spec.wks_block(),
            Normalization::None,
            &[layer],
        )
        .unwrap();
        assert_eq!(InputSpec::of_model(&model), spec);
        let eig: Vec<f32> = values.iter().map(|v| *v as f32).collect();
        let mut taps = vec![SplineTap::default(); 300];
        let mut wk = vec![0.0f32; model.wks_weights_len()];
        let basis = model.shape_basis(&eig, &mut taps, &mut wk).unwrap();
        let mut worst = 0.0f32;
        for v in 0..200 {
            let row: Vec<f32> = (0..300).map(|k| vectors[(v, k)] as f32).collect();
            let mut x = [0.0f32; 250];
            model.input_vector(basis, &row, &mut x).unwrap();
            for (j, got) in x.iter().enumerate() {
                let want = host[(j, v)];
                worst = worst.max((got - want).abs() / want.abs().max(1.0));
            }
        }
        assert!(worst < 1e-5, "worst relative difference {worst:e}");
    }

    #[test]
    fn geometry_only_spec_is_the_geometry_vector_and_errors_are_typed() {
        let (values, vectors) = spectrum(30, 20, 4);
        let spline = SplineTable {
            bases: 10,
            origin: -30.0,
            spacing: 10.0,
        };
        let spec = InputSpec::new(spline, 30);
        assert_eq!(spec.width(), 10);
        assert_eq!(spec.with_wks(5).with_wks(0), spec);
        let x = input_vectors(&spec, &values, vectors.as_ref()).unwrap();
        let g = geometry_vectors(&spline, &values, vectors.as_ref()).unwrap();
        assert_eq!(x, g);
        assert!(matches!(
            input_vectors(&InputSpec::new(spline, 31), &values, vectors.as_ref()),
            Err(lbssd_core::Error::DimensionMismatch {
                expected: 31,
                found: 30
            })
        ));
        let flat = vec![0.0; 30];
        assert_eq!(
            input_vectors(&spec.with_wks(5), &flat, vectors.as_ref()),
            Err(lbssd_core::Error::DegenerateSpectrum)
        );
        // The WKS rows are the baseline WKS of the same eigenpairs.
        let x = input_vectors(&spec.with_wks(5), &values, vectors.as_ref()).unwrap();
        let w = wks(&values, vectors.as_ref(), 5);
        assert_eq!(x.rows(10, 5).into_owned(), w);
    }
}
