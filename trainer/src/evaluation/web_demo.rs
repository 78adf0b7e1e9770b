//! The browser demo's pack (`lbssd export-web`): the procedural pair
//! ([`crate::geometry::shapes::bumpy`]) with its spectra, a model, and what the native core
//! computes on it (`expected.json`, which the browser test checks the page against). The pack's
//! format is [`crate::formats::web_pack`].

use crate::formats::web_pack::{PackShape, WebPack, WebPackError};
use crate::geometry::eigen::EigenParams;
use crate::geometry::mesh::Mesh;
use crate::geometry::shapes::bumpy::{bent_copy, bumpy_sphere};
use crate::learning::model::f32_le_bytes as le;
use lbssd_core::SplitMix64 as Rng;
use lbssd_core::{
    nearest_all, Activation, F32Le, Layer, Match, Model, Normalization, SplineTable, SplineTap,
};

/// Parameters of the procedurally generated demo pair ([`demo`]).
#[derive(Clone, Debug, PartialEq)]
pub struct DemoParams {
    /// Icosphere subdivisions of the base mesh (default 4: 2,562 vertices, 5,120 faces).
    pub subdivisions: u32,
    /// Eigenpairs `s` per shape (default 64).
    pub eigenpairs: usize,
    /// Spline bases `m` (default 32).
    pub bases: u16,
    /// Hidden layer widths between `m` and the 64 output bits (default `[64]`).
    pub hidden: Vec<u16>,
    /// Seed of the random weights (default 0x7EB_DE30).
    pub seed: u64,
}

impl Default for DemoParams {
    fn default() -> Self {
        Self {
            subdivisions: 4,
            eigenpairs: 64,
            bases: 32,
            hidden: vec![64],
            seed: 0x7EB_DE30,
        }
    }
}

/// Why the demo could not be generated.
#[derive(Debug, thiserror::Error)]
pub enum DemoError {
    /// Building the Laplacian failed.
    #[error("operators: {0}")]
    Operators(#[from] crate::geometry::operators::OperatorError),
    /// The eigensolver failed.
    #[error("eigensolver: {0}")]
    Eigen(#[from] crate::geometry::eigen::EigenError),
    /// The model or the encoder rejected something.
    #[error("core: {0}")]
    Core(lbssd_core::Error),
    /// The pack could not be assembled.
    #[error("pack: {0}")]
    Pack(#[from] WebPackError),
}

impl From<lbssd_core::Error> for DemoError {
    fn from(e: lbssd_core::Error) -> Self {
        DemoError::Core(e)
    }
}

/// The demo pack and what the native core computes on it (what the page must show).
#[derive(Clone, Debug)]
pub struct Demo {
    /// The pack: shape 0 (query), shape 1 (target), identity ground truth.
    pub pack: WebPack,
    /// 64-bit descriptors of shape 0.
    pub codes_a: Vec<u64>,
    /// 64-bit descriptors of shape 1.
    pub codes_b: Vec<u64>,
    /// Nearest shape-1 vertex of each shape-0 vertex.
    pub a_to_b: Vec<Match>,
    /// Nearest shape-0 vertex of each shape-1 vertex.
    pub b_to_a: Vec<Match>,
    /// Shape-0 vertices whose nearest match is their ground-truth vertex.
    pub correct: usize,
    /// Mutual nearest-neighbour pairs.
    pub mutual: usize,
}

fn encode_all(model: &Model<'_>, shape: &PackShape) -> Result<Vec<u64>, lbssd_core::Error> {
    let mut taps = vec![SplineTap::default(); shape.eigenvalues.len()];
    let taps = model.spectrum_basis(&shape.eigenvalues, &mut taps)?;
    let mut codes = vec![0u64; shape.positions.len()];
    model.encode_rows(taps, &shape.rows, &mut codes)?;
    Ok(codes)
}

/// Builds the procedural demo: [`bumpy_sphere`] and [`bent_copy`], their first `s`
/// eigenpairs from [`crate::geometry::eigen::solve`] on [`crate::geometry::operators::build`] (unit-area cotangent
/// Laplacian, lumped mass), and an **untrained** 64-bit model: random Gaussian weights (scale `1/√inputs`), tanh
/// hidden layers, spline knots spread evenly up to the larger of the two shapes' `λ_s`, and
/// z-score statistics of the geometry vectors over both shapes (so each bit splits the vertices
/// roughly in half). Then encodes and matches both shapes with the native core.
///
/// # Errors
/// [`DemoError`] when a spectrum, the model or the pack cannot be built.
pub fn demo(params: &DemoParams) -> Result<Demo, DemoError> {
    let a = bumpy_sphere(params.subdivisions);
    let b = bent_copy(&a);
    let s = params.eigenpairs;
    let eigen = EigenParams {
        k: s,
        ..EigenParams::default()
    };
    let spectrum = |mesh: &Mesh| -> Result<crate::geometry::eigen::Spectrum, DemoError> {
        let ops = crate::geometry::operators::build(mesh)?;
        Ok(crate::geometry::eigen::solve(
            &ops.stiffness,
            &ops.mass,
            &eigen,
        )?)
    };
    let spec_a = spectrum(&a)?;
    let spec_b = spectrum(&b)?;
    let shape_a = PackShape::from_spectrum(
        "bumpy sphere",
        &a,
        &spec_a.values,
        spec_a.vectors.as_ref(),
        s,
    )?;
    let shape_b = PackShape::from_spectrum(
        "bumpy sphere, bent and stretched",
        &b,
        &spec_b.values,
        spec_b.vectors.as_ref(),
        s,
    )?;

    // The untrained model.
    let m = params.bases;
    let lambda_max = shape_a
        .eigenvalues
        .last()
        .copied()
        .unwrap_or(1.0)
        .max(shape_b.eigenvalues.last().copied().unwrap_or(1.0));
    let spacing = lambda_max / f32::from(m - 3);
    let spline = SplineTable {
        bases: m,
        origin: -3.0 * spacing,
        spacing,
    };
    let mut sizes = vec![m];
    sizes.extend(&params.hidden);
    sizes.push(64);
    let mut rng = Rng(params.seed);
    let mut parts = Vec::new();
    for (li, pair) in sizes.windows(2).enumerate() {
        let (i, o) = (pair[0], pair[1]);
        let scale = (1.0 / f64::from(i)).sqrt();
        let w: Vec<f32> = (0..usize::from(i) * usize::from(o))
            .map(|_| (rng.normal() * scale) as f32)
            .collect();
        let bias: Vec<f32> = (0..o).map(|_| (rng.normal() * 0.1) as f32).collect();
        let act = if li + 2 < sizes.len() {
            Activation::Tanh
        } else {
            Activation::Identity
        };
        parts.push((i, o, act, le(&w), le(&bias)));
    }
    let layers = parts
        .iter()
        .map(|(i, o, act, w, bias)| {
            Ok(Layer {
                inputs: *i,
                outputs: *o,
                activation: *act,
                weights: F32Le::new(w)?.into(),
                bias: F32Le::new(bias)?,
            })
        })
        .collect::<Result<Vec<_>, lbssd_core::Error>>()?;
    // z-score statistics of the L2-normalised geometry vectors over both shapes.
    let plain = Model::new(64, s as u16, spline, Normalization::None, &layers)?;
    let md = usize::from(m);
    let (mut sum, mut sum2, mut count) = (vec![0f64; md], vec![0f64; md], 0usize);
    let mut g = vec![0f32; md];
    for shape in [&shape_a, &shape_b] {
        let mut taps = vec![SplineTap::default(); s];
        let taps = plain.spectrum_basis(&shape.eigenvalues, &mut taps)?;
        for row in shape.rows.chunks_exact(s) {
            let gv = plain.geometry_vector(taps, row, &mut g)?;
            for (j, &x) in gv.iter().enumerate() {
                sum[j] += f64::from(x);
                sum2[j] += f64::from(x) * f64::from(x);
            }
            count += 1;
        }
    }
    let mean: Vec<f32> = sum.iter().map(|x| (x / count as f64) as f32).collect();
    let inv_std: Vec<f32> = sum
        .iter()
        .zip(&sum2)
        .map(|(s1, s2)| {
            let mu = s1 / count as f64;
            let var = (s2 / count as f64 - mu * mu).max(0.0);
            (1.0 / (var.sqrt() + 1e-6)) as f32
        })
        .collect();
    let (mean_b, inv_b) = (le(&mean), le(&inv_std));
    let normalization = Normalization::ZScore {
        mean: F32Le::new(&mean_b)?,
        inv_std: F32Le::new(&inv_b)?,
    };
    let model = Model::new(64, s as u16, spline, normalization, &layers)?;
    let mut model_bytes = vec![0u8; model.encoded_len()];
    let used = model.write(&mut model_bytes)?.len();
    model_bytes.truncate(used);

    let codes_a = encode_all(&model, &shape_a)?;
    let codes_b = encode_all(&model, &shape_b)?;
    let mut a_to_b = vec![Match::default(); codes_a.len()];
    nearest_all(&codes_a, &codes_b, &mut a_to_b)?;
    let mut b_to_a = vec![Match::default(); codes_b.len()];
    nearest_all(&codes_b, &codes_a, &mut b_to_a)?;
    let correct = a_to_b
        .iter()
        .enumerate()
        .filter(|(i, m)| m.index as usize == *i)
        .count();
    let mutual = lbssd_core::mutual_pairs(&a_to_b, &b_to_a).count();

    let meta_json = format!(
        concat!(
            "{{\"title\": \"lbssd demo: procedural pair\", ",
            "\"model\": \"untrained demo model: random weights (seed {seed}), {sizes}, z-score from both shapes\", ",
            "\"shapes\": \"icosphere({sub}) with three bumps, and a bent, stretched copy\", ",
            "\"groundTruth\": \"identity (same vertex ids)\", ",
            "\"eigenpairs\": {s}, \"bits\": 64}}"
        ),
        seed = params.seed,
        sizes = sizes
            .iter()
            .map(u16::to_string)
            .collect::<Vec<_>>()
            .join("-"),
        sub = params.subdivisions,
        s = s,
    );
    let n = shape_a.positions.len();
    let pack = WebPack {
        meta_json,
        model: model_bytes,
        shapes: vec![shape_a, shape_b],
        ground_truth: Some((0..n as u32).collect()),
    };
    Ok(Demo {
        pack,
        codes_a,
        codes_b,
        a_to_b,
        b_to_a,
        correct,
        mutual,
    })
}

impl Demo {
    /// What the page must display, as JSON: vertex counts, `correct`, `mutual`, and FNV-1a
    /// hashes of the descriptor bytes and of the match indices (for a cheap bit-identity check).
    pub fn expected_json(&self) -> String {
        let fnv = |bytes: &mut dyn Iterator<Item = u8>| {
            bytes.fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
                (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
            })
        };
        let codes = |c: &[u64]| fnv(&mut c.iter().flat_map(|x| x.to_le_bytes()));
        let idx = |m: &[Match]| fnv(&mut m.iter().flat_map(|x| x.index.to_le_bytes()));
        format!(
            "{{\"verticesA\": {}, \"verticesB\": {}, \"correct\": {}, \"mutual\": {}, \"codesAHash\": \"{:016x}\", \"codesBHash\": \"{:016x}\", \"aToBHash\": \"{:016x}\", \"bToAHash\": \"{:016x}\"}}\n",
            self.codes_a.len(),
            self.codes_b.len(),
            self.correct,
            self.mutual,
            codes(&self.codes_a),
            codes(&self.codes_b),
            idx(&self.a_to_b),
            idx(&self.b_to_a)
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn small_demo_round_trips_and_its_counts_follow_from_the_matches() {
        let params = DemoParams {
            subdivisions: 2,
            eigenpairs: 20,
            bases: 12,
            hidden: vec![32],
            seed: 7,
        };
        let d = demo(&params).unwrap();
        let bytes = d.pack.to_bytes().unwrap();
        assert_eq!(WebPack::from_bytes(&bytes).unwrap(), d.pack);
        let [a, b] = &d.pack.shapes[..] else {
            panic!("two shapes expected")
        };
        assert_eq!((a.positions.len(), b.positions.len()), (162, 162));
        assert_eq!(a.eigenvalues.len(), 20);
        assert!(a.eigenvalues.windows(2).all(|w| w[0] <= w[1]));
        assert!(a.eigenvalues[0].abs() < 1e-3 && a.eigenvalues[1] > 1.0);
        let model = Model::from_bytes(&d.pack.model).unwrap();
        assert_eq!((model.bits(), model.eigenpairs()), (64, 20));
        // Codes vary over the shape, and the counts are those of the stored matches.
        let mut distinct = d.codes_a.clone();
        distinct.sort_unstable();
        distinct.dedup();
        assert!(distinct.len() > 40, "{} distinct codes", distinct.len());
        let correct = (0..162)
            .filter(|&i| d.a_to_b[i].index as usize == i)
            .count();
        assert_eq!(d.correct, correct);
        let json = d.expected_json();
        assert!(json.contains(&format!("\"correct\": {correct},")), "{json}");
        assert!(
            json.contains(&format!("\"mutual\": {},", d.mutual)),
            "{json}"
        );
        // Same parameters, same bytes.
        assert_eq!(demo(&params).unwrap().pack.to_bytes().unwrap(), bytes);
    }
}
