//! Triangle meshes: the in-memory type shared by every part of lbssd, and its file I/O.
//!
//! Reading ([`read`], [`parse`]): OFF, OBJ and PLY (ASCII, binary little- and big-endian). The
//! parsers are our own (small, streaming over an in-memory buffer) because the readily available
//! crates report errors without a line or byte offset (`tobj`'s `LoadError` is a plain enum) and
//! would allocate what a PLY header claims before checking it. What every reader guarantees:
//!
//! - Bad input is a [`MeshError`] naming the file, the line (text) or byte offset (binary) and the
//!   problem; no input makes a reader panic, and no count from a header is allocated before it is
//!   checked against the bytes the file can hold.
//! - Polygons with more than three corners are fan-triangulated `(v0, vi, vi+1)` and counted in
//!   [`MeshReport::polygons_triangulated`].
//! - Vertex positions are kept in the file's units, in file order: vertex ids stay aligned with
//!   ground-truth correspondences.
//! - Errors: indices out of range, NaN/inf coordinates, no vertices or no faces, zero total area.
//! - Reported, not errors ([`MeshReport`]): zero-area faces (kept in the mesh; the operator builder
//!   skips them), unreferenced vertices (kept so ids stay aligned; the operator builder decouples
//!   them, see [`crate::operators::IsolatedVertexPolicy`]), non-manifold edges and vertices
//!   (kept; the cotangent Laplacian is defined face by face and works on them), boundary edges.
//!
//! Compatible decimation of a class (simplify one pose, reuse the kept vertex ids and connectivity
//! for all poses) is in [`decimate`].
//!
//! Writing ([`write_off_to`], [`write_ply_to`]): to any [`std::io::Write`]; the trainer puts
//! files on disk atomically (temporary file in the destination directory, renamed over the
//! destination only once complete, so a crash never leaves a half-written mesh).

pub mod decimate;
mod error;
mod obj;
mod off;
mod ply;
mod report;
mod text;
mod write;

pub use error::{Location, MeshError, MeshErrorKind};
pub use report::MeshReport;
pub use write::{check_colors, write_off_to, write_ply_to};

use std::path::Path;

/// An indexed triangle mesh.
///
/// - `vertices`: `#V` positions, in the file's units (no scaling applied on load).
/// - `faces`: `#F` triangles as 0-based vertex indices, counter-clockwise seen from outside where
///   the source is consistently oriented (nothing here relies on orientation).
#[derive(Clone, Debug, PartialEq)]
pub struct Mesh {
    /// Vertex positions, `#V × 3`.
    pub vertices: Vec<[f64; 3]>,
    /// Triangles, `#F × 3`, 0-based indices into `vertices`.
    pub faces: Vec<[u32; 3]>,
}

impl Mesh {
    /// Total surface area, in squared file units (zero-area faces contribute nothing).
    /// Indices must be in range (every mesh from [`read`] satisfies this); out-of-range faces are
    /// skipped rather than panicking.
    pub fn area(&self) -> f64 {
        self.faces
            .iter()
            .filter_map(|f| {
                let p = [
                    self.vertices.get(f[0] as usize)?,
                    self.vertices.get(f[1] as usize)?,
                    self.vertices.get(f[2] as usize)?,
                ];
                Some(0.5 * report::double_area(p))
            })
            .sum()
    }
}

/// A mesh file format.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// Object File Format (`.off`), ASCII.
    Off,
    /// Wavefront OBJ (`.obj`), only `v` and `f` statements are used.
    Obj,
    /// Stanford PLY (`.ply`), ASCII or binary.
    Ply,
}

impl Format {
    /// The format named by a path's extension (case-insensitive), if any.
    pub fn from_path(path: &Path) -> Option<Format> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "off" => Some(Format::Off),
            "obj" => Some(Format::Obj),
            "ply" => Some(Format::Ply),
            _ => None,
        }
    }

    /// The format suggested by a file's first bytes (`OFF`/`COFF`/`NOFF`, `ply`), if any. OBJ has no
    /// magic and is never guessed.
    pub fn sniff(bytes: &[u8]) -> Option<Format> {
        let start = bytes
            .iter()
            .position(|b| !b.is_ascii_whitespace())
            .unwrap_or(bytes.len());
        let head = &bytes[start..];
        if head.starts_with(b"ply") {
            Some(Format::Ply)
        } else if [&b"OFF"[..], b"COFF", b"NOFF", b"CNOFF"]
            .iter()
            .any(|m| head.starts_with(m))
        {
            Some(Format::Off)
        } else {
            None
        }
    }
}

/// A mesh as read from a file, with what was noticed about it.
#[derive(Clone, Debug, PartialEq)]
pub struct LoadedMesh {
    /// The triangles and vertices.
    pub mesh: Mesh,
    /// Warnings and topology: zero-area faces, unreferenced vertices, non-manifold elements.
    pub report: MeshReport,
}

/// Files larger than this are refused before being read (4 GiB; the largest benchmark mesh is
/// about 6 MB).
pub const MAX_FILE_BYTES: u64 = 4 << 30;

/// Reads a mesh file; the format comes from the extension (`.off`, `.obj`, `.ply`, any case), or
/// from the first bytes when the extension is unknown.
///
/// # Errors
/// A [`MeshError`] naming `path`: I/O failures, an unknown format, a file over
/// [`MAX_FILE_BYTES`], and every parse or validation problem listed in [`MeshErrorKind`].
pub fn read(path: impl AsRef<Path>) -> Result<LoadedMesh, MeshError> {
    let path = path.as_ref();
    let io = |e| MeshError::new(path, Location::None, MeshErrorKind::Io(e));
    let size = std::fs::metadata(path).map_err(io)?.len();
    if size > MAX_FILE_BYTES {
        return Err(MeshError::new(
            path,
            Location::None,
            MeshErrorKind::FileTooLarge { bytes: size },
        ));
    }
    let bytes = std::fs::read(path).map_err(io)?;
    parse_named(&bytes, path)
}

/// Parses the bytes of a file called `name` as [`read`] would read that file: the format from
/// the name's extension, or from the first bytes when the extension is unknown, and the same
/// errors naming `name` (the browser's geometry module passes the file name a person picked, so
/// its messages are the CLI's). The file-size limit of [`read`] is the caller's to apply.
///
/// # Errors
/// [`MeshErrorKind::UnknownFormat`] and every error of [`parse`].
pub fn parse_named(bytes: &[u8], name: &Path) -> Result<LoadedMesh, MeshError> {
    let format = Format::from_path(name)
        .or_else(|| Format::sniff(bytes))
        .ok_or_else(|| MeshError::new(name, Location::None, MeshErrorKind::UnknownFormat))?;
    parse(bytes, format, name)
}

/// Parses a mesh held in memory. `name` is only used in error messages.
///
/// # Errors
/// As [`read`], except I/O.
///
/// ```
/// use lbssd_geometry::mesh::{parse, Format, Location};
/// use std::path::Path;
/// // A quad: fan-triangulated into two triangles, with a warning.
/// let quad = b"OFF\n4 1 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n";
/// let m = parse(quad, Format::Off, Path::new("quad.off")).unwrap();
/// assert_eq!(m.mesh.faces, vec![[0, 1, 2], [0, 2, 3]]);
/// assert_eq!(m.report.polygons_triangulated, 1);
/// // A bad index names the file and the line.
/// let bad = b"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 5\n";
/// let e = parse(bad, Format::Off, Path::new("bad.off")).unwrap_err();
/// assert_eq!(e.location, Location::Line(6));
/// assert_eq!(
///     e.to_string(),
///     "bad.off: line 6: vertex index 5 is out of range (the mesh has 3 vertices)"
/// );
/// ```
pub fn parse(bytes: &[u8], format: Format, name: &Path) -> Result<LoadedMesh, MeshError> {
    let raw = match format {
        Format::Off => off::parse(bytes),
        Format::Obj => obj::parse(bytes),
        Format::Ply => ply::parse(bytes),
    }
    .map_err(|(location, kind)| MeshError::new(name, location, kind))?;
    finish(raw).map_err(|kind| MeshError::new(name, Location::None, kind))
}

/// What a format parser hands over: in-range triangles, finite positions.
pub(crate) struct Parsed {
    pub(crate) mesh: Mesh,
    pub(crate) polygons_triangulated: usize,
    pub(crate) notes: Vec<String>,
}

fn finish(parsed: Parsed) -> Result<LoadedMesh, MeshErrorKind> {
    let mesh = parsed.mesh;
    if mesh.vertices.is_empty() || mesh.faces.is_empty() {
        return Err(MeshErrorKind::Empty {
            vertices: mesh.vertices.len(),
            faces: mesh.faces.len(),
        });
    }
    let area = mesh.area();
    if !(area > 0.0 && area.is_finite()) {
        return Err(MeshErrorKind::ZeroArea(area));
    }
    let mut report = MeshReport::analyze(&mesh);
    report.polygons_triangulated = parsed.polygons_triangulated;
    report.notes = parsed.notes;
    Ok(LoadedMesh { mesh, report })
}
