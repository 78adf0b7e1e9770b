//! OFF and PLY writers; both write a temporary file next to the destination and rename it.

use super::error::{Location, MeshError, MeshErrorKind};
use super::Mesh;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;

/// Writes `mesh` as ASCII OFF (`OFF`, `#V #F 0`, `x y z` lines in shortest round-trip decimal
/// form, `3 i j k` lines). Reading the file back gives exactly the same mesh.
///
/// # Errors
/// [`MeshErrorKind::Io`] if the temporary file cannot be created, written or renamed; the
/// destination is then untouched and the temporary file removed.
///
/// ```
/// use lbssd_trainer::{mesh, shapes};
/// let path = std::env::temp_dir().join(format!("lbssd-doc-{}.off", std::process::id()));
/// let m = shapes::torus(2.0, 0.5, 8, 6);
/// mesh::write_off(&path, &m).unwrap();
/// assert_eq!(mesh::read(&path).unwrap().mesh, m);
/// # std::fs::remove_file(&path).unwrap();
/// ```
pub fn write_off(path: impl AsRef<Path>, mesh: &Mesh) -> Result<(), MeshError> {
    atomically(path.as_ref(), |w| {
        writeln!(w, "OFF")?;
        writeln!(w, "{} {} 0", mesh.vertices.len(), mesh.faces.len())?;
        for p in &mesh.vertices {
            writeln!(w, "{} {} {}", p[0], p[1], p[2])?;
        }
        for f in &mesh.faces {
            writeln!(w, "3 {} {} {}", f[0], f[1], f[2])?;
        }
        Ok(())
    })
}

/// Writes `mesh` as binary little-endian PLY: `vertex` with `double x, y, z` (plus
/// `uchar red, green, blue` when `colors` is given, one `[r, g, b]` per vertex), and `face` with
/// `list uchar int vertex_indices`. Reading the file back gives exactly the same mesh.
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
    atomically(path, |w| ply_body(w, mesh, colors))
}

/// [`write_ply`] staged in `tx`: the file appears when `tx` is committed.
///
/// # Errors
/// As [`write_ply`] (an I/O error is one of writing the temporary file).
pub fn stage_ply(
    tx: &mut crate::atomic::Transaction,
    path: impl AsRef<Path>,
    mesh: &Mesh,
    colors: Option<&[[u8; 3]]>,
) -> Result<(), MeshError> {
    let path = path.as_ref();
    check_colors(path, mesh, colors)?;
    tx.write(path, |w| ply_body(w, mesh, colors))
        .map_err(|e| MeshError::new(path, Location::None, MeshErrorKind::Io(e)))
}

fn check_colors(path: &Path, mesh: &Mesh, colors: Option<&[[u8; 3]]>) -> Result<(), MeshError> {
    if let Some(c) = colors {
        if c.len() != mesh.vertices.len() {
            return Err(MeshError::new(
                path,
                Location::None,
                MeshErrorKind::ColorCount {
                    colors: c.len(),
                    vertices: mesh.vertices.len(),
                },
            ));
        }
    }
    Ok(())
}

fn ply_body(w: &mut impl Write, mesh: &Mesh, colors: Option<&[[u8; 3]]>) -> std::io::Result<()> {
    writeln!(w, "ply")?;
    writeln!(w, "format binary_little_endian 1.0")?;
    writeln!(w, "comment written by lbssd")?;
    writeln!(w, "element vertex {}", mesh.vertices.len())?;
    for c in ["x", "y", "z"] {
        writeln!(w, "property double {c}")?;
    }
    if colors.is_some() {
        for c in ["red", "green", "blue"] {
            writeln!(w, "property uchar {c}")?;
        }
    }
    writeln!(w, "element face {}", mesh.faces.len())?;
    writeln!(w, "property list uchar int vertex_indices")?;
    writeln!(w, "end_header")?;
    for (k, p) in mesh.vertices.iter().enumerate() {
        for x in p {
            w.write_all(&x.to_le_bytes())?;
        }
        if let Some(c) = colors {
            w.write_all(&c[k])?;
        }
    }
    for f in &mesh.faces {
        w.write_all(&[3])?;
        for &i in f {
            // PLY's `int` is signed 32-bit: refuse an index that does not fit rather than
            // write a negative one.
            let i = i32::try_from(i).map_err(|_| {
                std::io::Error::new(
                    std::io::ErrorKind::InvalidInput,
                    "vertex index above 2^31 - 1 cannot be stored as PLY int",
                )
            })?;
            w.write_all(&i.to_le_bytes())?;
        }
    }
    Ok(())
}

/// [`crate::atomic::write_atomic`] with its I/O error named after `path`.
fn atomically(
    path: &Path,
    body: impl FnOnce(&mut BufWriter<File>) -> std::io::Result<()>,
) -> Result<(), MeshError> {
    crate::atomic::write_atomic(path, body)
        .map_err(|e| MeshError::new(path, Location::None, MeshErrorKind::Io(e)))
}
