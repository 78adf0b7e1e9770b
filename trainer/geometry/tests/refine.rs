//! Map refinement and orientation on analytic cases: a shape matched to a re-triangulated copy of
//! itself converges to the identity; a mirrored copy is detected as mirrored, and the
//! reflection-odd descriptors change sign on it (and nowhere else: not under a rigid motion, not
//! when every face is turned inward). The shape is the demo's bumpy sphere, which has no
//! symmetry, so the identity is the only near-isometry. A functional map fitted from descriptors
//! (smooth functions of the coordinates) is the identity on the same shape and starts a
//! refinement that finds the identity map on a re-triangulated copy. With the orientation
//! operators (Ren et al. 2018) in the fit, the joint solve reduces to the closed form when they
//! weigh nothing, lowers the energy otherwise, and tells the identity from the mirror symmetry of
//! a shape that has one, where intrinsic descriptors cannot.

use lbssd_core::SplitMix64;
use lbssd_geometry::eigen::EigenParams;
use lbssd_geometry::mesh::Mesh;
use lbssd_geometry::refine::spectral_ops::{coefficients, combine, orientation_basis};
use lbssd_geometry::refine::{
    check_orientation, fit_descriptor_fmap, fit_energy, fit_fmap_with_operators, map_orientation,
    odd_descriptors, pointwise_from_fmap, zoomout, zoomout_with, FitInputs, FmapFit, Neighbours,
    OddParams, OperatorPair, RefineError, SpectralShape, ZoomOutParams,
};
use lbssd_geometry::shapes::bumpy::bumpy_sphere;
use lbssd_geometry::spectrum::{compute, Computed};
use std::collections::HashMap;

fn spectrum(mesh: &Mesh, k: usize) -> Computed {
    compute(
        mesh,
        &EigenParams {
            k,
            ..EigenParams::default()
        },
    )
    .unwrap()
}

fn shape(c: &Computed) -> SpectralShape<'_> {
    SpectralShape {
        vectors: c.record.vectors.as_ref(),
        mass: &c.operators.mass,
    }
}

/// The same vertices, re-triangulated: every third interior edge whose two faces are still
/// untouched is flipped (the quad's other diagonal), so about a third of the faces change.
fn retriangulate(mesh: &Mesh) -> Mesh {
    let mut edge_faces: HashMap<(u32, u32), Vec<usize>> = HashMap::new();
    for (fi, f) in mesh.faces.iter().enumerate() {
        for (a, b) in [(f[0], f[1]), (f[1], f[2]), (f[2], f[0])] {
            edge_faces.entry((a.min(b), a.max(b))).or_default().push(fi);
        }
    }
    let mut edges: Vec<_> = edge_faces.into_iter().collect();
    edges.sort();
    let mut faces = mesh.faces.clone();
    let mut touched = vec![false; faces.len()];
    for (n, ((a, b), fs)) in edges.into_iter().enumerate() {
        if n % 3 != 0 || fs.len() != 2 || touched[fs[0]] || touched[fs[1]] {
            continue;
        }
        let opposite = |f: [u32; 3]| *f.iter().find(|&&v| v != a && v != b).unwrap();
        let (f, g) = (faces[fs[0]], faces[fs[1]]);
        let (c, d) = (opposite(f), opposite(g));
        // Keep the orientation of f: it runs a → b or b → a.
        let a_to_b = (0..3).any(|i| f[i] == a && f[(i + 1) % 3] == b);
        let (p, q) = if a_to_b { (a, b) } else { (b, a) };
        faces[fs[0]] = [p, d, c];
        faces[fs[1]] = [d, q, c];
        touched[fs[0]] = true;
        touched[fs[1]] = true;
    }
    Mesh {
        vertices: mesh.vertices.clone(),
        faces,
    }
}

/// `x → −x`, with every face's corner order reversed so the faces still point outward.
fn mirrored(mesh: &Mesh) -> Mesh {
    Mesh {
        vertices: mesh.vertices.iter().map(|p| [-p[0], p[1], p[2]]).collect(),
        faces: mesh.faces.iter().map(|f| [f[0], f[2], f[1]]).collect(),
    }
}

/// The identity on vertex ids with a share `wrong` of the vertices sent to random vertices.
fn noisy_identity(n: usize, wrong: f64, seed: u64) -> Vec<u32> {
    let mut rng = SplitMix64(seed);
    (0..n as u32)
        .map(|i| {
            if rng.uniform() < wrong {
                (rng.uniform() * n as f64) as u32 % n as u32
            } else {
                i
            }
        })
        .collect()
}

fn exact_share(map: &[u32]) -> f64 {
    map.iter()
        .enumerate()
        .filter(|(i, &j)| *i == j as usize)
        .count() as f64
        / map.len() as f64
}

/// Share of vertices mapped to themselves or to a neighbour (an edge of `mesh`).
fn within_one_ring(mesh: &Mesh, map: &[u32]) -> f64 {
    let mut ring: Vec<Vec<u32>> = vec![Vec::new(); mesh.vertices.len()];
    for f in &mesh.faces {
        for k in 0..3 {
            ring[f[k] as usize].push(f[(k + 1) % 3]);
            ring[f[k] as usize].push(f[(k + 2) % 3]);
        }
    }
    map.iter()
        .enumerate()
        .filter(|(i, &j)| *i == j as usize || ring[*i].contains(&j))
        .count() as f64
        / map.len() as f64
}

#[test]
fn a_retriangulated_copy_converges_to_the_identity() {
    let a = bumpy_sphere(4);
    let b = retriangulate(&a);
    let changed = a.faces.iter().zip(&b.faces).filter(|(f, g)| f != g).count();
    assert!(changed > a.faces.len() / 5, "{changed} faces changed");
    assert!(check_orientation(&b).is_consistent());
    let (sa, sb) = (spectrum(&a, 60), spectrum(&b, 60));
    let init = noisy_identity(a.vertices.len(), 0.3, 7);
    assert!(exact_share(&init) < 0.75);
    for params in [
        ZoomOutParams {
            k_start: 8,
            k_end: 50,
            step: 3,
            samples: 0,
            ..ZoomOutParams::default()
        },
        // Sampled, with the orthogonal projection.
        ZoomOutParams {
            k_start: 8,
            k_end: 50,
            step: 3,
            samples: 600,
            full_from: 0,
            local_from: 0,
            local_rings: 3,
            polish: 2,
            orthogonal: true,
        },
        // Sampled up to a basis of 29, every vertex from 30 on.
        ZoomOutParams {
            k_start: 8,
            k_end: 50,
            step: 3,
            samples: 600,
            full_from: 30,
            ..ZoomOutParams::default()
        },
        // Every vertex, searching near the previous images from a basis of 30 on.
        ZoomOutParams {
            k_start: 8,
            k_end: 50,
            step: 3,
            samples: 0,
            local_from: 30,
            local_rings: 2,
            ..ZoomOutParams::default()
        },
    ] {
        let nb = Neighbours::from_faces(b.vertices.len(), &b.faces).unwrap();
        let r = zoomout_with(shape(&sa), shape(&sb), &init, &params, None, Some(&nb)).unwrap();
        let (share, ring) = (exact_share(&r.map), within_one_ring(&a, &r.map));
        // Sampled: the last step maps every vertex from a C fitted on 600 of them.
        let floor = if params.samples == 0 || params.full_from > 0 {
            0.97
        } else {
            0.9
        };
        assert!(share > floor, "{params:?}: {share} of the vertices exact");
        assert!(ring > 0.995, "{params:?}: {ring} within one ring");
        assert_eq!(r.fmap.nrows(), 50);
        // The map keeps the orientation: it is no mirror map.
        let o = map_orientation(&a, &b, &r.map);
        assert!(!o.is_mirrored() && o.score() > 0.95, "{o:?}");
    }
}

#[test]
fn the_local_search_runs_only_with_the_adjacency_of_b() {
    let a = bumpy_sphere(3);
    let b = retriangulate(&a);
    let (sa, sb) = (spectrum(&a, 40), spectrum(&b, 40));
    let n = a.vertices.len();
    let init = noisy_identity(n, 0.3, 5);
    let params = ZoomOutParams {
        k_start: 8,
        k_end: 35,
        step: 3,
        local_from: 20,
        local_rings: 1,
        ..ZoomOutParams::default()
    };
    let full = ZoomOutParams {
        local_from: 0,
        ..params
    };
    // Without B's adjacency every step searches all of B.
    let plain = zoomout(shape(&sa), shape(&sb), &init, &params, None).unwrap();
    let everywhere = zoomout(shape(&sa), shape(&sb), &init, &full, None).unwrap();
    assert_eq!(plain.map, everywhere.map);
    let other = Neighbours::from_faces(n - 1, &[[0, 1, 2]]).unwrap();
    let err = zoomout_with(shape(&sa), shape(&sb), &init, &params, None, Some(&other)).unwrap_err();
    assert_eq!(
        err,
        RefineError::Length {
            what: "B's adjacency",
            expected: n,
            found: n - 1
        }
    );
    // With it, from a basis of 20 on: another search, and nearly the same identity map.
    let nb = Neighbours::from_faces(n, &b.faces).unwrap();
    let local = zoomout_with(shape(&sa), shape(&sb), &init, &params, None, Some(&nb)).unwrap();
    assert_ne!(local.map, everywhere.map);
    let (share, full_share) = (exact_share(&local.map), exact_share(&everywhere.map));
    assert!(share > full_share - 0.05, "{share} against {full_share}");
    assert!(within_one_ring(&a, &local.map) > 0.99);
}

#[test]
fn a_mirrored_copy_is_detected_as_mirrored() {
    let a = bumpy_sphere(4);
    let b = mirrored(&a);
    let (ra, rb) = (check_orientation(&a), check_orientation(&b));
    assert!(ra.is_consistent() && rb.is_consistent());
    assert_eq!((ra.sign(), rb.sign()), (1.0, 1.0), "both face outward");
    // Intrinsically the mirror image is the same shape: refinement from a noisy identity finds
    // the identity on ids, which is the reflection, and the orientation test says so.
    let (sa, sb) = (spectrum(&a, 60), spectrum(&b, 60));
    let init = noisy_identity(a.vertices.len(), 0.3, 9);
    let params = ZoomOutParams {
        k_start: 8,
        k_end: 50,
        step: 3,
        samples: 0,
        ..ZoomOutParams::default()
    };
    let r = zoomout(shape(&sa), shape(&sb), &init, &params, None).unwrap();
    assert!(exact_share(&r.map) > 0.97);
    let o = map_orientation(&a, &b, &r.map);
    assert!(o.is_mirrored() && o.score() < -0.95, "{o:?}");
    // The reflection-odd descriptors change sign vertex by vertex.
    let odd = |m: &Mesh, c: &Computed| {
        odd_descriptors(
            m,
            &c.record.values,
            shape(c),
            &check_orientation(m),
            &OddParams::default(),
        )
    };
    let (oa, ob) = (odd(&a, &sa), odd(&b, &sb));
    assert_eq!(oa.ncols(), 6);
    let mut worst = 0.0f64;
    for i in 0..oa.nrows() {
        for c in 0..oa.ncols() {
            worst = worst.max((oa[(i, c)] + ob[(i, c)]).abs());
        }
    }
    assert!(worst < 1e-6, "o_A + o_B up to {worst}");
}

#[test]
fn odd_descriptors_ignore_rigid_motion_and_face_direction() {
    let a = bumpy_sphere(3);
    let sa = spectrum(&a, 50);
    let base = odd_descriptors(
        &a,
        &sa.record.values,
        shape(&sa),
        &check_orientation(&a),
        &OddParams::default(),
    );
    // Each column has unit RMS on the unit-area surface and is not constant.
    for c in 0..base.ncols() {
        let rms = (0..base.nrows())
            .map(|i| sa.operators.mass[i] * base[(i, c)].powi(2))
            .sum::<f64>()
            .sqrt();
        assert!((rms - 1.0).abs() < 1e-9, "column {c}: RMS {rms}");
    }
    // Rotated about z and shifted; and, separately, every face turned inward.
    let (s, co) = 0.7f64.sin_cos();
    let moved = Mesh {
        vertices: a
            .vertices
            .iter()
            .map(|p| [co * p[0] - s * p[1] + 3.0, s * p[0] + co * p[1], p[2] - 1.0])
            .collect(),
        faces: a.faces.clone(),
    };
    let inward = Mesh {
        vertices: a.vertices.clone(),
        faces: a.faces.iter().map(|f| [f[0], f[2], f[1]]).collect(),
    };
    assert_eq!(check_orientation(&inward).sign(), -1.0);
    for m in [&moved, &inward] {
        let c = spectrum(m, 50);
        let o = odd_descriptors(
            m,
            &c.record.values,
            shape(&c),
            &check_orientation(m),
            &OddParams::default(),
        );
        for i in 0..o.nrows() {
            for k in 0..o.ncols() {
                assert!(
                    (o[(i, k)] - base[(i, k)]).abs() < 1e-5,
                    "vertex {i}, column {k}"
                );
            }
        }
    }
}

/// Monomials of degree 1–3 of the vertex coordinates (19 smooth extrinsic functions, equal on
/// any copy with the same vertex positions).
fn monomials(mesh: &Mesh) -> faer::Mat<f64> {
    let mut exps = Vec::new();
    for i in 0..4u32 {
        for j in 0..4u32 {
            for k in 0..4u32 {
                if (1..=3).contains(&(i + j + k)) {
                    exps.push((i, j, k));
                }
            }
        }
    }
    faer::Mat::from_fn(mesh.vertices.len(), exps.len(), |v, c| {
        let p = mesh.vertices[v];
        let (i, j, k) = exps[c];
        p[0].powi(i as i32) * p[1].powi(j as i32) * p[2].powi(k as i32)
    })
}

#[test]
fn a_descriptor_fit_on_the_same_shape_is_the_identity() {
    // Identical shapes and descriptors: C = I has zero energy (the commutativity weights vanish
    // on the diagonal), so it is the minimiser.
    let a = bumpy_sphere(3);
    let sa = spectrum(&a, 30);
    let d = monomials(&a);
    assert_eq!(d.ncols(), 19);
    let w = vec![1.0; d.ncols()];
    for laplacian in [0.0, 0.01, 1.0] {
        let fit = FmapFit { k: 15, laplacian };
        let v = &sa.record.values;
        let c = fit_descriptor_fmap(
            shape(&sa),
            shape(&sa),
            v,
            v,
            d.as_ref(),
            d.as_ref(),
            &w,
            &fit,
        )
        .unwrap();
        let mut worst = 0.0f64;
        for i in 0..15 {
            for j in 0..15 {
                let e = if i == j { 1.0 } else { 0.0 };
                worst = worst.max((c[(i, j)] - e).abs());
            }
        }
        assert!(worst < 1e-6, "μ {laplacian}: |C − I| up to {worst}");
    }
}

#[test]
fn a_descriptor_fit_on_a_retriangulated_copy_recovers_the_identity_map() {
    // Near-isometric copy: separately computed bases (signs, near-degenerate rotations), so C is
    // an orthogonal-looking matrix rather than I; the map it induces, refined, is the identity.
    let a = bumpy_sphere(4);
    let b = retriangulate(&a);
    let (sa, sb) = (spectrum(&a, 60), spectrum(&b, 60));
    let (da, db) = (monomials(&a), monomials(&b));
    let w = vec![1.0; da.ncols()];
    let fit = FmapFit {
        k: 12,
        laplacian: 0.01,
    };
    let (va, vb) = (&sa.record.values, &sb.record.values);
    let c = fit_descriptor_fmap(
        shape(&sa),
        shape(&sb),
        va,
        vb,
        da.as_ref(),
        db.as_ref(),
        &w,
        &fit,
    )
    .unwrap();
    // Cᵀ C ≈ I (the functional map of an isometry between orthonormal bases).
    let mut worst = 0.0f64;
    for i in 0..12 {
        for j in 0..12 {
            let g: f64 = (0..12).map(|r| c[(r, i)] * c[(r, j)]).sum();
            worst = worst.max((g - if i == j { 1.0 } else { 0.0 }).abs());
        }
    }
    assert!(worst < 0.1, "|CᵀC − I| up to {worst}");
    let start = pointwise_from_fmap(shape(&sa), shape(&sb), c.as_ref(), None).unwrap();
    let ring0 = within_one_ring(&a, &start);
    assert!(ring0 > 0.3, "{ring0} of the start within one ring");
    let params = ZoomOutParams {
        k_start: 12,
        k_end: 50,
        step: 3,
        samples: 0,
        ..ZoomOutParams::default()
    };
    let r = zoomout(shape(&sa), shape(&sb), &start, &params, None).unwrap();
    let ring = within_one_ring(&a, &r.map);
    assert!(ring > 0.99, "{ring} of the refined map within one ring");
    assert!(r.energy.is_finite() && r.energy >= 0.0);
    // On the shape itself, from the identity, the final map is its own functional map's map:
    // the energy is zero.
    let ids: Vec<u32> = (0..a.vertices.len() as u32).collect();
    let same = zoomout(shape(&sa), shape(&sa), &ids, &params, None).unwrap();
    assert_eq!(same.map, ids);
    assert!(same.energy < 1e-12, "energy {}", same.energy);
}

#[test]
fn descriptor_fit_inputs_of_the_wrong_size_are_errors() {
    let a = bumpy_sphere(2);
    let sa = spectrum(&a, 20);
    let d = monomials(&a);
    let v = &sa.record.values;
    let w = vec![1.0; d.ncols()];
    let fit = |k| FmapFit { k, laplacian: 0.01 };
    let run = |dd: faer::MatRef<'_, f64>, w: &[f64], f: FmapFit| {
        fit_descriptor_fmap(shape(&sa), shape(&sa), v, v, d.as_ref(), dd, w, &f)
    };
    assert!(matches!(
        run(d.as_ref(), &w, fit(21)),
        Err(RefineError::BasisTooSmall {
            needed: 21,
            have: 20
        })
    ));
    assert!(matches!(
        run(d.subcols(0, 3), &w, fit(10)),
        Err(RefineError::Length { .. })
    ));
    assert!(matches!(
        run(d.as_ref(), &w[1..], fit(10)),
        Err(RefineError::Length { .. })
    ));
    assert!(matches!(
        run(
            d.as_ref(),
            &w,
            FmapFit {
                k: 10,
                laplacian: f64::NAN
            }
        ),
        Err(RefineError::Schedule(_))
    ));
    let c = faer::Mat::<f64>::zeros(10, 9);
    assert!(matches!(
        pointwise_from_fmap(shape(&sa), shape(&sa), c.as_ref(), None),
        Err(RefineError::Length { .. })
    ));
}

/// The orientation operators (fit basis size `k`) of the columns of `d` on a shape, one per
/// column, each weighted `1/√d`.
fn orientation_ops(
    mesh: &Mesh,
    c: &Computed,
    d: faer::MatRef<'_, f64>,
    k: usize,
) -> Vec<faer::Mat<f64>> {
    let basis = orientation_basis(mesh, shape(c), &check_orientation(mesh), k).unwrap();
    let co = coefficients(shape(c), d, k);
    (0..d.ncols())
        .map(|g| combine(&basis, &(0..k).map(|i| co[(i, g)]).collect::<Vec<_>>()))
        .collect()
}

fn pairs<'a>(
    oa: &'a [faer::Mat<f64>],
    ob: &'a [faer::Mat<f64>],
    weight: f64,
) -> Vec<OperatorPair<'a>> {
    oa.iter()
        .zip(ob)
        .map(|(a, b)| OperatorPair {
            a: a.as_ref(),
            b: b.as_ref(),
            weight,
        })
        .collect()
}

#[test]
fn the_joint_fit_without_operators_is_the_closed_form_and_with_them_lowers_its_energy() {
    let a = bumpy_sphere(3);
    let b = lbssd_geometry::shapes::bumpy::bent_copy(&a);
    let (sa, sb) = (spectrum(&a, 30), spectrum(&b, 30));
    let (da, db) = (monomials(&a), monomials(&b));
    let w = vec![1.0 / (da.ncols() as f64).sqrt(); da.ncols()];
    let inputs = FitInputs {
        a: shape(&sa),
        b: shape(&sb),
        values_a: &sa.record.values,
        values_b: &sb.record.values,
        desc_a: da.as_ref(),
        desc_b: db.as_ref(),
        weights: &w,
    };
    let fit = FmapFit {
        k: 14,
        laplacian: 0.1,
    };
    let closed = fit_descriptor_fmap(
        inputs.a,
        inputs.b,
        inputs.values_a,
        inputs.values_b,
        da.as_ref(),
        db.as_ref(),
        &w,
        &fit,
    )
    .unwrap();
    let (oa, ob) = (
        orientation_ops(&a, &sa, da.as_ref(), fit.k),
        orientation_ops(&b, &sb, db.as_ref(), fit.k),
    );
    let max_diff = |x: &faer::Mat<f64>, y: &faer::Mat<f64>| {
        let mut m = 0.0f64;
        for i in 0..fit.k {
            for j in 0..fit.k {
                m = m.max((x[(i, j)] - y[(i, j)]).abs());
            }
        }
        m
    };
    // No terms, or terms of weight 0: the rows decouple and the answer is the closed form's.
    for ops in [Vec::new(), pairs(&oa, &ob, 0.0)] {
        let joint = fit_fmap_with_operators(&inputs, &ops, &fit).unwrap();
        let d = max_diff(&joint, &closed);
        assert!(d < 1e-8, "{} terms: |Δ| up to {d}", ops.len());
    }
    // With the orientation terms: the joint minimiser's energy is below the closed form's
    // answer's (which ignores them), and adding the terms can only raise the minimum.
    let ops = pairs(&oa, &ob, 0.5);
    let joint = fit_fmap_with_operators(&inputs, &ops, &fit).unwrap();
    let e_joint = fit_energy(&inputs, &ops, &fit, joint.as_ref()).unwrap();
    let e_closed = fit_energy(&inputs, &ops, &fit, closed.as_ref()).unwrap();
    let e_plain = fit_energy(&inputs, &[], &fit, closed.as_ref()).unwrap();
    assert!(e_joint < e_closed, "{e_joint} vs {e_closed}");
    assert!(e_joint >= e_plain - 1e-12, "{e_joint} vs {e_plain}");
    // The energy is a quadratic minimised at `joint`: any step away raises it.
    let mut step = joint.clone();
    step[(2, 3)] += 1e-3;
    assert!(fit_energy(&inputs, &ops, &fit, step.as_ref()).unwrap() > e_joint);
    // Operators of the wrong size, negative weights, too large a basis: errors.
    let small = faer::Mat::<f64>::zeros(3, 3);
    let bad = [OperatorPair {
        a: small.as_ref(),
        b: small.as_ref(),
        weight: 1.0,
    }];
    assert!(matches!(
        fit_fmap_with_operators(&inputs, &bad, &fit),
        Err(RefineError::Length { .. })
    ));
    let negative = pairs(&oa, &ob, -1.0);
    assert!(matches!(
        fit_fmap_with_operators(&inputs, &negative, &fit),
        Err(RefineError::Schedule(_))
    ));
    // Nothing to fit (zero weights, no Laplacian term): singular, reported.
    let zero = vec![0.0; w.len()];
    let empty = FitInputs {
        weights: &zero,
        ..inputs
    };
    let flat = FmapFit {
        k: 6,
        laplacian: 0.0,
    };
    assert!(matches!(
        fit_fmap_with_operators(&empty, &[], &flat),
        Err(RefineError::Singular { k: 6, .. })
    ));
    let huge = FmapFit {
        k: lbssd_geometry::refine::MAX_COUPLED_K + 1,
        laplacian: 0.1,
    };
    assert!(matches!(
        fit_fmap_with_operators(&inputs, &[], &huge),
        Err(RefineError::Schedule(_))
    ));
}

/// A bumpy sphere whose two bumps lie in the plane x = 0: the mirror x → −x is an isometry of the
/// mesh (the icosphere's vertex set and faces are symmetric under it), and its only one.
fn symmetric_bumpy() -> Mesh {
    let mut mesh = lbssd_geometry::shapes::icosphere(3, 1.0);
    for p in &mut mesh.vertices {
        let mut r = 1.0;
        for (c, height, width) in [
            ([0.0, 0.0, 1.0], 0.55, 0.35),
            ([0.0, 0.94, -0.34], 0.3, 0.3),
        ] {
            let d2: f64 = (0..3).map(|i| (p[i] - c[i]).powi(2)).sum();
            r += height * (-d2 / (2.0 * width * width)).exp();
        }
        *p = p.map(|x| x * r);
    }
    mesh
}

#[test]
fn the_orientation_term_tells_the_identity_from_the_mirror_symmetry() {
    let a = symmetric_bumpy();
    let n = a.vertices.len();
    // The mirror as a vertex permutation.
    let mirror: Vec<u32> = a
        .vertices
        .iter()
        .map(|p| {
            let q = [-p[0], p[1], p[2]];
            let d = |v: &[f64; 3]| (0..3).map(|i| (v[i] - q[i]).powi(2)).sum::<f64>();
            (0..n)
                .min_by(|&i, &j| d(&a.vertices[i]).total_cmp(&d(&a.vertices[j])))
                .unwrap() as u32
        })
        .collect();
    assert!(mirror.iter().enumerate().any(|(i, &j)| i != j as usize));
    let sa = spectrum(&a, 16);
    let k = 10;
    // Intrinsic descriptors (squared eigenfunctions): the same at a point and at its mirror
    // image, so the descriptor and Laplacian terms cannot tell the two maps apart.
    let d = faer::Mat::from_fn(n, 12, |v, c| sa.record.vectors[(v, c + 1)].powi(2));
    assert!((0..n).all(|v| (d[(v, 3)] - d[(mirror[v] as usize, 3)]).abs() < 1e-6));
    let w = vec![1.0 / 12f64.sqrt(); 12];
    let values = &sa.record.values;
    let inputs = FitInputs {
        a: shape(&sa),
        b: shape(&sa),
        values_a: values,
        values_b: values,
        desc_a: d.as_ref(),
        desc_b: d.as_ref(),
        weights: &w,
    };
    let fit = FmapFit { k, laplacian: 0.1 };
    let o = orientation_ops(&a, &sa, d.as_ref(), k);
    let ops = pairs(&o, &o, 1.0 / 12f64.sqrt());
    // The mirror's functional map C_S = Φᵀ M Π_S Φ.
    let phi = &sa.record.vectors;
    let mass = &sa.operators.mass;
    let cs = faer::Mat::from_fn(k, k, |i, j| {
        (0..n)
            .map(|v| phi[(v, i)] * mass[v] * phi[(mirror[v] as usize, j)])
            .sum::<f64>()
    });
    let id = faer::Mat::<f64>::identity(k, k);
    // Without the operators both maps have (near) zero energy; with them the identity keeps 0
    // and the mirror costs 4 Σ w² = 4 (an even function's orientation operator anticommutes
    // with the mirror: C_S O C_S = −O, so C_S O − O C_S = 2 C_S O).
    let plain = |c: &faer::Mat<f64>| fit_energy(&inputs, &[], &fit, c.as_ref()).unwrap();
    let full = |c: &faer::Mat<f64>| fit_energy(&inputs, &ops, &fit, c.as_ref()).unwrap();
    assert!(
        plain(&id) < 1e-12 && plain(&cs) < 1e-3,
        "{} {}",
        plain(&id),
        plain(&cs)
    );
    assert!(full(&id) < 1e-12);
    assert!((full(&cs) - 4.0).abs() < 0.2, "mirror energy {}", full(&cs));
    // The joint fit finds the identity, whose pointwise map keeps the orientation.
    let c = fit_fmap_with_operators(&inputs, &ops, &fit).unwrap();
    let mut worst = 0.0f64;
    for i in 0..k {
        for j in 0..k {
            worst = worst.max((c[(i, j)] - id[(i, j)]).abs());
        }
    }
    assert!(worst < 1e-4, "|C − I| up to {worst}");
    let map = pointwise_from_fmap(shape(&sa), shape(&sa), c.as_ref(), None).unwrap();
    let o = map_orientation(&a, &a, &map);
    assert!(o.score() > 0.9, "{o:?}");
}
