//! Procedural meshes for tests, examples and the demos: the analytic test shapes below, the worm
//! family of `lbssd demo` ([`worm`]) and the browser demo's bumpy pair ([`bumpy`]).
//!
//! Every generator is deterministic: the same arguments always give the same vertex order and the
//! same faces, bit for bit. Faces are counter-clockwise seen from outside (closed surfaces) or from
//! `+z` (the rectangle).
//!
//! | generator | `#V` | `#F` | boundary | exact area |
//! |---|---|---|---|---|
//! | [`icosphere`]`(s, r)` | `10·4^s + 2` (s = 4: 2,562) | `20·4^s` | none | → `4π r²` as s grows |
//! | [`rectangle`]`(w, h, nx, ny)` | `(nx+1)(ny+1)` | `2·nx·ny` | 4 sides | `w·h` exactly |
//! | [`torus`]`(R, r, nu, nv)` | `nu·nv` | `2·nu·nv` | none | → `4π² R r` as nu, nv grow |

pub mod bumpy;
pub mod worm;

use crate::mesh::Mesh;
use std::collections::HashMap;

/// Largest subdivision level [`icosphere`] produces (10,485,762 vertices); larger requests are
/// clamped to it, so vertex indices always fit in `u32` and memory stays bounded.
pub const MAX_ICOSPHERE_SUBDIVISIONS: u32 = 10;

/// A geodesic sphere: the regular icosahedron, each triangle split into four `subdivisions`
/// times, every vertex projected onto the sphere of `radius` centred at the origin.
///
/// - `#V = 10·4^s + 2` (s = 0: 12, 1: 42, 2: 162, 3: 642, 4: 2,562, 5: 10,242);
///   `#F = 20·4^s`. Closed, genus 0, no boundary.
/// - Units: `radius` in whatever unit the caller wants; the mesh area tends to `4π radius²`
///   from below as `s` grows (s = 4: about 0.3% less).
/// - The first 12 vertices are the icosahedron's; a new vertex is appended for each edge the first
///   time a face (in face order) splits it, so the order is deterministic.
/// - `subdivisions` above [`MAX_ICOSPHERE_SUBDIVISIONS`] is clamped to it.
///
/// ```
/// let m = lbssd_geometry::shapes::icosphere(4, 1.0);
/// assert_eq!(m.vertices.len(), 2562);
/// assert_eq!(m.faces.len(), 5120);
/// ```
pub fn icosphere(subdivisions: u32, radius: f64) -> Mesh {
    let s = subdivisions.min(MAX_ICOSPHERE_SUBDIVISIONS);
    let t = (1.0 + 5f64.sqrt()) / 2.0;
    let mut vertices: Vec<[f64; 3]> = [
        [-1.0, t, 0.0],
        [1.0, t, 0.0],
        [-1.0, -t, 0.0],
        [1.0, -t, 0.0],
        [0.0, -1.0, t],
        [0.0, 1.0, t],
        [0.0, -1.0, -t],
        [0.0, 1.0, -t],
        [t, 0.0, -1.0],
        [t, 0.0, 1.0],
        [-t, 0.0, -1.0],
        [-t, 0.0, 1.0],
    ]
    .iter()
    .map(|&p| normalized(p))
    .collect();
    let mut faces: Vec<[u32; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..s {
        let mut midpoint: HashMap<(u32, u32), u32> = HashMap::with_capacity(faces.len() * 3 / 2);
        let mut next = Vec::with_capacity(faces.len() * 4);
        for &[a, b, c] in &faces {
            let mut mid = |i: u32, j: u32| -> u32 {
                let key = (i.min(j), i.max(j));
                *midpoint.entry(key).or_insert_with(|| {
                    let (p, q) = (vertices[i as usize], vertices[j as usize]);
                    vertices.push(normalized([p[0] + q[0], p[1] + q[1], p[2] + q[2]]));
                    // Cannot truncate: #V ≤ 10·4^10 + 2 < 2^32.
                    (vertices.len() - 1) as u32
                })
            };
            let (ab, bc, ca) = (mid(a, b), mid(b, c), mid(c, a));
            next.extend_from_slice(&[[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        faces = next;
    }
    for v in &mut vertices {
        for x in v.iter_mut() {
            *x *= radius;
        }
    }
    Mesh { vertices, faces }
}

/// A flat `width × height` rectangle in the `z = 0` plane, `[0, width] × [0, height]`, with
/// `nx × ny` equal cells, each split into two triangles by the diagonal from its lower-left to its
/// upper-right corner.
///
/// - `#V = (nx+1)(ny+1)`, `#F = 2·nx·ny`; area exactly `width·height`; open, with the four sides
///   as boundary.
/// - Vertex `(i, j)` (column `i ∈ 0..=nx`, row `j ∈ 0..=ny`) has index `j·(nx+1) + i` and
///   position `(i·width/nx, j·height/ny, 0)`.
/// - With square cells the cotangent Laplacian of this grid is exactly the 5-point finite-difference
///   stencil (the diagonals face two right angles and get weight 0), which tests rely on.
/// - `nx = 0` or `ny = 0` gives a mesh without faces (which the operator builder rejects).
///
/// ```
/// let m = lbssd_geometry::shapes::rectangle(2.0, 1.0, 4, 2);
/// assert_eq!(m.vertices.len(), 15);
/// assert_eq!(m.faces.len(), 16);
/// assert_eq!(m.vertices[14], [2.0, 1.0, 0.0]);
/// ```
pub fn rectangle(width: f64, height: f64, nx: u32, ny: u32) -> Mesh {
    let (cols, rows) = (nx as usize + 1, ny as usize + 1);
    let mut vertices = Vec::with_capacity(cols * rows);
    for j in 0..rows {
        for i in 0..cols {
            // Divide last so the far side lands exactly on `width` / `height`.
            let x = if nx == 0 {
                0.0
            } else {
                (i as f64 * width) / nx as f64
            };
            let y = if ny == 0 {
                0.0
            } else {
                (j as f64 * height) / ny as f64
            };
            vertices.push([x, y, 0.0]);
        }
    }
    let mut faces = Vec::with_capacity(2 * nx as usize * ny as usize);
    let idx = |i: u32, j: u32| j * (nx + 1) + i;
    for j in 0..ny {
        for i in 0..nx {
            let (a, b, c, d) = (idx(i, j), idx(i + 1, j), idx(i + 1, j + 1), idx(i, j + 1));
            faces.push([a, b, c]);
            faces.push([a, c, d]);
        }
    }
    Mesh { vertices, faces }
}

/// A ring torus around the `z` axis: tube centre circle of radius `major`, tube radius `minor`,
/// `n_major` segments around the axis and `n_minor` around the tube.
///
/// - `#V = n_major·n_minor`, `#F = 2·n_major·n_minor`; closed, genus 1 (Euler characteristic 0).
/// - Vertex `(u, v)` has index `u·n_minor + v` and position
///   `((major + minor·cos θ_v)·cos φ_u, (major + minor·cos θ_v)·sin φ_u, minor·sin θ_v)` with
///   `φ_u = 2πu/n_major`, `θ_v = 2πv/n_minor`.
/// - Area tends to `4π²·major·minor` as both counts grow.
/// - Counts below 3 give a degenerate (non-manifold or empty) surface; use at least 3 each.
///
/// ```
/// let m = lbssd_geometry::shapes::torus(2.0, 0.5, 32, 16);
/// assert_eq!(m.vertices.len(), 512);
/// assert_eq!(m.faces.len(), 1024);
/// ```
pub fn torus(major: f64, minor: f64, n_major: u32, n_minor: u32) -> Mesh {
    let (nu, nv) = (n_major as usize, n_minor as usize);
    let mut vertices = Vec::with_capacity(nu * nv);
    for u in 0..nu {
        let phi = std::f64::consts::TAU * u as f64 / nu as f64;
        for v in 0..nv {
            let theta = std::f64::consts::TAU * v as f64 / nv as f64;
            let rho = major + minor * theta.cos();
            vertices.push([rho * phi.cos(), rho * phi.sin(), minor * theta.sin()]);
        }
    }
    let mut faces = Vec::with_capacity(2 * nu * nv);
    let idx = |u: u32, v: u32| (u % n_major) * n_minor + (v % n_minor);
    for u in 0..n_major {
        for v in 0..n_minor {
            let (a, b, c, d) = (idx(u, v), idx(u + 1, v), idx(u + 1, v + 1), idx(u, v + 1));
            faces.push([a, b, c]);
            faces.push([a, c, d]);
        }
    }
    Mesh { vertices, faces }
}

fn normalized(p: [f64; 3]) -> [f64; 3] {
    let n = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
    [p[0] / n, p[1] / n, p[2] / n]
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashSet;

    fn area(m: &Mesh) -> f64 {
        m.faces
            .iter()
            .map(|f| {
                let [a, b, c] = f.map(|i| m.vertices[i as usize]);
                let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
                let v = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
                let n = [
                    u[1] * v[2] - u[2] * v[1],
                    u[2] * v[0] - u[0] * v[2],
                    u[0] * v[1] - u[1] * v[0],
                ];
                0.5 * (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt()
            })
            .sum()
    }

    /// Every undirected edge of a closed surface is shared by exactly two faces, used once in each
    /// direction (consistent orientation).
    fn assert_closed_oriented(m: &Mesh) {
        let mut directed = HashSet::new();
        for f in &m.faces {
            for k in 0..3 {
                assert!(
                    directed.insert((f[k], f[(k + 1) % 3])),
                    "duplicate directed edge"
                );
            }
        }
        for &(a, b) in &directed {
            assert!(directed.contains(&(b, a)), "edge {a}-{b} has no twin");
        }
    }

    #[test]
    fn icosphere_counts_radius_and_euler() {
        for s in 0..=4 {
            let m = icosphere(s, 2.5);
            let v = 10 * 4usize.pow(s) + 2;
            assert_eq!(m.vertices.len(), v);
            assert_eq!(m.faces.len(), 20 * 4usize.pow(s));
            for p in &m.vertices {
                let r = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
                assert!((r - 2.5).abs() < 1e-12);
            }
            assert_closed_oriented(&m);
            // Outward orientation: the signed volume is positive.
            let vol: f64 = m
                .faces
                .iter()
                .map(|f| {
                    let [a, b, c] = f.map(|i| m.vertices[i as usize]);
                    a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
                        + a[2] * (b[0] * c[1] - b[1] * c[0])
                })
                .sum::<f64>()
                / 6.0;
            assert!(vol > 0.0);
        }
        let a = area(&icosphere(4, 1.0));
        let exact = 4.0 * std::f64::consts::PI;
        assert!(a < exact && a > 0.995 * exact, "area {a}");
    }

    #[test]
    fn icosphere_is_deterministic() {
        assert_eq!(icosphere(3, 1.0), icosphere(3, 1.0));
        assert_eq!(icosphere(0, 1.0).vertices.len(), 12);
    }

    #[test]
    fn rectangle_layout_area_and_boundary() {
        let m = rectangle(3.0, 2.0, 6, 5);
        assert_eq!(m.vertices.len(), 7 * 6);
        assert_eq!(m.faces.len(), 60);
        assert!((area(&m) - 6.0).abs() < 1e-12);
        assert_eq!(m.vertices[6], [3.0, 0.0, 0.0]);
        assert_eq!(m.vertices[41], [3.0, 2.0, 0.0]);
        // Counter-clockwise seen from +z: positive signed area for every face.
        for f in &m.faces {
            let [a, b, c] = f.map(|i| m.vertices[i as usize]);
            let z = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
            assert!(z > 0.0);
        }
        // Boundary edges (used by one face): 2·(nx + ny).
        let mut count: HashMap<(u32, u32), u32> = HashMap::new();
        for f in &m.faces {
            for k in 0..3 {
                let (a, b) = (f[k], f[(k + 1) % 3]);
                *count.entry((a.min(b), a.max(b))).or_default() += 1;
            }
        }
        assert_eq!(count.values().filter(|&&c| c == 1).count(), 22);
        assert!(rectangle(1.0, 1.0, 0, 3).faces.is_empty());
    }

    #[test]
    fn torus_counts_area_and_topology() {
        let m = torus(2.0, 0.5, 64, 32);
        assert_eq!(m.vertices.len(), 2048);
        assert_eq!(m.faces.len(), 4096);
        assert_closed_oriented(&m);
        // Outward orientation: signed volume positive, near 2π² R r².
        let vol: f64 = m
            .faces
            .iter()
            .map(|f| {
                let [a, b, c] = f.map(|i| m.vertices[i as usize]);
                a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
                    + a[2] * (b[0] * c[1] - b[1] * c[0])
            })
            .sum::<f64>()
            / 6.0;
        let exact_vol = 2.0 * std::f64::consts::PI.powi(2) * 2.0 * 0.25;
        assert!((vol - exact_vol).abs() < 0.01 * exact_vol, "volume {vol}");
        // Euler characteristic V - E + F = 0 for genus 1; E = 3F/2 on a closed surface.
        let (v, f) = (m.vertices.len() as i64, m.faces.len() as i64);
        assert_eq!(v - 3 * f / 2 + f, 0);
        let exact = 4.0 * std::f64::consts::PI.powi(2) * 2.0 * 0.5;
        assert!((area(&m) - exact).abs() < 0.01 * exact);
    }
}
