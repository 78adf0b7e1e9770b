//! The browser demo's procedural pair: a bumpy icosphere ([`bumpy_sphere`]) and a bent,
//! stretched copy of it ([`bent_copy`]) with the same vertex ids, so the ground truth is the
//! identity.

use crate::mesh::Mesh;

/// Shape 0 of the demo: an icosphere with three bumps of different sizes, so that no symmetry
/// makes distant vertices intrinsically alike.
pub fn bumpy_sphere(subdivisions: u32) -> Mesh {
    let mut mesh = super::icosphere(subdivisions, 1.0);
    let bumps: [([f64; 3], f64, f64); 3] = [
        ([0.0, 0.0, 1.0], 0.55, 0.35),
        ([0.94, 0.0, -0.34], 0.3, 0.3),
        ([-0.47, 0.82, -0.34], 0.15, 0.25),
    ];
    for p in &mut mesh.vertices {
        let mut r = 1.0;
        for (c, height, width) in bumps {
            let d2 = (p[0] - c[0]).powi(2) + (p[1] - c[1]).powi(2) + (p[2] - c[2]).powi(2);
            r += height * (-d2 / (2.0 * width * width)).exp();
        }
        *p = [p[0] * r, p[1] * r, p[2] * r];
    }
    mesh
}

/// Shape 1 of the demo: shape 0 bent (a rotation about the x axis that grows with height, up to
/// 0.6 rad) and stretched by 10% along x; same vertex ids, so the ground truth is the identity.
pub fn bent_copy(a: &Mesh) -> Mesh {
    let mut mesh = a.clone();
    for p in &mut mesh.vertices {
        let angle = 0.3 * p[2];
        let (s, c) = angle.sin_cos();
        let (y, z) = (c * p[1] - s * p[2], s * p[1] + c * p[2]);
        *p = [1.1 * p[0], y, z];
    }
    mesh
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn demo_shapes_share_vertex_ids_and_differ_in_geometry() {
        let a = bumpy_sphere(2);
        let b = bent_copy(&a);
        assert_eq!(a.faces, b.faces);
        assert_eq!(a.vertices.len(), 162);
        assert!(a.vertices.iter().zip(&b.vertices).any(|(p, q)| p != q));
        // The bumps break the sphere's symmetry: radii vary by more than 30%.
        let r: Vec<f64> = a
            .vertices
            .iter()
            .map(|p| (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt())
            .collect();
        let (lo, hi) = r
            .iter()
            .fold((f64::MAX, 0f64), |(lo, hi), &x| (lo.min(x), hi.max(x)));
        assert!(hi / lo > 1.3, "{lo} {hi}");
    }
}
