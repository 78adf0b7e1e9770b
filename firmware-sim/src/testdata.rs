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

use std::string::{String, ToString};
use std::vec::Vec;

use lbssd_core::{nearest, top_k, Activation, F32Le, Layer, Match, Model, Normalization};
use lbssd_core::{SplineTable, SplineTap, WksBlock};

use crate::app::{Expected, Inputs};
use crate::limits::{DB_LEN, EIGENPAIRS, LAYER_SIZES, MAX_WKS_ENERGIES, QUERIES, TOP_K};
use crate::sliced::{slice, sliced_len};

/// The seed of every random choice.
pub const SEED: u64 = 0x1b55_d0f1_4a11_0004;
/// Standard deviation of the noise added to a query row (rows have unit variance).
pub const ROW_NOISE: f64 = 0.05;
/// Spline knot spacing of the test model, in unit-area eigenvalue units.
pub const SPACING: f32 = 25.0;
/// The environment variable that selects the firmware's model ([`ModelChoice::from_env`]).
pub const MODEL_ENV: &str = "LBSSD_FW_MODEL";
use lbssd_core::SplitMix64 as Rng;

/// Which `f32` model the test data is made for (its int8 twin is always its quantisation).
#[derive(Clone, Debug, PartialEq)]
pub enum ModelChoice {
    /// The random [`LAYER_SIZES`] model (tanh, Xavier-scaled weights, z-score statistics of
    /// shape A), with a WKS block of this many energies in front of the first layer when
    /// non-zero (then the first layer has `150 + E` inputs).
    Random {
        /// WKS energies `E` (0: no WKS block).
        wks_energies: u16,
    },
    /// A model file (for example one `lbssd train` wrote), which must have `s =`
    /// [`EIGENPAIRS`], 64 bits and at most [`MAX_WKS_ENERGIES`] WKS energies; the rows and
    /// spectra stay synthetic.
    File(Vec<u8>),
}

impl ModelChoice {
    /// The choice named by [`MODEL_ENV`]: unset or empty is the random model without WKS,
    /// `random-wks` the random model with 100 WKS energies, anything else a model file's path.
    ///
    /// # Errors
    /// The file cannot be read (the message names it).
    pub fn from_env() -> Result<Self, String> {
        match std::env::var(MODEL_ENV).unwrap_or_default().as_str() {
            "" => Ok(ModelChoice::Random { wks_energies: 0 }),
            "random-wks" => Ok(ModelChoice::Random { wks_energies: 100 }),
            path => std::fs::read(path)
                .map(ModelChoice::File)
                .map_err(|e| std::format!("{MODEL_ENV}={path}: {e}")),
        }
    }
}

/// The test data and the expected results, in owned memory.
#[derive(Clone, Debug, PartialEq)]
pub struct TestData {
    /// The `.lbssd` model file (`f32` weights).
    pub model: Vec<u8>,
    /// The same model with int8 weights ([`quantize`]).
    pub model_int8: Vec<u8>,
    /// Shape B's eigenvalues (the query shape), [`EIGENPAIRS`] values.
    pub eigenvalues: Vec<f32>,
    /// [`QUERIES`] query rows of shape B, row-major.
    pub rows: Vec<f32>,
    /// The database: codes of shape A's [`DB_LEN`] vertices under the `f32` model.
    pub db: Vec<u64>,
    /// The same vertices' codes under the int8 model.
    pub db_int8: Vec<u64>,
    /// The `f32` database bit-sliced ([`crate::sliced`]).
    pub db_sliced: Vec<u32>,
    /// The vertex of A each query row was made from.
    pub targets: Vec<u32>,
    /// The host's descriptor of each query (`f32` model).
    pub codes: Vec<u64>,
    /// The host's nearest database entry of each query.
    pub top1: Vec<Match>,
    /// The host's [`TOP_K`] nearest entries of each query.
    pub topk: Vec<[Match; TOP_K]>,
    /// The host's int8 descriptor of each query.
    pub int8_codes: Vec<u64>,
    /// The host's nearest int8 database entry of each int8 query.
    pub int8_top1: Vec<Match>,
    /// The host's [`TOP_K`] nearest int8 database entries of each int8 query.
    pub int8_topk: Vec<[Match; TOP_K]>,
}

/// The int8 twin of a model file: [`lbssd_core::Model::quantized`] (the quantiser
/// `lbssd quantize` uses), written as a format-v2 file.
///
/// # Errors
/// The core's reason when `model` is not a valid model file.
pub fn quantize(model: &[u8]) -> Result<Vec<u8>, lbssd_core::Error> {
    let decoded = Model::from_bytes(model)?;
    let mut scratch = std::vec![0u8; decoded.quantized_scratch_len()];
    let q = decoded.quantized(&mut scratch)?;
    let mut file = std::vec![0u8; q.encoded_len()];
    let n = q.write(&mut file)?.len();
    file.truncate(n);
    Ok(file)
}

fn le(values: &[f32]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}

/// One layer's weights and biases as little-endian bytes: `(inputs, outputs, weights, bias)`.
type LayerBytes = (u16, u16, Vec<u8>, Vec<u8>);

/// Random Xavier-scaled weights and small biases for `sizes`.
fn random_layers(rng: &mut Rng, sizes: &[u16]) -> Vec<LayerBytes> {
    sizes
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

/// The model file of `layers` with the given WKS block and z-score statistics (`None`: no
/// normalisation).
fn model_file(layers: &[LayerBytes], wks: u16, zscore: Option<(&[f32], &[f32])>) -> Vec<u8> {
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
    let model = Model::with_wks(
        LAYER_SIZES[3],
        EIGENPAIRS as u16,
        SplineTable {
            bases: LAYER_SIZES[0],
            origin: -3.0 * SPACING,
            spacing: SPACING,
        },
        (wks > 0).then_some(WksBlock { energies: wks }),
        normalization,
        &layers,
    )
    .expect("the test model is valid");
    let mut file = std::vec![0u8; model.encoded_len()];
    model.write(&mut file).expect("buffer of encoded_len bytes");
    file
}

/// Per-dimension mean and reciprocal standard deviation of the input vectors of `rows`, as a
/// trainer stores them (training-set statistics), so the random network sees centred inputs
/// and its bits are about balanced, like a trained model's.
fn zscore_stats(
    layers: &[LayerBytes],
    wks: u16,
    eigenvalues: &[f32],
    rows: &[f32],
) -> (Vec<f32>, Vec<f32>) {
    let file = model_file(layers, wks, None);
    let model = Model::from_bytes(&file).expect("the test model decodes");
    let mut taps = std::vec![SplineTap::default(); EIGENPAIRS];
    let mut table = std::vec![0.0f32; model.wks_weights_len()];
    let basis = model
        .shape_basis(eigenvalues, &mut taps, &mut table)
        .expect("finite spectrum of length s");
    let m = model.input_width();
    let (mut sum, mut sum2) = (std::vec![0f64; m], std::vec![0f64; m]);
    let mut g = std::vec![0f32; m];
    let n = rows.len() / EIGENPAIRS;
    for row in rows.chunks_exact(EIGENPAIRS) {
        let g = model
            .input_vector(basis, row, &mut g)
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

/// Codes of rows with the host core (the WKS, if any, from the `E × s` table: the firmware
/// streams it, so agreement also checks the streamed path).
fn encode(model_file: &[u8], eigenvalues: &[f32], rows: &[f32]) -> Vec<u64> {
    let model = Model::from_bytes(model_file).expect("the test model decodes");
    let mut taps = std::vec![SplineTap::default(); EIGENPAIRS];
    let mut table = std::vec![0.0f32; model.wks_weights_len()];
    let basis = model
        .shape_basis(eigenvalues, &mut taps, &mut table)
        .expect("finite spectrum of length s");
    let mut codes = std::vec![0u64; rows.len() / EIGENPAIRS];
    model
        .encode_rows(basis, rows, &mut codes)
        .expect("finite rows of length s");
    codes
}

/// Top-1 and top-k of every query in `db` (host core).
fn matches(codes: &[u64], db: &[u64]) -> (Vec<Match>, Vec<[Match; TOP_K]>) {
    let top1 = codes
        .iter()
        .map(|c| nearest(c, db).expect("non-empty database"))
        .collect();
    let topk = codes
        .iter()
        .map(|c| {
            let top = top_k::<u64, TOP_K>(c, db).expect("non-empty database");
            let mut a = [Match::default(); TOP_K];
            a.copy_from_slice(&top);
            a
        })
        .collect();
    (top1, topk)
}

/// Checks that a model file fits this firmware.
fn check_model_file(bytes: &[u8]) -> Result<(), String> {
    let m = Model::from_bytes(bytes).map_err(|e| std::format!("model file: {e}"))?;
    if m.eigenpairs() != EIGENPAIRS || m.bits() != 64 || m.wks_energies() > MAX_WKS_ENERGIES {
        return Err(std::format!(
            "model file: {} (this firmware is built for s = {EIGENPAIRS}, 64 bits, at most \
             {MAX_WKS_ENERGIES} WKS energies)",
            m.summary()
        ));
    }
    Ok(())
}

/// Generates the test data and the expected results for the default model (the random
/// [`LAYER_SIZES`] model without WKS; deterministic: the same bytes every time).
///
/// # Panics
/// Only if `lbssd-core` rejected the generated model or inputs, which would be a bug here.
pub fn generate() -> TestData {
    generate_for(&ModelChoice::Random { wks_energies: 0 }).expect("the random model fits")
}

/// Generates the test data and the expected results for `choice` (deterministic).
///
/// # Errors
/// A [`ModelChoice::File`] that is not a valid model or does not fit the firmware (the
/// message says why); a random WKS block of more than [`MAX_WKS_ENERGIES`] energies.
pub fn generate_for(choice: &ModelChoice) -> Result<TestData, String> {
    let mut rng = Rng(SEED);
    // Drawn first in every case, so the spectra and rows do not depend on the model choice.
    let random_wks = match choice {
        ModelChoice::Random { wks_energies } => Some(*wks_energies),
        ModelChoice::File(_) => None,
    };
    if random_wks.is_some_and(|e| usize::from(e) > MAX_WKS_ENERGIES) {
        return Err("random model: more WKS energies than MAX_WKS_ENERGIES".to_string());
    }
    let mut sizes = LAYER_SIZES;
    sizes[0] += random_wks.unwrap_or(0);
    let layers = random_layers(&mut rng, &sizes);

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

    let model = match (choice, random_wks) {
        (ModelChoice::File(bytes), _) => {
            check_model_file(bytes)?;
            bytes.clone()
        }
        (ModelChoice::Random { .. }, wks) => {
            let wks = wks.unwrap_or(0);
            let (mean, inv_std) = zscore_stats(&layers, wks, &spectrum_a, &rows_a);
            model_file(&layers, wks, Some((&mean, &inv_std)))
        }
    };
    let model_int8 = quantize(&model).map_err(|e| std::format!("quantising: {e}"))?;
    let db = encode(&model, &spectrum_a, &rows_a);
    let db_int8 = encode(&model_int8, &spectrum_a, &rows_a);
    let codes = encode(&model, &spectrum_b, &rows_b);
    let int8_codes = encode(&model_int8, &spectrum_b, &rows_b);
    let (top1, topk) = matches(&codes, &db);
    let (int8_top1, int8_topk) = matches(&int8_codes, &db_int8);
    let mut db_sliced = std::vec![0u32; sliced_len(db.len())];
    slice(&db, &mut db_sliced).expect("sliced_len words");
    Ok(TestData {
        model,
        model_int8,
        eigenvalues: spectrum_b,
        rows: rows_b,
        db,
        db_int8,
        db_sliced,
        targets,
        codes,
        top1,
        topk,
        int8_codes,
        int8_top1,
        int8_topk,
    })
}

impl TestData {
    /// The borrowed inputs of [`crate::app::run`].
    pub fn inputs(&self) -> Inputs<'_> {
        Inputs {
            model: &self.model,
            model_int8: &self.model_int8,
            eigenvalues: &self.eigenvalues,
            rows: &self.rows,
            db: &self.db,
            db_int8: &self.db_int8,
            db_sliced: &self.db_sliced,
            targets: &self.targets,
            expected: Expected {
                codes: &self.codes,
                top1: &self.top1,
                topk: &self.topk,
                int8_codes: &self.int8_codes,
                int8_top1: &self.int8_top1,
                int8_topk: &self.int8_topk,
            },
        }
    }

    /// The result lines `fw-expect` prints and the firmware must print ([`write_result_line`]).
    ///
    /// [`write_result_line`]: crate::app::write_result_line
    pub fn expected_lines(&self) -> String {
        use crate::app::{write_result_line, QueryResult};
        let mut out = String::new();
        for q in 0..self.codes.len() {
            write_result_line(
                &mut out,
                q,
                self.targets[q],
                QueryResult {
                    code: self.codes[q],
                    top1: self.top1[q],
                    topk: &self.topk[q],
                },
                QueryResult {
                    code: self.int8_codes[q],
                    top1: self.int8_top1[q],
                    topk: &self.int8_topk[q],
                },
            )
            .expect("writing to a String cannot fail");
        }
        out
    }

    /// Rust source declaring the data as `static`s for the firmware (flash). `model_path` and
    /// `int8_path` are the absolute paths of the two model files, embedded with `include_bytes!`
    /// as `MODEL` and `MODEL_INT8`. Floats are written as their bit patterns, so the firmware
    /// sees exactly the host's values.
    pub fn to_rust_source(&self, model_path: &str, int8_path: &str) -> String {
        use std::fmt::Write;
        let mut s = String::new();
        let f32s = |s: &mut String, name: &str, doc: &str, v: &[f32]| {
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
        let u64s = |s: &mut String, name: &str, doc: &str, v: &[u64]| {
            let _ = writeln!(
                s,
                "#[doc = {doc:?}]\npub static {name}: [u64; {}] = [",
                v.len()
            );
            for c in v {
                let _ = writeln!(s, "    {c:#018x},");
            }
            s.push_str("];\n");
        };
        let top1s = |s: &mut String, name: &str, doc: &str, v: &[Match]| {
            let _ = writeln!(
                s,
                "#[doc = {doc:?}]\npub static {name}: [Match; {}] = [",
                v.len()
            );
            for m in v {
                let _ = writeln!(s, "    {},", format_match(m));
            }
            s.push_str("];\n");
        };
        let topks = |s: &mut String, name: &str, doc: &str, v: &[[Match; TOP_K]]| {
            let _ = writeln!(
                s,
                "#[doc = {doc:?}]\npub static {name}: [[Match; {TOP_K}]; {}] = [",
                v.len()
            );
            for list in v {
                let items: Vec<String> = list.iter().map(format_match).collect();
                let _ = writeln!(s, "    [{}],", items.join(", "));
            }
            s.push_str("];\n");
        };
        let _ = writeln!(
            s,
            "// Generated by lbssd_firmware_sim::testdata (seed {SEED:#x}); do not edit.\n\
             /// The model file (f32 weights), used in place by `Model::from_bytes`.\n\
             pub static MODEL: [u8; {}] = *include_bytes!({model_path:?});\n\
             /// The int8 model file, used in place by `Model::from_bytes`.\n\
             pub static MODEL_INT8: [u8; {}] = *include_bytes!({int8_path:?});",
            self.model.len(),
            self.model_int8.len()
        );
        f32s(
            &mut s,
            "EIGENVALUES",
            "The query shape's eigenvalues.",
            &self.eigenvalues,
        );
        f32s(&mut s, "ROWS", "The query rows, row-major.", &self.rows);
        u64s(
            &mut s,
            "DB",
            "The reference descriptors (f32 model).",
            &self.db,
        );
        u64s(
            &mut s,
            "DB_INT8",
            "The reference descriptors (int8 model).",
            &self.db_int8,
        );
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
        u64s(
            &mut s,
            "EXPECTED_CODES",
            "The host's descriptors.",
            &self.codes,
        );
        top1s(
            &mut s,
            "EXPECTED_TOP1",
            "The host's top-1 matches.",
            &self.top1,
        );
        topks(
            &mut s,
            "EXPECTED_TOPK",
            "The host's top-k lists.",
            &self.topk,
        );
        u64s(
            &mut s,
            "EXPECTED_INT8_CODES",
            "The host's int8 descriptors.",
            &self.int8_codes,
        );
        top1s(
            &mut s,
            "EXPECTED_INT8_TOP1",
            "The host's int8 top-1 matches.",
            &self.int8_top1,
        );
        topks(
            &mut s,
            "EXPECTED_INT8_TOPK",
            "The host's int8 top-k lists.",
            &self.int8_topk,
        );
        s
    }
}

fn format_match(m: &Match) -> String {
    std::format!("Match {{ distance: {}, index: {} }}", m.distance, m.index)
}
