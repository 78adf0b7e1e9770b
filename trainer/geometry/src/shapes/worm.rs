//! Procedural near-isometric shape families for the default demo and tests: a bumpy closed tube
//! (a "worm") whose centre line bends differently in every pose.
//!
//! Every pose has the same vertices in the same order — vertex `i` of one pose corresponds to
//! vertex `i` of every other (the SCAPE/TOSCA convention) — but the matching is not trivial:
//! - the bending changes the embedding (a tube of radius `r` bent with curvature `κ` stretches by
//!   at most `κr`, kept below 0.25, so poses are near-isometric, not isometric);
//! - each pose draws its own diagonal for every grid quad, so triangulations differ;
//! - each pose jitters every vertex by a fraction of the local edge length.
//!
//! Bumps (Gaussian bulges at fixed, asymmetric places on the surface) break the tube's symmetries
//! so that points are distinguishable intrinsically.

use crate::mesh::Mesh;
use lbssd_core::SplitMix64 as SplitMix;
use std::f64::consts::{PI, TAU};

/// Parameters of the worm family.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WormParams {
    /// Rings along the body (excluding the caps).
    pub rings: usize,
    /// Vertices around each ring.
    pub around: usize,
    /// Rings in each hemispherical cap (excluding the pole).
    pub cap_rings: usize,
    /// Body length (the tube radius is 1).
    pub length: f64,
    /// Largest curvature of the bent centre line (times the radius: the strain bound).
    pub max_curvature: f64,
    /// Vertex jitter as a fraction of the mean edge length.
    pub jitter: f64,
}

impl Default for WormParams {
    /// 60 rings × 24 around + two 5-ring caps: 1,682 vertices; length 12; curvature ≤ 0.25;
    /// jitter 0.1.
    fn default() -> Self {
        WormParams {
            rings: 60,
            around: 24,
            cap_rings: 5,
            length: 12.0,
            max_curvature: 0.25,
            jitter: 0.1,
        }
    }
}

/// Bumps: (position along the body in [0, 1], angle, height, width).
const BUMPS: [(f64, f64, f64, f64); 6] = [
    (0.15, 0.0, 0.45, 0.9),
    (0.30, 2.2, 0.35, 0.7),
    (0.50, 4.0, 0.55, 1.1),
    (0.62, 1.0, 0.30, 0.6),
    (0.80, 3.3, 0.40, 0.8),
    (0.92, 5.4, 0.25, 0.5),
];

/// Number of vertices of a worm with these parameters.
pub fn worm_vertex_count(p: &WormParams) -> usize {
    (p.rings + 2 * p.cap_rings) * p.around + 2
}

/// Pose `pose` of the worm family (pose 0 is straight; others bend with a pose-specific
/// curvature profile), deterministic in `(params, pose, seed)`.
pub fn worm(p: &WormParams, pose: u32, seed: u64) -> Mesh {
    let mut rng = SplitMix(seed ^ (u64::from(pose) + 1).wrapping_mul(0x9e37_79b9_7f4a_7c15));
    // Curvature profile κ(s) = a sin(2π f s / L + φ) + c, scaled so |κ| ≤ max_curvature.
    let (a, f, phase, c) = if pose == 0 {
        (0.0, 1.0, 0.0, 0.0)
    } else {
        (
            rng.uniform() * 2.0 - 1.0,
            0.5 + 1.5 * rng.uniform(),
            TAU * rng.uniform(),
            0.5 * (rng.uniform() * 2.0 - 1.0),
        )
    };
    let norm = (a.abs() + c.abs()).max(1e-12);
    let kappa = |s: f64| p.max_curvature / norm * (a * (TAU * f * s / p.length + phase).sin() + c);
    // Integrate the planar centre line (tangent angle α, position) with fine steps.
    let steps = 4000;
    let ds = p.length / steps as f64;
    let mut line = Vec::with_capacity(steps + 1); // (x, y, α)
    let (mut x, mut y, mut alpha) = (0.0f64, 0.0f64, 0.0f64);
    line.push((x, y, alpha));
    for i in 0..steps {
        let s = (i as f64 + 0.5) * ds;
        alpha += kappa(s) * ds;
        x += alpha.cos() * ds;
        y += alpha.sin() * ds;
        line.push((x, y, alpha));
    }
    let frame = |s: f64| {
        let t = (s / ds).clamp(0.0, steps as f64);
        let i = (t.floor() as usize).min(steps - 1);
        let w = t - i as f64;
        let (x0, y0, a0) = line[i];
        let (x1, y1, a1) = line[i + 1];
        (x0 + w * (x1 - x0), y0 + w * (y1 - y0), a0 + w * (a1 - a0))
    };
    let radius = |u: f64, theta: f64| {
        let mut r = 1.0;
        for (bu, bt, h, wdt) in BUMPS {
            let du = (u - bu) * p.length;
            let dt = ((theta - bt + PI).rem_euclid(TAU)) - PI;
            r += h * (-(du * du + dt * dt) / (2.0 * wdt * wdt)).exp();
        }
        r
    };
    // Surface point at body coordinate s (may be outside [0, L] on the caps) and angle θ, with
    // cap factor `shrink` ∈ [0, 1] on the radius.
    let point = |s: f64, theta: f64, shrink: f64| {
        let sc = s.clamp(0.0, p.length);
        let (cx, cy, al) = frame(sc);
        let (tx, ty) = (al.cos(), al.sin());
        // Straight extension beyond the ends for the caps.
        let (cx, cy) = (cx + (s - sc) * tx, cy + (s - sc) * ty);
        let (nx, ny) = (-ty, tx);
        let r = radius(sc / p.length, theta) * shrink;
        [
            cx + r * theta.cos() * nx,
            cy + r * theta.cos() * ny,
            r * theta.sin(),
        ]
    };
    let mut vertices = Vec::with_capacity(worm_vertex_count(p));
    let n = p.around;
    // Pole at the start, cap rings, body rings, cap rings, pole at the end.
    vertices.push(point(-1.0, 0.0, 0.0));
    let mut ring_params: Vec<(f64, f64)> = Vec::new(); // (s, shrink)
    for k in 1..=p.cap_rings {
        let phi = PI / 2.0 * k as f64 / (p.cap_rings + 1) as f64;
        ring_params.push((-phi.cos(), phi.sin()));
    }
    for k in 0..p.rings {
        ring_params.push((p.length * k as f64 / (p.rings - 1) as f64, 1.0));
    }
    for k in (1..=p.cap_rings).rev() {
        let phi = PI / 2.0 * k as f64 / (p.cap_rings + 1) as f64;
        ring_params.push((p.length + phi.cos(), phi.sin()));
    }
    for &(s, shrink) in &ring_params {
        for j in 0..n {
            vertices.push(point(s, TAU * j as f64 / n as f64, shrink));
        }
    }
    vertices.push(point(p.length + 1.0, 0.0, 0.0));
    let last = vertices.len() as u32 - 1;
    let rings = ring_params.len();
    let id = |ring: usize, j: usize| (1 + ring * n + j % n) as u32;
    let mut faces = Vec::with_capacity(2 * n * rings);
    for j in 0..n {
        faces.push([0, id(0, j + 1), id(0, j)]);
    }
    for ring in 0..rings - 1 {
        for j in 0..n {
            let (a, b, c, d) = (
                id(ring, j),
                id(ring, j + 1),
                id(ring + 1, j + 1),
                id(ring + 1, j),
            );
            // Each pose picks its own diagonal: a different triangulation of the same vertices.
            if rng.next_u64() & 1 == 0 {
                faces.push([a, b, c]);
                faces.push([a, c, d]);
            } else {
                faces.push([a, b, d]);
                faces.push([b, c, d]);
            }
        }
    }
    for j in 0..n {
        faces.push([last, id(rings - 1, j), id(rings - 1, j + 1)]);
    }
    // Jitter: a random offset of `jitter` × the local ring spacing, so sampling differs per pose.
    let h = p.length / (p.rings - 1) as f64;
    for v in vertices.iter_mut() {
        for c in v.iter_mut() {
            *c += p.jitter * h * (rng.uniform() * 2.0 - 1.0) / 3f64.sqrt();
        }
    }
    Mesh { vertices, faces }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn edge_lengths(m: &Mesh) -> std::collections::BTreeMap<(u32, u32), f64> {
        let mut e = std::collections::BTreeMap::new();
        for f in &m.faces {
            for k in 0..3 {
                let (a, b) = (f[k].min(f[(k + 1) % 3]), f[k].max(f[(k + 1) % 3]));
                let (p, q) = (m.vertices[a as usize], m.vertices[b as usize]);
                let d =
                    ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt();
                e.insert((a, b), d);
            }
        }
        e
    }

    #[test]
    fn worm_is_a_closed_manifold_with_consistent_vertex_ids() {
        let p = WormParams::default();
        let a = worm(&p, 0, 1);
        let b = worm(&p, 3, 1);
        assert_eq!(a.vertices.len(), worm_vertex_count(&p));
        assert_eq!(b.vertices.len(), a.vertices.len());
        // Closed: every edge has exactly two faces; Euler characteristic 2.
        let mut count = std::collections::HashMap::new();
        for f in &b.faces {
            for k in 0..3 {
                let (x, y) = (f[k].min(f[(k + 1) % 3]), f[k].max(f[(k + 1) % 3]));
                *count.entry((x, y)).or_insert(0) += 1;
            }
        }
        assert!(count.values().all(|c| *c == 2));
        let chi = b.vertices.len() as i64 - count.len() as i64 + b.faces.len() as i64;
        assert_eq!(chi, 2);
        // Poses differ in embedding and triangulation but are near-isometric: edges shared by
        // both poses keep their length within the strain bound plus the jitter.
        assert_ne!(a.faces, b.faces);
        let (ea, eb) = (edge_lengths(&a), edge_lengths(&b));
        let shared: Vec<f64> = ea
            .iter()
            .filter_map(|(k, la)| eb.get(k).map(|lb| lb / la))
            .collect();
        assert!(shared.len() > ea.len() / 2);
        let mut sorted = shared.clone();
        sorted.sort_by(f64::total_cmp);
        let median = sorted[sorted.len() / 2];
        assert!((median - 1.0).abs() < 0.05, "median edge ratio {median}");
        // The bent pose really bends: its end is far from the straight pose's end.
        let end = |m: &Mesh| m.vertices[m.vertices.len() - 1];
        let (ea, eb) = (end(&a), end(&b));
        assert!(((ea[0] - eb[0]).powi(2) + (ea[1] - eb[1]).powi(2)).sqrt() > 1.0);
        // Deterministic.
        assert_eq!(worm(&p, 3, 1), b);
    }
}
