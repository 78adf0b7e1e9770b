//! Invariants of the cotangent stiffness and barycentric mass over several generated meshes, and
//! agreement with libigl's numbers stored in `tests/fixtures/` (see
//! `scripts/make_operator_fixture.py` for how they were produced).

use lbssd_trainer::geometry::mesh::Mesh;
use lbssd_trainer::geometry::operators::{build, build_with, OperatorParams, Operators};
use lbssd_trainer::geometry::shapes;
use std::path::PathBuf;

/// A small deterministic generator (xorshift64*), so tests do not depend on a crate's stream.
struct Rng(u64);
impl Rng {
    fn next_f64(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Uniform in [-1, 1).
    fn sym(&mut self) -> f64 {
        2.0 * self.next_f64() - 1.0
    }
    fn below(&mut self, n: usize) -> usize {
        ((self.next_f64() * n as f64) as usize).min(n - 1)
    }
}

fn jitter(mut mesh: Mesh, amount: f64, seed: u64) -> Mesh {
    let mut rng = Rng(seed);
    for p in &mut mesh.vertices {
        for x in p.iter_mut() {
            *x += amount * rng.sym();
        }
    }
    mesh
}

/// The generated meshes every invariant is checked on: closed and open, regular and irregular
/// (jitter makes obtuse angles, i.e. negative weights), genus 0 and 1.
fn meshes() -> Vec<(&'static str, Mesh)> {
    vec![
        ("icosphere3", shapes::icosphere(3, 1.0)),
        (
            "icosphere2_jittered",
            jitter(shapes::icosphere(2, 2.0), 0.08, 1),
        ),
        ("rectangle", shapes::rectangle(3.0, 2.0, 12, 9)),
        (
            "rectangle_jittered",
            jitter(shapes::rectangle(3.0, 2.0, 12, 9), 0.05, 2),
        ),
        ("torus", shapes::torus(2.0, 0.6, 24, 12)),
        (
            "torus_jittered",
            jitter(shapes::torus(2.0, 0.6, 24, 12), 0.05, 3),
        ),
    ]
}

fn raw() -> OperatorParams {
    OperatorParams {
        unit_area: false,
        ..Default::default()
    }
}

fn entries(ops: &Operators) -> Vec<((usize, usize), f64)> {
    let mut e: Vec<_> = ops
        .stiffness
        .iter()
        .map(|(v, (i, j))| ((i, j), *v))
        .collect();
    e.sort_by_key(|a| a.0);
    e
}

fn max_abs(ops: &Operators) -> f64 {
    ops.stiffness.data().iter().fold(0.0, |m, x| m.max(x.abs()))
}

fn mat_vec(ops: &Operators, x: &[f64]) -> Vec<f64> {
    let mut y = vec![0.0; x.len()];
    for (v, (i, j)) in ops.stiffness.iter() {
        y[i] += v * x[j];
    }
    y
}

/// Max |a − b| over both matrices' entries and the mass, relative to the largest magnitude.
fn max_rel_diff(a: &Operators, b: &Operators) -> f64 {
    let (ea, eb) = (entries(a), entries(b));
    assert_eq!(ea.len(), eb.len(), "sparsity patterns differ");
    let scale = max_abs(a);
    let mut d: f64 = 0.0;
    for (x, y) in ea.iter().zip(&eb) {
        assert_eq!(x.0, y.0, "sparsity patterns differ");
        d = d.max((x.1 - y.1).abs() / scale);
    }
    let mscale = a.mass.iter().fold(0.0f64, |m, x| m.max(*x));
    for (x, y) in a.mass.iter().zip(&b.mass) {
        d = d.max((x - y).abs() / mscale);
    }
    d
}

#[test]
fn stiffness_is_csc_exactly_symmetric_with_zero_row_sums() {
    for (name, mesh) in meshes() {
        let ops = build(&mesh).unwrap();
        assert!(ops.stiffness.is_csc(), "{name}");
        assert!(ops.degenerate_faces.is_empty() && ops.isolated_vertices.is_empty());
        let scale = max_abs(&ops);
        let t = ops.stiffness.transpose_view().to_csc();
        assert_eq!(
            t.indptr().raw_storage(),
            ops.stiffness.indptr().raw_storage()
        );
        assert_eq!(t.indices(), ops.stiffness.indices(), "{name}");
        // Symmetric bit for bit: L_ij and L_ji are the same sum in the same order.
        assert_eq!(t.data(), ops.stiffness.data(), "{name}: asymmetric");
        let ones = vec![1.0; mesh.vertices.len()];
        let worst = mat_vec(&ops, &ones)
            .iter()
            .fold(0.0f64, |m, x| m.max(x.abs()));
        assert!(worst <= 1e-13 * scale, "{name}: |L·1| = {worst}");
        // Every column holds its diagonal entry.
        for j in 0..mesh.vertices.len() {
            assert!(ops.stiffness.get(j, j).is_some(), "{name}: no diagonal {j}");
        }
    }
}

#[test]
fn stiffness_is_positive_semi_definite() {
    // The P1 finite-element stiffness is PSD on any mesh, even with negative cotangent weights.
    let mut rng = Rng(42);
    for (name, mesh) in meshes() {
        let ops = build(&mesh).unwrap();
        for _ in 0..20 {
            let x: Vec<f64> = (0..mesh.vertices.len()).map(|_| rng.sym()).collect();
            let lx = mat_vec(&ops, &x);
            let q: f64 = x.iter().zip(&lx).map(|(a, b)| a * b).sum();
            assert!(q > 0.0, "{name}: xᵀLx = {q}");
        }
    }
}

#[test]
fn mass_is_positive_and_sums_to_one_after_scaling() {
    for (name, mesh) in meshes() {
        let ops = build(&mesh).unwrap();
        assert!(ops.mass.iter().all(|&m| m > 0.0), "{name}");
        let total: f64 = ops.mass.iter().sum();
        assert!((total - 1.0).abs() < 1e-13, "{name}: total mass {total}");
        let expected = 1.0 / ops.original_area.sqrt();
        assert!((ops.area_scale - expected).abs() <= 1e-15 * expected);
        // Without scaling, the mass sums to the area.
        let r = build_with(&mesh, &raw()).unwrap();
        let total_raw: f64 = r.mass.iter().sum();
        assert!((total_raw - r.original_area).abs() < 1e-12 * r.original_area);
        assert_eq!(r.area_scale, 1.0);
    }
    let rect = build_with(&shapes::rectangle(3.0, 2.0, 7, 5), &raw()).unwrap();
    assert!((rect.original_area - 6.0).abs() < 1e-13);
}

#[test]
fn scaling_positions_does_not_change_unit_area_operators() {
    for (name, mesh) in meshes() {
        let base = build(&mesh).unwrap();
        for factor in [1e-3, 1e3] {
            let mut m = mesh.clone();
            for p in &mut m.vertices {
                for x in p.iter_mut() {
                    *x *= factor;
                }
            }
            let scaled = build(&m).unwrap();
            let d = max_rel_diff(&base, &scaled);
            assert!(d < 1e-12, "{name} ×{factor}: rel diff {d}");
            let ratio = base.area_scale / scaled.area_scale;
            assert!((ratio - factor).abs() < 1e-12 * factor, "{name}: {ratio}");
            // Raw operators: L unchanged, M scales with factor².
            let (r0, r1) = (
                build_with(&mesh, &raw()).unwrap(),
                build_with(&m, &raw()).unwrap(),
            );
            for (a, b) in r0.mass.iter().zip(&r1.mass) {
                assert!((b / a - factor * factor).abs() < 1e-12 * factor * factor);
            }
        }
    }
}

#[test]
fn face_order_and_corner_rotation_do_not_matter() {
    let mut rng = Rng(7);
    for (name, mesh) in meshes() {
        let base = build(&mesh).unwrap();
        let mut m = mesh.clone();
        // Fisher–Yates shuffle of the faces, then rotate each face's corners (keeps orientation).
        for i in (1..m.faces.len()).rev() {
            let j = rng.below(i + 1);
            m.faces.swap(i, j);
        }
        for f in &mut m.faces {
            f.rotate_left(rng.below(3));
        }
        // Reversing orientation must not matter either (cotangents are unsigned-area based).
        for f in m.faces.iter_mut().step_by(3) {
            f.swap(0, 1);
        }
        let d = max_rel_diff(&base, &build(&m).unwrap());
        assert!(d < 1e-14, "{name}: rel diff {d}");
    }
}

#[test]
fn dirichlet_energy_of_linear_functions_on_flat_meshes_is_exact() {
    // On a flat mesh a linear function f = a·x + b·y is reproduced exactly by P1 elements, so
    // fᵀ L f = ∫ |∇f|² = (a² + b²)·area and (L f)_i = 0 at every interior vertex.
    let mut mesh = shapes::rectangle(3.0, 2.0, 12, 9);
    let mut rng = Rng(11);
    for (k, p) in mesh.vertices.iter_mut().enumerate() {
        let (i, j) = (k % 13, k / 13);
        if i != 0 && i != 12 && j != 0 && j != 9 {
            p[0] += 0.1 * rng.sym();
            p[1] += 0.07 * rng.sym();
        }
    }
    let ops = build_with(&mesh, &raw()).unwrap();
    let (a, b) = (0.7, -1.3);
    let f: Vec<f64> = mesh.vertices.iter().map(|p| a * p[0] + b * p[1]).collect();
    let lf = mat_vec(&ops, &f);
    let energy: f64 = f.iter().zip(&lf).map(|(x, y)| x * y).sum();
    let exact = (a * a + b * b) * 6.0;
    assert!(
        (energy - exact).abs() < 1e-12 * exact,
        "{energy} vs {exact}"
    );
    for (k, v) in lf.iter().enumerate() {
        let (i, j) = (k % 13, k / 13);
        if i != 0 && i != 12 && j != 0 && j != 9 {
            assert!(v.abs() < 1e-12, "interior vertex {k}: {v}");
        }
    }
}

#[test]
fn sphere_coordinate_functions_are_near_eigenfunctions() {
    // On the unit sphere x, y, z are eigenfunctions with λ = 2; after unit-area scaling λ = 2·4π.
    let mesh = shapes::icosphere(4, 1.0);
    let ops = build(&mesh).unwrap();
    for c in 0..3 {
        let f: Vec<f64> = mesh.vertices.iter().map(|p| p[c]).collect();
        let lf = mat_vec(&ops, &f);
        let num: f64 = f.iter().zip(&lf).map(|(x, y)| x * y).sum();
        let den: f64 = f.iter().zip(&ops.mass).map(|(x, m)| x * x * m).sum();
        let rayleigh = num / den;
        let exact = 2.0 * 4.0 * std::f64::consts::PI;
        assert!(
            (rayleigh - exact).abs() < 0.005 * exact,
            "{rayleigh} vs {exact}"
        );
    }
}

fn fixtures() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures")
}

/// Reads a fixture of `L i j value` / `M i value` lines (see `scripts/make_operator_fixture.py`).
fn read_reference(name: &str) -> (Vec<(usize, usize, f64)>, Vec<f64>) {
    let text = std::fs::read_to_string(fixtures().join(name)).unwrap();
    let (mut l, mut m) = (Vec::new(), Vec::new());
    for line in text.lines().filter(|s| !s.starts_with('#')) {
        let t: Vec<&str> = line.split_whitespace().collect();
        match t[0] {
            "L" => l.push((
                t[1].parse().unwrap(),
                t[2].parse().unwrap(),
                t[3].parse().unwrap(),
            )),
            "M" => {
                assert_eq!(t[1].parse::<usize>().unwrap(), m.len());
                m.push(t[2].parse().unwrap());
            }
            other => panic!("bad fixture line kind {other}"),
        }
    }
    (l, m)
}

#[test]
fn agrees_with_libigl_cotmatrix_and_barycentric_massmatrix() {
    for name in ["operator_grid", "operator_torus"] {
        let mesh = lbssd_trainer::geometry::mesh::read(fixtures().join(format!("{name}.off")))
            .unwrap()
            .mesh;
        let ops = build_with(&mesh, &raw()).unwrap();
        let (reference, mass) = read_reference(&format!("{name}_libigl.txt"));
        // Same pattern: ours has every upper-triangle entry libigl has (and explicit zeros only on
        // the diagonal, which libigl would drop).
        let ours: Vec<((usize, usize), f64)> = entries(&ops)
            .into_iter()
            .filter(|((i, j), v)| i <= j && *v != 0.0)
            .collect();
        assert_eq!(ours.len(), reference.len(), "{name}: nonzero count");
        let scale = max_abs(&ops);
        let mut worst: f64 = 0.0;
        for (((i, j), v), &(ri, rj, rv)) in ours.iter().zip(&reference) {
            assert_eq!((*i, *j), (ri, rj), "{name}: pattern");
            worst = worst.max((v - rv).abs() / scale);
        }
        assert!(worst < 1e-14, "{name}: max rel diff of L {worst}");
        assert!(
            reference.iter().any(|&(i, j, v)| i != j && v > 0.0),
            "fixture has no obtuse weights"
        );
        let mscale = mass.iter().fold(0.0f64, |m, x| m.max(*x));
        let mworst = ops
            .mass
            .iter()
            .zip(&mass)
            .fold(0.0f64, |w, (a, b)| w.max((a - b).abs() / mscale));
        assert!(mworst < 1e-14, "{name}: max rel diff of M {mworst}");
        println!("{name}: max |ΔL|/max|L| = {worst:.2e}, max |ΔM|/max M = {mworst:.2e}");
    }
}
