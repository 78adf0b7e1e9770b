//! The browser demo's pack (`lbssd export-web`): a **trained** LBSSD model, two test shapes of
//! its protocol with their spectra and ground truth, the model's expected accuracy from the
//! protocol's evaluation, and what the native core computes on the pair (`expected.json`, which
//! the browser test checks the page against). The pack's format is [`crate::formats::web_pack`].
//!
//! Two sources ([`WebDemoSource`]):
//! - [`WebDemoSource::Procedural`] (the default, any machine, CI): the protocol of `lbssd demo`
//!   ([`super::demo`], 8 training and 4 test worm poses, 100 eigenpairs, its training recipe)
//!   run for LBSSD alone at the chosen width; the pack holds the first two test poses (ids 8
//!   and 9, never seen in training). Redistributable: everything is generated.
//! - [`WebDemoSource::Scape`] (`--data DIR`): the SCAPE protocol (`lbssd eval --dataset scape`,
//!   default recipe) for LBSSD alone; the pack holds its first test pair. Built locally only:
//!   the data's licence forbids redistribution, so its `META` says `"redistributable": false`
//!   and `web/check-pack.mjs` refuses to put it in an npm package.

use super::demo::{run as run_protocol, DemoConfig};
use super::error::ExperimentError;
use super::methods::{Fitted, MethodKind};
use super::pair::PairResult;
use super::runner::{run_benchmark, Plan};
use crate::encoding::codes::{with_codes, Codes, CodesError};
use crate::formats::web_pack::{PackShape, WebPack, WebPackError};
use crate::geometry::spectrum::PreparedShape;
use crate::learning::model::TrainedModel;
use crate::learning::recipe::Recipe;
use crate::learning::train::Progress;
use std::path::PathBuf;

/// Which model and shapes the pack holds.
#[derive(Clone, Debug, PartialEq)]
pub enum WebDemoSource {
    /// The procedural protocol of `lbssd demo` (no data needed).
    Procedural,
    /// The SCAPE protocol on the data under `data` (holding `scape/`); spectra cached in `cache`.
    Scape {
        /// The data root.
        data: PathBuf,
        /// Spectrum cache folder.
        cache: PathBuf,
    },
}

/// Why the demo pack could not be built.
#[derive(Debug, thiserror::Error)]
pub enum DemoError {
    /// The protocol (spectra, training data, evaluation) failed.
    #[error(transparent)]
    Experiment(#[from] ExperimentError),
    /// Opening the data or splitting the protocol failed.
    #[error(transparent)]
    Data(#[from] super::protocol::ProtocolError),
    /// The data root could not be opened.
    #[error(transparent)]
    Dataset(#[from] super::dataset::DatasetError),
    /// Encoding the pair failed.
    #[error("encoding the demo pair: {0}")]
    Codes(#[from] CodesError),
    /// The trained model could not be exported.
    #[error("exporting the model: {0}")]
    Export(#[from] crate::learning::model::ExportError),
    /// The pack could not be assembled.
    #[error("pack: {0}")]
    Pack(#[from] WebPackError),
    /// The protocol produced no LBSSD model or fewer than two test shapes.
    #[error("{0}")]
    Incomplete(&'static str),
}

/// The protocol's mean accuracy of the packed model over its test pairs (the eval report's row).
#[derive(Clone, Debug, PartialEq)]
pub struct ExpectedAccuracy {
    /// Ordered test pairs averaged.
    pub pairs: usize,
    /// Mean share of vertices whose true match is among the best 1% of candidates (0–1).
    pub hit1: f64,
    /// Mean share within the best 5% (0–1).
    pub hit5: f64,
    /// Mean Figure-5 count (of 100 samples).
    pub fig5: f64,
}

/// What the native core computes on the packed pair, vertex for vertex what the page computes:
/// `lbssd-core`'s bit-exact encoder on the pack's `f32` spectra, top-1 Hamming matches (lowest
/// index among ties) and expected ranks of the true matches (ties at their expectation).
#[derive(Clone, Debug)]
pub struct PairOutcome {
    /// Codes of shape 0 (query) and shape 1 (target).
    pub codes: [Codes; 2],
    /// Top-1 match in shape 1 of each shape-0 vertex.
    pub a_to_b: Vec<lbssd_core::Match>,
    /// Top-1 match in shape 0 of each shape-1 vertex.
    pub b_to_a: Vec<lbssd_core::Match>,
    /// Share of shape-0 vertices whose true match is among the best 1% of shape 1's vertices
    /// (the CMC's hit@1%, expected ranks).
    pub hit1: f64,
    /// Share of shape-0 vertices whose top-1 match is exactly the true vertex.
    pub top1: f64,
    /// Mutual nearest-neighbour pairs.
    pub mutual: usize,
}

/// The demo pack and what the native core computes on it.
#[derive(Clone, Debug)]
pub struct Demo {
    /// The pack: shape 0 (query), shape 1 (target), ground truth, `META` with the provenance.
    pub pack: WebPack,
    /// The protocol's accuracy of the model.
    pub expected: ExpectedAccuracy,
    /// The native results on the packed pair.
    pub outcome: PairOutcome,
}

fn fnv(bytes: impl Iterator<Item = u8>) -> u64 {
    bytes.fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

fn code_bytes(c: &Codes) -> Vec<u8> {
    with_codes!(c, v => {
        let mut out = vec![0u8; v.len() * c.bits() / 8];
        // Cannot fail: the buffer is exactly the codes' size.
        let _ = lbssd_core::write_codes(v, &mut out);
        out
    })
}

/// Encodes and matches the pair as the page does and measures it against `truth`.
///
/// # Errors
/// [`CodesError`] from the encoder or the matcher.
pub fn pair_outcome(
    model_bytes: &[u8],
    a: &PackShape,
    b: &PackShape,
    truth: &[u32],
) -> Result<PairOutcome, CodesError> {
    let encode = |s: &PackShape| -> Result<Codes, CodesError> {
        let k = s.eigenvalues.len();
        let n = s.positions.len();
        let values: Vec<f64> = s.eigenvalues.iter().map(|&x| f64::from(x)).collect();
        let vectors = faer::Mat::from_fn(n, k, |v, j| f64::from(s.rows[v * k + j]));
        Codes::encode_exact(model_bytes, &values, vectors.as_ref())
    };
    let ca = encode(a)?;
    let cb = encode(b)?;
    let ranks = ca.ranks_in(&cb, truth)?;
    let a_to_b = ca.nearest_in(&cb)?;
    let b_to_a = cb.nearest_in(&ca)?;
    let top1 = a_to_b
        .iter()
        .zip(truth)
        .filter(|(m, &t)| m.index == t)
        .count() as f64
        / truth.len().max(1) as f64;
    let mutual = lbssd_core::mutual_pairs(&a_to_b, &b_to_a).count();
    Ok(PairOutcome {
        codes: [ca, cb],
        a_to_b,
        b_to_a,
        hit1: ranks.hit_rate(1.0),
        top1,
        mutual,
    })
}

/// Mean accuracy of the LBSSD rows of `results`.
fn expected_of(results: &[PairResult]) -> ExpectedAccuracy {
    let rows: Vec<&PairResult> = results
        .iter()
        .filter(|r| r.method == MethodKind::Lbssd)
        .collect();
    let mean = |f: &dyn Fn(&PairResult) -> f64| {
        rows.iter().map(|r| f(r)).sum::<f64>() / rows.len().max(1) as f64
    };
    ExpectedAccuracy {
        pairs: rows.len(),
        hit1: mean(&|r| r.cmc[2]),
        hit5: mean(&|r| r.cmc[3]),
        fig5: mean(&|r| r.fig5),
    }
}

/// JSON string literal of `s` (quotes, backslashes and control characters escaped).
fn json_str(s: &str) -> String {
    let mut out = String::from("\"");
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            c if (c as u32) < 0x20 => out.push_str(&format!("\\u{:04x}", c as u32)),
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

/// Provenance of a pack, written into its `META`.
struct Provenance<'a> {
    title: &'a str,
    model: String,
    shapes: String,
    protocol: String,
    redistributable: bool,
}

fn assemble(
    model: &TrainedModel,
    (a, b): (&PreparedShape, &PreparedShape),
    expected: ExpectedAccuracy,
    p: &Provenance<'_>,
) -> Result<Demo, DemoError> {
    let model_bytes = model.to_bytes()?;
    let s = model.eigenpairs;
    let shape = |p: &PreparedShape| {
        PackShape::from_spectrum(&p.name, &p.mesh, &p.values, p.vectors.as_ref(), s)
    };
    let (sa, sb) = (shape(a)?, shape(b)?);
    // Same class: the ground truth is the same vertex id (SCAPE/TOSCA and the worms alike).
    let n = sa.positions.len().min(sb.positions.len());
    let truth: Vec<u32> = (0..n as u32).collect();
    if sa.positions.len() != sb.positions.len() {
        return Err(DemoError::Incomplete(
            "the demo pair must have the same vertex count (identity ground truth)",
        ));
    }
    let outcome = pair_outcome(&model_bytes, &sa, &sb, &truth)?;
    let meta_json = format!(
        concat!(
            "{{\"title\": {title}, \"model\": {model}, \"shapes\": {shapes}, ",
            "\"groundTruth\": \"same vertex id (shapes of one class)\", ",
            "\"protocol\": {protocol}, \"redistributable\": {redistributable}, ",
            "\"bits\": {bits}, \"eigenpairs\": {s}, ",
            "\"expected\": {{\"pairs\": {pairs}, \"hit1\": {hit1:.6}, \"hit5\": {hit5:.6}, \"fig5\": {fig5:.6}}}}}"
        ),
        title = json_str(p.title),
        model = json_str(&p.model),
        shapes = json_str(&p.shapes),
        protocol = json_str(&p.protocol),
        redistributable = p.redistributable,
        bits = model.bits(),
        s = s,
        pairs = expected.pairs,
        hit1 = expected.hit1,
        hit5 = expected.hit5,
        fig5 = expected.fig5,
    );
    let pack = WebPack {
        meta_json,
        model: model_bytes,
        shapes: vec![sa, sb],
        ground_truth: Some(truth),
    };
    Ok(Demo {
        pack,
        expected,
        outcome,
    })
}

fn lbssd_model(fitted: &[(Fitted, usize)]) -> Result<&TrainedModel, DemoError> {
    fitted
        .iter()
        .find_map(|(f, _)| match f {
            Fitted::Lbssd(m) => Some(m),
            _ => None,
        })
        .ok_or(DemoError::Incomplete("the protocol trained no LBSSD model"))
}

/// Runs the source's protocol for LBSSD at `bits` bits and packs the model with two test
/// shapes. `log` receives the protocol's progress lines, `progress` the training steps.
///
/// # Errors
/// [`DemoError`] naming what failed.
pub fn build(
    source: &WebDemoSource,
    bits: usize,
    log: &mut dyn FnMut(&str),
    progress: &mut dyn FnMut(&Progress),
) -> Result<Demo, DemoError> {
    match source {
        WebDemoSource::Procedural => {
            let standard = DemoConfig::standard();
            let cfg = DemoConfig {
                bits: vec![bits],
                methods: vec![MethodKind::Lbssd],
                ..standard
            };
            let r = run_protocol(&cfg, log)?;
            let model = lbssd_model(&r.fitted)?;
            let (Some(a), Some(b)) = (r.test.first(), r.test.get(1)) else {
                return Err(DemoError::Incomplete(
                    "the protocol has fewer than two test shapes",
                ));
            };
            let expected = expected_of(&r.pairs);
            let p = Provenance {
                title: "lbssd demo: procedural worms",
                model: format!(
                    "LBSSD-{bits} trained by lbssd demo's procedural protocol ({} training poses of the worm family, {} training pairs, {} epochs, seed {})",
                    cfg.train, cfg.train_config.pairs, cfg.train_config.epochs, cfg.train_config.seed
                ),
                shapes: format!(
                    "{} and {}: test poses of the protocol, never seen in training ({} vertices, re-triangulated and jittered per pose)",
                    a.name, b.name, a.mesh.vertices.len()
                ),
                protocol: format!(
                    "lbssd demo ({} ordered test pairs of {} test poses)",
                    expected.pairs, cfg.test
                ),
                redistributable: true,
            };
            assemble(model, (a, b), expected, &p)
        }
        WebDemoSource::Scape { data, cache } => {
            let ds = super::dataset::Dataset::open(data)?;
            let protocol = super::protocol::Protocol::Scape;
            let split = protocol.split(&ds, Some(cache))?;
            let cfg = protocol.recipe(Recipe::Default, bits);
            let plan = Plan {
                train: &split.train,
                test: &split.test,
                pairs: &split.pairs,
                methods: &[MethodKind::Lbssd],
                bits: &[bits],
                cfg: &cfg,
                seeds: 1,
                samples: 1000,
                maps: None,
            };
            let bench = run_benchmark(&plan, log, progress)?;
            let model = lbssd_model(&bench.fitted)?;
            let &(i, j) = split
                .pairs
                .first()
                .ok_or(DemoError::Incomplete("the protocol has no test pair"))?;
            let (a, b) = (&split.test[i], &split.test[j]);
            let expected = expected_of(&bench.results);
            let p = Provenance {
                title: "lbssd demo: SCAPE (local build, not redistributable)",
                model: format!(
                    "LBSSD-{bits} trained by the SCAPE protocol ({} training poses, default recipe, {} training pairs, seed {})",
                    split.train.len(), cfg.pairs, cfg.seed
                ),
                shapes: format!(
                    "SCAPE {} and {}: a test pair of the protocol ({} vertices)",
                    a.name, b.name, a.mesh.vertices.len()
                ),
                protocol: format!("lbssd eval --dataset scape ({} ordered test pairs)", expected.pairs),
                redistributable: false,
            };
            assemble(model, (a, b), expected, &p)
        }
    }
}

impl Demo {
    /// What the page must display, as JSON: vertex counts, the pair's measured `hit1` and
    /// `top1` (percent with one decimal, as the page prints them), `mutual`, the expected
    /// accuracy, and FNV-1a 64 hashes of the descriptor bytes (the core's serialised order) and
    /// of the match indices (`u32` LE), for a cheap bit-identity check.
    pub fn expected_json(&self) -> String {
        let o = &self.outcome;
        let idx = |m: &[lbssd_core::Match]| fnv(m.iter().flat_map(|x| x.index.to_le_bytes()));
        format!(
            concat!(
                "{{\"verticesA\": {}, \"verticesB\": {}, \"bits\": {}, \"eigenpairs\": {}, ",
                "\"hit1\": \"{:.1}\", \"top1\": \"{:.1}\", \"mutual\": {}, ",
                "\"expectedHit1\": \"{:.1}\", \"expectedFig5\": \"{:.1}\", \"expectedPairs\": {}, ",
                "\"codesAHash\": \"{:016x}\", \"codesBHash\": \"{:016x}\", ",
                "\"aToBHash\": \"{:016x}\", \"bToAHash\": \"{:016x}\"}}\n"
            ),
            o.codes[0].len(),
            o.codes[1].len(),
            o.codes[0].bits(),
            self.pack.shapes[0].eigenvalues.len(),
            100.0 * o.hit1,
            100.0 * o.top1,
            o.mutual,
            100.0 * self.expected.hit1,
            self.expected.fig5,
            self.expected.pairs,
            fnv(code_bytes(&o.codes[0]).into_iter()),
            fnv(code_bytes(&o.codes[1]).into_iter()),
            idx(&o.a_to_b),
            idx(&o.b_to_a),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::shapes::worm::{worm, WormParams};

    #[test]
    fn the_pair_outcome_counts_follow_from_the_matches() {
        // Two small worm poses and an untrained-but-valid model: what matters here is that the
        // measured rates are those of the matches and ranks, whatever the model's quality.
        let p = WormParams {
            rings: 12,
            around: 8,
            cap_rings: 2,
            ..WormParams::default()
        };
        let prep = |pose| {
            crate::evaluation::prepare::prepare("w", "worm", worm(&p, pose, 3), 30, None, 1)
                .unwrap()
        };
        let (a, b) = (prep(8), prep(9));
        let model = crate::learning::model::fixtures::model(7);
        let expected = ExpectedAccuracy {
            pairs: 1,
            hit1: 0.5,
            hit5: 0.75,
            fig5: 40.0,
        };
        let d = assemble(
            &model,
            (&a, &b),
            expected,
            &Provenance {
                title: "t",
                model: "m \"q\"".into(),
                shapes: "s".into(),
                protocol: "p".into(),
                redistributable: true,
            },
        )
        .unwrap();
        let bytes = d.pack.to_bytes().unwrap();
        assert_eq!(WebPack::from_bytes(&bytes).unwrap(), d.pack);
        assert!(d.pack.meta_json.contains("\"model\": \"m \\\"q\\\"\""));
        let n = a.mesh.vertices.len();
        let o = &d.outcome;
        let top1 = (0..n).filter(|&i| o.a_to_b[i].index as usize == i).count();
        assert_eq!(o.top1, top1 as f64 / n as f64);
        // hit@1%: expected rank (ties at their expectation) within max(1, 1% of B), recomputed
        // here from the core's rank_of on the stored codes.
        let Codes::B32(ca) = &o.codes[0] else {
            panic!("32-bit codes expected")
        };
        let Codes::B32(cb) = &o.codes[1] else {
            panic!("32-bit codes expected")
        };
        let limit = (0.01 * n as f64).max(1.0);
        let hits = (0..n)
            .filter(|&i| lbssd_core::rank_of(&ca[i], cb, i).unwrap().expected() <= limit)
            .count();
        assert_eq!(o.hit1, hits as f64 / n as f64);
        assert!(
            o.hit1 > 0.0,
            "a fixture model still ranks some true matches first"
        );
        let json = d.expected_json();
        assert!(
            json.contains(&format!("\"mutual\": {},", o.mutual)),
            "{json}"
        );
        assert!(json.contains("\"expectedHit1\": \"50.0\""), "{json}");
    }
}
