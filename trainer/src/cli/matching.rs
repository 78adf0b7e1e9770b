//! `lbssd match`: the raw Hamming matcher (what the core, WASM and firmware do): every vertex of
//! A matched to B, one line per vertex of A, optionally both meshes coloured.

use super::encode::encode_shape;
use super::error::{io, JobError, UsageError};
use super::inputs::load_spectra;
use crate::encoding::fastmatch::Backend;
use crate::evaluation::correspond::pair_colors;
use crate::formats::atomic::Transaction;
use crate::formats::correspondence::stage_correspondence;
use crate::formats::mesh::stage_ply;
use crate::learning::model::TrainedModel;
use std::path::Path;

/// `<stem of the input>.ply`, the name of a shape's coloured mesh in `lbssd match --ply`.
fn ply_name(input: &Path) -> String {
    let stem = input
        .file_stem()
        .map_or("shape".into(), |s| s.to_string_lossy().into_owned());
    format!("{stem}.ply")
}

/// `lbssd match`: for every vertex of shape `a`, its raw Hamming top-1 on shape `b` (lowest index
/// among ties; codes from the batched encoder) and the distance,
/// written to `output`; with `ply_dir`, both meshes coloured so matched vertices share a colour.
/// `spectra` are optional precomputed spectra of mesh inputs `a` and `b` (see [`load_spectra`]);
/// `backend` is the matching backend (`--backend`; every backend gives the same matches).
/// Every input is checked before the first file is written, and the files are committed together
/// (a [`Transaction`]): after an error none of them is new and none it would replace is changed.
///
/// # Errors
/// [`JobError`] naming the file.
pub fn match_meshes(
    model: &Path,
    a: &Path,
    b: &Path,
    spectra: [Option<&Path>; 2],
    output: &Path,
    ply_dir: Option<&Path>,
    backend: Backend,
) -> Result<Vec<lbssd_core::Match>, JobError> {
    let m = TrainedModel::load(model)?;
    let (sa, sb) = load_spectra((a, spectra[0]), (b, spectra[1]), m.eigenpairs)?;
    if ply_dir.is_some() && (sa.mesh.is_none() || sb.mesh.is_none()) {
        return Err(
            UsageError("--ply needs mesh inputs (a .spec file has no faces)".into()).into(),
        );
    }
    if ply_dir.is_some() && ply_name(a) == ply_name(b) {
        return Err(UsageError(format!(
            "--ply: both shapes would be written to {} (rename one input)",
            ply_name(a)
        ))
        .into());
    }
    let ca = encode_shape(&m, &sa, spectra[0].unwrap_or(a))?;
    let cb = encode_shape(&m, &sb, spectra[1].unwrap_or(b))?;
    let ab = ca.nearest_in_with(&cb, backend)?;
    let colours = match (ply_dir, &sa.mesh) {
        (Some(_), Some(ma)) => Some(pair_colors(ma, &cb.nearest_in_with(&ca, backend)?)),
        _ => None,
    };
    crate::geometry::interrupt::check()?;
    let mut tx = Transaction::new();
    stage_correspondence(&mut tx, output, &ab).map_err(io(output))?;
    if let (Some(dir), Some((col_a, col_b)), Some(ma), Some(mb)) =
        (ply_dir, colours, &sa.mesh, &sb.mesh)
    {
        tx.create_dir_all(dir).map_err(io(dir))?;
        stage_ply(&mut tx, dir.join(ply_name(a)), ma, Some(&col_a))?;
        stage_ply(&mut tx, dir.join(ply_name(b)), mb, Some(&col_b))?;
    }
    tx.commit()?;
    Ok(ab)
}
