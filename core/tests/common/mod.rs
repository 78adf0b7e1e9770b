//! Test helpers: owned model parts (the core only borrows), a seeded RNG, and plausible spectra.
#![allow(dead_code)]

use lbssd_core::{Activation, F32Le, Layer, Model, Normalization, SplineTable};

/// Little-endian bytes of `values`.
pub fn le(values: &[f32]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}
/// The tests' deterministic generator.
pub use lbssd_core::SplitMix64 as Rng;

/// One layer's owned parts: `(inputs, outputs, activation, weights row-major, bias)`.
pub type OwnedLayer = (u16, u16, Activation, Vec<f32>, Vec<f32>);

/// A model's parts in owned memory.
pub struct OwnedModel {
    pub bits: u16,
    pub eigenpairs: u16,
    pub spline: SplineTable,
    /// `(mean, inv_std)` when z-scored.
    pub zscore: Option<(Vec<f32>, Vec<f32>)>,
    /// `(inputs, outputs, activation, weights row-major, bias)`.
    pub layers: Vec<OwnedLayer>,
    bytes: Vec<(Vec<u8>, Vec<u8>)>,
    norm_bytes: Option<(Vec<u8>, Vec<u8>)>,
}

impl OwnedModel {
    /// A random MLP `sizes[0]-sizes[1]-...` (Xavier-like scale), tanh everywhere, optional z-score.
    pub fn random(sizes: &[u16], eigenpairs: u16, spacing: f32, zscore: bool, seed: u64) -> Self {
        let mut rng = Rng(seed);
        let m = sizes[0];
        let mut layers = Vec::new();
        for pair in sizes.windows(2) {
            let (i, o) = (pair[0], pair[1]);
            let scale = (1.0 / f64::from(i)).sqrt();
            let w = (0..usize::from(i) * usize::from(o))
                .map(|_| (rng.normal() * scale) as f32)
                .collect();
            let b = (0..o).map(|_| (rng.normal() * 0.1) as f32).collect();
            layers.push((i, o, Activation::Tanh, w, b));
        }
        let zscore = zscore.then(|| {
            let mean = (0..m).map(|_| (rng.uniform() * 0.1) as f32).collect();
            let inv = (0..m)
                .map(|_| (5.0 + rng.uniform() * 20.0) as f32)
                .collect();
            (mean, inv)
        });
        Self::new(
            *sizes.last().unwrap(),
            eigenpairs,
            SplineTable {
                bases: m,
                origin: -3.0 * spacing,
                spacing,
            },
            zscore,
            layers,
        )
    }

    pub fn new(
        bits: u16,
        eigenpairs: u16,
        spline: SplineTable,
        zscore: Option<(Vec<f32>, Vec<f32>)>,
        layers: Vec<OwnedLayer>,
    ) -> Self {
        let bytes = layers.iter().map(|l| (le(&l.3), le(&l.4))).collect();
        let norm_bytes = zscore.as_ref().map(|(m, s)| (le(m), le(s)));
        OwnedModel {
            bits,
            eigenpairs,
            spline,
            zscore,
            layers,
            bytes,
            norm_bytes,
        }
    }

    /// The borrowed, validated core model.
    pub fn model(&self) -> Result<Model<'_>, lbssd_core::Error> {
        let layers: Vec<Layer<'_>> = self
            .layers
            .iter()
            .zip(&self.bytes)
            .map(|(l, (w, b))| Layer {
                inputs: l.0,
                outputs: l.1,
                activation: l.2,
                weights: F32Le::new(w).unwrap(),
                bias: F32Le::new(b).unwrap(),
            })
            .collect();
        let normalization = match &self.norm_bytes {
            None => Normalization::None,
            Some((m, s)) => Normalization::ZScore {
                mean: F32Le::new(m).unwrap(),
                inv_std: F32Le::new(s).unwrap(),
            },
        };
        Model::new(
            self.bits,
            self.eigenpairs,
            self.spline,
            normalization,
            &layers,
        )
    }

    /// The model file bytes.
    pub fn file(&self) -> Vec<u8> {
        let model = self.model().unwrap();
        let mut out = vec![0u8; model.encoded_len()];
        let n = model.write(&mut out).unwrap().len();
        assert_eq!(n, out.len());
        out
    }
}

/// A plausible unit-area spectrum: λ_0 = 0, then increasing roughly linearly (Weyl's law) up to
/// about 12·s, with jitter.
pub fn spectrum(s: usize, rng: &mut Rng) -> Vec<f32> {
    let mut v: Vec<f32> = (0..s)
        .map(|k| {
            if k == 0 {
                0.0
            } else {
                (12.0 * k as f64 * (1.0 + 0.2 * (rng.uniform() - 0.5))) as f32
            }
        })
        .collect();
    v.sort_by(f32::total_cmp);
    v
}

/// Random eigenvector rows (`n × s`, row-major), scale like M-orthonormal vectors on a
/// unit-area mesh with a few thousand vertices (entries of order 1).
pub fn rows(n: usize, s: usize, rng: &mut Rng) -> Vec<f32> {
    (0..n * s).map(|_| rng.normal() as f32).collect()
}
