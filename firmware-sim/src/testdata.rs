//! The firmware's deterministic test data and the host's expected results (feature `gen`).
//!
//! Everything comes from one fixed seed ([`SEED`]):
//! - a random model [`LAYER_SIZES`] (tanh, Xavier-scaled weights) with `s =` [`EIGENPAIRS`] and
//!   spline spacing 25 (so the 150 bases cover eigenvalues up to 3,675), whose z-score input
//!   statistics are those of shape A's geometry vectors, as a trainer would store them;
//! - shape A: a plausible unit-area spectrum (`λ_0 = 0`, then roughly `12 k` with ±10 % jitter, as
//!   Weyl's law has for a unit-area surface) and [`DB_LEN`] random eigenvector rows, whose codes
//!   form the database;
//! - shape B (the query shape): A's spectrum with ±0.5 % jitter, and [`QUERIES`] rows copied from
//!   A's rows at distinct target vertices plus Gaussian noise (σ = [`ROW_NOISE`]).
//!
//! The expected results are computed with `lbssd-core` on the host: `encode_rows`, `nearest`
//! and `top_k`.

use std::vec::Vec;

use lbssd_core::{nearest, top_k, Activation, F32Le, Layer, Match, Model, Normalization};
use lbssd_core::{SplineTable, SplineTap};

use crate::app::{Expected, Inputs};
use crate::int8::{encode_int8, Int8Layer};
use crate::limits::{DB_LEN, EIGENPAIRS, LAYER_SIZES, QUERIES, TOP_K};
use crate::sliced::{slice, sliced_len};

/// The seed of every random choice.
pub const SEED: u64 = 0x1b55_d0f1_4a11_0004;
/// Standard deviation of the noise added to a query row (rows have unit variance).
pub const ROW_NOISE: f64 = 0.05;
/// Spline knot spacing of the test model, in unit-area eigenvalue units.
pub const SPACING: f32 = 25.0;
use lbssd_core::SplitMix64 as Rng;

/// The test data and the expected results, in owned memory.
#[derive(Clone, Debug, PartialEq)]
pub struct TestData {
    /// The `.lbssd` model file.
    pub model: Vec<u8>,
    /// Shape B's eigenvalues (the query shape), [`EIGENPAIRS`] values.
    pub eigenvalues: Vec<f32>,
    /// [`QUERIES`] query rows of shape B, row-major.
    pub rows: Vec<f32>,
    /// The database: codes of shape A's [`DB_LEN`] vertices.
    pub db: Vec<u64>,
    /// The database bit-sliced ([`crate::sliced`]).
    pub db_sliced: Vec<u32>,
    /// The vertex of A each query row was made from.
    pub targets: Vec<u32>,
    /// The host's descriptor of each query.
    pub codes: Vec<u64>,
    /// The host's nearest database entry of each query.
    pub top1: Vec<Match>,
    /// The host's [`TOP_K`] nearest entries of each query.
    pub topk: Vec<[Match; TOP_K]>,
    /// The model's layers quantised to int8 ([`crate::int8`]).
    pub int8: Vec<Int8Parts>,
    /// The host's int8 descriptor of each query.
    pub int8_codes: Vec<u64>,
    /// The int8 descriptors of the database rows (host only: for measuring the loss).
    pub int8_db: Vec<u64>,
}

/// One quantised layer in owned memory.
#[derive(Clone, Debug, PartialEq)]
pub struct Int8Parts {
    /// Input width.
    pub inputs: u16,
    /// Output width.
    pub outputs: u16,
    /// Quantised weights, row-major.
    pub weights: Vec<i8>,
    /// One scale per row.
    pub scales: Vec<f32>,
    /// The biases (unchanged, `f32`).
    pub bias: Vec<f32>,
}

impl Int8Parts {
    /// The borrowed layer (tanh, as every layer of the test model).
    pub fn layer(&self) -> Int8Layer<'_> {
        Int8Layer {
            inputs: self.inputs,
            outputs: self.outputs,
            activation: Activation::Tanh,
            weights: &self.weights,
            scales: &self.scales,
            bias: &self.bias,
        }
    }
}

/// Quantises every layer of `model` row by row: `scale_o = max_i |w_oi| / 127`,
/// `q_oi = round(w_oi / scale_o)` (an all-zero row gets scale 1 and zeros).
pub fn quantize(model: &Model<'_>) -> Vec<Int8Parts> {
    model
        .layers()
        .iter()
        .map(|l| {
            let n_in = usize::from(l.inputs);
            let w: Vec<f32> = l.weights.iter().collect();
            let mut weights = Vec::with_capacity(w.len());
            let mut scales = Vec::with_capacity(usize::from(l.outputs));
            for row in w.chunks_exact(n_in) {
                let amax = row.iter().fold(0.0f32, |m, v| m.max(v.abs()));
                let scale = if amax > 0.0 { amax / 127.0 } else { 1.0 };
                weights.extend(
                    row.iter()
                        .map(|v| (v / scale).round().clamp(-127.0, 127.0) as i8),
                );
                scales.push(scale);
            }
            Int8Parts {
                inputs: l.inputs,
                outputs: l.outputs,
                weights,
                scales,
                bias: l.bias.iter().collect(),
            }
        })
        .collect()
}

/// Int8 codes of rows (see [`crate::int8::encode_int8`]).
pub fn encode_int8_rows(
    model: &Model<'_>,
    int8: &[Int8Parts],
    eigenvalues: &[f32],
    rows: &[f32],
) -> Vec<u64> {
    let layers: Vec<Int8Layer<'_>> = int8.iter().map(Int8Parts::layer).collect();
    let mut taps = std::vec![SplineTap::default(); EIGENPAIRS];
    let taps = model
        .spectrum_basis(eigenvalues, &mut taps)
        .expect("finite spectrum of length s");
    rows.chunks_exact(EIGENPAIRS)
        .map(|row| encode_int8(model, &layers, taps, row).expect("int8 layers match the model"))
        .collect()
}

fn le(values: &[f32]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}

/// One layer's weights and biases as little-endian bytes: `(inputs, outputs, weights, bias)`.
type LayerBytes = (u16, u16, Vec<u8>, Vec<u8>);

/// Random Xavier-scaled weights and small biases for [`LAYER_SIZES`].
fn random_layers(rng: &mut Rng) -> Vec<LayerBytes> {
    LAYER_SIZES
        .windows(2)
        .map(|pair| {
            let (i, o) = (pair[0], pair[1]);
            let scale = (1.0 / f64::from(i)).sqrt();
            let w: Vec<f32> = (0..usize::from(i) * usize::from(o))
                .map(|_| (rng.normal() * scale) as f32)
                .collect();
            let b: Vec<f32> = (0..o).map(|_| (rng.normal() * 0.1) as f32).collect();
            (i, o, le(&w), le(&b))
        })
        .collect()
}

/// The model file of `layers` with the given z-score statistics (`None`: no normalisation).
fn model_file(layers: &[LayerBytes], zscore: Option<(&[f32], &[f32])>) -> Vec<u8> {
    let stats = zscore.map(|(mean, inv_std)| (le(mean), le(inv_std)));
    let normalization = match &stats {
        None => Normalization::None,
        Some((mean, inv_std)) => Normalization::ZScore {
            mean: F32Le::new(mean).expect("whole f32 values"),
            inv_std: F32Le::new(inv_std).expect("whole f32 values"),
        },
    };
    let layers: Vec<Layer<'_>> = layers
        .iter()
        .map(|(i, o, w, b)| Layer {
            inputs: *i,
            outputs: *o,
            activation: Activation::Tanh,
            weights: F32Le::new(w).expect("whole f32 values").into(),
            bias: F32Le::new(b).expect("whole f32 values"),
        })
        .collect();
    let model = Model::new(
        LAYER_SIZES[3],
        EIGENPAIRS as u16,
        SplineTable {
            bases: LAYER_SIZES[0],
            origin: -3.0 * SPACING,
            spacing: SPACING,
        },
        normalization,
        &layers,
    )
    .expect("the test model is valid");
    let mut file = std::vec![0u8; model.encoded_len()];
    model.write(&mut file).expect("buffer of encoded_len bytes");
    file
}

/// Per-dimension mean and reciprocal standard deviation of the geometry vectors of `rows`, as
/// a trainer stores them (training-set statistics), so the random network sees centred inputs
/// and its bits are about balanced, like a trained model's.
fn zscore_stats(layers: &[LayerBytes], eigenvalues: &[f32], rows: &[f32]) -> (Vec<f32>, Vec<f32>) {
    let file = model_file(layers, None);
    let model = Model::from_bytes(&file).expect("the test model decodes");
    let mut taps = std::vec![SplineTap::default(); EIGENPAIRS];
    let taps = model
        .spectrum_basis(eigenvalues, &mut taps)
        .expect("finite spectrum of length s");
    let m = usize::from(LAYER_SIZES[0]);
    let (mut sum, mut sum2) = (std::vec![0f64; m], std::vec![0f64; m]);
    let mut g = std::vec![0f32; m];
    let n = rows.len() / EIGENPAIRS;
    for row in rows.chunks_exact(EIGENPAIRS) {
        let g = model
            .geometry_vector(taps, row, &mut g)
            .expect("finite rows of length s");
        for (j, &v) in g.iter().enumerate() {
            sum[j] += f64::from(v);
            sum2[j] += f64::from(v) * f64::from(v);
        }
    }
    let mean: Vec<f64> = sum.iter().map(|s| s / n as f64).collect();
    let inv_std = sum2
        .iter()
        .zip(&mean)
        .map(|(s2, mu)| (1.0 / (s2 / n as f64 - mu * mu).max(1e-12).sqrt()) as f32)
        .collect();
    (mean.iter().map(|&v| v as f32).collect(), inv_std)
}

/// Codes of `n` rows with the host core.
fn encode(model: &Model<'_>, eigenvalues: &[f32], rows: &[f32]) -> Vec<u64> {
    let mut taps = std::vec![SplineTap::default(); EIGENPAIRS];
    let taps = model
        .spectrum_basis(eigenvalues, &mut taps)
        .expect("finite spectrum of length s");
    let mut codes = std::vec![0u64; rows.len() / EIGENPAIRS];
    model
        .encode_rows(taps, rows, &mut codes)
        .expect("finite rows of length s");
    codes
}

/// Generates the test data and the expected results (deterministic: the same bytes every time).
///
/// # Panics
/// Only if `lbssd-core` rejected the generated model or inputs, which would be a bug here.
pub fn generate() -> TestData {
    let mut rng = Rng(SEED);
    let layers = random_layers(&mut rng);

    let mut spectrum_a: Vec<f32> = (0..EIGENPAIRS)
        .map(|k| {
            if k == 0 {
                0.0
            } else {
                (12.0 * k as f64 * (1.0 + 0.2 * (rng.uniform() - 0.5))) as f32
            }
        })
        .collect();
    spectrum_a.sort_by(f32::total_cmp);
    let mut spectrum_b: Vec<f32> = spectrum_a
        .iter()
        .map(|&l| (f64::from(l) * (1.0 + 0.01 * (rng.uniform() - 0.5))) as f32)
        .collect();
    spectrum_b.sort_by(f32::total_cmp);

    let rows_a: Vec<f32> = (0..DB_LEN * EIGENPAIRS)
        .map(|_| rng.normal() as f32)
        .collect();
    let mut targets: Vec<u32> = Vec::with_capacity(QUERIES);
    while targets.len() < QUERIES {
        let t = (rng.next_u64() % DB_LEN as u64) as u32;
        if !targets.contains(&t) {
            targets.push(t);
        }
    }
    let rows_b: Vec<f32> = targets
        .iter()
        .flat_map(|&t| {
            let start = t as usize * EIGENPAIRS;
            rows_a[start..start + EIGENPAIRS].to_vec()
        })
        .map(|v| (f64::from(v) + ROW_NOISE * rng.normal()) as f32)
        .collect();

    let (mean, inv_std) = zscore_stats(&layers, &spectrum_a, &rows_a);
    let model = model_file(&layers, Some((&mean, &inv_std)));
    let (db, codes, int8, int8_codes, int8_db) = {
        let decoded = Model::from_bytes(&model).expect("the test model decodes");
        let int8 = quantize(&decoded);
        let int8_codes = encode_int8_rows(&decoded, &int8, &spectrum_b, &rows_b);
        let int8_db = encode_int8_rows(&decoded, &int8, &spectrum_a, &rows_a);
        (
            encode(&decoded, &spectrum_a, &rows_a),
            encode(&decoded, &spectrum_b, &rows_b),
            int8,
            int8_codes,
            int8_db,
        )
    };
    let top1 = codes
        .iter()
        .map(|c| nearest(c, &db).expect("non-empty database"))
        .collect();
    let topk = codes
        .iter()
        .map(|c| {
            let top = top_k::<u64, TOP_K>(c, &db).expect("non-empty database");
            let mut a = [Match::default(); TOP_K];
            a.copy_from_slice(&top);
            a
        })
        .collect();
    let mut db_sliced = std::vec![0u32; sliced_len(db.len())];
    slice(&db, &mut db_sliced).expect("sliced_len words");
    TestData {
        model,
        eigenvalues: spectrum_b,
        rows: rows_b,
        db,
        db_sliced,
        targets,
        codes,
        top1,
        topk,
        int8,
        int8_codes,
        int8_db,
    }
}

impl TestData {
    /// The int8 layers, borrowed from `self` (for [`TestData::inputs`]).
    pub fn int8_layers(&self) -> Vec<Int8Layer<'_>> {
        self.int8.iter().map(Int8Parts::layer).collect()
    }

    /// The borrowed inputs of [`crate::app::run`]; `int8_layers` from [`TestData::int8_layers`].
    pub fn inputs<'a>(&'a self, int8_layers: &'a [Int8Layer<'a>]) -> Inputs<'a> {
        Inputs {
            model: &self.model,
            int8_layers,
            eigenvalues: &self.eigenvalues,
            rows: &self.rows,
            db: &self.db,
            db_sliced: &self.db_sliced,
            targets: &self.targets,
            expected: Expected {
                codes: &self.codes,
                top1: &self.top1,
                topk: &self.topk,
                int8_codes: &self.int8_codes,
            },
        }
    }

    /// Rust source declaring the data as `static`s for the firmware (flash). `model_path` is the
    /// absolute path of the model file, embedded with `include_bytes!` as `MODEL: [u8; N]`.
    /// Floats are written as their bit patterns, so the firmware sees exactly the host's values.
    pub fn to_rust_source(&self, model_path: &str) -> std::string::String {
        use std::fmt::Write;
        let mut s = std::string::String::new();
        let f32s = |s: &mut std::string::String, name: &str, doc: &str, v: &[f32]| {
            let _ = writeln!(
                s,
                "#[doc = {doc:?}]\npub static {name}: [f32; {}] = [",
                v.len()
            );
            for x in v {
                let _ = writeln!(s, "    f32::from_bits({:#010x}),", x.to_bits());
            }
            s.push_str("];\n");
        };
        let matches = |m: &Match| format_match(m);
        let _ = writeln!(
            s,
            "// Generated by lbssd_firmware_sim::testdata (seed {SEED:#x}); do not edit.\n\
             /// The model file, used in place by `Model::from_bytes`.\n\
             pub static MODEL: [u8; {}] = *include_bytes!({model_path:?});",
            self.model.len()
        );
        f32s(
            &mut s,
            "EIGENVALUES",
            "The query shape's eigenvalues.",
            &self.eigenvalues,
        );
        f32s(&mut s, "ROWS", "The query rows, row-major.", &self.rows);
        let _ = writeln!(
            s,
            "/// The reference descriptors.\npub static DB: [u64; {}] = [",
            self.db.len()
        );
        for c in &self.db {
            let _ = writeln!(s, "    {c:#018x},");
        }
        s.push_str("];\n");
        let _ = writeln!(
            s,
            "/// The reference descriptors, bit-sliced.\npub static DB_SLICED: [u32; {}] = [",
            self.db_sliced.len()
        );
        for w in &self.db_sliced {
            let _ = writeln!(s, "    {w:#010x},");
        }
        s.push_str("];\n");
        let _ = writeln!(
            s,
            "/// The true database index of each query.\npub static TARGETS: [u32; {}] = {:?};",
            self.targets.len(),
            self.targets
        );
        let _ = writeln!(
            s,
            "/// The host's descriptors.\npub static EXPECTED_CODES: [u64; {}] = [",
            self.codes.len()
        );
        for c in &self.codes {
            let _ = writeln!(s, "    {c:#018x},");
        }
        s.push_str("];\n");
        let _ = writeln!(
            s,
            "/// The host's top-1 matches.\npub static EXPECTED_TOP1: [Match; {}] = [",
            self.top1.len()
        );
        for m in &self.top1 {
            let _ = writeln!(s, "    {},", matches(m));
        }
        s.push_str("];\n");
        let _ = writeln!(
            s,
            "/// The host's top-k lists.\npub static EXPECTED_TOPK: [[Match; {TOP_K}]; {}] = [",
            self.topk.len()
        );
        for list in &self.topk {
            let items: Vec<std::string::String> = list.iter().map(format_match).collect();
            let _ = writeln!(s, "    [{}],", items.join(", "));
        }
        s.push_str("];\n");
        let _ = writeln!(
            s,
            "/// The host's int8 descriptors.\npub static EXPECTED_INT8_CODES: [u64; {}] = [",
            self.int8_codes.len()
        );
        for c in &self.int8_codes {
            let _ = writeln!(s, "    {c:#018x},");
        }
        s.push_str("];\n");
        let mut layers = std::string::String::new();
        for (k, l) in self.int8.iter().enumerate() {
            let _ = writeln!(
                s,
                "/// Int8 weights of layer {k}.\npub static INT8_WEIGHTS_{k}: [i8; {}] = {:?};",
                l.weights.len(),
                l.weights
            );
            f32s(
                &mut s,
                &std::format!("INT8_SCALES_{k}"),
                "Int8 row scales.",
                &l.scales,
            );
            f32s(
                &mut s,
                &std::format!("INT8_BIAS_{k}"),
                "Biases of the int8 layer.",
                &l.bias,
            );
            let _ = writeln!(
                layers,
                "    Int8Layer {{ inputs: {}, outputs: {}, activation: Activation::Tanh, weights: &INT8_WEIGHTS_{k}, scales: &INT8_SCALES_{k}, bias: &INT8_BIAS_{k} }},",
                l.inputs, l.outputs
            );
        }
        let _ = writeln!(
            s,
            "/// The int8 layers.\npub static INT8_LAYERS: [Int8Layer<'static>; {}] = [\n{layers}];",
            self.int8.len()
        );
        s
    }
}

fn format_match(m: &Match) -> std::string::String {
    std::format!("Match {{ distance: {}, index: {} }}", m.distance, m.index)
}
