//! Orientation: what tells left from right on a consistently oriented mesh, which intrinsic
//! quantities (eigenfunctions, HKS, WKS, geodesics) cannot.
//!
//! - [`check_orientation`]: whether a mesh's faces are consistently oriented (no edge is traversed
//!   in the same direction by two faces) and which way they face (the sign of the enclosed signed
//!   volume: positive for outward normals on a closed surface).
//! - [`odd_descriptors`]: reflection-odd scalar functions `o(x) = n · (∇f_a × ∇f_b)` of pairs of
//!   smooth intrinsic functions (heat kernel signatures at a few times). Under an
//!   orientation-preserving near-isometry `T` they are preserved, `o_A ≈ o_B ∘ T`; under an
//!   orientation-reversing one (a left/right mirror map) they change sign.
//! - [`map_orientation`]: for a pointwise map, the share of A's surface whose triangles keep their
//!   orientation when mapped onto B, against the share that is turned over: a mirror map turns
//!   most of them over.
//!
//! Convention: `n` is the **outward** normal: face normals `(p_j − p_i) × (p_k − p_i)` of faces
//! `(i, j, k)`, times the sign of the mesh's signed volume, so a mesh with inward-facing
//! (clockwise) faces gives the same descriptors as its flipped copy. An open surface whose signed
//! volume is within rounding of zero keeps the face order as given ([`OrientationReport::sign`]).

use super::zoomout::SpectralShape;
use crate::vec3::{cross, dot, norm, sub, triangle_normal};
use faer::linalg::matmul::matmul;
use faer::{Accum, Mat, Par};
use std::collections::HashMap;

use crate::mesh::Mesh;

/// What [`check_orientation`] found.
#[derive(Clone, Debug, PartialEq)]
pub struct OrientationReport {
    /// Edges traversed in the same direction by two (or more) faces: each one means two
    /// neighbouring faces disagree about which side is out. 0 on a consistently oriented mesh.
    pub conflicting_edges: usize,
    /// One conflicting edge's two faces (indices into the mesh's faces), if any.
    pub example: Option<(usize, usize)>,
    /// Edges with a single face (holes and open borders).
    pub boundary_edges: usize,
    /// Signed enclosed volume `Σ p_i · (p_j × p_k) / 6` over the faces, in cubed mesh units:
    /// positive when the faces are counter-clockwise seen from outside.
    pub signed_volume: f64,
    /// `|signed volume| / area^{3/2}`: near 0 for an open, flat-ish surface, about 0.09 for a
    /// sphere, 0.02–0.05 for a human body.
    pub relative_volume: f64,
}

/// Relative volumes below this count as no volume: the face order then decides the side
/// ([`OrientationReport::sign`]).
pub const MIN_RELATIVE_VOLUME: f64 = 1e-6;

impl OrientationReport {
    /// `true` when no edge is traversed twice in one direction.
    pub fn is_consistent(&self) -> bool {
        self.conflicting_edges == 0
    }

    /// `+1` when the faces' own normals point outward (counter-clockwise seen from outside), `−1`
    /// when they point inward; `+1` for a surface that encloses no volume
    /// ([`MIN_RELATIVE_VOLUME`]).
    pub fn sign(&self) -> f64 {
        if self.relative_volume >= MIN_RELATIVE_VOLUME && self.signed_volume < 0.0 {
            -1.0
        } else {
            1.0
        }
    }

    /// `Ok` for a consistently oriented mesh.
    ///
    /// # Errors
    /// [`OrientationError`] with the count and an example pair of faces.
    pub fn require_consistent(&self) -> Result<(), OrientationError> {
        match self.example {
            Some((f, g)) if self.conflicting_edges > 0 => Err(OrientationError {
                conflicting_edges: self.conflicting_edges,
                faces: (f, g),
            }),
            _ => Ok(()),
        }
    }
}

/// A mesh whose faces are not consistently oriented: left and right cannot be told apart.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error(
    "faces are not consistently oriented: {conflicting_edges} edges are traversed in the same \
     direction by two faces (for example faces {} and {}, 0-based); the orientation cue needs \
     every face counter-clockwise seen from the same side (re-orient the mesh, or run without the \
     cue)",
    faces.0,
    faces.1
)]
pub struct OrientationError {
    /// Edges traversed twice in one direction.
    pub conflicting_edges: usize,
    /// An example: two faces (0-based) that traverse one edge in the same direction.
    pub faces: (usize, usize),
}

/// Checks a mesh's face orientation ([`OrientationReport`]). Faces with repeated vertices are
/// skipped.
pub fn check_orientation(mesh: &Mesh) -> OrientationReport {
    let mut directed: HashMap<(u32, u32), usize> = HashMap::with_capacity(3 * mesh.faces.len());
    let mut conflicting = 0;
    let mut example = None;
    for (fi, f) in mesh.faces.iter().enumerate() {
        if f[0] == f[1] || f[1] == f[2] || f[0] == f[2] {
            continue;
        }
        for (a, b) in [(f[0], f[1]), (f[1], f[2]), (f[2], f[0])] {
            if let Some(&other) = directed.get(&(a, b)) {
                conflicting += 1;
                example.get_or_insert((other, fi));
            } else {
                directed.insert((a, b), fi);
            }
        }
    }
    let boundary = directed
        .keys()
        .filter(|(a, b)| !directed.contains_key(&(*b, *a)))
        .count();
    let mut volume = 0.0;
    for f in &mesh.faces {
        let [a, b, c] = corners(mesh, f);
        volume += dot(a, cross(b, c)) / 6.0;
    }
    let area = mesh.area();
    OrientationReport {
        conflicting_edges: conflicting,
        example,
        boundary_edges: boundary,
        signed_volume: volume,
        relative_volume: if area > 0.0 {
            volume.abs() / area.powf(1.5)
        } else {
            0.0
        },
    }
}

/// How many heat kernel signatures [`odd_descriptors`] pairs up, and how it smooths them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct OddParams {
    /// HKS times (≥ 2): `times · (times − 1) / 2` descriptors, one per pair. Default 4 (6
    /// descriptors).
    pub times: usize,
    /// Eigenpairs of the HKS, whose times span `4 ln 10 / λ_{k−1}` to `4 ln 10 / λ_1`
    /// (geometric; pyFM's HKS range over the first `k` eigenpairs). Default 50.
    pub eigenpairs: usize,
    /// Eigenfunctions the descriptors are smoothed onto (their mass-weighted projection; 0 = no
    /// smoothing). Default 60.
    pub smooth: usize,
}

impl Default for OddParams {
    fn default() -> Self {
        OddParams {
            times: 4,
            eigenpairs: 50,
            smooth: 60,
        }
    }
}

/// Reflection-odd descriptors of a mesh (see the [module docs](self)): for each pair `a < b` of
/// [`OddParams::times`] heat kernel signatures `f_t(x) = Σ_k exp(−t λ_k) φ_k(x)²` of the
/// unit-area shape, `o_ab = n · (∇f_a × ∇f_b)` per face (piecewise-linear gradients on the
/// unit-area mesh, `n` outward: [`OrientationReport::sign`]), averaged to the vertices by area,
/// smoothed onto the first [`OddParams::smooth`] eigenfunctions, and divided by its
/// mass-weighted RMS (so each column has unit RMS on the unit-area surface). Returns `#V ×
/// (times · (times − 1) / 2)`, columns in pair order `(0,1), (0,2), …`.
///
/// `values`/`shape` are the mesh's unit-area spectrum (ascending eigenvalues, M-orthonormal
/// eigenvectors, the lumped mass), `orientation` its [`check_orientation`].
///
/// # Panics
/// When the spectrum has fewer than 2 eigenpairs or its row count is not the vertex count.
pub fn odd_descriptors(
    mesh: &Mesh,
    values: &[f64],
    shape: SpectralShape<'_>,
    orientation: &OrientationReport,
    params: &OddParams,
) -> Mat<f64> {
    let n = mesh.vertices.len();
    assert_eq!(shape.vectors.nrows(), n, "one eigenvector row per vertex");
    let k = params
        .eigenpairs
        .min(values.len())
        .min(shape.vectors.ncols());
    assert!(k >= 2, "odd descriptors need at least 2 eigenpairs");
    let m = params.times.max(2);
    let l1 = values[1].max(1e-12);
    let lk = values[k - 1].max(l1 * (1.0 + 1e-9));
    let (t0, t1) = (4.0 * 10f64.ln() / lk, 4.0 * 10f64.ln() / l1);
    let times: Vec<f64> = (0..m)
        .map(|i| t0 * (t1 / t0).powf(i as f64 / (m - 1) as f64))
        .collect();
    // HKS, #V × m.
    let hks = Mat::from_fn(n, m, |i, t| {
        (0..k)
            .map(|j| (-times[t] * values[j]).exp() * shape.vectors[(i, j)].powi(2))
            .sum::<f64>()
    });
    let scale = 1.0 / mesh.area().sqrt();
    let sign = orientation.sign();
    let pairs: Vec<(usize, usize)> = (0..m)
        .flat_map(|a| (a + 1..m).map(move |b| (a, b)))
        .collect();
    let mut out = Mat::<f64>::zeros(n, pairs.len());
    let mut weight = vec![0.0; n];
    for f in &mesh.faces {
        let p = corners(mesh, f).map(|v| v.map(|x| x * scale));
        let normal = cross(sub(p[1], p[0]), sub(p[2], p[0]));
        let area2 = norm(normal);
        if area2 <= 1e-300 || f[0] == f[1] || f[1] == f[2] || f[0] == f[2] {
            continue;
        }
        let unit = normal.map(|x| x / area2);
        // ∇ of the hat function of corner c: n × (opposite edge, counter-clockwise) / 2A.
        let hat = |c: usize| {
            let e = sub(p[(c + 2) % 3], p[(c + 1) % 3]);
            cross(unit, e).map(|x| x / area2)
        };
        let hats = [hat(0), hat(1), hat(2)];
        let grad = |t: usize| {
            let mut g = [0.0; 3];
            for (c, h) in hats.iter().enumerate() {
                let v = hks[(f[c] as usize, t)];
                for d in 0..3 {
                    g[d] += v * h[d];
                }
            }
            g
        };
        let grads: Vec<[f64; 3]> = (0..m).map(grad).collect();
        let w = 0.5 * area2;
        for (col, &(a, b)) in pairs.iter().enumerate() {
            let o = sign * dot(unit, cross(grads[a], grads[b]));
            for &v in f {
                out[(v as usize, col)] += w * o;
            }
        }
        for &v in f {
            weight[v as usize] += w;
        }
    }
    for i in 0..n {
        if weight[i] > 0.0 {
            for col in 0..pairs.len() {
                out[(i, col)] /= weight[i];
            }
        }
    }
    let ks = params.smooth.min(shape.vectors.ncols());
    if ks > 0 {
        let phi = shape.vectors.subcols(0, ks);
        let weighted = Mat::from_fn(n, pairs.len(), |i, c| shape.mass[i] * out[(i, c)]);
        let mut coef = Mat::<f64>::zeros(ks, pairs.len());
        matmul(
            coef.as_mut(),
            Accum::Replace,
            phi.transpose(),
            weighted.as_ref(),
            1.0,
            Par::Seq,
        );
        matmul(
            out.as_mut(),
            Accum::Replace,
            phi,
            coef.as_ref(),
            1.0,
            Par::Seq,
        );
    }
    for c in 0..pairs.len() {
        let ms: f64 = (0..n).map(|i| shape.mass[i] * out[(i, c)].powi(2)).sum();
        let total: f64 = shape.mass.iter().sum();
        let rms = (ms / total.max(1e-300)).sqrt();
        if rms > 0.0 {
            for i in 0..n {
                out[(i, c)] /= rms;
            }
        }
    }
    out
}

/// How a pointwise map treats orientation ([`map_orientation`]): shares of A's area whose
/// triangles keep or reverse their orientation when their corners are mapped onto B.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MapOrientation {
    /// Share of A's area whose mapped triangles keep their orientation.
    pub preserved: f64,
    /// Share whose mapped triangles are turned over.
    pub reversed: f64,
    /// Share whose mapped triangles are degenerate (two corners on one vertex of B).
    pub degenerate: f64,
}

impl MapOrientation {
    /// `(preserved − reversed) / (preserved + reversed)`, in `[−1, 1]`: near +1 for an
    /// orientation-preserving map, near −1 for a mirror map; 0 when every triangle degenerates.
    pub fn score(&self) -> f64 {
        let s = self.preserved + self.reversed;
        if s > 0.0 {
            (self.preserved - self.reversed) / s
        } else {
            0.0
        }
    }

    /// `true` when more of A's area is turned over than kept: the map is (mostly) a mirror map.
    pub fn is_mirrored(&self) -> bool {
        self.reversed > self.preserved
    }
}

/// The orientation of a pointwise map `map: A → B` (one index into B per vertex of A): for each
/// face `(i, j, k)` of A, whether the mapped triangle `(T(i), T(j), T(k))` on B faces the same
/// way as B's outward vertex normals there (both meshes' outward sides from
/// [`check_orientation`]); weighted by A's face areas.
///
/// # Panics
/// When `map.len()` is not A's vertex count or an index is out of range for B.
pub fn map_orientation(a: &Mesh, b: &Mesh, map: &[u32]) -> MapOrientation {
    assert_eq!(map.len(), a.vertices.len(), "one image per vertex of A");
    let sa = check_orientation(a).sign();
    let sb = check_orientation(b).sign();
    let nb = vertex_normals(b);
    let (mut keep, mut flip, mut degenerate) = (0.0, 0.0, 0.0);
    for f in &a.faces {
        let w = norm(triangle_normal(corners(a, f)));
        if w == 0.0 {
            continue;
        }
        let img = f.map(|v| map[v as usize] as usize);
        if img[0] == img[1] || img[1] == img[2] || img[0] == img[2] {
            degenerate += w;
            continue;
        }
        let q = img.map(|v| b.vertices[v]);
        let nq = triangle_normal(q);
        let mut reference = [0.0; 3];
        for &v in &img {
            for d in 0..3 {
                reference[d] += nb[v][d];
            }
        }
        let s = sa * sb * dot(nq, reference);
        if s > 0.0 {
            keep += w;
        } else if s < 0.0 {
            flip += w;
        } else {
            degenerate += w;
        }
    }
    let total = keep + flip + degenerate;
    let share = |x: f64| if total > 0.0 { x / total } else { 0.0 };
    MapOrientation {
        preserved: share(keep),
        reversed: share(flip),
        degenerate: share(degenerate),
    }
}

/// Area-weighted vertex normals from the faces as given (not unit length; zero at vertices of no
/// face of positive area).
pub fn vertex_normals(mesh: &Mesh) -> Vec<[f64; 3]> {
    let mut n = vec![[0.0; 3]; mesh.vertices.len()];
    for f in &mesh.faces {
        let fnorm = triangle_normal(corners(mesh, f));
        for &v in f {
            for d in 0..3 {
                n[v as usize][d] += fnorm[d];
            }
        }
    }
    n
}

fn corners(mesh: &Mesh, f: &[u32; 3]) -> [[f64; 3]; 3] {
    f.map(|v| mesh.vertices[v as usize])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shapes::icosphere;

    #[test]
    fn a_sphere_is_consistent_and_outward_and_its_flip_inward() {
        let s = icosphere(2, 1.0);
        let r = check_orientation(&s);
        assert!(r.is_consistent() && r.boundary_edges == 0);
        assert!(r.signed_volume > 0.0 && r.sign() == 1.0);
        // Volume of the inscribed polyhedron: a little under 4π/3.
        assert!((r.signed_volume - 4.0 * std::f64::consts::PI / 3.0).abs() < 0.2);
        let mut flipped = s.clone();
        for f in &mut flipped.faces {
            f.swap(1, 2);
        }
        let rf = check_orientation(&flipped);
        assert!(rf.is_consistent() && rf.sign() == -1.0);
        // One face turned over: its three edges now run the same way as a neighbour's.
        let mut bad = s.clone();
        bad.faces[5].swap(1, 2);
        let rb = check_orientation(&bad);
        assert_eq!(rb.conflicting_edges, 3);
        let e = rb.require_consistent().unwrap_err();
        assert!(e.to_string().contains("3 edges"), "{e}");
        assert!(e.faces.0 == 5 || e.faces.1 == 5);
    }

    #[test]
    fn the_identity_keeps_orientation_and_a_reflection_turns_it_over() {
        let s = icosphere(2, 1.0);
        let id: Vec<u32> = (0..s.vertices.len() as u32).collect();
        let o = map_orientation(&s, &s, &id);
        assert!((o.preserved - 1.0).abs() < 1e-12 && o.score() > 0.999);
        // The mirror x → −x of a sphere maps vertex v to the vertex at the mirrored position.
        let mirror: Vec<u32> = s
            .vertices
            .iter()
            .map(|p| {
                let q = [-p[0], p[1], p[2]];
                (0..s.vertices.len())
                    .min_by(|&i, &j| {
                        norm(sub(s.vertices[i], q)).total_cmp(&norm(sub(s.vertices[j], q)))
                    })
                    .unwrap() as u32
            })
            .collect();
        let m = map_orientation(&s, &s, &mirror);
        assert!(m.is_mirrored() && m.score() < -0.999, "{m:?}");
    }
}
