//! The native side of the browser refinement benchmark (`web/bench-correspond.sh`): times what
//! the geometry module's `correspond` export does — both shapes' mass and orientation
//! (`MapShape::new`), the codes' initial map with the orientation cue, ZoomOut and the mirror
//! check — on the same pair through the same function `lbssd correspond` calls, from
//! precomputed spectra and the batched encoder's codes (as `lbssd correspond --spectrum-a
//! --spectrum-b` would; file reading, encoding and writing are not timed).
//!
//! ```text
//! cargo run --release -p lbssd-trainer --example web_correspond_bench -- \
//!     MODEL A B A.spec B.spec RUNS THREADS MAP_OUT
//! ```
//!
//! Prints one JSON line `{"threads", "seconds": [...]}`, one entry per run, and writes the map
//! (one vertex of B per line, `lbssd correspond`'s format) to `MAP_OUT`.

use lbssd_trainer::evaluation::mapping::{correspond, CorrespondParams, MapShape, Start};
use lbssd_trainer::geometry::spectrum::SpectrumRecord;
use lbssd_trainer::learning::model::TrainedModel;
use std::path::PathBuf;
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [model, a, b, spec_a, spec_b, runs, threads, out] = args.as_slice() else {
        return Err(
            "usage: web_correspond_bench MODEL A B A.spec B.spec RUNS THREADS MAP_OUT".into(),
        );
    };
    let (runs, threads): (usize, usize) = (runs.parse()?, threads.parse()?);
    let m = TrainedModel::load(&PathBuf::from(model))?;
    let ma = lbssd_trainer::geometry::mesh::read(a)?.mesh;
    let mb = lbssd_trainer::geometry::mesh::read(b)?.mesh;
    let sa = SpectrumRecord::read(&PathBuf::from(spec_a))?;
    let sb = SpectrumRecord::read(&PathBuf::from(spec_b))?;
    sa.check_mesh(&ma, &PathBuf::from(spec_a))?;
    sb.check_mesh(&mb, &PathBuf::from(spec_b))?;
    let ca = m.encode_batched(&sa.values, sa.vectors.as_ref())?;
    let cb = m.encode_batched(&sb.values, sb.vectors.as_ref())?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()?;
    let mut seconds = Vec::with_capacity(runs);
    let mut map = Vec::new();
    for _ in 0..runs {
        let t = Instant::now();
        let r = pool.install(|| {
            let a = MapShape::new(&ma, &sa.values, sa.vectors.as_ref())?;
            let b = MapShape::new(&mb, &sb.values, sb.vectors.as_ref())?;
            correspond(
                &a,
                &b,
                Start::Codes(&ca),
                Start::Codes(&cb),
                &CorrespondParams::default(),
            )
        })?;
        seconds.push(t.elapsed().as_secs_f64());
        map = r.map;
    }
    let text: String = map.iter().map(|j| format!("{j}\n")).collect();
    std::fs::write(out, text)?;
    println!(
        "{{\"threads\": {threads}, \"seconds\": [{}]}}",
        seconds
            .iter()
            .map(|s| format!("{s:.6}"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    Ok(())
}
