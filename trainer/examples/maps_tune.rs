//! Correspondence settings (refinement schedule, orientation cue) on validation splits of
//! **training** shapes only, the splits of `examples/tune.rs` (no test shape of any protocol is
//! loaded or scored):
//!
//! ```text
//! cargo run --release -p lbssd-trainer --example maps_tune -- [--tosca|--humans] DATA CACHE BITS VARIANT...
//! ```
//!
//! `--scape-cv1`/`--scape-cv2`: the 2-fold split of SCAPE's training poses of
//! `docs/correspondence.md` ("Robust refinement"), 15 pairs each.
//! SCAPE (default): LBSSD trained on 9 of the 12 training poses, the 3 pairs among mesh012, 042
//! and 066 scored. `--tosca`: trained on the TOSCA protocol's training shapes less dog and
//! horse7/15; scored on dog0–2, horse7–15 and michael0–1. `--humans`: trained on SCAPE's 12
//! training poses; scored on the pairs among gorilla1, 5, 8, 14 and among michael7–10.
//! Models are trained once per split, width and seed and kept in `CACHE/maps-tune-*.lbssd`.
//!
//! Each `VARIANT` is `key=value` overrides: `start` (`lbssd` or `wks`), `refine` (`true`/`false`),
//! `k0`, `kend`, `step`, `samples`, `full`, `local`, `rings` (the schedule), `cue` (`true`/`false`), `iw` and `rw` (the
//! cue's weights in the initial map and in the refinement), `times`, `eig`, `smooth` (the odd
//! descriptors), `seed` (the model's), `noise` (with `start=truth`: the share of vertices
//! sent elsewhere), `init` (`points`, `fmap` or `best`: the refinement's
//! start), `fk`, `mu`, `ow` (the functional-map start's basis size, Laplacian weight and odd
//! weight), `orient`, `dcomm` (its orientation-operator and descriptor-commutativity weights),
//! `wks` (the weight of real-valued WKS columns in its fit). The functional-map start's unset
//! keys keep `FmapStart::default` (so `init=fmap` alone has the adopted `orient` 0.3; `orient=0`
//! is the fit before 2026-12-23). `init=select`: several starts, each refined both ways, one
//! kept by a ground-truth-free score (`RefineStart::Select`); `cand` lists its candidates,
//! comma-separated: a basis size `K` (the functional-map start at `fk` = `K`), `K/W` (the same
//! with `orient` = `W`) or `p` (the pointwise start), default `50,30,p`; `crit` (`cycle`,
//! `coverage`, `orth` or `energy`) the score. `diag=true` with `init=select`: no selection by
//! `correspond`; instead every candidate is printed per pair with its true error and every
//! score (and the error of the inverted `B → A` map's functional map), followed by the result
//! each criterion's choice (and the best choice by the ground truth) would give. `coll=pick` /
//! `coll=refine`: the maps of every validation class chosen across the class
//! (`refine::collection::correspond_collection`: each pair's own map against its routes through
//! the class's other shapes; `refine`: a kept route is refined again), printed next to the
//! pair's own map.
//! Prints per pair the mean geodesic error (fraction of the diameter), whether it fails (> 0.10)
//! and whether the map is mirrored, then the means.

use lbssd_trainer::evaluation::dataset::{load_class, Dataset, SCAPE_CLASS};
use lbssd_trainer::evaluation::geodesics::eval_geodesics;
use lbssd_trainer::evaluation::map_eval::score_map;
use lbssd_trainer::evaluation::mapping::{
    correspond, CorrespondParams, FmapStart, MapShape, OrientationCue, RefineStart, Start,
};
use lbssd_trainer::evaluation::methods::{fit_method, spectral_descriptor, Fitted, MethodKind};
use lbssd_trainer::evaluation::prepare::prepare;
use lbssd_trainer::geometry::refine::mapping::{
    correspond_both_ways, pick, SelectCriterion, SelectFit, SelectStarts, Start as GeoStart,
};
use lbssd_trainer::geometry::refine::ZoomOutParams;
use lbssd_trainer::geometry::spectrum::PreparedShape;
use lbssd_trainer::learning::data::training_data;
use lbssd_trainer::learning::model::TrainedModel;
use lbssd_trainer::learning::recipe::TrainConfig;
use std::path::Path;
use std::time::Instant;

type Error = Box<dyn std::error::Error>;

struct Validation {
    train: Vec<PreparedShape>,
    val: Vec<PreparedShape>,
    pairs: Vec<(usize, usize)>,
    /// The classes of `val` (index ranges); `pairs` are the pairs within each.
    groups: Vec<std::ops::Range<usize>>,
    recipe: fn(usize) -> TrainConfig,
}

fn scape_poses(ds: &Dataset, poses: &[u32], cache: &Path) -> Result<Vec<PreparedShape>, Error> {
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

fn pairs_among(groups: &[std::ops::Range<usize>]) -> Vec<(usize, usize)> {
    groups
        .iter()
        .flat_map(|r| {
            let first = r.start;
            lbssd_trainer::evaluation::protocol::unordered_pairs(r.len())
                .into_iter()
                .map(move |(i, j)| (first + i, first + j))
        })
        .collect()
}

fn split(which: &str, ds: &Dataset, cache: &Path) -> Result<Validation, Error> {
    use lbssd_trainer::evaluation::protocol::{scape, tosca};
    Ok(match which {
        "--tosca" => {
            let split = tosca(ds, 300, Some(cache), None)?;
            let held =
                |p: &PreparedShape| p.class == "dog" || p.name == "horse7" || p.name == "horse15";
            let (held_out, train): (Vec<_>, Vec<_>) = split.train.into_iter().partition(held);
            let mut val: Vec<PreparedShape> = ["dog0", "dog1", "dog2", "horse7", "horse15"]
                .iter()
                .map(|n| held_out.iter().find(|p| p.name == *n).cloned())
                .collect::<Option<_>>()
                .ok_or("validation shape missing")?;
            val.extend(
                train
                    .iter()
                    .filter(|p| p.name == "michael0" || p.name == "michael1")
                    .cloned(),
            );
            Validation {
                train,
                val,
                pairs: pairs_among(&[0..3, 3..5, 5..7]),
                groups: vec![0..3, 3..5, 5..7],
                recipe: TrainConfig::tosca_recipe,
            }
        }
        "--humans" => {
            let train = scape(ds, 300, Some(cache))?.train;
            let t = tosca(ds, 300, Some(cache), None)?;
            let names = [
                "gorilla1",
                "gorilla5",
                "gorilla8",
                "gorilla14",
                "michael7",
                "michael8",
                "michael9",
                "michael10",
            ];
            let val = names
                .iter()
                .map(|n| t.train.iter().find(|p| p.name == *n).cloned())
                .collect::<Option<_>>()
                .ok_or("validation shape missing")?;
            Validation {
                train,
                val,
                pairs: pairs_among(&[0..4, 4..8]),
                groups: vec![0..4, 4..8],
                recipe: TrainConfig::transfer_recipe,
            }
        }
        "--scape-cv1" | "--scape-cv2" => {
            // docs/correspondence.md, "Robust refinement": SCAPE's training poses alternately
            // into two halves; fold 1 trains on O and scores E's 15 pairs, fold 2 the reverse.
            let (e, o): (&[u32], &[u32]) = (&[0, 12, 30, 42, 54, 66], &[6, 24, 36, 48, 60, 70]);
            let (train, val) = if which == "--scape-cv1" {
                (o, e)
            } else {
                (e, o)
            };
            Validation {
                train: scape_poses(ds, train, cache)?,
                val: scape_poses(ds, val, cache)?,
                pairs: lbssd_trainer::evaluation::protocol::unordered_pairs(6),
                groups: std::iter::once(0..6).collect(),
                recipe: TrainConfig::default_recipe,
            }
        }
        _ => Validation {
            train: scape_poses(ds, &[0, 6, 24, 30, 36, 48, 54, 60, 70], cache)?,
            val: scape_poses(ds, &[12, 42, 66], cache)?,
            pairs: vec![(0, 1), (0, 2), (1, 2)],
            groups: std::iter::once(0..3).collect(),
            recipe: TrainConfig::default_recipe,
        },
    })
}

fn main() -> Result<(), Error> {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let which = match args.first().map(String::as_str) {
        Some(f @ ("--tosca" | "--humans" | "--scape-cv1" | "--scape-cv2")) => {
            let f = f.to_string();
            args.remove(0);
            f
        }
        _ => String::new(),
    };
    if args.len() < 4 {
        return Err("usage: maps_tune [--tosca|--humans] DATA CACHE BITS VARIANT...".into());
    }
    let ds = Dataset::open(&args[0])?;
    let cache = Path::new(&args[1]);
    let bits: usize = args[2].parse()?;
    let v = split(&which, &ds, cache)?;
    let geo = eval_geodesics(&v.val, 1000)?;
    let shapes: Vec<MapShape<'_>> = v
        .val
        .iter()
        .map(|p| MapShape::new(&p.mesh, &p.values, p.vectors.as_ref()))
        .collect::<Result<_, _>>()?;
    let tag = if which.is_empty() {
        "scape"
    } else {
        &which[2..]
    };
    let mut models: Vec<(u64, TrainedModel)> = Vec::new();
    for spec in &args[3..] {
        let (mut zo, mut cue) = (ZoomOutParams::default(), OrientationCue::default());
        let (mut fstart, mut start_kind) = (FmapStart::default(), "points");
        let (mut refine, mut use_cue, mut start, mut seed) = (true, true, "lbssd", 1u64);
        let mut noise = 0.0f64;
        let (mut cand, mut crit, mut diag) = ("50,30,p".to_string(), SelectCriterion::Cycle, false);
        let mut coll: Option<bool> = None;
        for kv in spec.split_whitespace() {
            let (k, val) = kv.split_once('=').ok_or(format!("{kv}: not key=value"))?;
            match k {
                "start" => {
                    start = match val {
                        "wks" => "wks",
                        "truth" => "truth",
                        _ => "lbssd",
                    }
                }
                "refine" => refine = val.parse()?,
                "cue" => use_cue = val.parse()?,
                "k0" => zo.k_start = val.parse()?,
                "kend" => zo.k_end = val.parse()?,
                "step" => zo.step = val.parse()?,
                "samples" => zo.samples = val.parse()?,
                "full" => zo.full_from = val.parse()?,
                "local" => zo.local_from = val.parse()?,
                "rings" => zo.local_rings = val.parse()?,
                "polish" => zo.polish = val.parse()?,
                "ortho" => zo.orthogonal = val.parse()?,
                "iw" => cue.init_weight = val.parse()?,
                "rw" => cue.refine_weight = val.parse()?,
                "times" => cue.odd.times = val.parse()?,
                "eig" => cue.odd.eigenpairs = val.parse()?,
                "smooth" => cue.odd.smooth = val.parse()?,
                "seed" => seed = val.parse()?,
                "noise" => noise = val.parse()?,
                "init" => {
                    start_kind = if val == "fmap" {
                        "fmap"
                    } else if val == "best" {
                        "best"
                    } else if val == "select" {
                        "select"
                    } else {
                        "points"
                    }
                }
                "fk" => fstart.fit.k = val.parse()?,
                "mu" => fstart.fit.laplacian = val.parse()?,
                "ow" => fstart.odd_weight = val.parse()?,
                "orient" => fstart.orient_weight = val.parse()?,
                "dcomm" => fstart.dcomm_weight = val.parse()?,
                "wks" => fstart.wks_weight = val.parse()?,
                "cand" => cand = val.to_string(),
                "crit" => crit = criterion(val)?,
                "diag" => diag = val.parse()?,
                "coll" => {
                    coll = match val {
                        "pick" => Some(false),
                        "refine" => Some(true),
                        "off" => None,
                        _ => return Err(format!("coll={val}: pick, refine or off").into()),
                    }
                }
                other => return Err(format!("unknown key {other}").into()),
            }
        }
        let params = CorrespondParams {
            refine: refine.then_some(zo),
            cue: use_cue.then_some(cue),
            start: match start_kind {
                "fmap" => RefineStart::Fmap(fstart),
                "best" => RefineStart::Best(fstart),
                "select" => {
                    let starts = candidates(&cand, &fstart)?;
                    let fmaps: Vec<_> = starts.iter().flatten().collect();
                    if fmaps.len() > 3 {
                        return Err(format!("{cand}: init=select takes at most 3 fits").into());
                    }
                    let mut fits = [SelectFit {
                        k: 0,
                        orient_weight: 0.0,
                    }; 3];
                    for (s, f) in fits.iter_mut().zip(&fmaps) {
                        *s = SelectFit {
                            k: f.fit.k,
                            orient_weight: f.orient_weight,
                        };
                    }
                    RefineStart::Select(SelectStarts {
                        fmap: fstart,
                        fits,
                        pointwise: starts.iter().any(Option::is_none),
                        criterion: crit,
                    })
                }
                _ => RefineStart::Pointwise,
            },
        };

        let descs: Vec<Start<'_>>;
        let wks: Vec<faer::Mat<f64>>;
        let codes: Vec<lbssd_trainer::encoding::codes::Codes>;
        if start == "wks" || start == "truth" {
            wks = v
                .val
                .iter()
                .map(|p| {
                    let d = spectral_descriptor(MethodKind::Wks, &p.values, p.vectors.as_ref());
                    faer::Mat::from_fn(d.ncols(), d.nrows(), |i, k| f64::from(d[(k, i)]))
                })
                .collect();
            descs = wks.iter().map(|m| Start::Real(m.as_ref())).collect();
        } else {
            if !models.iter().any(|(s, _)| *s == seed) {
                let path = cache.join(format!("maps-tune-{tag}-{bits}-{seed}.lbssd"));
                let model = if path.exists() {
                    TrainedModel::load(&path)?
                } else {
                    let cfg = TrainConfig {
                        seed,
                        ..(v.recipe)(bits)
                    };
                    let data = training_data(&v.train, &cfg)?;
                    let Fitted::Lbssd(m) =
                        fit_method(MethodKind::Lbssd, bits, &v.train, &data, &cfg, &mut |_| {})
                    else {
                        unreachable!("LBSSD fits a model")
                    };
                    m.save(&path)?;
                    m
                };
                models.push((seed, model));
            }
            let model = &models.iter().find(|(s, _)| *s == seed).expect("trained").1;
            codes = v
                .val
                .iter()
                .map(|p| model.encode_exact(&p.values, p.vectors.as_ref()))
                .collect::<Result<_, _>>()?;
            descs = codes.iter().map(Start::Codes).collect();
        }
        if let Some(refine_composed) = coll {
            collection_run(
                &v,
                &shapes,
                &geo,
                &descs,
                &params,
                refine_composed,
                spec,
                bits,
            )?;
            continue;
        }
        if diag {
            let starts = candidates(&cand, &fstart)?;
            diagnose(
                &v, &shapes, &geo, &descs, &params, &starts, &cand, spec, bits,
            )?;
            continue;
        }
        let (mut err, mut fail, mut mirror, mut secs) = (0.0, 0, 0, 0.0);
        let (mut w5, mut init_err) = (0.0, 0.0);
        let mut line = String::new();
        for &(i, j) in &v.pairs {
            let t = Instant::now();
            let c = if start == "truth" {
                // The ground truth (same vertex ids) as the initial map: the refinement's floor.
                // `noise`: that share of the vertices (every ⌈1/noise⌉-th, deterministic) sent to
                // a vertex a fixed stride away instead (a perturbed ground truth).
                let n = v.val[i].mesh.vertices.len() as u32;
                let every = if noise > 0.0 {
                    (1.0 / noise).ceil() as u32
                } else {
                    0
                };
                let init: Vec<u32> = (0..n)
                    .map(|x| {
                        if every > 0 && x % every == 0 {
                            (x + n / 3) % n
                        } else {
                            x
                        }
                    })
                    .collect();
                let zo = params.refine.unwrap_or_default();
                let map = lbssd_trainer::geometry::refine::zoomout(
                    shapes[i].spectral(),
                    shapes[j].spectral(),
                    &init,
                    &zo,
                    None,
                )?
                .map;
                lbssd_trainer::evaluation::mapping::Correspondence {
                    orientation: lbssd_trainer::geometry::refine::map_orientation(
                        &v.val[i].mesh,
                        &v.val[j].mesh,
                        &map,
                    ),
                    initial: init,
                    map,
                    seconds: (0.0, 0.0),
                    energy: None,
                    from_fmap: false,
                }
            } else {
                correspond(&shapes[i], &shapes[j], descs[i], descs[j], &params)?
            };
            secs += t.elapsed().as_secs_f64();
            let s = score_map(&c.map, &geo[j], &geo[j].samples);
            let s0 = score_map(&c.initial, &geo[j], &geo[j].samples);
            w5 += s.within_5 / v.pairs.len() as f64;
            init_err += s0.mean_error / v.pairs.len() as f64;
            err += s.mean_error;
            fail += usize::from(s.failed());
            mirror += usize::from(c.orientation.is_mirrored());
            line += &format!(
                "\n    {}-{} {:.4} (initial {:.3}; {:.4} of √area; energy {:.4}){}{}{}",
                v.val[i].name,
                v.val[j].name,
                s.mean_error,
                s0.mean_error,
                s.mean_error_area,
                c.energy.unwrap_or(f64::NAN),
                if c.from_fmap { " fmap" } else { "" },
                if s.failed() { " F" } else { "" },
                if c.orientation.is_mirrored() {
                    " M"
                } else {
                    ""
                }
            );
        }
        let n = v.pairs.len() as f64;
        println!(
            "{bits} [{spec}]: mean error {:.4} (initial {init_err:.4})  within 5% {:.1}  failed {fail}/{}  mirrored {mirror}  {:.2} s/pair\n   {line}",
            err / n,
            100.0 * w5,
            v.pairs.len(),
            secs / n
        );
    }
    Ok(())
}

/// A shape's descriptors as the rows the geometry crate's starts take (codes as ±1 signs).
fn start_rows(s: &Start<'_>) -> faer::Mat<f64> {
    match s {
        Start::Codes(c) => c.signs(),
        Start::Real(m) => m.to_owned(),
    }
}

/// The geometry crate's start over `rows` (from [`start_rows`] of `s`).
fn geo_start<'m>(s: &Start<'_>, rows: &'m faer::Mat<f64>) -> GeoStart<'m> {
    match s {
        Start::Codes(_) => GeoStart::Signs(rows.as_ref()),
        Start::Real(_) => GeoStart::Real(rows.as_ref()),
    }
}

/// `coll=pick|refine`: every validation group's maps chosen across the group
/// (`correspond_collection`), scored against each pair's own map.
#[allow(clippy::too_many_arguments)]
fn collection_run(
    v: &Validation,
    shapes: &[MapShape<'_>],
    geo: &[lbssd_trainer::evaluation::geodesics::EvalGeodesics],
    descs: &[Start<'_>],
    params: &CorrespondParams,
    refine_composed: bool,
    spec: &str,
    bits: usize,
) -> Result<(), Error> {
    use lbssd_trainer::geometry::refine::collection::{correspond_collection, CollectionParams};
    let signs: Vec<faer::Mat<f64>> = descs.iter().map(start_rows).collect();
    let t = Instant::now();
    let (mut own, mut kept) = ((0.0f64, 0usize, 0usize), (0.0f64, 0usize, 0usize));
    let mut switched = 0usize;
    let mut line = String::new();
    for g in &v.groups {
        let starts: Vec<GeoStart<'_>> = signs[g.clone()]
            .iter()
            .zip(&descs[g.clone()])
            .map(|(m, d)| geo_start(d, m))
            .collect();
        let maps = correspond_collection(
            &shapes[g.clone()],
            &starts,
            &CollectionParams {
                pair: *params,
                refine_composed,
            },
        )?;
        for &(i, j) in v.pairs.iter().filter(|(i, _)| g.contains(i)) {
            let m = maps
                .iter()
                .find(|m| m.from == i - g.start && m.to == j - g.start)
                .ok_or("pair missing from the collection's maps")?;
            let so = score_map(&m.direct, &geo[j], &geo[j].samples);
            let sk = score_map(&m.kept.map, &geo[j], &geo[j].samples);
            let mirrored = m.kept.orientation.is_mirrored();
            let direct_mirrored = lbssd_trainer::geometry::refine::map_orientation(
                &v.val[i].mesh,
                &v.val[j].mesh,
                &m.direct,
            )
            .is_mirrored();
            own.0 += so.mean_error;
            own.1 += usize::from(so.failed());
            own.2 += usize::from(direct_mirrored);
            kept.0 += sk.mean_error;
            kept.1 += usize::from(sk.failed());
            kept.2 += usize::from(mirrored);
            switched += usize::from(m.via.is_some());
            line += &format!(
                "\n    {}-{} own {:.4}{} kept {:.4}{}{} via {} (disagreement {:.4})",
                v.val[i].name,
                v.val[j].name,
                so.mean_error,
                if so.failed() { " F" } else { "" },
                sk.mean_error,
                if sk.failed() { " F" } else { "" },
                if mirrored { " M" } else { "" },
                m.via
                    .map_or("-".to_string(), |c| v.val[g.start + c].name.clone()),
                m.disagreement,
            );
        }
    }
    let n = v.pairs.len() as f64;
    println!(
        "{bits} [{spec}]: own maps mean error {:.4} failed {}/{} mirrored {}; collection {:.4} failed {}/{} mirrored {}; {switched} pairs switched; {:.1} s/pair\n   {line}",
        own.0 / n,
        own.1,
        v.pairs.len(),
        own.2,
        kept.0 / n,
        kept.1,
        v.pairs.len(),
        kept.2,
        t.elapsed().as_secs_f64() / n,
    );
    Ok(())
}

fn criterion(name: &str) -> Result<SelectCriterion, Error> {
    Ok(match name {
        "cycle" => SelectCriterion::Cycle,
        "coverage" => SelectCriterion::Coverage,
        "orth" => SelectCriterion::Orthogonality,
        "energy" => SelectCriterion::Energy,
        other => return Err(format!("crit={other}: cycle, coverage, orth or energy").into()),
    })
}

/// The candidate starts of `cand` (`K`, `K/W` or `p`, comma-separated) around `base`.
fn candidates(cand: &str, base: &FmapStart) -> Result<Vec<Option<FmapStart>>, Error> {
    cand.split(',')
        .map(|c| {
            if c == "p" {
                return Ok(None);
            }
            let (k, w) = match c.split_once('/') {
                Some((k, w)) => (k.parse()?, w.parse()?),
                None => (c.parse()?, base.orient_weight),
            };
            let mut f = *base;
            f.fit.k = k;
            f.orient_weight = w;
            Ok(Some(f))
        })
        .collect()
}

/// `diag=true`: every candidate of every pair with its true error and scores, then what each
/// criterion's choice would give (no selection inside `correspond`).
#[allow(clippy::too_many_arguments)]
fn diagnose(
    v: &Validation,
    shapes: &[MapShape<'_>],
    geo: &[lbssd_trainer::evaluation::geodesics::EvalGeodesics],
    descs: &[Start<'_>],
    params: &CorrespondParams,
    starts: &[Option<FmapStart>],
    cand: &str,
    spec: &str,
    bits: usize,
) -> Result<(), Error> {
    use lbssd_trainer::geometry::refine::{map_orientation, pointwise_from_fmap, Cue};
    let crits = [
        ("cycle", SelectCriterion::Cycle),
        ("coverage", SelectCriterion::Coverage),
        ("orth", SelectCriterion::Orthogonality),
        ("energy", SelectCriterion::Energy),
    ];
    let names: Vec<&str> = cand.split(',').collect();
    // Per criterion (and the oracle, last): summed error, failures, mirrored.
    let mut table = vec![(0.0f64, 0usize, 0usize); crits.len() + 1];
    let mut per_cand = vec![(0.0f64, 0usize); starts.len()];
    let t = Instant::now();
    println!("{bits} [{spec}] diagnostic (candidates {cand}):");
    for &(i, j) in &v.pairs {
        let (ra, rb) = (start_rows(&descs[i]), start_rows(&descs[j]));
        let all = correspond_both_ways(
            &shapes[i],
            &shapes[j],
            geo_start(&descs[i], &ra),
            geo_start(&descs[j], &rb),
            params,
            starts,
        )?;
        let mut errs = Vec::new();
        let mut mirrored = Vec::new();
        println!("  {}-{}:", v.val[i].name, v.val[j].name);
        for (c, name) in all.iter().zip(&names) {
            let s = score_map(&c.ab.map, &geo[j], &geo[j].samples);
            // The B → A functional map transposed (it is orthogonal), turned into a map A → B
            // with every vertex (no cue): the "other direction, inverted" start's map.
            let ct = c.ba.fmap.transpose().to_owned();
            let inv = pointwise_from_fmap(
                shapes[i].spectral(),
                shapes[j].spectral(),
                ct.as_ref(),
                None::<Cue<'_>>,
            )?;
            let si = score_map(&inv, &geo[j], &geo[j].samples);
            let m = map_orientation(&v.val[i].mesh, &v.val[j].mesh, &c.ab.map).is_mirrored();
            println!(
                "    {name:>6}: error {:.4}{} (inverted B→A {:.4})  cycle {:.4}  coverage {:.4}  orth {:.4}  energy {:.4}",
                s.mean_error,
                match (s.failed(), m) {
                    (true, true) => " FM",
                    (true, false) => " F",
                    (false, true) => " M",
                    _ => "",
                },
                si.mean_error,
                c.scores.cycle,
                c.scores.coverage,
                c.scores.orthogonality,
                0.5 * (c.ab.energy + c.ba.energy),
            );
            errs.push((s.mean_error, s.failed()));
            mirrored.push(m);
        }
        for (k, (e, f)) in errs.iter().enumerate() {
            per_cand[k].0 += e;
            per_cand[k].1 += usize::from(*f);
        }
        let mut choose = |row: usize, k: usize| {
            table[row].0 += errs[k].0;
            table[row].1 += usize::from(errs[k].1);
            table[row].2 += usize::from(mirrored[k]);
        };
        let mut picked = Vec::new();
        for (r, (_, crit)) in crits.iter().enumerate() {
            let k = pick(&all, *crit);
            picked.push(names[k]);
            choose(r, k);
        }
        let oracle = (0..errs.len())
            .min_by(|&x, &y| errs[x].0.total_cmp(&errs[y].0))
            .expect("candidates");
        choose(crits.len(), oracle);
        println!(
            "    picked (cycle, coverage, orth, energy): {picked:?}, best by truth {}",
            names[oracle]
        );
    }
    let n = v.pairs.len() as f64;
    println!("  per candidate (mean error, failed):");
    for (name, (e, f)) in names.iter().zip(&per_cand) {
        println!("    {name:>6}: {:.4}  failed {f}/{}", e / n, v.pairs.len());
    }
    println!("  per criterion (mean error, failed, mirrored):");
    for (r, (e, f, m)) in table.iter().enumerate() {
        let name = crits.get(r).map_or("truth (oracle)", |c| c.0);
        println!(
            "    {name:>14}: {:.4}  failed {f}/{}  mirrored {m}",
            e / n,
            v.pairs.len()
        );
    }
    println!("  {:.1} s/pair", t.elapsed().as_secs_f64() / n);
    Ok(())
}
