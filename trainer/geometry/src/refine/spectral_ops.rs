//! Operators of a function written in a spectral basis, the building blocks of the
//! operator-commutativity terms of a functional-map fit ([`super::fmap::fit_fmap_with_operators`]):
//!
//! - [`orientation_basis`]: the orientation operator of Ren et al. 2018 (BCICP), `O_f : g ↦
//!   ⟨n × ∇f, ∇g⟩`, for every basis function `f = φ_l` (`l < k`) as a `k × k` matrix
//!   `(O_l)_{ij} = ∫ φ_i ⟨n × ∇φ_l, ∇φ_j⟩ dA`. The operator of any smooth `f = Σ_l a_l φ_l` is
//!   `Σ_l a_l O_l` ([`combine`]). It needs the outward normal `n`, so consistently oriented faces;
//!   under a mirror map it changes sign (the reason it tells left from right).
//! - [`multiplication_basis`]: the multiplication operator `g ↦ f g` of Ovsjanikov-style
//!   descriptor commutativity, `(D_l)_{ij} = ∫ φ_i φ_l φ_j dA`, combined the same way.
//! - [`wks`]: the wave kernel signature, the real-valued columns a fit can add to the codes (the
//!   trainer's WKS descriptor is this function).
//!
//! Discretisation (both on the unit-area shape whose M-orthonormal eigenvectors and lumped mass
//! [`SpectralShape`] holds): functions are piecewise linear, gradients constant per face. The
//! orientation operator integrates face by face with the mean of `φ_i` over the face's corners,
//! `Σ_t |t| φ̄_i(t) n_t · (∇φ_l × ∇φ_j)(t)` — which equals `Φᵀ M (O_l Φ)` with the per-face values
//! area-averaged to the vertices and the lumped barycentric mass `M`. The multiplication operator
//! is `Φᵀ diag(M φ_l) Φ`. Positions are scaled by `1/√area` (the unit-area shape), and `n` is
//! outward by the sign of the enclosed volume ([`OrientationReport::sign`]).

use super::orientation::OrientationReport;
use super::zoomout::SpectralShape;
use super::RefineError;
use crate::cols::col_ref;
use crate::mesh::Mesh;
use crate::vec3::{cross, norm, sub};
use faer::linalg::matmul::matmul;
use faer::{Accum, Mat, MatRef, Par};

/// Checks that a basis of `k` functions is available on a shape of `n` vertices.
fn check_basis(shape: SpectralShape<'_>, k: usize, n: usize) -> Result<(), RefineError> {
    if k == 0 {
        return Err(RefineError::Schedule(
            "spectral operators: the basis size must be at least 1".into(),
        ));
    }
    if k > shape.vectors.ncols() {
        return Err(RefineError::BasisTooSmall {
            needed: k,
            have: shape.vectors.ncols(),
        });
    }
    for (what, found) in [
        ("eigenvector rows", shape.vectors.nrows()),
        ("mass", shape.mass.len()),
    ] {
        if found != n {
            return Err(RefineError::Length {
                what,
                expected: n,
                found,
            });
        }
    }
    Ok(())
}

/// The orientation operators `O_0 … O_{k−1}` of the first `k` basis functions of a mesh (see the
/// [module docs](self)): `k` matrices of `k × k`, `O_l[(i, j)] = ∫ φ_i n · (∇φ_l × ∇φ_j) dA` on
/// the unit-area shape, `n` the outward normal (`orientation` = the mesh's
/// [`super::check_orientation`]). Each `O_l` is antisymmetric in the smooth limit (`n × ∇φ_l` is
/// divergence-free) and changes sign when the mesh is mirrored.
///
/// Faces with repeated corners or zero area are skipped. Cost: `k` products of `k × #F × k`.
///
/// The faces must be consistently oriented (the caller checks with
/// [`OrientationReport::require_consistent`]);
/// on an inconsistent mesh the operators are meaningless.
///
/// # Errors
/// [`RefineError::BasisTooSmall`] when the shape has fewer than `k` eigenvectors,
/// [`RefineError::Length`] when the spectrum's rows or the mass do not match the vertices,
/// [`RefineError::Schedule`] for `k` = 0 or a face index out of range.
pub fn orientation_basis(
    mesh: &Mesh,
    shape: SpectralShape<'_>,
    orientation: &OrientationReport,
    k: usize,
) -> Result<Vec<Mat<f64>>, RefineError> {
    let n = mesh.vertices.len();
    check_basis(shape, k, n)?;
    if let Some(f) = mesh
        .faces
        .iter()
        .find(|f| f.iter().any(|&v| v as usize >= n))
    {
        return Err(RefineError::Schedule(format!(
            "spectral operators: face {f:?} names a vertex beyond the mesh's {n}"
        )));
    }
    let scale = 1.0 / mesh.area().sqrt().max(1e-300);
    let sign = orientation.sign();
    let phi = shape.vectors;
    // Per kept face: area, outward unit normal, corner ids; gradients of the k basis functions
    // (three #F × k matrices) and their corner means.
    let mut faces = Vec::with_capacity(mesh.faces.len());
    for f in &mesh.faces {
        if f[0] == f[1] || f[1] == f[2] || f[0] == f[2] {
            continue;
        }
        let p = f.map(|v| mesh.vertices[v as usize].map(|x| x * scale));
        let normal = cross(sub(p[1], p[0]), sub(p[2], p[0]));
        let area2 = norm(normal);
        if area2 <= 1e-300 {
            continue;
        }
        let unit = normal.map(|x| x / area2);
        // ∇ of corner c's hat function: unit × (opposite edge, counter-clockwise) / 2|t|.
        let hats =
            [0, 1, 2].map(|c| cross(unit, sub(p[(c + 2) % 3], p[(c + 1) % 3])).map(|x| x / area2));
        faces.push((*f, 0.5 * area2, unit.map(|x| sign * x), hats));
    }
    let nf = faces.len();
    let mut grad = [0, 1, 2].map(|_| Mat::<f64>::zeros(nf, k));
    let mut mean = Mat::<f64>::zeros(nf, k);
    // Column by column: the matrices are column-major.
    for j in 0..k {
        for (t, (f, area, _, hats)) in faces.iter().enumerate() {
            let v = f.map(|c| phi[(c as usize, j)]);
            for (d, g) in grad.iter_mut().enumerate() {
                g[(t, j)] = v[0] * hats[0][d] + v[1] * hats[1][d] + v[2] * hats[2][d];
            }
            mean[(t, j)] = area * (v[0] + v[1] + v[2]) / 3.0;
        }
    }
    let ops = crate::par::map_range(k, |l| {
        // V[t, j] = n_t · (∇φ_l × ∇φ_j) = (n_t × ∇φ_l) · ∇φ_j.
        let r: Vec<[f64; 3]> = faces
            .iter()
            .enumerate()
            .map(|(t, (_, _, n, _))| cross(*n, [grad[0][(t, l)], grad[1][(t, l)], grad[2][(t, l)]]))
            .collect();
        let mut v = Mat::<f64>::zeros(nf, k);
        for j in 0..k {
            let g = [
                col_ref(grad[0].as_ref(), j),
                col_ref(grad[1].as_ref(), j),
                col_ref(grad[2].as_ref(), j),
            ];
            for (t, (out, r)) in v.col_mut(j).iter_mut().zip(&r).enumerate() {
                *out = r[0] * g[0][t] + r[1] * g[1][t] + r[2] * g[2][t];
            }
        }
        let mut o = Mat::<f64>::zeros(k, k);
        matmul(
            o.as_mut(),
            Accum::Replace,
            mean.transpose(),
            v.as_ref(),
            1.0,
            Par::Seq,
        );
        o
    });
    Ok(ops)
}

/// The multiplication operators `D_0 … D_{k−1}` of the first `k` basis functions: `D_l[(i, j)] =
/// Σ_v M_v φ_i(v) φ_l(v) φ_j(v)` (symmetric in `i, j, l`), on the unit-area shape.
///
/// # Errors
/// [`RefineError::BasisTooSmall`] when the shape has fewer than `k` eigenvectors,
/// [`RefineError::Length`] when its mass does not match its rows, [`RefineError::Schedule`] for
/// `k` = 0.
pub fn multiplication_basis(
    shape: SpectralShape<'_>,
    k: usize,
) -> Result<Vec<Mat<f64>>, RefineError> {
    let n = shape.vectors.nrows();
    check_basis(shape, k, n)?;
    let phi = shape.vectors.subcols(0, k);
    Ok(crate::par::map_range(k, |l| {
        let w = Mat::from_fn(n, k, |v, j| shape.mass[v] * phi[(v, l)] * phi[(v, j)]);
        let mut d = Mat::<f64>::zeros(k, k);
        matmul(
            d.as_mut(),
            Accum::Replace,
            phi.transpose(),
            w.as_ref(),
            1.0,
            Par::Seq,
        );
        d
    }))
}

/// `Σ_l coef[l] · basis[l]`: the operator of the function with spectral coefficients `coef`
/// (`coef.len()` ≤ `basis.len()`; missing coefficients count as 0). `basis` must be non-empty and
/// its matrices of one size.
///
/// # Panics
/// When `basis` is empty or `coef` is longer than `basis`.
pub fn combine(basis: &[Mat<f64>], coef: &[f64]) -> Mat<f64> {
    assert!(!basis.is_empty() && coef.len() <= basis.len());
    let (r, c) = (basis[0].nrows(), basis[0].ncols());
    let mut out = Mat::<f64>::zeros(r, c);
    for (m, &a) in basis.iter().zip(coef) {
        if a != 0.0 {
            for j in 0..c {
                for i in 0..r {
                    out[(i, j)] += a * m[(i, j)];
                }
            }
        }
    }
    out
}

/// The wave kernel signature (Aubry et al. 2011, pyFM's conventions): eigenvalues `≤ 1e-5` are
/// dropped; `e_k = ln λ_k`, `σ = 7 (e_max − e_min) / count`, energies `E` =
/// `linspace(e_min + 2σ, e_max − 2σ, count)`, `wks(x, E) = Σ_k c_Ek φ_k(x)² / Σ_k c_Ek` with
/// `c_Ek = exp(−(E − e_k)² / 2σ²)`, over the first `min(values.len(), vectors.ncols())`
/// eigenpairs. Returns `#V × count` (column `E`: one energy). With no eigenvalue above `1e-5` the
/// columns are NaN.
pub fn wks(values: &[f64], vectors: MatRef<'_, f64>, count: usize) -> Mat<f64> {
    let s = values.len().min(vectors.ncols());
    let logs: Vec<f64> = values[..s]
        .iter()
        .map(|&l| if l > 1e-5 { l.ln() } else { f64::NAN })
        .collect();
    let valid: Vec<f64> = logs.iter().copied().filter(|v| v.is_finite()).collect();
    let e_min = valid.iter().copied().fold(f64::INFINITY, f64::min);
    let e_max = valid.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let sigma = 7.0 * (e_max - e_min) / count as f64;
    let (lo, hi) = (e_min + 2.0 * sigma, e_max - 2.0 * sigma);
    let coefs: Vec<Vec<f64>> = (0..count)
        .map(|i| {
            let a = if count > 1 {
                i as f64 / (count - 1) as f64
            } else {
                0.0
            };
            let e = lo + a * (hi - lo);
            logs.iter()
                .map(|lk| {
                    if lk.is_finite() {
                        (-(e - lk) * (e - lk) / (2.0 * sigma * sigma)).exp()
                    } else {
                        0.0
                    }
                })
                .collect()
        })
        .collect();
    let n = vectors.nrows();
    let mut out = Mat::<f64>::zeros(n, count);
    let sums: Vec<f64> = coefs.iter().map(|c| c.iter().sum::<f64>()).collect();
    let mut sq = vec![0.0f64; s];
    for x in 0..n {
        for (k, v) in sq.iter_mut().enumerate() {
            let p = vectors[(x, k)];
            *v = p * p;
        }
        for (f, c) in coefs.iter().enumerate() {
            let acc: f64 = c.iter().zip(&sq).map(|(a, b)| a * b).sum();
            out[(x, f)] = acc / sums[f];
        }
    }
    out
}

/// The spectral coefficients `Φ[:, :k]ᵀ M g` of the columns of `g` (`#V × d`): a `k × d` matrix
/// (column `c`: the coefficients of `g`'s column `c`, whose smooth part is `Φ[:, :k]` times it).
///
/// # Panics
/// When `g` or the mass does not have one row per eigenvector row, or `k` exceeds the basis.
pub fn coefficients(shape: SpectralShape<'_>, g: MatRef<'_, f64>, k: usize) -> Mat<f64> {
    let mg = Mat::from_fn(g.nrows(), g.ncols(), |i, c| shape.mass[i] * g[(i, c)]);
    let mut out = Mat::<f64>::zeros(k, g.ncols());
    matmul(
        out.as_mut(),
        Accum::Replace,
        shape.vectors.subcols(0, k).transpose(),
        mg.as_ref(),
        1.0,
        Par::Seq,
    );
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::refine::check_orientation;
    use crate::shapes::icosphere;

    fn frob(m: &Mat<f64>) -> f64 {
        let mut s = 0.0;
        for j in 0..m.ncols() {
            for i in 0..m.nrows() {
                s += m[(i, j)].powi(2);
            }
        }
        s.sqrt()
    }

    #[test]
    fn on_a_sphere_the_operator_of_z_rotates_x_into_y() {
        // Unit sphere, outward normals: n × ∇z = (y, −x, 0) on the sphere of radius 1, so
        // ⟨n × ∇z, ∇x⟩ = y. On the unit-area copy (positions · s, s = 1/√area) the function
        // values are unchanged and each gradient gains 1/s: O_z x = y · area.
        let mesh = icosphere(4, 1.0);
        let c = crate::spectrum::computed(&mesh, 4);
        let shape = SpectralShape {
            vectors: c.record.vectors.as_ref(),
            mass: &c.operators.mass,
        };
        let k = 4;
        let basis = orientation_basis(&mesh, shape, &check_orientation(&mesh), k).unwrap();
        let xyz = Mat::from_fn(mesh.vertices.len(), 3, |v, d| mesh.vertices[v][d]);
        let co = coefficients(shape, xyz.as_ref(), k);
        let col = |d: usize| (0..k).map(|i| co[(i, d)]).collect::<Vec<_>>();
        let oz = combine(&basis, &col(2));
        let area = mesh.area();
        let (cx, cy) = (col(0), col(1));
        let got: Vec<f64> = (0..k)
            .map(|i| (0..k).map(|j| oz[(i, j)] * cx[j]).sum())
            .collect();
        let want: Vec<f64> = cy.iter().map(|y| y * area).collect();
        let err: f64 = got.iter().zip(&want).map(|(g, w)| (g - w).powi(2)).sum();
        let size: f64 = want.iter().map(|w| w * w).sum();
        assert!(err.sqrt() < 0.02 * size.sqrt(), "{got:?} vs {want:?}");
        // And y into −x; z is left alone.
        let gy: Vec<f64> = (0..k)
            .map(|i| (0..k).map(|j| oz[(i, j)] * cy[j]).sum())
            .collect();
        let e2: f64 = gy
            .iter()
            .zip(&cx)
            .map(|(g, x)| (g + x * area).powi(2))
            .sum();
        assert!(e2.sqrt() < 0.02 * size.sqrt(), "{gy:?}");
    }

    #[test]
    fn operators_are_nearly_antisymmetric_and_flip_under_a_mirror() {
        let mesh = crate::shapes::bumpy::bumpy_sphere(3);
        let c = crate::spectrum::computed(&mesh, 12);
        let shape = SpectralShape {
            vectors: c.record.vectors.as_ref(),
            mass: &c.operators.mass,
        };
        let k = 8;
        let ops = orientation_basis(&mesh, shape, &check_orientation(&mesh), k).unwrap();
        // The mirror x → −x has the same Laplacian and mass (same eigenvectors) and reverses
        // the faces' turning sense; the operators change sign exactly.
        let mut mirror = mesh.clone();
        for p in &mut mirror.vertices {
            p[0] = -p[0];
        }
        let mops = orientation_basis(&mirror, shape, &check_orientation(&mirror), k).unwrap();
        for l in 1..k {
            let o = &ops[l];
            let sum = Mat::from_fn(k, k, |i, j| o[(i, j)] + mops[l][(i, j)]);
            assert!(frob(&sum) < 1e-9 * frob(o).max(1.0), "l = {l}");
            let sym = Mat::from_fn(k, k, |i, j| o[(i, j)] + o[(j, i)]);
            assert!(
                frob(&sym) < 0.05 * frob(o),
                "l = {l}: {} vs {}",
                frob(&sym),
                frob(o)
            );
        }
        // The constant function has no gradient.
        assert!(frob(&ops[0]) < 1e-9 * frob(&ops[1]));
        // Faces turned inward everywhere: the volume sign restores the outward normal.
        let mut inward = mesh.clone();
        for f in &mut inward.faces {
            f.swap(1, 2);
        }
        let iops = orientation_basis(&inward, shape, &check_orientation(&inward), k).unwrap();
        let d = Mat::from_fn(k, k, |i, j| ops[3][(i, j)] - iops[3][(i, j)]);
        assert!(frob(&d) < 1e-9 * frob(&ops[3]));
    }

    #[test]
    fn multiplication_operators_of_the_constant_are_the_identity_and_errors_are_clear() {
        let mesh = icosphere(2, 1.0);
        let c = crate::spectrum::computed(&mesh, 6);
        let shape = SpectralShape {
            vectors: c.record.vectors.as_ref(),
            mass: &c.operators.mass,
        };
        let d = multiplication_basis(shape, 6).unwrap();
        // φ_0 is the constant 1/√(total mass) = 1 on the unit-area shape (up to sign).
        let c0 = c.record.vectors[(0, 0)];
        for i in 0..6 {
            for j in 0..6 {
                let want = if i == j { c0 } else { 0.0 };
                assert!((d[0][(i, j)] - want).abs() < 1e-9, "{i} {j}");
                // Symmetric in its indices.
                assert!((d[2][(i, j)] - d[i][(2, j)]).abs() < 1e-12);
            }
        }
        assert!(matches!(
            multiplication_basis(shape, 7),
            Err(RefineError::BasisTooSmall { needed: 7, have: 6 })
        ));
        assert!(matches!(
            orientation_basis(&mesh, shape, &check_orientation(&mesh), 0),
            Err(RefineError::Schedule(_))
        ));
        let short = SpectralShape {
            vectors: c.record.vectors.as_ref(),
            mass: &c.operators.mass[1..],
        };
        assert!(matches!(
            multiplication_basis(short, 3),
            Err(RefineError::Length { what: "mass", .. })
        ));
    }
}
