//! Geodesic distances by the heat method (Crane, Weischedel & Wardetzky 2013), farthest point
//! sampling and a geodesic diameter estimate.
//!
//! # Method
//! With the PSD cotangent stiffness `L` and the lumped barycentric mass `M` of the mesh *in its
//! own units* (see [`crate::operators`]), and `t = h²` where `h` is the mean edge length:
//! 1. solve `(M + tL) u = δ_s` (one step of backward-Euler heat flow from source `s`);
//! 2. per face, `X = −∇u / |∇u|` (unit vectors pointing away from the source);
//! 3. solve `L φ = −∇·X`, with the integrated divergence
//!    `(∇·X)_i = ½ Σ_faces (cot θ₁ (e₁·X) + cot θ₂ (e₂·X))` over the two edges `e₁, e₂` leaving
//!    `i` in each face (θ the angle opposite each edge) — the minus sign because `L` is the
//!    positive semi-definite operator, `−Δ`;
//! 4. shift `φ` so that `φ_s = 0`.
//!
//! Both matrices are factored once ([`SpdFactor`]) when a [`HeatGeodesics`] is built, and every
//! query solves many sources at once (multi-right-hand-side solves, rayon across sources for the
//! per-face steps). Distances come in the mesh's units. Boundaries get the natural (Neumann)
//! condition in both solves. `L` is singular, so step 3 factors `L + εM` with
//! `ε = 1e-8 / area`, which perturbs the non-constant modes by `ε/λ₁ ≈ 2e-9` relative and whose
//! effect on the constant mode is removed by step 4.
//!
//! Accuracy is that of a PDE discretisation. Measured (tests in `trainer/tests/geodesic.rs`):
//! icosphere with 10,242 vertices, max error 0.8% of πr; flat 2×1 rectangle (81×41 grid), max
//! error 2.1% of the diagonal, at the corners far from the source (the Neumann-only boundary
//! condition is the method's weak spot; Crane et al. suggest averaging Neumann and Dirichlet
//! solutions, not done here); a SCAPE pose stays within 0.5% of the diameter of the
//! Euclidean lower bound and the edge-path upper bound. Against the exact MMP algorithm
//! (`scripts/validate_geodesics.sh`: pygeodesic, SCAPE mesh000, sources 0, 4321, 9000) the
//! error relative to the largest distance is 0.6% mean and 2.4–3.5% max, the same as
//! potpourri3d's heat method (0.5–0.6% mean, 2.3–3.4% max), from which these distances differ
//! by at most 0.15%.

use crate::eigen::{FactorError, SpdFactor};
use crate::mesh::Mesh;
use crate::operators::{self, OperatorError, OperatorParams};
use crate::vec3::{cross, dot, norm, sub};
use faer::Mat;

/// Columns solved together in one multi-right-hand-side batch (bounds the memory of a query at
/// `3 · 8 · #V · BATCH` bytes).
pub const BATCH: usize = 32;

/// Why geodesic distances could not be computed.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum GeodesicError {
    /// The mesh's operators could not be built.
    #[error("building the Laplacian: {0}")]
    Operators(#[from] OperatorError),
    /// A factorisation failed.
    #[error("factoring the heat or Poisson matrix: {0}")]
    Factor(#[from] FactorError),
    /// A source or start vertex is out of range.
    #[error("vertex {vertex} is out of range (the mesh has {n} vertices)")]
    VertexOutOfRange {
        /// The offending index.
        vertex: usize,
        /// Vertex count.
        n: usize,
    },
    /// More samples were requested than the mesh has vertices.
    #[error("asked for {count} farthest-point samples of a mesh with {n} vertices")]
    TooManySamples {
        /// Requested count.
        count: usize,
        /// Vertex count.
        n: usize,
    },
    /// `time_factor` is not positive and finite.
    #[error("heat time factor must be positive and finite, got {0}")]
    BadTimeFactor(f64),
    /// [`crate::interrupt::request`] was called (SIGINT in `lbssd`): the factorisations and the
    /// many-source solves poll it between steps and between batches of [`BATCH`] sources.
    #[error(transparent)]
    Interrupted(#[from] crate::interrupt::Interrupted),
}

/// Options of [`HeatGeodesics::with_params`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HeatParams {
    /// Heat time `t = time_factor · h²`, `h` the mean edge length. Default 1 (Crane et al.'s
    /// recommendation); larger values smooth the distance, smaller ones sharpen it and need a
    /// finer mesh.
    pub time_factor: f64,
}

impl Default for HeatParams {
    fn default() -> Self {
        Self { time_factor: 1.0 }
    }
}

/// Per-face geometry for the gradient and divergence.
#[derive(Clone, Copy, Debug)]
struct FaceGeom {
    v: [usize; 3],
    /// `N × e_i / (2A)` for the edge `e_i` opposite corner `i` (counter-clockwise), so
    /// `∇u = Σ u_i g_i`.
    grad: [[f64; 3]; 3],
    /// Edges leaving corner `i`: to the next and to the previous corner.
    edges: [[[f64; 3]; 2]; 3],
    /// Cotangent of the angle at each corner.
    cot: [f64; 3],
}

/// A heat-method distance solver for one mesh: factor once, query many sources.
///
/// ```
/// use lbssd_geometry::{geodesic::HeatGeodesics, shapes};
/// let sphere = shapes::icosphere(4, 1.0);
/// let solver = HeatGeodesics::new(&sphere).unwrap();
/// let d = solver.distances(&[0]).unwrap();
/// // The antipode of vertex 0 is at great-circle distance π.
/// let p = sphere.vertices[0];
/// let anti = (0..sphere.vertices.len())
///     .min_by(|&a, &b| {
///         let dot = |v: [f64; 3]| v[0] * p[0] + v[1] * p[1] + v[2] * p[2];
///         dot(sphere.vertices[a]).total_cmp(&dot(sphere.vertices[b]))
///     })
///     .unwrap();
/// assert!((d[(anti, 0)] - std::f64::consts::PI).abs() < 0.02 * std::f64::consts::PI);
/// ```
#[derive(Debug)]
pub struct HeatGeodesics {
    n: usize,
    faces: Vec<FaceGeom>,
    mass: Vec<f64>,
    heat: SpdFactor,
    poisson: SpdFactor,
    isolated: Vec<u32>,
    /// Connected component of each vertex through the non-degenerate faces (isolated vertices
    /// are their own): heat never crosses between components, so distances across are `+∞`.
    component: Vec<u32>,
    mean_edge: f64,
    time: f64,
}

/// Labels each vertex with the smallest vertex id of its connected component over `faces`.
fn components(n: usize, faces: &[FaceGeom]) -> Vec<u32> {
    fn find(p: &mut [u32], mut x: u32) -> u32 {
        while p[x as usize] != x {
            let up = p[p[x as usize] as usize];
            p[x as usize] = up;
            x = up;
        }
        x
    }
    let mut parent: Vec<u32> = (0..n as u32).collect();
    for f in faces {
        for c in 1..3 {
            let (a, b) = (
                find(&mut parent, f.v[0] as u32),
                find(&mut parent, f.v[c] as u32),
            );
            parent[a.max(b) as usize] = a.min(b);
        }
    }
    (0..n as u32).map(|v| find(&mut parent, v)).collect()
}

impl HeatGeodesics {
    /// Builds the solver with [`HeatParams::default`].
    ///
    /// # Errors
    /// See [`with_params`](Self::with_params).
    pub fn new(mesh: &Mesh) -> Result<Self, GeodesicError> {
        Self::with_params(mesh, &HeatParams::default())
    }

    /// Builds the operators of `mesh` in its own units and factors `M + tL` and `L + εM`.
    ///
    /// Zero-area faces are skipped exactly as [`operators::build_with`] skips them; vertices in
    /// no face of non-zero area get distance `+∞`.
    ///
    /// # Errors
    /// [`GeodesicError::Operators`] (empty mesh, bad indices, NaN coordinates, zero area),
    /// [`GeodesicError::Factor`], [`GeodesicError::BadTimeFactor`];
    /// [`GeodesicError::Interrupted`] (polled before and after each factorisation).
    pub fn with_params(mesh: &Mesh, params: &HeatParams) -> Result<Self, GeodesicError> {
        if !(params.time_factor.is_finite() && params.time_factor > 0.0) {
            return Err(GeodesicError::BadTimeFactor(params.time_factor));
        }
        let ops = operators::build_with(
            mesh,
            &OperatorParams {
                unit_area: false,
                ..Default::default()
            },
        )?;
        let n = mesh.vertices.len();
        let skipped: std::collections::HashSet<usize> =
            ops.degenerate_faces.iter().copied().collect();
        let mut faces = Vec::with_capacity(mesh.faces.len());
        let (mut edge_sum, mut edge_count) = (0.0, 0usize);
        for (fi, f) in mesh.faces.iter().enumerate() {
            if skipped.contains(&fi) {
                continue;
            }
            let v = [f[0] as usize, f[1] as usize, f[2] as usize];
            let p = [
                mesh.vertices[v[0]],
                mesh.vertices[v[1]],
                mesh.vertices[v[2]],
            ];
            let nrm = cross(sub(p[1], p[0]), sub(p[2], p[0]));
            let double_area = norm(nrm);
            if double_area.is_nan() || double_area <= 0.0 {
                continue;
            }
            let unit_n = [
                nrm[0] / double_area,
                nrm[1] / double_area,
                nrm[2] / double_area,
            ];
            let mut grad = [[0.0; 3]; 3];
            let mut edges = [[[0.0; 3]; 2]; 3];
            let mut cot = [0.0; 3];
            for i in 0..3 {
                let (j, k) = ((i + 1) % 3, (i + 2) % 3);
                let e = sub(p[k], p[j]);
                let g = cross(unit_n, e);
                grad[i] = [g[0] / double_area, g[1] / double_area, g[2] / double_area];
                let (a, b) = (sub(p[j], p[i]), sub(p[k], p[i]));
                edges[i] = [a, b];
                cot[i] = dot(a, b) / norm(cross(a, b)).max(f64::MIN_POSITIVE);
                edge_sum += norm(e);
                edge_count += 1;
            }
            faces.push(FaceGeom {
                v,
                grad,
                edges,
                cot,
            });
        }
        // Every interior edge is counted twice; the mean is unaffected to first order, and
        // boundary edges are few.
        let mean_edge = edge_sum / edge_count.max(1) as f64;
        let time = params.time_factor * mean_edge * mean_edge;
        crate::interrupt::check()?;
        let heat = SpdFactor::new(&ops.stiffness, time, &ops.mass)?;
        crate::interrupt::check()?;
        let eps = 1e-8 / ops.original_area;
        let shifted: Vec<f64> = ops.mass.iter().map(|m| eps * m).collect();
        let poisson = SpdFactor::new(&ops.stiffness, 1.0, &shifted)?;
        crate::interrupt::check()?;
        let component = components(n, &faces);
        Ok(Self {
            n,
            component,
            faces,
            mass: ops.mass,
            heat,
            poisson,
            isolated: ops.isolated_vertices,
            mean_edge,
            time,
        })
    }

    /// Number of vertices.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Mean edge length `h` (mesh units).
    pub fn mean_edge_length(&self) -> f64 {
        self.mean_edge
    }

    /// Heat time `t` used (mesh units squared).
    pub fn heat_time(&self) -> f64 {
        self.time
    }

    /// Distances from each source, `#V × sources.len()`: column `j` holds the geodesic distance
    /// (mesh units) of every vertex to `sources[j]`, with `0` at the source and `+∞` at vertices
    /// in no face of non-zero area. Values are clamped at 0 from below (the PDE solution can dip
    /// slightly negative next to the source).
    ///
    /// # Errors
    /// [`GeodesicError::VertexOutOfRange`]; [`GeodesicError::Interrupted`] when
    /// [`crate::interrupt::request`] was called (checked before every batch of [`BATCH`]
    /// sources and after the last, so a Ctrl-C stops a long query within one batch).
    pub fn distances(&self, sources: &[usize]) -> Result<Mat<f64>, GeodesicError> {
        self.distances_with_progress(sources, &mut |_, _| {})
    }

    /// [`distances`](Self::distances), calling `progress(done, total)` after every batch of
    /// [`BATCH`] sources (`done` sources of `total` solved so far).
    ///
    /// # Errors
    /// As [`distances`](Self::distances).
    pub fn distances_with_progress(
        &self,
        sources: &[usize],
        progress: &mut dyn FnMut(usize, usize),
    ) -> Result<Mat<f64>, GeodesicError> {
        if let Some(&vertex) = sources.iter().find(|&&s| s >= self.n) {
            return Err(GeodesicError::VertexOutOfRange { vertex, n: self.n });
        }
        let mut out = Mat::<f64>::zeros(self.n, sources.len());
        for (bi, chunk) in sources.chunks(BATCH).enumerate() {
            crate::interrupt::check()?;
            let block = self.solve_batch(chunk);
            out.as_mut()
                .subcols_mut(bi * BATCH, chunk.len())
                .copy_from(&block);
            progress(bi * BATCH + chunk.len(), sources.len());
        }
        crate::interrupt::check()?;
        Ok(out)
    }

    /// Distances from one source (see [`distances`](Self::distances)).
    ///
    /// # Errors
    /// [`GeodesicError::VertexOutOfRange`].
    pub fn distance_from(&self, source: usize) -> Result<Vec<f64>, GeodesicError> {
        let d = self.distances(&[source])?;
        Ok((0..self.n).map(|i| d[(i, 0)]).collect())
    }

    fn solve_batch(&self, sources: &[usize]) -> Mat<f64> {
        let (n, s) = (self.n, sources.len());
        // 1. Heat flow.
        let mut u = Mat::<f64>::zeros(n, s);
        for (j, &src) in sources.iter().enumerate() {
            u[(src, j)] = 1.0;
        }
        self.heat.solve_unchecked(u.as_mut(), faer::Par::Seq);
        // 2–3. Normalised gradient and its divergence, one source per task.
        let columns: Vec<Vec<f64>> = crate::par::map_range(s, |j| {
            let uj = u.col(j);
            let mut div = vec![0.0; n];
            for f in &self.faces {
                let mut g = [0.0; 3];
                for c in 0..3 {
                    let w = uj[f.v[c]];
                    for (gx, fx) in g.iter_mut().zip(f.grad[c]) {
                        *gx += w * fx;
                    }
                }
                let len = norm(g);
                if len.is_nan() || len <= 0.0 {
                    continue; // flat heat (far from the source at rounding level): no direction
                }
                let x = [-g[0] / len, -g[1] / len, -g[2] / len];
                for c in 0..3 {
                    let (next, prev) = ((c + 1) % 3, (c + 2) % 3);
                    // Edge to `next` is opposite corner `prev`, edge to `prev` opposite `next`.
                    div[f.v[c]] += 0.5
                        * (f.cot[prev] * dot(f.edges[c][0], x)
                            + f.cot[next] * dot(f.edges[c][1], x));
                }
            }
            div
        });
        let mut phi = Mat::from_fn(n, s, |i, j| -columns[j][i]);
        drop(columns);
        self.poisson.solve_unchecked(phi.as_mut(), faer::Par::Seq);
        // 4. Shift so the source is at 0.
        for (j, &src) in sources.iter().enumerate() {
            let base = phi[(src, j)];
            for i in 0..n {
                phi[(i, j)] = (phi[(i, j)] - base).max(0.0);
            }
            for &v in &self.isolated {
                phi[(v as usize, j)] = f64::INFINITY;
            }
            // Other components: unreachable (the Poisson solution there is an arbitrary shift).
            let own = self.component[src];
            for (i, &c) in self.component.iter().enumerate() {
                if c != own {
                    phi[(i, j)] = f64::INFINITY;
                }
            }
        }
        phi
    }

    /// Farthest point sampling with geodesic distance: starts at `first`, then repeatedly adds
    /// the vertex farthest (heat-method distance) from all samples so far; ties go to the lowest
    /// index. Returns the `count` samples in the order picked and, for each, its distance to the
    /// earlier samples when it was picked (`+∞` for the first): a decreasing covering radius.
    ///
    /// Cost: `count` single-source queries.
    ///
    /// # Errors
    /// [`GeodesicError::VertexOutOfRange`] for `first`, [`GeodesicError::TooManySamples`] when
    /// `count > #V`.
    pub fn farthest_point_sampling(
        &self,
        count: usize,
        first: usize,
    ) -> Result<(Vec<usize>, Vec<f64>), GeodesicError> {
        if first >= self.n {
            return Err(GeodesicError::VertexOutOfRange {
                vertex: first,
                n: self.n,
            });
        }
        if count > self.n {
            return Err(GeodesicError::TooManySamples { count, n: self.n });
        }
        let mut samples = Vec::with_capacity(count);
        let mut radii = Vec::with_capacity(count);
        if count == 0 {
            return Ok((samples, radii));
        }
        let mut nearest = vec![f64::INFINITY; self.n];
        let mut next = first;
        let mut radius = f64::INFINITY;
        for _ in 0..count {
            samples.push(next);
            radii.push(radius);
            let d = self.distance_from(next)?;
            for (m, x) in nearest.iter_mut().zip(&d) {
                if x < m {
                    *m = *x;
                }
            }
            for &s in &samples {
                nearest[s] = 0.0; // a sample is never picked twice
            }
            let (idx, r) = argmax_finite(&nearest);
            next = idx;
            radius = r;
        }
        Ok((samples, radii))
    }

    /// Estimates the geodesic diameter by repeated double sweeps: from vertex 0 go to the
    /// farthest vertex `a`, from `a` to the farthest `b`, and repeat from `b` while the distance
    /// grows (at most 4 sweeps). Returns `(a, b, d(a, b))`, a lower bound of the true diameter up
    /// to the heat method's error.
    ///
    /// # Errors
    /// None in practice (the sweep only queries valid vertices); the type is shared with the
    /// other queries.
    pub fn diameter(&self) -> Result<(usize, usize, f64), GeodesicError> {
        let (mut a, _) = argmax_finite(&self.distance_from(0)?);
        let mut best = (a, a, 0.0);
        for _ in 0..4 {
            let (b, len) = argmax_finite(&self.distance_from(a)?);
            if len <= best.2 * (1.0 + 1e-12) {
                break;
            }
            best = (a, b, len);
            a = b;
        }
        Ok(best)
    }

    /// Lumped mass of each vertex, mesh units² (as used by the heat step).
    pub fn mass(&self) -> &[f64] {
        &self.mass
    }
}

/// Index and value of the largest finite entry (lowest index on ties); `(0, 0)` if none.
fn argmax_finite(v: &[f64]) -> (usize, f64) {
    let mut best = (0, f64::NEG_INFINITY);
    for (i, &x) in v.iter().enumerate() {
        if x.is_finite() && x > best.1 {
            best = (i, x);
        }
    }
    if best.1.is_finite() {
        best
    } else {
        (0, 0.0)
    }
}

/// Shortest paths along mesh edges from `source` (Dijkstra, Euclidean edge lengths, mesh units).
/// An *upper bound* of the exact geodesic distance, useful to validate [`HeatGeodesics`];
/// unreachable vertices get `+∞`.
///
/// # Errors
/// [`GeodesicError::VertexOutOfRange`] if `source` or a face index is out of range.
pub fn edge_dijkstra(mesh: &Mesh, source: usize) -> Result<Vec<f64>, GeodesicError> {
    let n = mesh.vertices.len();
    if source >= n {
        return Err(GeodesicError::VertexOutOfRange { vertex: source, n });
    }
    let mut adj: Vec<Vec<(usize, f64)>> = vec![Vec::new(); n];
    for f in &mesh.faces {
        for c in 0..3 {
            let (a, b) = (f[c] as usize, f[(c + 1) % 3] as usize);
            if a >= n || b >= n {
                return Err(GeodesicError::VertexOutOfRange {
                    vertex: a.max(b),
                    n,
                });
            }
            let w = norm(sub(mesh.vertices[a], mesh.vertices[b]));
            adj[a].push((b, w));
            adj[b].push((a, w));
        }
    }
    let mut dist = vec![f64::INFINITY; n];
    dist[source] = 0.0;
    let mut heap = std::collections::BinaryHeap::new();
    heap.push(std::cmp::Reverse((OrdF64(0.0), source)));
    while let Some(std::cmp::Reverse((OrdF64(d), v))) = heap.pop() {
        if d > dist[v] {
            continue;
        }
        for &(w, len) in &adj[v] {
            let nd = d + len;
            if nd < dist[w] {
                dist[w] = nd;
                heap.push(std::cmp::Reverse((OrdF64(nd), w)));
            }
        }
    }
    Ok(dist)
}

/// Total order on the finite, non-negative distances of [`edge_dijkstra`].
#[derive(Clone, Copy, PartialEq)]
struct OrdF64(f64);
impl Eq for OrdF64 {}
impl PartialOrd for OrdF64 {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for OrdF64 {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        self.0.total_cmp(&other.0)
    }
}
