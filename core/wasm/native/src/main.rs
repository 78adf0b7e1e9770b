//! Host tool for the WASM module: what the native core computes, for the JS side to compare with.
//!
//! ```text
//! lbssd-wasm-native fixture DIR   # bit-identity fixtures for web/test/api.test.mjs
//! lbssd-wasm-native bench DIR     # native timings + the same inputs for web/bench.mjs
//! ```
//!
//! Everything is deterministic (SplitMix64 with fixed seeds). Files are raw little-endian arrays
//! (`.f32`, `.u32`, descriptors `.bin` in the core's serialised order) plus a `manifest.json`.
#![deny(missing_docs)]

use lbssd_core::{
    nearest_all, top_k, write_codes, Activation, Code, F32Le, Layer, Match, Model, Normalization,
    SplineTable, SplineTap, WksBlock,
};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

type Res<T> = Result<T, Box<dyn std::error::Error>>;
use lbssd_core::SplitMix64 as Rng;

fn le(values: &[f32]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}

fn le_u32(values: impl IntoIterator<Item = u32>) -> Vec<u8> {
    values.into_iter().flat_map(|v| v.to_le_bytes()).collect()
}

/// A random MLP `sizes[0] - … - sizes[last]` (Xavier-like scale), serialised as a model file.
fn random_model(
    sizes: &[u16],
    eigenpairs: u16,
    act: Activation,
    zscore: bool,
    wks: u16,
    seed: u64,
) -> Res<Vec<u8>> {
    let mut rng = Rng(seed);
    // The input width: `bases` spline values followed by `wks` WKS energies (format v2).
    let m = sizes[0];
    let bases = m.checked_sub(wks).ok_or("fewer inputs than WKS energies")?;
    let mut parts = Vec::new();
    for pair in sizes.windows(2) {
        let (i, o) = (pair[0], pair[1]);
        let scale = (1.0 / f64::from(i)).sqrt();
        let w: Vec<f32> = (0..usize::from(i) * usize::from(o))
            .map(|_| (rng.normal() * scale) as f32)
            .collect();
        let b: Vec<f32> = (0..o).map(|_| (rng.normal() * 0.1) as f32).collect();
        parts.push((i, o, le(&w), le(&b)));
    }
    let norm: Option<(Vec<u8>, Vec<u8>)> = zscore.then(|| {
        // Spline inputs are L2-normalised (small entries): a small mean and a large inverse
        // deviation. WKS inputs are weighted means of φ² (about 1 for these random rows): a mean
        // near 1 and an inverse deviation near 2, so neither block saturates the first layer.
        let mean: Vec<f32> = (0..m)
            .map(|i| {
                let u = rng.uniform();
                (if i < bases { u * 0.1 } else { 0.9 + 0.2 * u }) as f32
            })
            .collect();
        let inv: Vec<f32> = (0..m)
            .map(|i| {
                let u = rng.uniform();
                (if i < bases {
                    5.0 + u * 20.0
                } else {
                    1.0 + 2.0 * u
                }) as f32
            })
            .collect();
        (le(&mean), le(&inv))
    });
    let layers = parts
        .iter()
        .map(|(i, o, w, b)| {
            Ok(Layer {
                inputs: *i,
                outputs: *o,
                activation: act,
                weights: F32Le::new(w)?.into(),
                bias: F32Le::new(b)?,
            })
        })
        .collect::<Result<Vec<_>, lbssd_core::Error>>()?;
    let normalization = match &norm {
        None => Normalization::None,
        Some((mean, inv)) => Normalization::ZScore {
            mean: F32Le::new(mean)?,
            inv_std: F32Le::new(inv)?,
        },
    };
    // Knots spread over a Weyl-law spectrum up to about 12·s (see `spectrum`).
    let spacing = 12.0 * f32::from(eigenpairs) / f32::from(bases - 3);
    let spline = SplineTable {
        bases,
        origin: -3.0 * spacing,
        spacing,
    };
    let model = Model::with_wks(
        *sizes.last().ok_or("no sizes")?,
        eigenpairs,
        spline,
        (wks > 0).then_some(WksBlock { energies: wks }),
        normalization,
        &layers,
    )?;
    let mut out = vec![0u8; model.encoded_len()];
    let n = model.write(&mut out)?.len();
    out.truncate(n);
    Ok(out)
}

/// A plausible unit-area spectrum: 0, then roughly 12·k with jitter, ascending.
fn spectrum(s: usize, rng: &mut Rng) -> Vec<f32> {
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

fn rows(n: usize, s: usize, rng: &mut Rng) -> Vec<f32> {
    (0..n * s).map(|_| rng.normal() as f32).collect()
}

fn encode<C: Code>(model: &Model<'_>, eig: &[f32], rows: &[f32]) -> Res<Vec<C>> {
    let mut taps = vec![SplineTap::default(); eig.len()];
    let mut wks = vec![0.0f32; model.wks_weights_len()];
    let basis = model.shape_basis(eig, &mut taps, &mut wks)?;
    let mut codes = vec![C::ZERO; rows.len() / model.eigenpairs()];
    model.encode_rows(basis, rows, &mut codes)?;
    Ok(codes)
}

fn code_bytes<C: Code>(codes: &[C]) -> Res<Vec<u8>> {
    let mut out = vec![0u8; codes.len() * C::BYTES];
    write_codes(codes, &mut out)?;
    Ok(out)
}

struct Writer {
    dir: PathBuf,
}

impl Writer {
    fn put(&self, name: &str, bytes: &[u8]) -> Res<()> {
        std::fs::write(self.dir.join(name), bytes)?;
        Ok(())
    }
}

/// The top-k size the fixtures use; the module serves it from its `K = 16` instantiation.
const FIXTURE_K: usize = 5;

/// Encodes both shapes of one case and matches A against B, writing everything.
fn case_outputs<C: Code>(
    w: &Writer,
    model: &[u8],
    a: (&[f32], &[f32]),
    b: (&[f32], &[f32]),
) -> Res<()> {
    let model = Model::from_bytes(model)?;
    let ca: Vec<C> = encode(&model, a.0, a.1)?;
    let cb: Vec<C> = encode(&model, b.0, b.1)?;
    w.put("codes_a.bin", &code_bytes(&ca)?)?;
    w.put("codes_b.bin", &code_bytes(&cb)?)?;
    let mut m = vec![Match::default(); ca.len()];
    nearest_all(&ca, &cb, &mut m)?;
    w.put("nearest_index.u32", &le_u32(m.iter().map(|x| x.index)))?;
    w.put(
        "nearest_distance.u32",
        &le_u32(m.iter().map(|x| x.distance)),
    )?;
    let mut ti = Vec::new();
    let mut td = Vec::new();
    for q in &ca {
        for t in top_k::<C, FIXTURE_K>(q, &cb)? {
            ti.push(t.index);
            td.push(t.distance);
        }
    }
    w.put("topk_index.u32", &le_u32(ti))?;
    w.put("topk_distance.u32", &le_u32(td))?;
    Ok(())
}

macro_rules! by_bits {
    ($bits:expr, $f:ident($($arg:expr),*)) => {
        match $bits {
            16 => $f::<u16>($($arg),*),
            32 => $f::<u32>($($arg),*),
            64 => $f::<u64>($($arg),*),
            128 => $f::<[u64; 2]>($($arg),*),
            192 => $f::<[u64; 3]>($($arg),*),
            256 => $f::<[u64; 4]>($($arg),*),
            _ => Err("unsupported width".into()),
        }
    };
}

/// One fixture case: name, layer sizes, eigenpairs s, activation, z-score, vertices of A and B,
/// WKS energies (0 = none; the first layer's inputs then include them).
type Case = (
    &'static str,
    &'static [u16],
    u16,
    Activation,
    bool,
    usize,
    usize,
    u16,
);

fn fixture(dir: &Path) -> Res<()> {
    // (name, layer sizes, eigenpairs s, activation, z-score, vertices of A, of B, WKS energies)
    let cases: [Case; 6] = [
        (
            "r16-tanh-zscore",
            &[12, 24, 16],
            40,
            Activation::Tanh,
            true,
            300,
            240,
            0,
        ),
        (
            "r32-tanh-zscore-wks",
            &[36, 24, 32],
            50,
            Activation::Tanh,
            true,
            257,
            301,
            20,
        ),
        (
            "r64-tanh-zscore",
            &[32, 48, 64],
            80,
            Activation::Tanh,
            true,
            400,
            400,
            0,
        ),
        (
            "r128-identity",
            &[24, 128],
            30,
            Activation::Identity,
            false,
            129,
            130,
            0,
        ),
        (
            "r192-relu",
            &[16, 40, 192],
            30,
            Activation::Relu,
            true,
            64,
            70,
            0,
        ),
        (
            "r256-tanh-4layers",
            &[32, 64, 64, 128, 256],
            60,
            Activation::Tanh,
            true,
            100,
            90,
            0,
        ),
    ];
    let mut manifest = String::from("{\n  \"k\": ");
    let _ = write!(manifest, "{FIXTURE_K},\n  \"cases\": [\n");
    for (ci, (name, sizes, s, act, z, na, nb, wks)) in cases.iter().enumerate() {
        let w = Writer {
            dir: dir.join(name),
        };
        std::fs::create_dir_all(&w.dir)?;
        let seed = 0x1b55_d000 + ci as u64;
        let model = random_model(sizes, *s, *act, *z, *wks, seed)?;
        let mut rng = Rng(seed ^ 0xa5a5);
        let s = usize::from(*s);
        let eig_a = spectrum(s, &mut rng);
        let rows_a = rows(*na, s, &mut rng);
        // B: a perturbed copy of A's spectrum (first min(na, nb) rows, small noise), plus extra
        // random rows when B is larger, so matches are meaningful and ties occur at 16 bits.
        let eig_b: Vec<f32> = eig_a
            .iter()
            .map(|l| l * (1.0 + 0.01 * rng.normal() as f32).abs())
            .collect();
        let mut rows_b: Vec<f32> = rows_a
            .iter()
            .take(na.min(nb) * s)
            .map(|x| x + 0.05 * rng.normal() as f32)
            .collect();
        rows_b.extend(rows(nb.saturating_sub(*na), s, &mut rng));
        w.put("model.lbssd", &model)?;
        w.put("eig_a.f32", &le(&eig_a))?;
        w.put("rows_a.f32", &le(&rows_a))?;
        w.put("eig_b.f32", &le(&eig_b))?;
        w.put("rows_b.f32", &le(&rows_b))?;
        let bits = usize::from(*sizes.last().ok_or("no sizes")?);
        by_bits!(
            bits,
            case_outputs(&w, &model, (&eig_a, &rows_a), (&eig_b, &rows_b))
        )?;
        let _ = writeln!(
            manifest,
            "    {{\"name\": \"{name}\", \"bits\": {bits}, \"eigenpairs\": {s}, \"verticesA\": {na}, \"verticesB\": {nb}}}{}",
            if ci + 1 < cases.len() { "," } else { "" }
        );
    }
    manifest.push_str("  ]\n}\n");
    std::fs::write(dir.join("manifest.json"), manifest)?;
    println!("fixtures written to {}", dir.display());
    Ok(())
}

/// CPU time of the calling thread in nanoseconds, from `/proc/thread-self/schedstat` (Linux);
/// `None` elsewhere. Unlike wall time it does not count time the thread waited for a core, which
/// matters on a shared machine.
fn thread_cpu_ns() -> Option<u64> {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()?
        .split_whitespace()
        .next()?
        .parse()
        .ok()
}

/// Best (smallest) wall-clock and thread-CPU times of `reps` runs of `f`, in seconds (CPU time
/// is NaN where unavailable), and the last result.
fn best_of<T>(reps: usize, mut f: impl FnMut() -> Res<T>) -> Res<(f64, f64, T)> {
    let (mut wall, mut cpu) = (f64::INFINITY, f64::INFINITY);
    let mut last = None;
    for _ in 0..reps {
        let c0 = thread_cpu_ns();
        let t = Instant::now();
        let v = f()?;
        wall = wall.min(t.elapsed().as_secs_f64());
        cpu = match (c0, thread_cpu_ns()) {
            (Some(a), Some(b)) => cpu.min(b.saturating_sub(a) as f64 * 1e-9),
            _ => f64::NAN,
        };
        last = Some(v);
    }
    Ok((wall, cpu, last.ok_or("no repetitions")?))
}

fn bench(dir: &Path) -> Res<()> {
    std::fs::create_dir_all(dir)?;
    let w = Writer {
        dir: dir.to_path_buf(),
    };
    // Matching: 10k × 10k random 64-bit codes, top-1.
    let n = 10_000;
    let mut rng = Rng(0xbe7c_0001);
    let q: Vec<u64> = (0..n).map(|_| rng.next_u64()).collect();
    let db: Vec<u64> = (0..n).map(|_| rng.next_u64()).collect();
    let (match_s, match_cpu, found) = best_of(15, || {
        let mut m = vec![Match::default(); n];
        nearest_all(&q, &db, &mut m)?;
        Ok(m)
    })?;
    w.put("match_q.bin", &code_bytes(&q)?)?;
    w.put("match_db.bin", &code_bytes(&db)?)?;
    w.put("match_index.u32", &le_u32(found.iter().map(|m| m.index)))?;
    // Encoding: the benchmark's 150-100-80-64 model (docs/benchmarks.md) with s = 300, 2,000 vertices.
    let (s, nv) = (300usize, 2_000usize);
    let model_bytes = random_model(
        &[150, 100, 80, 64],
        s as u16,
        Activation::Tanh,
        true,
        0,
        0xbe7c_0002,
    )?;
    let model = Model::from_bytes(&model_bytes)?;
    let eig = spectrum(s, &mut rng);
    let r = rows(nv, s, &mut rng);
    let (encode_s, encode_cpu, codes) = best_of(15, || encode::<u64>(&model, &eig, &r))?;
    w.put("encode_model.lbssd", &model_bytes)?;
    w.put("encode_eig.f32", &le(&eig))?;
    w.put("encode_rows.f32", &le(&r))?;
    w.put("encode_codes.bin", &code_bytes(&codes)?)?;
    let pairs = (n * n) as f64;
    let json = format!(
        "{{\n  \"match\": {{\"queries\": {n}, \"database\": {n}, \"bits\": 64, \"seconds\": {match_s:.6}, \"cpuSeconds\": {match_cpu:.6}, \"pairsPerSecond\": {:.0}, \"pairsPerCpuSecond\": {:.0}}},\n  \"encode\": {{\"vertices\": {nv}, \"eigenpairs\": {s}, \"layers\": \"150-100-80-64\", \"seconds\": {encode_s:.6}, \"cpuSeconds\": {encode_cpu:.6}, \"verticesPerSecond\": {:.0}, \"verticesPerCpuSecond\": {:.0}}}\n}}\n",
        pairs / match_s,
        pairs / match_cpu,
        nv as f64 / encode_s,
        nv as f64 / encode_cpu
    );
    std::fs::write(dir.join("native.json"), &json)?;
    print!("{json}");
    Ok(())
}

fn main() -> Res<()> {
    let args: Vec<String> = std::env::args().collect();
    match (args.get(1).map(String::as_str), args.get(2)) {
        (Some("fixture"), Some(dir)) => fixture(Path::new(dir)),
        (Some("bench"), Some(dir)) => bench(Path::new(dir)),
        _ => Err("usage: lbssd-wasm-native (fixture|bench) DIR".into()),
    }
}
