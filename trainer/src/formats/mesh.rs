//! Meshes on disk: OFF and PLY files written atomically ([`super::atomic`]: a temporary file next
//! to the destination, renamed over it once complete). The serialisation is
//! `lbssd_geometry::mesh`'s ([`write_off_to`], [`write_ply_to`]).

use super::atomic::{write_atomic, Transaction};
use lbssd_geometry::mesh::{
    check_colors, write_off_to, write_ply_to, Location, Mesh, MeshError, MeshErrorKind,
};
use std::path::Path;

/// Writes `mesh` as ASCII OFF ([`write_off_to`]). Reading the file back gives exactly the same
/// mesh.
///
/// # Errors
/// [`MeshErrorKind::Io`] if the temporary file cannot be created, written or renamed; the
/// destination is then untouched and the temporary file removed.
///
/// ```
/// use lbssd_trainer::formats::mesh::write_off;
/// use lbssd_trainer::geometry::{mesh, shapes};
/// let path = std::env::temp_dir().join(format!("lbssd-doc-{}.off", std::process::id()));
/// let m = shapes::torus(2.0, 0.5, 8, 6);
/// write_off(&path, &m).unwrap();
/// assert_eq!(mesh::read(&path).unwrap().mesh, m);
/// # std::fs::remove_file(&path).unwrap();
/// ```
pub fn write_off(path: impl AsRef<Path>, mesh: &Mesh) -> Result<(), MeshError> {
    let path = path.as_ref();
    write_atomic(path, |w| write_off_to(w, mesh)).map_err(|e| io(path, e))
}

/// Writes `mesh` as binary little-endian PLY ([`write_ply_to`]), with one `[r, g, b]` per
/// vertex when `colors` is given. Reading the file back gives exactly the same mesh.
///
/// # Errors
/// [`MeshErrorKind::ColorCount`] if `colors` is not `#V` long (nothing is written);
/// [`MeshErrorKind::Io`] as for [`write_off`].
pub fn write_ply(
    path: impl AsRef<Path>,
    mesh: &Mesh,
    colors: Option<&[[u8; 3]]>,
) -> Result<(), MeshError> {
    let path = path.as_ref();
    check_colors(path, mesh, colors)?;
    write_atomic(path, |w| write_ply_to(w, mesh, colors)).map_err(|e| io(path, e))
}

/// [`write_ply`] staged in `tx`: the file appears when `tx` is committed.
///
/// # Errors
/// As [`write_ply`] (an I/O error is one of writing the temporary file).
pub fn stage_ply(
    tx: &mut Transaction,
    path: impl AsRef<Path>,
    mesh: &Mesh,
    colors: Option<&[[u8; 3]]>,
) -> Result<(), MeshError> {
    let path = path.as_ref();
    check_colors(path, mesh, colors)?;
    tx.write(path, |w| write_ply_to(w, mesh, colors))
        .map_err(|e| io(path, e))
}

fn io(path: &Path, e: std::io::Error) -> MeshError {
    MeshError::new(path, Location::None, MeshErrorKind::Io(e))
}
