//! Compatible decimation: simplify one pose of a class, reuse the result for every pose.
//!
//! [`decimate`] simplifies a reference mesh by **half-edge collapses** (`u → v`: vertex `u` is
//! removed and its faces are re-attached to `v`, which keeps its original position), ordered by
//! the quadric error (Garland–Heckbert quadrics of the faces around both ends, evaluated at `v`'s
//! position). Because no vertex ever moves, the result is described by the ids of the kept
//! vertices and the new connectivity ([`Decimation`]), and [`Decimation::apply`] builds the
//! decimated mesh of **any pose of the same class** from those ids: decimated vertex `i` of every pose
//! is original vertex `kept[i]`, so the "same vertex id" ground truth stays exact (this is how the
//! paper's authors brought shapes to about 10k vertices).
//!
//! A collapse is made only if it keeps the surface a manifold of the same topology and shape:
//!
//! - the link condition (the two ends share exactly the neighbours opposite the edge);
//! - no face normal turns by more than about 78° (`cos > 0.2`) and no new face is a sliver
//!   (quality `4√3·A / Σℓ² ≥ 0.02`, 1 for an equilateral triangle);
//! - a boundary vertex only slides along a boundary edge, and boundary edges carry extra quadrics
//!   (planes through the edge, perpendicular to its face, weight [`BOUNDARY_WEIGHT`]) so corners
//!   are kept;
//! - non-manifold vertices and the ends of non-manifold edges are locked (never collapsed, and
//!   nothing collapses into them), so e.g. SCAPE's pinched vertex 419 survives unchanged.
//!
//! The order is deterministic (ties broken by vertex ids), so the same input always gives the
//! same decimation.

use super::report::MeshReport;
use super::Mesh;
use crate::vec3::{cross, dot, norm, sub, triangle_normal as normal};
use std::cmp::Ordering;
use std::collections::BinaryHeap;

/// Weight of the boundary-preserving quadrics, relative to the area-weighted face quadrics
/// (both scale as length⁴).
pub const BOUNDARY_WEIGHT: f64 = 100.0;

/// The result of [`decimate`]: which vertices survive and how they are connected.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Decimation {
    /// Original id of each decimated vertex, `#V'`, strictly ascending.
    pub kept: Vec<u32>,
    /// Triangles of the decimated mesh, `#F' × 3`, indices into `kept` (decimated ids).
    pub faces: Vec<[u32; 3]>,
    /// Number of vertices of the reference mesh.
    pub original_vertices: usize,
}

/// Why a decimation could not be made or applied.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum DecimateError {
    /// A target below 4 vertices cannot be a closed surface.
    #[error("target of {0} vertices is too small (at least 4)")]
    TargetTooSmall(usize),
    /// A face index is out of range.
    #[error("face {face} refers to a vertex beyond the {vertices} vertices")]
    IndexOutOfRange {
        /// Face index.
        face: usize,
        /// Vertex count.
        vertices: usize,
    },
    /// [`Decimation::apply`] got a pose with a different vertex count.
    #[error("pose has {found} vertices, the decimation was made for {expected}")]
    VertexCountMismatch {
        /// Vertices of the reference mesh.
        expected: usize,
        /// Vertices of the given pose.
        found: usize,
    },
}

impl Decimation {
    /// The decimated mesh of `pose` (a mesh of the same class, with the same vertex ids as the
    /// reference mesh): vertex `i` is `pose.vertices[kept[i]]`; the faces are [`Self::faces`];
    /// `pose.faces` is not used.
    ///
    /// # Errors
    /// [`DecimateError::VertexCountMismatch`] if `pose` has a different number of vertices.
    pub fn apply(&self, pose: &Mesh) -> Result<Mesh, DecimateError> {
        if pose.vertices.len() != self.original_vertices {
            return Err(DecimateError::VertexCountMismatch {
                expected: self.original_vertices,
                found: pose.vertices.len(),
            });
        }
        Ok(Mesh {
            vertices: self
                .kept
                .iter()
                .map(|&v| pose.vertices[v as usize])
                .collect(),
            faces: self.faces.clone(),
        })
    }
}

/// Simplifies `mesh` to about `target_vertices` vertices (see the [module docs](self)).
///
/// Returns with `kept.len() == target_vertices` unless no allowed collapse remains first (then
/// more vertices are kept); a target at or above `#V` returns the mesh unchanged (minus faces
/// that repeat a vertex). Unreferenced vertices are never removed. Cost about
/// `O(#V log #V)` with small constants: SCAPE's 12,500 vertices take a fraction of a second.
///
/// # Errors
/// [`DecimateError::TargetTooSmall`] below 4; [`DecimateError::IndexOutOfRange`] for a face
/// index `≥ #V`.
///
/// ```
/// use lbssd_geometry::{mesh::decimate::decimate, shapes};
/// let sphere = shapes::icosphere(3, 1.0);
/// let d = decimate(&sphere, 100).unwrap();
/// assert_eq!(d.kept.len(), 100);
/// let small = d.apply(&sphere).unwrap();
/// assert_eq!(small.vertices[7], sphere.vertices[d.kept[7] as usize]);
/// // Closed genus 0: F = 2V − 4.
/// assert_eq!(small.faces.len(), 196);
/// ```
pub fn decimate(mesh: &Mesh, target_vertices: usize) -> Result<Decimation, DecimateError> {
    if target_vertices < 4 {
        return Err(DecimateError::TargetTooSmall(target_vertices));
    }
    let n = mesh.vertices.len();
    for (face, f) in mesh.faces.iter().enumerate() {
        if f.iter().any(|&i| i as usize >= n) {
            return Err(DecimateError::IndexOutOfRange { face, vertices: n });
        }
    }
    let mut state = State::new(mesh);
    let mut alive = n;
    let mut heap = BinaryHeap::new();
    for u in 0..n as u32 {
        for v in state.neighbours(u) {
            state.push(&mut heap, u, v);
        }
    }
    while alive > target_vertices {
        let Some(c) = heap.pop() else { break };
        if !state.current(&c) || !state.allowed(c.u, c.v) {
            continue;
        }
        state.collapse(c.u, c.v);
        alive -= 1;
        // Costs changed around v, and the validity of collapses changed around its whole ring:
        // queue the edges of the ring again (duplicates are harmless, stale ones are skipped).
        let ring = state.neighbours(c.v);
        for &w in &ring {
            state.push(&mut heap, c.v, w);
            state.push(&mut heap, w, c.v);
            for x in state.neighbours(w) {
                if x != c.v {
                    state.push(&mut heap, w, x);
                }
            }
        }
    }
    Ok(state.finish())
}

/// A symmetric 4×4 quadric, upper triangle row by row.
#[derive(Clone, Copy, Default)]
struct Quadric([f64; 10]);

impl Quadric {
    /// `w · [n; d][n; d]ᵀ` for the plane `n·x + d = 0`.
    fn plane(n: [f64; 3], d: f64, w: f64) -> Quadric {
        let p = [n[0], n[1], n[2], d];
        let mut q = [0.0; 10];
        let mut k = 0;
        for i in 0..4 {
            for j in i..4 {
                q[k] = w * p[i] * p[j];
                k += 1;
            }
        }
        Quadric(q)
    }

    fn add(&mut self, o: &Quadric) {
        for (a, b) in self.0.iter_mut().zip(&o.0) {
            *a += b;
        }
    }

    /// `[x; 1]ᵀ Q [x; 1]`.
    fn eval(&self, x: [f64; 3]) -> f64 {
        let p = [x[0], x[1], x[2], 1.0];
        let mut s = 0.0;
        let mut k = 0;
        for i in 0..4 {
            for j in i..4 {
                let term = self.0[k] * p[i] * p[j];
                s += if i == j { term } else { 2.0 * term };
                k += 1;
            }
        }
        s
    }
}

/// A queued collapse `u → v` with the version stamps of both quadrics when it was costed.
struct Candidate {
    cost: f64,
    u: u32,
    v: u32,
    stamp_u: u32,
    stamp_v: u32,
}

impl PartialEq for Candidate {
    fn eq(&self, o: &Self) -> bool {
        self.cmp(o) == Ordering::Equal
    }
}
impl Eq for Candidate {}
impl PartialOrd for Candidate {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Candidate {
    /// Reversed, so the max-heap pops the cheapest; ties go to the smallest `(u, v)`.
    fn cmp(&self, o: &Self) -> Ordering {
        o.cost
            .total_cmp(&self.cost)
            .then_with(|| (o.u, o.v).cmp(&(self.u, self.v)))
    }
}

struct State<'a> {
    pos: &'a [[f64; 3]],
    faces: Vec<[u32; 3]>,
    face_alive: Vec<bool>,
    /// Alive faces around each vertex.
    around: Vec<Vec<u32>>,
    quadric: Vec<Quadric>,
    stamp: Vec<u32>,
    vertex_alive: Vec<bool>,
    locked: Vec<bool>,
}

impl<'a> State<'a> {
    fn new(mesh: &'a Mesh) -> Self {
        let n = mesh.vertices.len();
        let pos = &mesh.vertices[..];
        // Faces repeating a vertex carry no surface; drop them up front.
        let faces: Vec<[u32; 3]> = mesh
            .faces
            .iter()
            .copied()
            .filter(|f| f[0] != f[1] && f[1] != f[2] && f[2] != f[0])
            .collect();
        let mut around = vec![Vec::new(); n];
        let mut quadric = vec![Quadric::default(); n];
        for (fi, f) in faces.iter().enumerate() {
            for &v in f {
                around[v as usize].push(fi as u32);
            }
            let nrm = normal(f.map(|i| pos[i as usize]));
            let len = norm(nrm);
            if len > 0.0 {
                let u = nrm.map(|x| x / len);
                let q = Quadric::plane(u, -dot(u, pos[f[0] as usize]), 0.5 * len);
                for &v in f {
                    quadric[v as usize].add(&q);
                }
            }
        }
        let report = MeshReport::analyze(&Mesh {
            vertices: mesh.vertices.clone(),
            faces: faces.clone(),
        });
        let mut locked = vec![false; n];
        for &v in &report.non_manifold_vertices {
            locked[v as usize] = true;
        }
        for e in &report.non_manifold_edges {
            locked[e[0] as usize] = true;
            locked[e[1] as usize] = true;
        }
        let mut s = State {
            pos,
            face_alive: vec![true; faces.len()],
            faces,
            around,
            quadric,
            stamp: vec![0; n],
            vertex_alive: vec![true; n],
            locked,
        };
        // Boundary quadrics: a plane through each boundary edge, perpendicular to its face.
        for fi in 0..s.faces.len() {
            let f = s.faces[fi];
            let nrm = normal(f.map(|i| pos[i as usize]));
            for k in 0..3 {
                let (a, b) = (f[k], f[(k + 1) % 3]);
                if s.edge_faces(a, b) != 1 {
                    continue;
                }
                let e = sub(pos[b as usize], pos[a as usize]);
                let side = cross(e, nrm);
                let len = norm(side);
                if len > 0.0 {
                    let u = side.map(|x| x / len);
                    let w = BOUNDARY_WEIGHT * dot(e, e);
                    let q = Quadric::plane(u, -dot(u, pos[a as usize]), w);
                    s.quadric[a as usize].add(&q);
                    s.quadric[b as usize].add(&q);
                }
            }
        }
        s
    }

    fn neighbours(&self, u: u32) -> Vec<u32> {
        let mut out: Vec<u32> = self.around[u as usize]
            .iter()
            .flat_map(|&f| self.faces[f as usize])
            .filter(|&w| w != u)
            .collect();
        out.sort_unstable();
        out.dedup();
        out
    }

    /// Alive faces containing both `a` and `b`.
    fn edge_faces(&self, a: u32, b: u32) -> usize {
        self.around[a as usize]
            .iter()
            .filter(|&&f| self.faces[f as usize].contains(&b))
            .count()
    }

    fn on_boundary(&self, u: u32) -> bool {
        self.neighbours(u)
            .into_iter()
            .any(|w| self.edge_faces(u, w) == 1)
    }

    fn push(&self, heap: &mut BinaryHeap<Candidate>, u: u32, v: u32) {
        if self.locked[u as usize] || self.locked[v as usize] {
            return;
        }
        let mut q = self.quadric[u as usize];
        q.add(&self.quadric[v as usize]);
        heap.push(Candidate {
            cost: q.eval(self.pos[v as usize]),
            u,
            v,
            stamp_u: self.stamp[u as usize],
            stamp_v: self.stamp[v as usize],
        });
    }

    fn current(&self, c: &Candidate) -> bool {
        self.vertex_alive[c.u as usize]
            && self.vertex_alive[c.v as usize]
            && self.stamp[c.u as usize] == c.stamp_u
            && self.stamp[c.v as usize] == c.stamp_v
    }

    fn allowed(&self, u: u32, v: u32) -> bool {
        let shared = self.edge_faces(u, v);
        if shared == 0 || shared > 2 {
            return false;
        }
        // Link condition: common neighbours are exactly the vertices opposite the edge.
        let (nu, nv) = (self.neighbours(u), self.neighbours(v));
        let common = nu.iter().filter(|w| nv.binary_search(w).is_ok()).count();
        if common != shared {
            return false;
        }
        // A boundary vertex may only slide along a boundary edge.
        if self.on_boundary(u) && shared != 1 {
            return false;
        }
        // A closed surface must keep at least a tetrahedron around the collapse.
        if shared == 2 && nu.len() + nv.len() < 8 {
            return false;
        }
        let pv = self.pos[v as usize];
        for &f in &self.around[u as usize] {
            let face = self.faces[f as usize];
            if face.contains(&v) {
                continue;
            }
            let old = face.map(|i| self.pos[i as usize]);
            let new = face.map(|i| if i == u { pv } else { self.pos[i as usize] });
            let (n0, n1) = (normal(old), normal(new));
            let (l0, l1) = (norm(n0), norm(n1));
            // `l1 > 0` is false for NaN too: a degenerate new face is refused.
            let usable = l1 > 0.0 && dot(n0, n1) >= 0.2 * l0 * l1;
            if !usable {
                return false;
            }
            let edges: f64 = (0..3)
                .map(|k| {
                    let e = sub(new[(k + 1) % 3], new[k]);
                    dot(e, e)
                })
                .sum();
            if 2.0 * 3f64.sqrt() * l1 < 0.02 * edges {
                return false;
            }
        }
        true
    }

    fn collapse(&mut self, u: u32, v: u32) {
        let faces_u = std::mem::take(&mut self.around[u as usize]);
        for f in faces_u {
            let face = &mut self.faces[f as usize];
            if face.contains(&v) {
                self.face_alive[f as usize] = false;
                for w in *face {
                    if w != u {
                        self.around[w as usize].retain(|&g| g != f);
                    }
                }
            } else {
                for w in face.iter_mut() {
                    if *w == u {
                        *w = v;
                    }
                }
                self.around[v as usize].push(f);
            }
        }
        let qu = self.quadric[u as usize];
        self.quadric[v as usize].add(&qu);
        self.stamp[v as usize] += 1;
        self.vertex_alive[u as usize] = false;
    }

    fn finish(self) -> Decimation {
        let n = self.pos.len();
        let mut new_id = vec![u32::MAX; n];
        let mut kept = Vec::new();
        for (v, id) in new_id.iter_mut().enumerate() {
            if self.vertex_alive[v] {
                *id = kept.len() as u32;
                kept.push(v as u32);
            }
        }
        let faces = self
            .faces
            .iter()
            .zip(&self.face_alive)
            .filter(|(_, &a)| a)
            .map(|(f, _)| f.map(|i| new_id[i as usize]))
            .collect();
        Decimation {
            kept,
            faces,
            original_vertices: n,
        }
    }
}
