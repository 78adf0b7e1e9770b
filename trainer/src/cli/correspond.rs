//! `lbssd correspond`: the dense map a user reaches for. Codes (batched encoder) → initial
//! Hamming map → ZoomOut refinement with the orientation cue → one line per vertex of A, its
//! image on B; optionally both meshes coloured. `--raw` stops after the initial map (what
//! `lbssd match` computes, without the distances).

use super::encode::encode_shape;
use super::error::{io, JobError, UsageError};
use super::inputs::{load_spectra, LoadedSpectrum};
use crate::evaluation::correspond::map_colors;
use crate::evaluation::mapping::{correspond, CorrespondParams, Correspondence, MapShape, Start};
use crate::formats::atomic::Transaction;
use crate::formats::correspondence::stage_map;
use crate::formats::mesh::stage_ply;
use crate::geometry::mesh::Mesh;
use crate::learning::model::TrainedModel;
use std::path::Path;

/// The inputs and settings of one `lbssd correspond` run.
#[derive(Clone, Debug)]
pub struct CorrespondJob<'a> {
    /// The model file.
    pub model: &'a Path,
    /// Mesh A (every vertex gets a line) and mesh B.
    pub shapes: [&'a Path; 2],
    /// Precomputed `.spec` files of A and B (checked against the meshes).
    pub spectra: [Option<&'a Path>; 2],
    /// The map file.
    pub output: &'a Path,
    /// Folder for the coloured PLYs.
    pub ply: Option<&'a Path>,
    /// Refinement and cue.
    pub params: CorrespondParams,
}

/// `<stem of the input>.ply`.
fn ply_name(input: &Path) -> String {
    let stem = input
        .file_stem()
        .map_or("shape".into(), |s| s.to_string_lossy().into_owned());
    format!("{stem}.ply")
}

fn mesh_of<'s>(s: &'s LoadedSpectrum, path: &Path) -> Result<&'s Mesh, JobError> {
    s.mesh.as_ref().ok_or_else(|| {
        JobError::from(UsageError(format!(
            "{}: correspond needs a mesh (the refinement and the orientation cue need its faces); \
             pass a .spec with --spectrum-a/--spectrum-b next to the mesh",
            path.display()
        )))
    })
}

fn map_shape<'s>(
    s: &'s LoadedSpectrum,
    mesh: &'s Mesh,
    path: &Path,
) -> Result<MapShape<'s>, JobError> {
    MapShape::new(mesh, &s.values, s.vectors.as_ref()).map_err(|source| JobError::Correspond {
        path: path.to_path_buf(),
        source,
    })
}

/// Runs `lbssd correspond` (see the module docs): every input is read and checked (model,
/// meshes, spectra, the meshes' face orientation when the cue is on, the schedule against the
/// eigenpairs) before anything is written; the map file and the PLYs are committed together.
///
/// # Errors
/// [`JobError`] naming the file: unreadable inputs, a spectrum of another mesh, inconsistently
/// oriented faces (with the cue), a schedule longer than the spectra, both PLYs on one name.
pub fn run(job: &CorrespondJob<'_>) -> Result<Correspondence, JobError> {
    let [pa, pb] = job.shapes;
    if let Some(z) = job.params.refine {
        if z.k_start == 0 || z.step == 0 || z.k_end < z.k_start {
            return Err(UsageError(format!(
                "--k-start {} --k-end {} --step {}: need 1 ≤ k-start ≤ k-end and step ≥ 1",
                z.k_start, z.k_end, z.step
            ))
            .into());
        }
    }
    if let Some(f) = job.params.start.fmap() {
        if !f.orient_weight.is_finite() || f.orient_weight < 0.0 {
            return Err(UsageError(format!(
                "--orient-weight {}: must be finite and ≥ 0",
                f.orient_weight
            ))
            .into());
        }
    }
    if job.ply.is_some() && ply_name(pa) == ply_name(pb) {
        return Err(UsageError(format!(
            "--ply: both shapes would be written to {} (rename one input)",
            ply_name(pa)
        ))
        .into());
    }
    let m = TrainedModel::load(job.model)?;
    let k = job.params.eigenpairs(m.eigenpairs);
    let (sa, sb) = load_spectra((pa, job.spectra[0]), (pb, job.spectra[1]), k)?;
    let (ma, mb) = (mesh_of(&sa, pa)?, mesh_of(&sb, pb)?);
    let (a, b) = (map_shape(&sa, ma, pa)?, map_shape(&sb, mb, pb)?);
    if job.params.cue.is_some() {
        for (s, path) in [(&a, pa), (&b, pb)] {
            s.orientation
                .require_consistent()
                .map_err(|source| JobError::Orientation {
                    path: path.to_path_buf(),
                    source,
                })?;
        }
    }
    if let Some(z) = job.params.refine {
        for (s, path) in [
            (&sa, job.spectra[0].unwrap_or(pa)),
            (&sb, job.spectra[1].unwrap_or(pb)),
        ] {
            if s.vectors.ncols() < z.k_end {
                return Err(UsageError(format!(
                    "{}: --k-end {} needs {} eigenpairs, the spectrum has {}",
                    path.display(),
                    z.k_end,
                    z.k_end,
                    s.vectors.ncols()
                ))
                .into());
            }
        }
    }
    let ca = encode_shape(&m, &sa, job.spectra[0].unwrap_or(pa))?;
    let cb = encode_shape(&m, &sb, job.spectra[1].unwrap_or(pb))?;
    let result = correspond(&a, &b, Start::Codes(&ca), Start::Codes(&cb), &job.params).map_err(
        |source| JobError::Correspond {
            path: pa.to_path_buf(),
            source,
        },
    )?;
    crate::geometry::interrupt::check()?;
    let mut tx = Transaction::new();
    stage_map(&mut tx, job.output, &result.map).map_err(io(job.output))?;
    if let Some(dir) = job.ply {
        let (col_a, col_b) = map_colors(&result.map, mb);
        tx.create_dir_all(dir).map_err(io(dir))?;
        stage_ply(&mut tx, dir.join(ply_name(pa)), ma, Some(&col_a))?;
        stage_ply(&mut tx, dir.join(ply_name(pb)), mb, Some(&col_b))?;
    }
    tx.commit()?;
    Ok(result)
}
