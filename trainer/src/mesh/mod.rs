//! Triangle meshes: the in-memory type shared by every part of the trainer.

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
