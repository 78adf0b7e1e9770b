//! What is noticed about a mesh besides errors: degenerate faces, unreferenced vertices,
//! boundary and non-manifold elements.

use super::Mesh;
use crate::operators::DEGENERATE_FACE_TOLERANCE;

/// Topology and quality report of a triangle mesh (see [`MeshReport::analyze`]).
///
/// Nothing listed here stops the pipeline: zero-area faces are skipped by the operator builder,
/// unreferenced vertices are decoupled by it (see [`crate::operators::IsolatedVertexPolicy`]),
/// and non-manifold elements are handled face by face.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MeshReport {
    /// Polygons with more than three corners that were fan-triangulated on load.
    pub polygons_triangulated: usize,
    /// Indices of faces with (numerically) zero area, ascending; the same test as
    /// [`crate::operators::DEGENERATE_FACE_TOLERANCE`], so these are the faces the operator builder
    /// skips. Includes faces that repeat a vertex.
    pub zero_area_faces: Vec<usize>,
    /// Vertices used by no face, ascending. They are kept so vertex ids stay aligned with
    /// ground-truth correspondences.
    pub unreferenced_vertices: Vec<u32>,
    /// Number of edges used by exactly one face.
    pub boundary_edges: usize,
    /// Edges `[a, b]` (`a < b`) used by three or more faces, ascending.
    pub non_manifold_edges: Vec<[u32; 2]>,
    /// Vertices whose incident faces form more than one edge-connected fan ("pinched"
    /// vertices, where two sheets touch at a point), ascending. Vertices on a non-manifold edge
    /// are listed only if their fans are also disconnected.
    pub non_manifold_vertices: Vec<u32>,
    /// Format-specific notes from the reader (ignored statements or fields).
    pub notes: Vec<String>,
}

impl MeshReport {
    /// Analyses `mesh` (indices must be in range; out-of-range faces are ignored). Cost
    /// `O(#F log #F)`; deterministic.
    ///
    /// ```
    /// use lbssd_geometry::{mesh::MeshReport, shapes};
    /// let r = MeshReport::analyze(&shapes::rectangle(2.0, 1.0, 4, 2));
    /// assert_eq!(r.boundary_edges, 12); // 2·(4 + 2)
    /// assert!(r.non_manifold_vertices.is_empty() && r.unreferenced_vertices.is_empty());
    /// ```
    pub fn analyze(mesh: &Mesh) -> MeshReport {
        let n = mesh.vertices.len();
        let faces: Vec<[u32; 3]> = mesh
            .faces
            .iter()
            .copied()
            .filter(|f| f.iter().all(|&i| (i as usize) < n))
            .collect();
        let zero_area_faces = mesh
            .faces
            .iter()
            .enumerate()
            .filter(|(_, f)| {
                f.iter().all(|&i| (i as usize) < n)
                    && is_degenerate(f.map(|i| &mesh.vertices[i as usize]))
            })
            .map(|(k, _)| k)
            .collect();

        let mut used = vec![false; n];
        for f in &faces {
            for &i in f {
                used[i as usize] = true;
            }
        }
        let unreferenced_vertices = (0..n).filter(|&v| !used[v]).map(|v| v as u32).collect();

        // Half-edges (a < b, face, corner of a, corner of b), sorted so each edge's faces are adjacent.
        let mut half: Vec<(u32, u32, u32, u32)> = Vec::with_capacity(3 * faces.len());
        for (fi, f) in faces.iter().enumerate() {
            for k in 0..3 {
                let (ka, kb) = (k, (k + 1) % 3);
                let (a, b) = (f[ka], f[kb]);
                if a == b {
                    continue;
                }
                let (ca, cb) = (3 * fi as u32 + ka as u32, 3 * fi as u32 + kb as u32);
                half.push(if a < b {
                    (a, b, ca, cb)
                } else {
                    (b, a, cb, ca)
                });
            }
        }
        half.sort_unstable();

        // Union-find over face corners: two corners of the same vertex are joined when their faces
        // share an edge through that vertex. A vertex is manifold iff its corners form one set.
        let mut parent: Vec<u32> = (0..3 * faces.len() as u32).collect();
        let mut boundary_edges = 0;
        let mut non_manifold_edges = Vec::new();
        let mut start = 0;
        while start < half.len() {
            let (a, b) = (half[start].0, half[start].1);
            let mut end = start + 1;
            while end < half.len() && half[end].0 == a && half[end].1 == b {
                end += 1;
            }
            match end - start {
                1 => boundary_edges += 1,
                2 => {}
                _ => non_manifold_edges.push([a, b]),
            }
            for k in start + 1..end {
                union(&mut parent, half[start].2, half[k].2);
                union(&mut parent, half[start].3, half[k].3);
            }
            start = end;
        }
        // Count distinct corner sets per vertex.
        let mut roots: Vec<(u32, u32)> = Vec::with_capacity(3 * faces.len());
        for (fi, f) in faces.iter().enumerate() {
            for (k, &v) in f.iter().enumerate() {
                roots.push((v, find(&mut parent, 3 * fi as u32 + k as u32)));
            }
        }
        roots.sort_unstable();
        roots.dedup();
        let mut non_manifold_vertices: Vec<u32> = roots
            .windows(2)
            .filter(|w| w[0].0 == w[1].0)
            .map(|w| w[0].0)
            .collect();
        non_manifold_vertices.dedup();

        MeshReport {
            polygons_triangulated: 0,
            zero_area_faces,
            unreferenced_vertices,
            boundary_edges,
            non_manifold_edges,
            non_manifold_vertices,
            notes: Vec::new(),
        }
    }

    /// One human-readable line per noteworthy finding (empty for a clean closed manifold).
    pub fn warnings(&self) -> Vec<String> {
        let mut w = Vec::new();
        let list = |v: &[u32]| {
            let shown: Vec<String> = v.iter().take(10).map(|x| x.to_string()).collect();
            format!(
                "{}{}",
                shown.join(", "),
                if v.len() > 10 { ", …" } else { "" }
            )
        };
        if self.polygons_triangulated > 0 {
            w.push(format!(
                "{} polygons with more than 3 vertices were fan-triangulated",
                self.polygons_triangulated
            ));
        }
        if !self.zero_area_faces.is_empty() {
            w.push(format!(
                "{} zero-area faces (skipped by the operator builder)",
                self.zero_area_faces.len()
            ));
        }
        if !self.unreferenced_vertices.is_empty() {
            w.push(format!(
                "{} unreferenced vertices, kept to preserve vertex ids: {}",
                self.unreferenced_vertices.len(),
                list(&self.unreferenced_vertices)
            ));
        }
        if !self.non_manifold_edges.is_empty() {
            w.push(format!(
                "{} non-manifold edges",
                self.non_manifold_edges.len()
            ));
        }
        if !self.non_manifold_vertices.is_empty() {
            w.push(format!(
                "{} non-manifold vertices: {}",
                self.non_manifold_vertices.len(),
                list(&self.non_manifold_vertices)
            ));
        }
        w.extend(self.notes.iter().cloned());
        w
    }
}

fn find(parent: &mut [u32], mut x: u32) -> u32 {
    while parent[x as usize] != x {
        let up = parent[parent[x as usize] as usize];
        parent[x as usize] = up; // path halving
        x = up;
    }
    x
}

fn union(parent: &mut [u32], a: u32, b: u32) {
    let (ra, rb) = (find(parent, a), find(parent, b));
    if ra != rb {
        // Smaller root wins, which keeps the structure deterministic.
        parent[ra.max(rb) as usize] = ra.min(rb);
    }
}

/// Twice the area of a triangle.
pub(crate) fn double_area(p: [&[f64; 3]; 3]) -> f64 {
    let u = [p[1][0] - p[0][0], p[1][1] - p[0][1], p[1][2] - p[0][2]];
    let v = [p[2][0] - p[0][0], p[2][1] - p[0][1], p[2][2] - p[0][2]];
    let c = [
        u[1] * v[2] - u[2] * v[1],
        u[2] * v[0] - u[0] * v[2],
        u[0] * v[1] - u[1] * v[0],
    ];
    (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt()
}

/// The zero-area test of [`DEGENERATE_FACE_TOLERANCE`].
fn is_degenerate(p: [&[f64; 3]; 3]) -> bool {
    let d2 = |a: &[f64; 3], b: &[f64; 3]| {
        (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)
    };
    let longest = d2(p[0], p[1]).max(d2(p[1], p[2])).max(d2(p[2], p[0]));
    let a = double_area(p);
    !(a.is_finite() && a > DEGENERATE_FACE_TOLERANCE * longest)
}
