//! OFF and PLY serialisation to any [`Write`]. Files on disk are written atomically by the
//! trainer (`lbssd_trainer::formats::mesh`: temporary file next to the destination, then rename).

use super::error::{Location, MeshError, MeshErrorKind};
use super::Mesh;
use std::io::Write;
use std::path::Path;

/// Writes `mesh` as ASCII OFF to `w` (`OFF`, `#V #F 0`, `x y z` lines in shortest round-trip
/// decimal form, `3 i j k` lines). Parsing the bytes back gives exactly the same mesh.
///
/// # Errors
/// The writer's I/O errors.
///
/// ```
/// use lbssd_geometry::{mesh, shapes};
/// let m = shapes::torus(2.0, 0.5, 8, 6);
/// let mut bytes = Vec::new();
/// mesh::write_off_to(&mut bytes, &m).unwrap();
/// let back = mesh::parse(&bytes, mesh::Format::Off, "torus.off".as_ref()).unwrap();
/// assert_eq!(back.mesh, m);
/// ```
pub fn write_off_to(w: &mut impl Write, mesh: &Mesh) -> std::io::Result<()> {
    writeln!(w, "OFF")?;
    writeln!(w, "{} {} 0", mesh.vertices.len(), mesh.faces.len())?;
    for p in &mesh.vertices {
        writeln!(w, "{} {} {}", p[0], p[1], p[2])?;
    }
    for f in &mesh.faces {
        writeln!(w, "3 {} {} {}", f[0], f[1], f[2])?;
    }
    Ok(())
}

/// `Ok` when `colors` is absent or holds one colour per vertex of `mesh`; `path` names the file
/// the colours were meant for.
///
/// # Errors
/// [`MeshErrorKind::ColorCount`].
pub fn check_colors(path: &Path, mesh: &Mesh, colors: Option<&[[u8; 3]]>) -> Result<(), MeshError> {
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

/// Writes `mesh` as binary little-endian PLY to `w`: `vertex` with `double x, y, z` (plus
/// `uchar red, green, blue` when `colors` is given, one `[r, g, b]` per vertex), and `face` with
/// `list uchar int vertex_indices`. Parsing the bytes back gives exactly the same mesh. Check
/// `colors` with [`check_colors`] first: a short colour list panics here.
///
/// # Errors
/// The writer's I/O errors, and [`std::io::ErrorKind::InvalidInput`] for a vertex index above
/// `2³¹ − 1` (PLY's `int` is signed).
pub fn write_ply_to(
    w: &mut impl Write,
    mesh: &Mesh,
    colors: Option<&[[u8; 3]]>,
) -> std::io::Result<()> {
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
