//! Ground-truth-free scores of a pair of maps `A → B` and `B → A`: cycle consistency
//! ([`cycle_error`]), coverage of the target ([`coverage`]) and the deviation of a map's
//! functional map from orthogonality ([`orthogonality_defect`]), gathered by [`map_scores`].
//! They let [`super::mapping::correspond`] choose between refinement starts without knowing the
//! true correspondence (`RefineStart::Select`).
//!
//! Conventions as in [`super::zoomout()`]: a map `A → B` is one 0-based index into B per vertex
//! of A; masses are the lumped vertex areas (any common scale: only their ratios enter).

use super::spectral_ops::coefficients;
use super::zoomout::SpectralShape;
use faer::linalg::matmul::matmul;
use faer::{Accum, Mat, Par};

/// The mass-weighted mean Euclidean distance between each vertex `x` of A and `ba[ab[x]]`, the
/// vertex it returns to after `A → B → A`, divided by `√area` of A (`positions` in the mesh's
/// own units, `area` its surface area in the same units). 0 for a pair of mutually inverse
/// maps; a map that sends a region to the wrong place and a reverse map that does not send it
/// back score above 0.
///
/// # Panics
/// When the lengths disagree (`positions`, `mass_a`, `ab` are `#A` long; `ba` is `#B` long and
/// every index of `ab` is below `#B`).
pub fn cycle_error(
    positions: &[[f64; 3]],
    area: f64,
    mass_a: &[f64],
    ab: &[u32],
    ba: &[u32],
) -> f64 {
    assert_eq!(positions.len(), ab.len(), "positions and map A → B");
    assert_eq!(mass_a.len(), ab.len(), "mass and map A → B");
    let (mut num, mut den) = (0.0, 0.0);
    for (x, (&y, &m)) in ab.iter().zip(mass_a).enumerate() {
        let back = ba[y as usize] as usize;
        let (p, q) = (positions[x], positions[back]);
        let d = ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt();
        num += m * d;
        den += m;
    }
    if den > 0.0 && area > 0.0 {
        num / den / area.sqrt()
    } else {
        0.0
    }
}

/// The share of B's mass whose vertices are the image of at least one vertex of A under `ab`
/// (1: every vertex of B is hit; a map that folds part of A onto another part covers less).
///
/// # Panics
/// When an index of `ab` is not below `mass_b.len()`.
pub fn coverage(mass_b: &[f64], ab: &[u32]) -> f64 {
    let mut hit = vec![false; mass_b.len()];
    for &y in ab {
        hit[y as usize] = true;
    }
    let total: f64 = mass_b.iter().sum();
    let covered: f64 = mass_b
        .iter()
        .zip(&hit)
        .filter(|(_, &h)| h)
        .map(|(m, _)| m)
        .sum();
    if total > 0.0 {
        covered / total
    } else {
        0.0
    }
}

/// `‖CᵀC − I‖_F / √k` for the functional map `C = Φ_A[:, :k]ᵀ M_A Π Φ_B[:, :k]` of the
/// pointwise map `ab` (every vertex of A, mass-weighted, not projected): 0 when the map carries
/// B's first `k` eigenfunctions onto M-orthonormal functions of A (a bijective map between
/// isometric shapes), larger when the map collapses or tears.
///
/// # Panics
/// When `k` exceeds a basis, or the lengths disagree.
pub fn orthogonality_defect(
    a: SpectralShape<'_>,
    b: SpectralShape<'_>,
    ab: &[u32],
    k: usize,
) -> f64 {
    let n = ab.len();
    assert_eq!(a.vectors.nrows(), n, "rows of A and map A → B");
    let pb = Mat::from_fn(n, k, |i, c| b.vectors[(ab[i] as usize, c)]);
    let c = coefficients(a, pb.as_ref(), k);
    let mut g = Mat::<f64>::zeros(k, k);
    matmul(
        g.as_mut(),
        Accum::Replace,
        c.transpose(),
        c.as_ref(),
        1.0,
        Par::Seq,
    );
    let mut s = 0.0;
    for i in 0..k {
        for j in 0..k {
            let e = g[(i, j)] - if i == j { 1.0 } else { 0.0 };
            s += e * e;
        }
    }
    (s / k.max(1) as f64).sqrt()
}

/// A shape as [`map_scores`] reads it: its vertex positions and surface area (mesh units) and
/// its spectrum and lumped mass.
#[derive(Clone, Copy, Debug)]
pub struct ScoredShape<'a> {
    /// Vertex positions, `#V`.
    pub positions: &'a [[f64; 3]],
    /// Surface area in the positions' units.
    pub area: f64,
    /// The eigenvectors and mass.
    pub spectral: SpectralShape<'a>,
}

/// The ground-truth-free scores of a pair of maps `ab: A → B`, `ba: B → A`, each the mean of
/// its value in both directions.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MapScores {
    /// [`cycle_error`] on A (`A → B → A`) and on B (`B → A → B`), averaged (lower is better).
    pub cycle: f64,
    /// [`coverage`] of B by `ab` and of A by `ba`, averaged (higher is better).
    pub coverage: f64,
    /// [`orthogonality_defect`] of `ab` and of `ba` at basis size `k`, averaged (lower is
    /// better).
    pub orthogonality: f64,
}

/// [`MapScores`] of the maps `ab: A → B` and `ba: B → A`, the functional maps taken at basis
/// size `k`.
///
/// # Panics
/// As the functions it calls, for maps of the wrong length or indices out of range.
pub fn map_scores(
    a: ScoredShape<'_>,
    b: ScoredShape<'_>,
    ab: &[u32],
    ba: &[u32],
    k: usize,
) -> MapScores {
    let cycle_a = cycle_error(a.positions, a.area, a.spectral.mass, ab, ba);
    let cycle_b = cycle_error(b.positions, b.area, b.spectral.mass, ba, ab);
    let cov = 0.5 * (coverage(b.spectral.mass, ab) + coverage(a.spectral.mass, ba));
    let orth = 0.5
        * (orthogonality_defect(a.spectral, b.spectral, ab, k)
            + orthogonality_defect(b.spectral, a.spectral, ba, k));
    MapScores {
        cycle: 0.5 * (cycle_a + cycle_b),
        coverage: cov,
        orthogonality: orth,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shapes::icosphere;

    #[test]
    fn the_identity_is_consistent_and_a_folding_map_is_not() {
        let mesh = icosphere(3, 1.0);
        let c = crate::spectrum::computed(&mesh, 20);
        let spectral = SpectralShape {
            vectors: c.record.vectors.as_ref(),
            mass: &c.operators.mass,
        };
        let shape = ScoredShape {
            positions: &mesh.vertices,
            area: mesh.area(),
            spectral,
        };
        let n = mesh.vertices.len();
        let id: Vec<u32> = (0..n as u32).collect();
        let s = map_scores(shape, shape, &id, &id, 15);
        assert_eq!(s.cycle, 0.0);
        assert!((s.coverage - 1.0).abs() < 1e-12, "{s:?}");
        assert!(s.orthogonality < 1e-6, "{s:?}");
        // Fold the lower half (z < 0) onto the upper half by the nearest vertex of the mirror
        // point (x, y, −z), both ways: half of the sphere is never hit, and its vertices do not
        // come back.
        let fold: Vec<u32> = (0..n)
            .map(|i| {
                let p = mesh.vertices[i];
                if p[2] >= 0.0 {
                    return i as u32;
                }
                let q = [p[0], p[1], -p[2]];
                let d = |j: usize| {
                    let v = mesh.vertices[j];
                    (v[0] - q[0]).powi(2) + (v[1] - q[1]).powi(2) + (v[2] - q[2]).powi(2)
                };
                (0..n)
                    .min_by(|&x, &y| d(x).total_cmp(&d(y)))
                    .expect("vertices") as u32
            })
            .collect();
        let f = map_scores(shape, shape, &fold, &fold, 15);
        assert!(f.cycle > 0.1, "{f:?}");
        assert!(f.coverage < 0.7, "{f:?}");
        assert!(f.orthogonality > 0.1, "{f:?}");
        // A map that is right one way but folded the other way is inconsistent too.
        let half = map_scores(shape, shape, &id, &fold, 15);
        assert!(
            half.cycle > 0.05 && half.cycle < f.cycle + 1e-12,
            "{half:?}"
        );
        assert!(
            half.coverage > f.coverage && half.coverage < 1.0,
            "{half:?}"
        );
        // Deterministic.
        assert_eq!(
            map_scores(shape, shape, &fold, &id, 15),
            map_scores(shape, shape, &fold, &id, 15)
        );
    }

    #[test]
    fn coverage_counts_mass_not_vertices() {
        let mass = [1.0, 3.0];
        assert_eq!(coverage(&mass, &[1, 1, 1]), 0.75);
        assert_eq!(coverage(&mass, &[0]), 0.25);
        assert_eq!(coverage(&mass, &[0, 1]), 1.0);
    }
}
