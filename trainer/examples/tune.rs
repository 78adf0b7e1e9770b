//! Recipe tuning on a validation split drawn from the SCAPE **training** poses only (the test
//! poses 018, 021, 035, 043, 057 are never loaded):
//!
//! ```text
//! cargo run --release -p lbssd-trainer --example tune -- DATA CACHE BITS VARIANT...
//! ```
//!
//! Trains on 9 of the 12 training poses (mesh000, 006, 024, 030, 036, 048, 054, 060, 070) and
//! evaluates LBSSD at `BITS` bits on the 3 pairs among the held-out poses mesh012, mesh042 and
//! mesh066, every vertex against every vertex. Each `VARIANT` is a space-separated list of
//! `key=value` overrides of the default recipe: `pairs`, `epochs`, `lr`, `hidden` (comma
//! list, e.g. `256,128`), `decorrelation`, `margin`, `references`, `seed`, `batch`, `wks` (energies, 0 = off); `default`
//! alone is the recipe as is. Prints hit@1%, hit@5% and the Figure-5 count per variant.

use lbssd_trainer::dataset::{load_class, Dataset, SCAPE_CLASS};
use lbssd_trainer::experiment::{
    describe_all, eval_geodesics, evaluate_pair, fit_method, prepare, training_data, PreparedShape,
    TrainConfig,
};
use lbssd_trainer::methods::MethodKind;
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
            "decorrelation" => cfg.decorrelation = v.parse()?,
            "margin" => cfg.margin_scale = v.parse()?,
            "references" => cfg.references = v.parse()?,
            "seed" => cfg.seed = v.parse()?,
            "wks" => cfg.wks_energies = v.parse()?,
            "hidden" => cfg.hidden = v.split(',').map(str::parse).collect::<Result<_, _>>()?,
            other => return Err(format!("unknown key {other}").into()),
        }
    }
    Ok(())
}

fn main() -> Result<(), Error> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.len() < 4 {
        return Err("usage: tune DATA CACHE BITS VARIANT...".into());
    }
    let ds = Dataset::open(&args[0])?;
    let cache = Path::new(&args[1]);
    let bits: usize = args[2].parse()?;
    let train = load(&ds, &[0, 6, 24, 30, 36, 48, 54, 60, 70], cache)?;
    let val = load(&ds, &[12, 42, 66], cache)?;
    let pairs = [(0, 1), (0, 2), (1, 2)];
    let base = TrainConfig::default_recipe(bits);
    // Training data depends on `references` and `wks` only here; rebuilt when they change.
    let mut data_for: Option<((usize, u16), lbssd_trainer::experiment::TrainingData)> = None;
    let geo = eval_geodesics(&val, 1000)?;
    for spec in &args[3..] {
        let mut cfg = base.clone();
        apply(&mut cfg, spec)?;
        let key = (cfg.references, cfg.wks_energies);
        if data_for.as_ref().is_none_or(|(k, _)| *k != key) {
            data_for = Some((key, training_data(&train, &cfg)?));
        }
        let data = &data_for.as_ref().expect("set above").1;
        let t = Instant::now();
        let fitted = fit_method(MethodKind::Lbssd, bits, &train, data, &cfg, &mut |_| {});
        let secs = t.elapsed().as_secs_f64();
        let descs = describe_all(&fitted, &val)?;
        let (mut h1, mut h5, mut f5) = (0.0, 0.0, 0.0);
        for &(i, j) in &pairs {
            let r = evaluate_pair(
                MethodKind::Lbssd,
                bits,
                (&val[i], &descs[i]),
                (&val[j], &descs[j]),
                &geo[j],
            )?;
            h1 += 100.0 * r.cmc[2] / 3.0;
            h5 += 100.0 * r.cmc[3] / 3.0;
            f5 += r.fig5 as f64 / 3.0;
        }
        println!("{bits} bits [{spec}]: hit@1% {h1:.1}  hit@5% {h5:.1}  Fig5 {f5:.1}  (train {secs:.0} s)");
    }
    Ok(())
}
