//! The mesh I/O error type.

use std::fmt;
use std::path::{Path, PathBuf};

/// Where in a file a problem is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Location {
    /// A 1-based line number (text formats and PLY headers).
    Line(usize),
    /// A 0-based byte offset (binary PLY bodies).
    Byte(u64),
    /// The whole file (I/O, empty mesh, zero area).
    None,
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Location::Line(n) => write!(f, "line {n}: "),
            Location::Byte(n) => write!(f, "byte {n}: "),
            Location::None => Ok(()),
        }
    }
}

/// A mesh could not be read or written: which file, where, and what.
#[derive(Debug, thiserror::Error)]
#[error("{}: {location}{kind}", path.display())]
pub struct MeshError {
    /// The file.
    pub path: PathBuf,
    /// Where in it.
    pub location: Location,
    /// What went wrong.
    #[source]
    pub kind: MeshErrorKind,
}

impl MeshError {
    /// The error `kind` about the file `path` at `location`.
    pub fn new(path: &Path, location: Location, kind: MeshErrorKind) -> Self {
        Self {
            path: path.to_path_buf(),
            location,
            kind,
        }
    }
}

/// The problem behind a [`MeshError`].
#[derive(Debug, thiserror::Error)]
pub enum MeshErrorKind {
    /// Reading or writing failed.
    #[error("I/O error: {0}")]
    Io(#[from] std::io::Error),
    /// Neither the extension nor the first bytes name a supported format.
    #[error("unknown mesh format (expected .off, .obj or .ply)")]
    UnknownFormat,
    /// The file is larger than [`super::MAX_FILE_BYTES`].
    #[error("file is {bytes} bytes, larger than the 4 GiB limit")]
    FileTooLarge {
        /// Its size.
        bytes: u64,
    },
    /// The header is not what the format requires.
    #[error("bad header: {0}")]
    BadHeader(String),
    /// A required field is absent (the line or file ended early).
    #[error("missing {0}")]
    MissingField(&'static str),
    /// A field is not a number of the expected kind.
    #[error("{field} {token:?} is not a valid number")]
    NotANumber {
        /// Which field.
        field: &'static str,
        /// The offending text (at most 40 characters).
        token: String,
    },
    /// The body holds fewer elements than the header declares.
    #[error("file ends after {found} of the {expected} declared {what}")]
    Truncated {
        /// Vertices or faces.
        what: &'static str,
        /// Declared count.
        expected: u64,
        /// Count actually present.
        found: u64,
    },
    /// There is content after the declared elements.
    #[error("unexpected content after the declared elements: {0:?}")]
    TrailingData(String),
    /// A declared count cannot fit in the file (or exceeds `u32` indexing).
    #[error("header claims {claimed} {what}, but the file can hold at most {max}")]
    ClaimTooLarge {
        /// Vertices, faces or list entries.
        what: &'static str,
        /// Declared count.
        claimed: u64,
        /// The most that the remaining bytes (or `u32` indices) allow.
        max: u64,
    },
    /// A face has fewer than three corners.
    #[error("face has {0} vertices; at least 3 are needed")]
    FaceTooSmall(u64),
    /// A face refers to a vertex that does not exist.
    #[error("vertex index {index} is out of range (the mesh has {vertex_count} vertices)")]
    IndexOutOfRange {
        /// The index as written (0-based, or 1-based / negative in OBJ).
        index: i64,
        /// The number of vertices available.
        vertex_count: u64,
    },
    /// A coordinate is NaN or infinite.
    #[error("vertex {vertex} has a non-finite coordinate")]
    NonFinite {
        /// 0-based vertex index.
        vertex: u64,
    },
    /// No vertices or no faces.
    #[error("mesh is empty ({vertices} vertices, {faces} faces)")]
    Empty {
        /// Vertex count.
        vertices: usize,
        /// Face count.
        faces: usize,
    },
    /// The faces have no total area (all degenerate), or it is not finite.
    #[error("total surface area is {0}")]
    ZeroArea(f64),
    /// A property the format needs is missing or has an unusable type.
    #[error("unsupported layout: {0}")]
    Unsupported(String),
    /// [`super::check_colors`]: a colour count different from the vertex count.
    #[error("{colors} colours given for {vertices} vertices")]
    ColorCount {
        /// Colours given.
        colors: usize,
        /// Vertices in the mesh.
        vertices: usize,
    },
}
