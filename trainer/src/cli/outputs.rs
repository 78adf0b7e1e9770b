//! What `lbssd demo` and `lbssd eval` write for a finished run: the report and plots, the
//! trained LBSSD models (one per width), and the first test pair's correspondence with both
//! meshes coloured, all staged in the caller's transaction.

use super::error::{io, JobError};
use crate::evaluation::correspond::pair_colors;
use crate::evaluation::methods::Fitted;
use crate::evaluation::pair::PairResult;
use crate::formats::atomic::Transaction;
use crate::formats::correspondence::stage_correspondence;
use crate::formats::mesh::stage_ply;
use crate::geometry::spectrum::PreparedShape;
use crate::learning::model::TrainedModel;
use std::path::{Path, PathBuf};

/// Where a run's outputs go (once the transaction is committed).
#[derive(Clone, Debug, Default)]
pub struct DemoOutputs {
    /// The report and plots.
    pub report: Vec<PathBuf>,
    /// The trained LBSSD models, one per width.
    pub models: Vec<PathBuf>,
    /// The correspondence of the first test pair and its coloured meshes.
    pub correspondence: Vec<PathBuf>,
}

impl DemoOutputs {
    /// Every file, report first.
    pub fn paths(&self) -> impl Iterator<Item = &PathBuf> {
        self.report
            .iter()
            .chain(&self.models)
            .chain(&self.correspondence)
    }

    /// The outputs of two runs, `self`'s first.
    pub fn and(self, other: DemoOutputs) -> DemoOutputs {
        DemoOutputs {
            report: [self.report, other.report].concat(),
            models: [self.models, other.models].concat(),
            correspondence: [self.correspondence, other.correspondence].concat(),
        }
    }
}

/// What a run produced, to be saved by [`save_outputs`].
pub struct RunOutputs<'a> {
    /// The report's title.
    pub title: &'a str,
    /// The report's first paragraph (what produced it).
    pub preamble: &'a str,
    /// Every per-pair result.
    pub results: &'a [PairResult],
    /// The map rows (empty: none).
    pub maps: &'a [crate::evaluation::map_eval::MapResult],
    /// The fitted methods with their widths.
    pub fitted: &'a [(Fitted, usize)],
    /// The pair whose correspondence is written.
    pub pair: (&'a PreparedShape, &'a PreparedShape),
}

/// Stages the report, models and first pair's correspondence of a run into `tx`; `place` is
/// the output folder and the file stem.
///
/// # Errors
/// [`JobError`] naming the file.
pub fn save_outputs(
    tx: &mut Transaction,
    place: (&Path, &str),
    run: &RunOutputs<'_>,
) -> Result<DemoOutputs, JobError> {
    let (out, stem) = place;
    crate::geometry::interrupt::check()?;
    let files = crate::evaluation::report::stage_report_with(
        tx,
        out,
        stem,
        (run.title, run.preamble),
        run.results,
        run.maps,
    )
    .map_err(io(out))?;
    let mut models = Vec::new();
    let mut corr = Vec::new();
    for (f, bits) in run.fitted {
        if let Fitted::Lbssd(model) = f {
            let p = out.join(format!("{stem}-lbssd-{bits}.lbssd"));
            model.stage(tx, &p)?;
            models.push(p);
            if corr.is_empty() {
                corr = write_pair(tx, out, stem, model, run.pair.0, run.pair.1)?;
            }
        }
    }
    Ok(DemoOutputs {
        report: files.paths,
        models,
        correspondence: corr,
    })
}

/// Matches `a` against `b` with `model` (bit-exact codes, raw Hamming top-1) and stages
/// `<stem>-corr.txt` plus `<stem>-A.ply` and `<stem>-B.ply` coloured so matched vertices share
/// a colour.
fn write_pair(
    tx: &mut Transaction,
    out: &Path,
    stem: &str,
    model: &TrainedModel,
    a: &PreparedShape,
    b: &PreparedShape,
) -> Result<Vec<PathBuf>, JobError> {
    let ca = model.encode_exact(&a.values, a.vectors.as_ref())?;
    let cb = model.encode_exact(&b.values, b.vectors.as_ref())?;
    let ab = ca.nearest_in(&cb)?;
    let ba = cb.nearest_in(&ca)?;
    let corr = out.join(format!("{stem}-corr.txt"));
    stage_correspondence(tx, &corr, &ab).map_err(io(&corr))?;
    let (col_a, col_b) = pair_colors(&a.mesh, &ba);
    let pa = out.join(format!("{stem}-{}.ply", a.name));
    let pb = out.join(format!("{stem}-{}.ply", b.name));
    stage_ply(tx, &pa, &a.mesh, Some(&col_a))?;
    stage_ply(tx, &pb, &b.mesh, Some(&col_b))?;
    Ok(vec![corr, pa, pb])
}
