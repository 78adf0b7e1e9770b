//! Test helpers: owned model parts (the core only borrows), a seeded RNG, and plausible spectra.
#![allow(dead_code)]

use lbssd_core::{
    quantize_row, Activation, F32Le, I8s, Layer, Model, Normalization, SplineTable, Weights,
    WksBlock,
};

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
    /// Number of WKS energies (0: no WKS block).
    pub wks: u16,
    /// Per layer: `Some((scale bytes, int8 bytes))` when the layer is stored as int8.
    int8: Vec<Option<(Vec<u8>, Vec<u8>)>>,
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
        let int8 = vec![None; layers.len()];
        OwnedModel {
            bits,
            eigenpairs,
            spline,
            zscore,
            layers,
            wks: 0,
            int8,
            bytes,
            norm_bytes,
        }
    }

    /// Declares a WKS block of `energies` (the caller sizes the first layer and z-score).
    pub fn with_wks(mut self, energies: u16) -> Self {
        self.wks = energies;
        self
    }

    /// Turns the last `energies` of the `m` geometry inputs into a WKS block: the spline keeps
    /// `m − energies` bases and the first layer (and z-score) stay as they are.
    pub fn split_wks(mut self, energies: u16) -> Self {
        self.spline.bases -= energies;
        self.wks = energies;
        self
    }

    /// Stores every layer as int8 (core's `quantize_row` per output row).
    pub fn quantised(mut self) -> Self {
        for k in 0..self.layers.len() {
            self = self.quantise_layer(k);
        }
        self
    }

    /// Stores layer `k` as int8 (core's `quantize_row` per output row).
    pub fn quantise_layer(mut self, k: usize) -> Self {
        let l = &self.layers[k];
        let i = usize::from(l.0);
        let mut q = vec![0u8; l.3.len()];
        let scales: Vec<f32> =
            l.3.chunks(i.max(1))
                .zip(q.chunks_mut(i.max(1)))
                .map(|(row, out)| quantize_row(row, out).unwrap())
                .collect();
        self.int8[k] = Some((le(&scales), q));
        self
    }

    /// The borrowed, validated core model.
    pub fn model(&self) -> Result<Model<'_>, lbssd_core::Error> {
        let layers: Vec<Layer<'_>> = self
            .layers
            .iter()
            .zip(&self.bytes)
            .zip(&self.int8)
            .map(|((l, (w, b)), q)| Layer {
                inputs: l.0,
                outputs: l.1,
                activation: l.2,
                weights: match q {
                    None => Weights::F32(F32Le::new(w).unwrap()),
                    Some((scales, values)) => Weights::Int8 {
                        scales: F32Le::new(scales).unwrap(),
                        values: I8s::new(values),
                    },
                },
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
        Model::with_wks(
            self.bits,
            self.eigenpairs,
            self.spline,
            (self.wks > 0).then_some(WksBlock { energies: self.wks }),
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
