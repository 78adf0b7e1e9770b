//! Recipe tuning on validation splits drawn from the **training** shapes only (no test shape of
//! either protocol is ever used):
//!
//! ```text
//! cargo run --release -p lbssd-trainer --example tune -- DATA CACHE BITS VARIANT...
//! cargo run --release -p lbssd-trainer --example tune -- --tosca DATA CACHE BITS VARIANT...
//! ```
//!
//! SCAPE: trains on 9 of the 12 training poses (mesh000, 006, 024, 030, 036, 048, 054, 060, 070)
//! and evaluates at `BITS` bits on the 3 pairs among the held-out poses mesh012, mesh042 and
//! mesh066 (the test poses 018, 021, 035, 043, 057 are never loaded).
//!
//! TOSCA (`--tosca`, the protocol's decimated shapes, `lbssd_trainer::evaluation::protocol::tosca`): of the
//! protocol's training shapes, the whole dog class and horse7/horse15 are held out; the model
//! trains on the rest, and is evaluated on the 3 pairs among dog0–2 (a class never trained on,
//! as wolf is in the test split) and on horse7–horse15 (a class with one training pose, horse0); michael0–michael1, two
//! training shapes, is reported too, to separate generalisation from fit.
//! Humans (`--humans`): trains on SCAPE's 12 training poses, as `lbssd eval --dataset
//! scape-humans` does, and evaluates on the 6 pairs among gorilla1, 5, 8, 14 and the 6 among
//! michael7–10 (TOSCA training shapes outside that protocol's test humans, decimated as in the
//! TOSCA protocol): a validation split for recipes meant to transfer across datasets. `CACHE`
//! must then hold both datasets' spectra (a directory of links to both caches will do).
//! `CACHE` should be the eval command's `<out>/cache` so the spectra are computed once.
//!
//! Every vertex is matched against every vertex. Each `VARIANT` is a space-separated list of
//! `key=value` overrides of the default recipe: `pairs`, `epochs`, `lr`, `hidden` (comma
//! list, e.g. `256,128`), `decorrelation`, `margin`, `references`, `seed`, `batch`, `wks`
//! (energies, 0 = off), `bases` (spline bases m), `radius` (ball radius / mean diameter),
//! `near` (near negatives per side), `nearfactor` (their outer radius in ball radii), `hard` (hard negatives per side) and `hardpool` (their pool per reference), `pooled` (true: one σ per input block), `method` (`lbssd`, `ossd-lsh`, `wks-lsh`, …; default `lbssd`);
//! `default` alone is the recipe as is. Prints hit@1%, hit@5% and the Figure-5 count (ties at the
//! minimum distance expected, as `lbssd eval` counts it) per variant and validation group, and
//! for binary methods a line of tie diagnostics: the Figure-5 count with the lowest-index tie
//! rule and with ties expected (first 100 samples), both as % of all 1,000 evaluation samples,
//! the mean number of candidates at the minimum distance, and the % of samples whose
//! lowest-index match is more than 30% of the diameter off (mostly symmetric flips).

use lbssd_trainer::encoding::codes::Codes;
use lbssd_trainer::evaluation::dataset::{load_class, Dataset, SCAPE_CLASS};
use lbssd_trainer::evaluation::geodesics::eval_geodesics;
use lbssd_trainer::evaluation::geodesics::EvalGeodesics;
use lbssd_trainer::evaluation::methods::Descriptors;
use lbssd_trainer::evaluation::methods::MethodKind;
use lbssd_trainer::evaluation::methods::{describe_all, fit_method};
use lbssd_trainer::evaluation::pair::{evaluate_pair, PairTruth};
use lbssd_trainer::evaluation::prepare::prepare;
use lbssd_trainer::geometry::spectrum::PreparedShape;
use lbssd_trainer::learning::data::training_data;
use lbssd_trainer::learning::recipe::TrainConfig;
use std::path::Path;
use std::time::Instant;

type Error = Box<dyn std::error::Error>;

fn load(ds: &Dataset, poses: &[u32], cache: &Path) -> Result<Vec<PreparedShape>, Error> {
    let shapes: Vec<_> = poses
        .iter()
        .map(|p| {
            ds.class(SCAPE_CLASS)
                .iter()
                .find(|s| s.index == *p)
                .cloned()
                .ok_or_else(|| format!("pose {p} missing"))
        })
        .collect::<Result<_, _>>()?;
    let meshes = load_class(&shapes, None)?;
    shapes
        .iter()
        .zip(meshes.meshes)
        .map(|(s, m)| Ok(prepare(&s.name, SCAPE_CLASS, m, 300, Some(cache), 1)?))
        .collect()
}

fn apply(cfg: &mut TrainConfig, spec: &str) -> Result<(), Error> {
    for kv in spec.split_whitespace() {
        if kv == "default" {
            continue;
        }
        let (k, v) = kv
            .split_once('=')
            .ok_or_else(|| format!("{kv}: not key=value"))?;
        match k {
            "pairs" => cfg.pairs = v.parse()?,
            "epochs" => cfg.epochs = v.parse()?,
            "lr" => cfg.lr = v.parse()?,
            "batch" => cfg.batch = v.parse()?,
            "decorrelation" => {
                cfg.decorrelation = v.parse()?;
                cfg.wide_decorrelation = cfg.decorrelation;
            }
            "margin" => {
                cfg.margin_scale = v.parse()?;
                cfg.wide_margin_scale = cfg.margin_scale;
            }
            "references" => cfg.references = v.parse()?,
            "hard" => cfg.hard_negatives = v.parse()?,
            "hardpool" => cfg.hard_pool = v.parse()?,
            "seed" => cfg.seed = v.parse()?,
            "wks" => cfg.wks_energies = v.parse()?,
            "bases" => cfg.bases = v.parse()?,
            "radius" => cfg.radius_fraction = v.parse()?,
            "near" => cfg.near_negatives = v.parse()?,
            "pooled" => cfg.pooled_zscore = v.parse()?,
            "nearfactor" => cfg.near_factor = v.parse()?,
            "hidden" => cfg.hidden = v.split(',').map(str::parse).collect::<Result<_, _>>()?,
            other => return Err(format!("unknown key {other}").into()),
        }
    }
    Ok(())
}

/// A validation split: training shapes, validation shapes and named groups of pairs.
struct Validation {
    train: Vec<PreparedShape>,
    val: Vec<PreparedShape>,
    groups: Vec<(&'static str, Vec<(usize, usize)>)>,
}

fn scape_split(ds: &Dataset, cache: &Path) -> Result<Validation, Error> {
    Ok(Validation {
        train: load(ds, &[0, 6, 24, 30, 36, 48, 54, 60, 70], cache)?,
        val: load(ds, &[12, 42, 66], cache)?,
        groups: vec![("scape 012/042/066", vec![(0, 1), (0, 2), (1, 2)])],
    })
}

fn humans_split(ds: &Dataset, cache: &Path) -> Result<Validation, Error> {
    // Trains on what `--dataset scape-humans` trains on; validates on TOSCA humanoids that are
    // not among that protocol's test shapes (every david pose and michael0–6 are test shapes
    // there; the TOSCA split loads them, and they are dropped here unseen).
    let train = lbssd_trainer::evaluation::protocol::scape(ds, 300, Some(cache))?.train;
    let tosca = lbssd_trainer::evaluation::protocol::tosca(ds, 300, Some(cache), None)?;
    let keep = ["gorilla1", "gorilla5", "gorilla8", "gorilla14"]
        .into_iter()
        .chain(HUMANS_VALIDATION);
    let val: Vec<PreparedShape> = keep
        .map(|name| {
            tosca
                .train
                .iter()
                .find(|p| p.name == name)
                .cloned()
                .ok_or_else(|| format!("validation shape {name} missing"))
        })
        .collect::<Result<_, _>>()?;
    let all = |range: std::ops::Range<usize>| {
        let first = range.start;
        lbssd_trainer::evaluation::protocol::unordered_pairs(range.len())
            .into_iter()
            .map(|(i, j)| (first + i, first + j))
            .collect::<Vec<_>>()
    };
    Ok(Validation {
        groups: vec![
            ("gorilla (humanoid, unseen)", all(0..4)),
            ("michael7-10 (unseen person)", all(4..8)),
        ],
        train,
        val,
    })
}

/// Michael poses outside the humans protocol's test set (michael0–6), for `--humans`.
const HUMANS_VALIDATION: [&str; 4] = ["michael7", "michael8", "michael9", "michael10"];

fn tosca_split(ds: &Dataset, cache: &Path) -> Result<Validation, Error> {
    // Only the protocol's training shapes are kept; its test shapes are dropped unseen.
    let split = lbssd_trainer::evaluation::protocol::tosca(ds, 300, Some(cache), None)?;
    let held_out = |p: &PreparedShape| {
        p.class == "dog" || (p.class == "horse" && (p.name == "horse7" || p.name == "horse15"))
    };
    let (mut val, train): (Vec<_>, Vec<_>) = split.train.into_iter().partition(held_out);
    // Two trained-on shapes show how much of the gap is generalisation rather than fit.
    val.extend(
        train
            .iter()
            .filter(|p| p.name == "michael0" || p.name == "michael1")
            .cloned(),
    );
    let find = |name: &str| {
        val.iter()
            .position(|p| p.name == name)
            .ok_or_else(|| format!("validation shape {name} missing"))
    };
    let (d0, d1, d2) = (find("dog0")?, find("dog1")?, find("dog2")?);
    let (h7, h15) = (find("horse7")?, find("horse15")?);
    let (m0, m1) = (find("michael0")?, find("michael1")?);
    Ok(Validation {
        groups: vec![
            ("dog0-2 (unseen class)", vec![(d0, d1), (d0, d2), (d1, d2)]),
            ("horse7-15 (one training pose)", vec![(h7, h15)]),
            ("michael0-1 (trained on)", vec![(m0, m1)]),
        ],
        train,
        val,
    })
}

fn main() -> Result<(), Error> {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let split_name = match args.first().map(String::as_str) {
        Some(flag @ ("--tosca" | "--humans")) => {
            let flag = flag.to_string();
            args.remove(0);
            flag
        }
        _ => String::new(),
    };
    if args.len() < 4 {
        return Err("usage: tune [--tosca | --humans] DATA CACHE BITS VARIANT...".into());
    }
    let ds = Dataset::open(&args[0])?;
    let cache = Path::new(&args[1]);
    let bits: usize = args[2].parse()?;
    let split = match split_name.as_str() {
        "--tosca" => tosca_split(&ds, cache)?,
        "--humans" => humans_split(&ds, cache)?,
        _ => scape_split(&ds, cache)?,
    };
    println!(
        "{} training shapes, {} validation shapes",
        split.train.len(),
        split.val.len()
    );
    let base = TrainConfig::default_recipe(bits);
    // Training data depends on `references`, `wks`, `bases`, `radius`, `nearfactor` and the
    // hard-negative pool size only here; rebuilt when one of them changes.
    type DataKey = (usize, u16, u16, u64, u64, usize);
    let mut data_for: Option<(DataKey, lbssd_trainer::learning::data::TrainingData)> = None;
    let geo = eval_geodesics(&split.val, 1000)?;
    for spec in &args[3..] {
        let mut cfg = base.clone();
        let mut method = MethodKind::Lbssd;
        let mut rest = Vec::new();
        for kv in spec.split_whitespace() {
            match kv.strip_prefix("method=") {
                Some(m) => method = MethodKind::parse(m).ok_or_else(|| format!("method {m}?"))?,
                None => rest.push(kv),
            }
        }
        apply(&mut cfg, &rest.join(" "))?;
        let key = (
            cfg.references,
            cfg.wks_energies,
            cfg.bases,
            cfg.radius_fraction.to_bits(),
            cfg.near_factor.to_bits(),
            // Hard-negative pools are part of the data (none when unused).
            if cfg.hard_negatives > 0 {
                cfg.hard_pool
            } else {
                0
            },
        );
        if data_for.as_ref().is_none_or(|(k, _)| *k != key) {
            data_for = Some((key, training_data(&split.train, &cfg)?));
        }
        let data = &data_for.as_ref().expect("set above").1;
        let t = Instant::now();
        let fitted = fit_method(method, bits, &split.train, data, &cfg, &mut |_| {});
        let secs = t.elapsed().as_secs_f64();
        let descs = describe_all(&fitted, &split.val)?;
        for (group, pairs) in &split.groups {
            let (mut h1, mut h5, mut f5) = (0.0, 0.0, 0.0);
            let mut diag = [0.0f64; 6];
            let n = pairs.len() as f64;
            for &(i, j) in pairs {
                let r = evaluate_pair(
                    method,
                    bits,
                    (&split.val[i], &descs[i]),
                    (&split.val[j], &descs[j]),
                    &geo[j],
                    &PairTruth::identity(&split.val[i], &split.val[j]),
                )?;
                h1 += 100.0 * r.cmc[2] / n;
                h5 += 100.0 * r.cmc[3] / n;
                f5 += r.fig5 / n;
                if let (Descriptors::Binary(ca), Descriptors::Binary(cb)) = (&descs[i], &descs[j]) {
                    let d = tie_diagnostics(ca, cb, &geo[j]);
                    for k in 0..6 {
                        diag[k] += d[k] / n;
                    }
                }
            }
            println!(
                "{bits} bits [{spec}] {group}: hit@1% {h1:.1}  hit@5% {h5:.1}  Fig5 {f5:.1}  (fit {secs:.0} s)"
            );
            // Real-valued methods have no tie diagnostics (their distances rarely tie).
            if !method.is_binary() {
                continue;
            }
            println!(
                "    ties: Fig5 lowest-index {:.1} / expected {:.1} (100 samples); of 1000: lowest {:.1} / expected {:.1} %; mean tied at min {:.2}; gross (>30%) {:.1} %",
                diag[0], diag[1], diag[2], diag[3], diag[4], diag[5]
            );
        }
    }
    Ok(())
}

/// Tie diagnostics of the sampled top-1 matches: Fig5 with the lowest index among the minima,
/// Fig5 expected under random tie-breaking (100 samples), the same two over all samples (%),
/// the mean number of candidates at the minimum distance, and the % of gross errors (> 30 %).
fn tie_diagnostics(a: &Codes, b: &Codes, geo: &EvalGeodesics) -> [f64; 6] {
    fn run<C: lbssd_core::Code>(a: &[C], b: &[C], geo: &EvalGeodesics) -> [f64; 6] {
        let mut out = [0.0; 6];
        let ns = geo.samples.len() as f64;
        for (j, &s) in geo.samples.iter().enumerate() {
            let q = &a[s as usize];
            let d: Vec<u32> = b.iter().map(|c| q.distance(c)).collect();
            let m = *d.iter().min().expect("non-empty");
            let tied: Vec<usize> = (0..d.len()).filter(|&i| d[i] == m).collect();
            let err = |i: usize| f64::from(geo.fields[(i, j)]) / geo.diameter;
            let low = f64::from(u8::from(err(tied[0]) < 0.1));
            let exp = tied.iter().filter(|&&i| err(i) < 0.1).count() as f64 / tied.len() as f64;
            if j < 100 {
                out[0] += low;
                out[1] += exp;
            }
            out[2] += 100.0 * low / ns;
            out[3] += 100.0 * exp / ns;
            out[4] += tied.len() as f64 / ns;
            out[5] += 100.0 * f64::from(u8::from(err(tied[0]) > 0.3)) / ns;
        }
        out
    }
    match (a, b) {
        (Codes::B16(a), Codes::B16(b)) => run(a, b, geo),
        (Codes::B32(a), Codes::B32(b)) => run(a, b, geo),
        (Codes::B64(a), Codes::B64(b)) => run(a, b, geo),
        _ => [f64::NAN; 6],
    }
}
