//! The discrete Laplace–Beltrami operator of a triangle mesh: cotangent stiffness and lumped mass.
//!
//! Conventions (the rest of lbssd relies on them):
//!
//! - **Stiffness `L` is positive semi-definite: `L_ij = −½ (cot α_ij + cot β_ij)` for every edge
//!   `ij`, where `α_ij`, `β_ij` are the angles opposite the edge in its (one or two) triangles,
//!   and `L_ii = −Σ_{j≠i} L_ij`.** This is the sign of geometry-central and robust-laplacian;
//!   libigl's `cotmatrix` is `−L`.
//! - **Mass `M` is lumped barycentric: `M_ii` = ⅓ of the total area of the triangles around
//!   vertex `i`.** (Not libigl's default mixed Voronoi mass.)
//! - The eigenproblem is `L φ = λ M φ`; `L` is stored as a [`sprs::CsMat`] in **CSC** form with both
//!   triangles stored (it is symmetric, so CSR and CSC hold the same arrays), sorted indices and an
//!   explicit diagonal entry in every column.
//! - Boundary edges simply have one triangle (natural / Neumann boundary condition); nothing else
//!   is done at the boundary. Non-manifold edges (three or more triangles) sum all their triangles'
//!   cotangents, which is the same rule applied face by face.
//! - By default positions are scaled by `s = 1/√A` (`A` the total area) before assembly, so the
//!   total mass is 1 and eigenvalues do not depend on the shape's units. `L` is scale-invariant;
//!   `M` scales as `s²`; eigenvalues in original units are `λ_unit · s²`.
//!
//! Degenerate geometry is handled on purpose, see [`DEGENERATE_FACE_TOLERANCE`],
//! [`MAX_COTANGENT`] and [`IsolatedVertexPolicy`].

use crate::mesh::Mesh;
use sprs::CsMat;

/// A face is treated as zero-area (skipped: it adds nothing to `L` or `M`, and its index is
/// reported in [`Operators::degenerate_faces`]) when `|e₁ × e₂| ≤ DEGENERATE_FACE_TOLERANCE ·
/// ℓ_max²`, with `ℓ_max` its longest edge. The test is relative, so it does not depend on units;
/// it catches faces whose area is at the level of rounding noise, including faces that repeat a
/// vertex index.
pub const DEGENERATE_FACE_TOLERANCE: f64 = 1e-12;

/// Largest cotangent magnitude a face may contribute. A sliver triangle (an angle below about
/// 1e-5 rad) would otherwise give weights near `1/angle` that swamp its rows and ruin the accuracy of
/// the factorisation of `L − σM`. When a face's largest `|cot|` exceeds this, its **three**
/// cotangents are scaled by the same factor: a common positive factor keeps the face's 3×3 block
/// positive semi-definite (for a triangle `cot A cot B + cot B cot C + cot C cot A = 1`), whereas
/// clipping each one separately can break positive semi-definiteness. Affected faces are counted in
/// [`Operators::clamped_faces`].
pub const MAX_COTANGENT: f64 = 1e5;

/// Mass given to an isolated vertex under [`IsolatedVertexPolicy::Decouple`], as a fraction of the
/// total area (after scaling: of 1).
pub const ISOLATED_MASS_FRACTION: f64 = 1e-12;

/// What to do with vertices that belong to no face of non-zero area (unreferenced vertices, or
/// vertices only in skipped degenerate faces). Such a vertex has zero stiffness and zero mass, so
/// the pencil `(L, M)` would be singular for every `λ`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum IsolatedVertexPolicy {
    /// Keep the vertex (vertex ids stay aligned with ground truth) and decouple it: `L_vv = 1`,
    /// `M_vv = ISOLATED_MASS_FRACTION · A`, no off-diagonal entries. Its only eigenpair is
    /// `λ = 1 / M_vv` (1e12 at unit area), far above any eigenvalue a spectrum computes, and every other
    /// eigenvector is exactly 0 there. `L·1 = 0` then fails on that row only. The vertices are listed
    /// in [`Operators::isolated_vertices`].
    #[default]
    Decouple,
    /// Fail with [`OperatorError::IsolatedVertices`].
    Error,
}

/// Options for [`build_with`]. `Default` is what [`build`] uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct OperatorParams {
    /// Scale positions to unit total area before assembly (default `true`). With `false`,
    /// [`Operators::area_scale`] is 1 and `M` is in the mesh's own squared units.
    pub unit_area: bool,
    /// Handling of vertices in no non-degenerate face (default [`IsolatedVertexPolicy::Decouple`]).
    pub isolated: IsolatedVertexPolicy,
}

impl Default for OperatorParams {
    fn default() -> Self {
        Self {
            unit_area: true,
            isolated: IsolatedVertexPolicy::Decouple,
        }
    }
}

/// Cotangent stiffness and lumped mass of a mesh, see the [module docs](self) for conventions.
#[derive(Clone, Debug)]
pub struct Operators {
    /// `L`, `#V × #V`, symmetric (bit for bit) positive semi-definite, **CSC**, both triangles
    /// stored, sorted row indices, every diagonal entry stored. Dimensionless (cotangents do not
    /// change with scale).
    pub stiffness: CsMat<f64>,
    /// Diagonal of the lumped barycentric mass `M`, `#V`, all entries `> 0`. Sums to 1 when
    /// built with unit-area scaling (up to isolated vertices' tiny masses).
    pub mass: Vec<f64>,
    /// The factor `s` applied to positions, `x_unit = s · x`; `s = 1/√A`, or 1 without
    /// unit-area scaling. Eigenvalues in the mesh's own units are `λ · s²`.
    pub area_scale: f64,
    /// Total area `A` of the input mesh in its own units (degenerate faces excluded).
    pub original_area: f64,
    /// Indices of faces skipped as zero-area, ascending (see [`DEGENERATE_FACE_TOLERANCE`]).
    pub degenerate_faces: Vec<usize>,
    /// Number of faces whose cotangents were scaled down (see [`MAX_COTANGENT`]).
    pub clamped_faces: usize,
    /// Vertices in no non-degenerate face, ascending (see [`IsolatedVertexPolicy`]).
    pub isolated_vertices: Vec<u32>,
}

/// Why operators could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum OperatorError {
    /// The mesh has no vertices or no faces.
    #[error("mesh is empty ({vertices} vertices, {faces} faces)")]
    EmptyMesh {
        /// Vertex count.
        vertices: usize,
        /// Face count.
        faces: usize,
    },
    /// The mesh has more vertices than `u32` indices can address.
    #[error("mesh has {0} vertices, more than u32 indices can address")]
    TooManyVertices(usize),
    /// A face refers to a vertex that does not exist.
    #[error("face {face} refers to vertex {index}, but the mesh has {vertex_count} vertices")]
    IndexOutOfRange {
        /// Face index.
        face: usize,
        /// The offending vertex index.
        index: u32,
        /// Number of vertices.
        vertex_count: usize,
    },
    /// A vertex position is NaN or infinite.
    #[error("vertex {vertex} has a non-finite coordinate {position:?}")]
    NonFiniteCoordinate {
        /// Vertex index.
        vertex: usize,
        /// Its position.
        position: [f64; 3],
    },
    /// All faces are degenerate (or the area overflowed), so there is nothing to normalise.
    #[error("total surface area is {0} (every face is degenerate or the area is not finite)")]
    ZeroArea(f64),
    /// Vertices in no non-degenerate face, under [`IsolatedVertexPolicy::Error`].
    #[error(
        "{count} vertices belong to no face of non-zero area (first: {first}); they make the \
         eigenproblem singular"
    )]
    IsolatedVertices {
        /// How many.
        count: usize,
        /// The smallest such vertex index.
        first: u32,
    },
}

/// Builds unit-area operators with the default [`OperatorParams`].
///
/// # Errors
/// See [`build_with`].
///
/// ```
/// let ops = lbssd_geometry::operators::build(&lbssd_geometry::shapes::icosphere(2, 3.0)).unwrap();
/// assert_eq!(ops.stiffness.rows(), 162);
/// assert!((ops.mass.iter().sum::<f64>() - 1.0).abs() < 1e-12);
/// ```
pub fn build(mesh: &Mesh) -> Result<Operators, OperatorError> {
    build_with(mesh, &OperatorParams::default())
}

/// Builds the cotangent stiffness and barycentric mass of `mesh`.
///
/// Cost: `O(#F)` plus one sort of `12·#F` triplets.
///
/// # Errors
/// - [`OperatorError::EmptyMesh`] without vertices or faces;
/// - [`OperatorError::TooManyVertices`] beyond `u32` range;
/// - [`OperatorError::IndexOutOfRange`] for a face index `≥ #V`;
/// - [`OperatorError::NonFiniteCoordinate`] for a NaN or infinite coordinate;
/// - [`OperatorError::ZeroArea`] if the non-degenerate faces have zero (or non-finite) total area;
/// - [`OperatorError::IsolatedVertices`] under [`IsolatedVertexPolicy::Error`].
///
/// ```
/// use lbssd_geometry::operators::{build_with, OperatorParams};
/// use lbssd_geometry::shapes;
/// // Unit square cells: the 5-point stencil, and masses of a third of the adjacent area.
/// let raw = OperatorParams { unit_area: false, ..Default::default() };
/// let ops = build_with(&shapes::rectangle(2.0, 2.0, 2, 2), &raw).unwrap();
/// assert_eq!(ops.stiffness.get(4, 4), Some(&4.0));
/// assert_eq!(ops.stiffness.get(4, 1), Some(&-1.0));
/// assert!((ops.mass[4] - 1.0).abs() < 1e-15);
/// ```
pub fn build_with(mesh: &Mesh, params: &OperatorParams) -> Result<Operators, OperatorError> {
    let n = mesh.vertices.len();
    if n == 0 || mesh.faces.is_empty() {
        return Err(OperatorError::EmptyMesh {
            vertices: n,
            faces: mesh.faces.len(),
        });
    }
    if u32::try_from(n).is_err() {
        return Err(OperatorError::TooManyVertices(n));
    }
    if let Some((vertex, &position)) = mesh
        .vertices
        .iter()
        .enumerate()
        .find(|(_, p)| !p.iter().all(|x| x.is_finite()))
    {
        return Err(OperatorError::NonFiniteCoordinate { vertex, position });
    }
    for (face, f) in mesh.faces.iter().enumerate() {
        if let Some(&index) = f.iter().find(|&&i| i as usize >= n) {
            return Err(OperatorError::IndexOutOfRange {
                face,
                index,
                vertex_count: n,
            });
        }
    }

    // Pass 1: per-face area and the three half-cotangents, in original units. Cotangents are
    // dimensionless, so only the mass needs the scale factor, applied at the end.
    let mut area_sum = 0.0;
    let mut mass = vec![0.0; n];
    let mut degenerate_faces = Vec::new();
    let mut clamped_faces = 0;
    // Off-diagonal entries as (column << 32 | row, value); the diagonal is derived at the end.
    let mut entries: Vec<(u64, f64)> = Vec::with_capacity(6 * mesh.faces.len());
    for (fi, f) in mesh.faces.iter().enumerate() {
        let p = f.map(|i| mesh.vertices[i as usize]);
        let Some((double_area, mut cots)) = face_geometry(&p) else {
            degenerate_faces.push(fi);
            continue;
        };
        let largest = cots.iter().fold(0.0f64, |m, c| m.max(c.abs()));
        if largest > MAX_COTANGENT {
            let factor = MAX_COTANGENT / largest;
            for c in &mut cots {
                *c *= factor;
            }
            clamped_faces += 1;
        }
        let third = double_area / 6.0;
        area_sum += 0.5 * double_area;
        for k in 0..3 {
            mass[f[k] as usize] += third;
            // Corner k is opposite the edge (k+1, k+2).
            let (i, j) = (f[(k + 1) % 3] as usize, f[(k + 2) % 3] as usize);
            let w = 0.5 * cots[k];
            entries.push((key(j, i), -w));
            entries.push((key(i, j), -w));
        }
    }
    if !(area_sum > 0.0 && area_sum.is_finite()) {
        return Err(OperatorError::ZeroArea(area_sum));
    }

    let isolated_vertices: Vec<u32> = (0..n)
        .filter(|&v| mass[v] == 0.0)
        .map(|v| v as u32) // n ≤ u32::MAX, checked above.
        .collect();
    if let (IsolatedVertexPolicy::Error, Some(&first)) =
        (params.isolated, isolated_vertices.first())
    {
        return Err(OperatorError::IsolatedVertices {
            count: isolated_vertices.len(),
            first,
        });
    }

    let area_scale = if params.unit_area {
        1.0 / area_sum.sqrt()
    } else {
        1.0
    };
    let s2 = area_scale * area_scale;
    for m in &mut mass {
        *m *= s2;
    }
    for &v in &isolated_vertices {
        mass[v as usize] = ISOLATED_MASS_FRACTION * area_sum * s2;
    }
    let stiffness = assemble(n, entries, &isolated_vertices);

    Ok(Operators {
        stiffness,
        mass,
        area_scale,
        original_area: area_sum,
        degenerate_faces,
        clamped_faces,
        isolated_vertices,
    })
}

/// Sort key of entry (row, column) in column-major order.
fn key(row: usize, col: usize) -> u64 {
    ((col as u64) << 32) | row as u64
}

/// Builds the CSC matrix from off-diagonal entries (duplicates summed in insertion order, i.e.
/// face order, so `L_ij` and `L_ji` are the same sum, bit for bit), with every diagonal entry
/// stored and set to `−Σ_{j≠i} L_ij` (1 for isolated vertices). Sorting the keys directly is
/// several times faster than a triplet matrix for these sizes.
fn assemble(n: usize, mut entries: Vec<(u64, f64)>, isolated: &[u32]) -> CsMat<f64> {
    // Stable, so equal keys keep face order.
    entries.sort_by_key(|e| e.0);
    let mut indptr = Vec::with_capacity(n + 1);
    let mut indices = Vec::with_capacity(entries.len() / 2 + n);
    let mut data = Vec::with_capacity(entries.len() / 2 + n);
    let mut next_isolated = isolated.iter().peekable();
    let mut k = 0;
    indptr.push(0);
    for col in 0..n {
        // Position of this column's diagonal entry, once placed.
        let mut diag_pos = None;
        let mut column_sum = 0.0;
        while k < entries.len() && (entries[k].0 >> 32) as usize == col {
            let row = (entries[k].0 & 0xffff_ffff) as usize;
            let mut v = 0.0;
            while k < entries.len()
                && (entries[k].0 & 0xffff_ffff) as usize == row
                && (entries[k].0 >> 32) as usize == col
            {
                v += entries[k].1;
                k += 1;
            }
            if diag_pos.is_none() && row > col {
                diag_pos = Some(data.len());
                indices.push(col);
                data.push(0.0);
            }
            indices.push(row);
            data.push(v);
            column_sum += v;
        }
        let d = if next_isolated.peek().is_some_and(|&&v| v as usize == col) {
            next_isolated.next();
            1.0
        } else {
            -column_sum
        };
        match diag_pos {
            Some(at) => data[at] = d,
            None => {
                indices.push(col);
                data.push(d);
            }
        }
        indptr.push(data.len());
    }
    // Indices are sorted and in range and `indptr` is monotone by construction, so the checked
    // constructor cannot fail on any input mesh.
    CsMat::new_csc((n, n), indptr, indices, data)
}

/// `|e₁ × e₂|` (twice the area) and the cotangents of the three corner angles, or `None` for a
/// face that counts as zero-area.
fn face_geometry(p: &[[f64; 3]; 3]) -> Option<(f64, [f64; 3])> {
    let sub = |a: [f64; 3], b: [f64; 3]| [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let cross = |a: [f64; 3], b: [f64; 3]| {
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    };
    // Edge vectors leaving each corner k towards k+1 and k+2.
    let e01 = sub(p[1], p[0]);
    let e12 = sub(p[2], p[1]);
    let e20 = sub(p[0], p[2]);
    let n = cross(e01, sub(p[2], p[0]));
    let double_area = dot(n, n).sqrt();
    let longest = dot(e01, e01).max(dot(e12, e12)).max(dot(e20, e20));
    // Written so that NaN or infinity (overflowed coordinates) also counts as degenerate.
    let usable = double_area.is_finite() && double_area > DEGENERATE_FACE_TOLERANCE * longest;
    if !usable {
        return None;
    }
    // cot of the angle at corner k = (u·v) / |u × v| with u, v its two outgoing edges; |u × v|
    // is twice the area at every corner.
    let c0 = dot(e01, sub(p[2], p[0])) / double_area;
    let c1 = dot(e12, sub(p[0], p[1])) / double_area;
    let c2 = dot(e20, sub(p[1], p[2])) / double_area;
    Some((double_area, [c0, c1, c2]))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shapes;

    fn dense(ops: &Operators) -> Vec<Vec<f64>> {
        let n = ops.stiffness.rows();
        let mut d = vec![vec![0.0; n]; n];
        for (v, (i, j)) in ops.stiffness.iter() {
            d[i][j] += *v;
        }
        d
    }

    #[test]
    fn right_triangle_has_known_weights() {
        // Legs of length 1 at vertex 0: angles 90°, 45°, 45°.
        let mesh = Mesh {
            vertices: vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
            faces: vec![[0, 1, 2]],
        };
        let params = OperatorParams {
            unit_area: false,
            ..Default::default()
        };
        let ops = build_with(&mesh, &params).unwrap();
        let d = dense(&ops);
        // Edge 1-2 faces the right angle: weight 0. Edges 0-1, 0-2 face 45°: −½·cot 45° = −½.
        assert!(d[1][2].abs() < 1e-15);
        assert!((d[0][1] + 0.5).abs() < 1e-15 && (d[0][2] + 0.5).abs() < 1e-15);
        assert!((d[0][0] - 1.0).abs() < 1e-15 && (d[1][1] - 0.5).abs() < 1e-15);
        for m in &ops.mass {
            assert!((m - 1.0 / 6.0).abs() < 1e-15);
        }
        assert_eq!(ops.area_scale, 1.0);
        assert!((ops.original_area - 0.5).abs() < 1e-15);
    }

    #[test]
    fn square_grid_gives_five_point_stencil() {
        let ops = build_with(
            &shapes::rectangle(4.0, 4.0, 4, 4),
            &OperatorParams {
                unit_area: false,
                ..Default::default()
            },
        )
        .unwrap();
        let d = dense(&ops);
        let c = 2 * 5 + 2; // interior vertex (2, 2)
        assert!((d[c][c] - 4.0).abs() < 1e-14);
        for nb in [c - 1, c + 1, c - 5, c + 5] {
            assert!((d[c][nb] + 1.0).abs() < 1e-14);
        }
        // The diagonal neighbours face two right angles.
        assert!(d[c][c + 6].abs() < 1e-14 && d[c][c - 6].abs() < 1e-14);
        // Interior mass: 6 triangles of area ½, a third each.
        assert!((ops.mass[c] - 1.0).abs() < 1e-14);
    }

    #[test]
    fn degenerate_and_isolated_are_reported() {
        let mut mesh = shapes::rectangle(1.0, 1.0, 2, 2);
        let extra = mesh.vertices.len() as u32;
        mesh.vertices.push([5.0, 5.0, 5.0]); // unreferenced
        mesh.vertices.push([6.0, 5.0, 5.0]); // only in degenerate faces
        mesh.faces.push([0, 1, 1]); // repeated index
        mesh.faces.push([0, 1, 2]); // collinear: vertices 0, 1, 2 lie on y = 0
        mesh.faces.push([extra + 1, extra + 1, 0]);
        let ops = build(&mesh).unwrap();
        assert_eq!(ops.degenerate_faces, vec![8, 9, 10]);
        assert_eq!(ops.isolated_vertices, vec![extra, extra + 1]);
        let lam = 1.0 / ops.mass[extra as usize];
        assert!((lam - 1e12).abs() < 1e-3 * 1e12);
        let d = dense(&ops);
        for v in [extra as usize, extra as usize + 1] {
            assert_eq!(d[v][v], 1.0);
            assert_eq!(d[v].iter().filter(|x| **x != 0.0).count(), 1);
        }
        let err = build_with(
            &mesh,
            &OperatorParams {
                isolated: IsolatedVertexPolicy::Error,
                ..Default::default()
            },
        )
        .unwrap_err();
        assert_eq!(
            err,
            OperatorError::IsolatedVertices {
                count: 2,
                first: extra
            }
        );
    }

    #[test]
    fn sliver_cotangents_are_scaled_and_stay_psd() {
        // Angles ≈ 1e-7, 1e-7 and π − 2e-7: cotangents ≈ 1e7, 1e7, −5e6.
        let mesh = Mesh {
            vertices: vec![[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [1.0, 1e-7, 0.0]],
            faces: vec![[0, 1, 2]],
        };
        let ops = build(&mesh).unwrap();
        assert_eq!(ops.clamped_faces, 1);
        let d = dense(&ops);
        let largest = d.iter().flatten().fold(0.0f64, |m, x| m.max(x.abs()));
        assert!(largest <= MAX_COTANGENT + 1e-9, "{largest}");
        // PSD of a 3×3 Laplacian ⇔ ab + bc + ca ≥ 0 for its edge weights.
        let (a, b, c) = (-d[0][1], -d[1][2], -d[2][0]);
        assert!(a * b + b * c + c * a > 0.0);
    }

    #[test]
    fn bad_input_is_an_error() {
        let good = shapes::rectangle(1.0, 1.0, 1, 1);
        let mut m = good.clone();
        m.faces[1][2] = 4;
        assert!(matches!(
            build(&m),
            Err(OperatorError::IndexOutOfRange {
                face: 1,
                index: 4,
                ..
            })
        ));
        let mut m = good.clone();
        m.vertices[3][1] = f64::NAN;
        assert!(matches!(
            build(&m),
            Err(OperatorError::NonFiniteCoordinate { vertex: 3, .. })
        ));
        let mut m = good.clone();
        m.vertices[0][0] = f64::INFINITY;
        assert!(build(&m).is_err());
        let m = Mesh {
            vertices: good.vertices.clone(),
            faces: vec![],
        };
        assert!(matches!(build(&m), Err(OperatorError::EmptyMesh { .. })));
        let m = Mesh {
            vertices: vec![[0.0; 3]; 3],
            faces: vec![[0, 1, 2]],
        };
        assert!(matches!(build(&m), Err(OperatorError::ZeroArea(_))));
        // Coordinates so large that squared lengths overflow: treated as degenerate, not NaN.
        let m = Mesh {
            vertices: vec![[0.0; 3], [1e200, 0.0, 0.0], [0.0, 1e200, 0.0]],
            faces: vec![[0, 1, 2]],
        };
        assert!(matches!(build(&m), Err(OperatorError::ZeroArea(_))));
    }
}
