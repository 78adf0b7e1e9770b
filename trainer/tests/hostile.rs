//! Hostile inputs through the real `lbssd` binary: every case must end with its documented exit
//! code and a message naming the file and the problem, never a panic, and must leave no output
//! file and no temporary file behind. Cases accepted on purpose (duplicate vertices, zero-area
//! faces, isolated vertices, disconnected components, a single triangle) must succeed, with a
//! warning where docs/reliability.md says so.

mod common;

use common::{lbssd_in, scratch};

use lbssd_core::SplitMix64;
use lbssd_trainer::formats::mesh::write_ply;
use lbssd_trainer::formats::spec;
use lbssd_trainer::geometry::mesh::Mesh;
use lbssd_trainer::geometry::spectrum::{mesh_checksum, Precision, SpectrumRecord};
use lbssd_trainer::learning::model::TrainedModel;
use lbssd_trainer::learning::nn::{Act, Mlp};
use std::path::{Path, PathBuf};
use std::process::Command;

fn tetra() -> Mesh {
    Mesh {
        vertices: vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.0],
        ],
        faces: vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]],
    }
}

fn off(m: &Mesh) -> String {
    let mut t = format!("OFF\n{} {} 0\n", m.vertices.len(), m.faces.len());
    for p in &m.vertices {
        t += &format!("{} {} {}\n", p[0], p[1], p[2]);
    }
    for f in &m.faces {
        t += &format!("3 {} {} {}\n", f[0], f[1], f[2]);
    }
    t
}

/// A small model of `s` eigenpairs (6 spline bases) in the core format.
fn model(s: usize) -> Vec<u8> {
    TrainedModel {
        eigenpairs: s,
        spline: lbssd_core::SplineTable {
            bases: 6,
            origin: -3.0,
            spacing: 1.0,
        },
        wks_energies: None,
        zscore: None,
        mlp: Mlp::new(&[6, 8, 16], Act::Tanh, 7),
    }
    .to_bytes()
    .unwrap()
}

/// The inputs every case draws from, written into `d`.
fn fixtures(d: &Path) {
    let w = |name: &str, bytes: &[u8]| std::fs::write(d.join(name), bytes).unwrap();
    let t = tetra();
    w("tetra.off", off(&t).as_bytes());
    w("empty.off", b"");
    w("empty.ply", b"");
    w("empty.obj", b"");
    let mut rng = SplitMix64(5);
    let random: Vec<u8> = (0..4096).map(|_| rng.next_u64() as u8).collect();
    w("random.ply", &random);
    w("random.off", &random);
    w("random.lbssd", &random);
    w("random.spec", &random);
    // Headers claiming 10^12 elements.
    w("claims.off", b"OFF\n1000000000000 1000000000000 0\n0 0 0\n");
    w(
        "claims.ply",
        b"ply\nformat binary_little_endian 1.0\nelement vertex 1000000000000\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n\0\0\0\0",
    );
    w(
        "claims_list.ply",
        b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty uchar x\nproperty uchar y\nproperty uchar z\nelement face 1\nproperty list uint int vertex_indices\nend_header\n\0\0\0\x01\0\0\0\x01\0\xff\xff\xff\xff\0\0\0\0",
    );
    w(
        "claims.obj",
        b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 1000000000000\n",
    );
    // Truncation in every section.
    let text = off(&t);
    w("trunc_header.off", &text.as_bytes()[..5]);
    w(
        "trunc_vertices.off",
        &text.as_bytes()[..text.find("0 0 1").unwrap()],
    );
    w("trunc_faces.off", &text.as_bytes()[..text.len() - 4]);
    write_ply(d.join("tetra.ply"), &t, None).unwrap();
    let ply = std::fs::read(d.join("tetra.ply")).unwrap();
    let body = ply.windows(11).position(|x| x == b"end_header\n").unwrap() + 11;
    w("trunc_header.ply", &ply[..body - 20]);
    w("trunc_vertices.ply", &ply[..body + 40]);
    w("trunc_faces.ply", &ply[..ply.len() - 3]);
    // NaN and infinity.
    w("nan.off", b"OFF\n3 1 0\n0 0 0\nnan 1 0\n0 1 0\n3 0 1 2\n");
    w("inf.obj", b"v 0 0 0\nv 1 inf 0\nv 0 1 0\nf 1 2 3\n");
    let mut nan = t.clone();
    nan.vertices[2][1] = f64::NAN;
    write_ply(d.join("nan.ply"), &nan, None).unwrap();
    // Degenerate geometry and topology.
    w("collinear.obj", b"v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n");
    w("points.off", b"OFF\n3 1 0\n0 0 0\n0 0 0\n0 0 0\n3 0 1 2\n");
    let mut dup = t.clone();
    dup.vertices.push([0.0, 0.0, 0.0]);
    dup.faces[0] = [4, 2, 1];
    w("duplicate_vertex.off", off(&dup).as_bytes());
    let mut zero = t.clone();
    zero.faces.push([0, 0, 1]);
    zero.vertices.push([0.5, 0.0, 0.0]);
    zero.faces.push([0, 4, 1]);
    w("zero_area_faces.off", off(&zero).as_bytes());
    let mut iso = t.clone();
    iso.vertices.push([5.0, 5.0, 5.0]);
    w("isolated_vertex.off", off(&iso).as_bytes());
    let mut two = t.clone();
    two.vertices
        .extend(t.vertices.iter().map(|p| [p[0] + 3.0, p[1], p[2]]));
    two.faces.extend(t.faces.iter().map(|f| f.map(|i| i + 4)));
    w("disconnected.off", off(&two).as_bytes());
    w(
        "triangle.off",
        b"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n",
    );
    // Spectra: the tetrahedron's, one for another mesh, and damaged ones.
    let other = lbssd_trainer::geometry::shapes::icosphere(0, 1.0);
    w("other.off", off(&other).as_bytes());
    let spec = |m: &Mesh, k: usize| {
        let ops = lbssd_trainer::geometry::operators::build(m).unwrap();
        let params = lbssd_trainer::geometry::eigen::EigenParams {
            k,
            block_size: 2,
            ..Default::default()
        };
        let s = lbssd_trainer::geometry::eigen::solve(&ops.stiffness, &ops.mass, &params).unwrap();
        SpectrumRecord::new(&s, mesh_checksum(m), ops.area_scale, params.shift)
    };
    let good = spec(&t, 3);
    spec::write(&good, &d.join("tetra.spec"), Precision::F64).unwrap();
    let bytes = good.to_bytes(Precision::F64).unwrap();
    w("empty.spec", b"");
    w("trunc.spec", &bytes[..bytes.len() - 9]);
    let mut nan_rec = good.clone();
    nan_rec.values[1] = f64::NAN;
    w("nan.spec", &nan_rec.to_bytes(Precision::F64).unwrap());
    let mut flipped = bytes.clone();
    flipped[100] ^= 1;
    w("corrupt.spec", &flipped);
    // Models: s = 2 and s = 4 (the tetrahedron's spectrum has k = 3), and one whose spline
    // table claims another m than its first layer takes.
    w("s2.lbssd", &model(2));
    w("s4.lbssd", &model(4));
    let mut m7 = model(2);
    // Payload: bits, s, m as one-byte varints; m is byte 22. Re-sign the payload.
    assert_eq!(m7[22], 6);
    m7[22] = 7;
    let crc = lbssd_core::crc32(&m7[20..]);
    m7[16..20].copy_from_slice(&crc.to_le_bytes());
    w("m7.lbssd", &m7);
    w("empty.lbssd", b"");
    let mut crc_bad = model(2);
    let last = crc_bad.len() - 1;
    crc_bad[last] ^= 0x40;
    w("corrupt.lbssd", &crc_bad);
}

/// One row of the table: arguments (`{d}` is the scratch folder), the exit code, text the
/// message must contain, and the output that must not exist afterwards.
struct Case {
    args: &'static str,
    code: i32,
    stderr: &'static [&'static str],
    output: &'static str,
}

const CASES: &[Case] = &[
    // Meshes: empty files and random bytes.
    Case { args: "spectrum {d}/empty.off -k 2 -o {d}/out.spec", code: 1, stderr: &["empty.off: line 1: missing OFF header"], output: "out.spec" },
    Case { args: "spectrum {d}/empty.ply -k 2 -o {d}/out.spec", code: 1, stderr: &["empty.ply", "no 'end_header' line"], output: "out.spec" },
    Case { args: "spectrum {d}/empty.obj -k 2 -o {d}/out.spec", code: 1, stderr: &["empty.obj", "mesh is empty (0 vertices, 0 faces)"], output: "out.spec" },
    Case { args: "spectrum {d}/random.ply -k 2 -o {d}/out.spec", code: 1, stderr: &["random.ply: line 1: bad header"], output: "out.spec" },
    Case { args: "spectrum {d}/random.off -k 2 -o {d}/out.spec", code: 1, stderr: &["random.off: line 1: bad header: expected OFF"], output: "out.spec" },
    // Headers claiming 10^12 elements: refused before allocating.
    Case { args: "spectrum {d}/claims.off -k 2 -o {d}/out.spec", code: 1, stderr: &["claims.off: line 2: header claims 1000000000000 vertices, but the file can hold at most"], output: "out.spec" },
    Case { args: "spectrum {d}/claims.ply -k 2 -o {d}/out.spec", code: 1, stderr: &["claims.ply: line 3: header claims 1000000000000 vertices"], output: "out.spec" },
    Case { args: "spectrum {d}/claims_list.ply -k 2 -o {d}/out.spec", code: 1, stderr: &["claims_list.ply: byte", "header claims 4294967295 list entries"], output: "out.spec" },
    Case { args: "spectrum {d}/claims.obj -k 2 -o {d}/out.spec", code: 1, stderr: &["claims.obj: line 4: vertex index 1000000000000 is out of range (the mesh has 3 vertices)"], output: "out.spec" },
    // Truncation in the header, the vertices and the faces.
    Case { args: "spectrum {d}/trunc_header.off -k 2 -o {d}/out.spec", code: 1, stderr: &["trunc_header.off: line 2: missing face count"], output: "out.spec" },
    Case { args: "spectrum {d}/trunc_vertices.off -k 2 -o {d}/out.spec", code: 1, stderr: &["trunc_vertices.off: line 2: header claims 4 vertices"], output: "out.spec" },
    Case { args: "spectrum {d}/trunc_faces.off -k 2 -o {d}/out.spec", code: 1, stderr: &["trunc_faces.off: line 2: header claims 4 faces, but the file can hold at most 3"], output: "out.spec" },
    Case { args: "spectrum {d}/trunc_header.ply -k 2 -o {d}/out.spec", code: 1, stderr: &["trunc_header.ply", "no 'end_header' line"], output: "out.spec" },
    Case { args: "spectrum {d}/trunc_vertices.ply -k 2 -o {d}/out.spec", code: 1, stderr: &["trunc_vertices.ply: line 4: header claims 4 vertices"], output: "out.spec" },
    Case { args: "spectrum {d}/trunc_faces.ply -k 2 -o {d}/out.spec", code: 1, stderr: &["trunc_faces.ply: byte 333: header claims 3 list entries, but the file can hold at most 2"], output: "out.spec" },
    // NaN and infinity.
    Case { args: "spectrum {d}/nan.off -k 2 -o {d}/out.spec", code: 1, stderr: &["nan.off: line 4: vertex 1 has a non-finite coordinate"], output: "out.spec" },
    Case { args: "spectrum {d}/inf.obj -k 2 -o {d}/out.spec", code: 1, stderr: &["inf.obj: line 2: vertex 1 has a non-finite coordinate"], output: "out.spec" },
    Case { args: "spectrum {d}/nan.ply -k 2 -o {d}/out.spec", code: 1, stderr: &["nan.ply: byte", "vertex 2 has a non-finite coordinate"], output: "out.spec" },
    // Zero total area: collinear, or all points equal.
    Case { args: "spectrum {d}/collinear.obj -k 2 -o {d}/out.spec", code: 1, stderr: &["collinear.obj: total surface area is 0"], output: "out.spec" },
    Case { args: "spectrum {d}/points.off -k 2 -o {d}/out.spec", code: 1, stderr: &["points.off: total surface area is 0"], output: "out.spec" },
    // k larger than the vertex count: the eigensolver refuses (exit 3), naming the mesh.
    Case { args: "spectrum {d}/triangle.off -k 5 -o {d}/out.spec", code: 3, stderr: &["triangle.off: eigensolver: asked for 5 eigenpairs of a problem of order 3; need 1 ≤ k < n"], output: "out.spec" },
    Case { args: "spectrum {d}/tetra.off -k 0 -o {d}/out.spec", code: 3, stderr: &["tetra.off: eigensolver: asked for 0 eigenpairs"], output: "out.spec" },
    // Spectrum files: empty, random, truncated, corrupted, NaN behind a valid CRC.
    Case { args: "encode --model {d}/s2.lbssd {d}/empty.spec -o {d}/out.codes", code: 1, stderr: &["empty.spec: not a spectrum file (bad magic)"], output: "out.codes" },
    Case { args: "encode --model {d}/s2.lbssd {d}/random.spec -o {d}/out.codes", code: 1, stderr: &["random.spec: not a spectrum file (bad magic)"], output: "out.codes" },
    Case { args: "encode --model {d}/s2.lbssd {d}/trunc.spec -o {d}/out.codes", code: 1, stderr: &["trunc.spec: truncated or oversized: header implies"], output: "out.codes" },
    Case { args: "encode --model {d}/s2.lbssd {d}/corrupt.spec -o {d}/out.codes", code: 1, stderr: &["corrupt.spec: checksum mismatch"], output: "out.codes" },
    Case { args: "encode --model {d}/s2.lbssd {d}/nan.spec -o {d}/out.codes", code: 1, stderr: &["nan.spec: eigenvalue 1 is NaN"], output: "out.codes" },
    // A spectrum of another mesh.
    Case { args: "encode --model {d}/s2.lbssd {d}/other.off --spectrum {d}/tetra.spec -o {d}/out.codes", code: 1, stderr: &["tetra.spec: spectrum is for a different mesh", "4 vertices", "12 vertices"], output: "out.codes" },
    Case { args: "match {d}/other.off {d}/tetra.off --spectrum-a {d}/tetra.spec --model {d}/s2.lbssd -o {d}/out.txt", code: 1, stderr: &["tetra.spec: spectrum is for a different mesh"], output: "out.txt" },
    // Models: for another s (4 > the spectrum's 3), inconsistent m, empty, random, corrupted.
    Case { args: "encode --model {d}/s4.lbssd {d}/tetra.spec -o {d}/out.codes", code: 1, stderr: &["tetra.spec: the model needs 4 eigenpairs, the spectrum has 3"], output: "out.codes" },
    Case { args: "encode --model {d}/s4.lbssd {d}/tetra.off -o {d}/out.codes", code: 3, stderr: &["tetra.off: eigensolver: asked for 4 eigenpairs of a problem of order 4"], output: "out.codes" },
    Case { args: "encode --model {d}/m7.lbssd {d}/tetra.spec -o {d}/out.codes", code: 1, stderr: &["m7.lbssd: invalid model: first layer inputs differ from the input width"], output: "out.codes" },
    Case { args: "encode --model {d}/empty.lbssd {d}/tetra.spec -o {d}/out.codes", code: 1, stderr: &["empty.lbssd: model file truncated: needed 20 bytes, only 0 present"], output: "out.codes" },
    Case { args: "encode --model {d}/random.lbssd {d}/tetra.spec -o {d}/out.codes", code: 1, stderr: &["random.lbssd: not an lbssd model file (bad magic)"], output: "out.codes" },
    Case { args: "encode --model {d}/corrupt.lbssd {d}/tetra.spec -o {d}/out.codes", code: 1, stderr: &["corrupt.lbssd: model file corrupted: CRC-32 stored"], output: "out.codes" },
    Case { args: "inspect {d}/empty.lbssd", code: 1, stderr: &["empty.lbssd: model file truncated"], output: "" },
    Case { args: "inspect {d}/random.lbssd", code: 1, stderr: &["random.lbssd: not an lbssd model file (bad magic)"], output: "" },
    Case { args: "inspect {d}/missing.lbssd", code: 1, stderr: &["missing.lbssd"], output: "" },
    // Geodesics: a source that is not a vertex.
    Case { args: "geodesics {d}/triangle.off -s 7 -o {d}/out.npy", code: 1, stderr: &["triangle.off: vertex 7 is out of range (the mesh has 3 vertices)"], output: "out.npy" },
    // Usage errors (exit 2), checked before anything is written.
    Case { args: "spectrum {d}/tetra.off -k 2", code: 2, stderr: &["nothing to write"], output: "" },
    Case { args: "spectrum", code: 2, stderr: &["Usage"], output: "" },
    Case { args: "encode --model {d}/s2.lbssd {d}/tetra.spec --spectrum {d}/tetra.spec -o {d}/out.codes", code: 2, stderr: &["a precomputed spectrum goes with a mesh input"], output: "out.codes" },
    Case { args: "match {d}/tetra.spec {d}/tetra.spec --model {d}/s2.lbssd -o {d}/out.txt --ply {d}/plys", code: 2, stderr: &["--ply needs mesh inputs"], output: "out.txt" },
    Case { args: "train --data {d} --bits 17 -o {d}/out.lbssd", code: 2, stderr: &["--bits 17"], output: "out.lbssd" },
    Case { args: "eval --data {d} --methods lbssd,nope --out {d}/out", code: 2, stderr: &["--methods: unknown method \"nope\""], output: "out" },
    // Accepted on purpose: the mesh is usable (documented handling), with warnings.
    // Duplicate vertices are distinct vertices (ids preserved): the surface is cut along them.
    Case { args: "spectrum {d}/duplicate_vertex.off -k 2 -o {d}/ok.spec", code: 0, stderr: &[], output: "" },
    Case { args: "spectrum {d}/zero_area_faces.off -k 2 -o {d}/ok.spec", code: 0, stderr: &["2 zero-area faces (skipped by the operator builder)"], output: "" },
    Case { args: "spectrum {d}/isolated_vertex.off -k 2 -o {d}/ok.spec", code: 0, stderr: &["1 unreferenced vertices, kept to preserve vertex ids: 4"], output: "" },
    Case { args: "spectrum {d}/disconnected.off -k 3 -o {d}/ok.spec", code: 0, stderr: &[], output: "" },
    Case { args: "geodesics {d}/disconnected.off -s 0 -o {d}/ok.npy", code: 0, stderr: &[], output: "" },
    Case { args: "spectrum {d}/triangle.off -k 2 -o {d}/ok.spec", code: 0, stderr: &[], output: "" },
    Case { args: "encode --model {d}/s2.lbssd {d}/tetra.off --spectrum {d}/tetra.spec -o {d}/ok.codes", code: 0, stderr: &[], output: "" },
];

fn leftover_temporaries(d: &Path) -> Vec<String> {
    std::fs::read_dir(d)
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".tmp"))
        .collect()
}

#[test]
fn hostile_inputs_give_their_exit_code_and_a_message_naming_the_file() {
    let d = scratch("hostile");
    fixtures(&d);
    let ds = d.to_str().unwrap();
    let mut failures = Vec::new();
    for case in CASES {
        let args: Vec<String> = case
            .args
            .split_whitespace()
            .map(|a| a.replace("{d}", ds))
            .collect();
        let out = Command::new(env!("CARGO_BIN_EXE_lbssd"))
            .args(&args)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        let mut problems = Vec::new();
        if out.status.code() != Some(case.code) {
            problems.push(format!(
                "exit {:?}, expected {}",
                out.status.code(),
                case.code
            ));
        }
        for want in case.stderr {
            if !stderr.contains(want) {
                problems.push(format!("stderr lacks {want:?}"));
            }
        }
        if stderr.contains("panicked") || stderr.contains("RUST_BACKTRACE") {
            problems.push("panicked".into());
        }
        if !case.output.is_empty() && d.join(case.output).exists() {
            problems.push(format!("{} was written", case.output));
        }
        let tmp = leftover_temporaries(&d);
        if !tmp.is_empty() {
            problems.push(format!("temporary files left: {tmp:?}"));
        }
        if !problems.is_empty() {
            failures.push(format!(
                "lbssd {}: {}\n  stderr: {stderr}",
                case.args,
                problems.join("; ")
            ));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// Every file under `d` (recursively), as paths relative to it, sorted.
fn tree(d: &Path) -> Vec<String> {
    fn walk(root: &Path, d: &Path, out: &mut Vec<String>) {
        for e in std::fs::read_dir(d).unwrap().filter_map(|e| e.ok()) {
            let p = e.path();
            let rel = p.strip_prefix(root).unwrap().display().to_string();
            if p.is_dir() {
                out.push(format!("{rel}/"));
                walk(root, &p, out);
            } else {
                out.push(rel);
            }
        }
    }
    let mut out = Vec::new();
    walk(d, d, &mut out);
    out.sort();
    out
}

/// Commands that write several files leave all of them or none: a directory sitting where the
/// last output must go makes the final rename fail, and then the outputs already renamed are
/// undone, files that existed before are back with their old contents, directories the job made
/// are gone, and no temporary or backup file is left.
#[test]
fn multi_file_commands_write_all_their_outputs_or_none() {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("all_or_nothing");
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    std::fs::write(d.join("tetra.off"), off(&tetra())).unwrap();
    std::fs::write(
        d.join("other.off"),
        off(&lbssd_trainer::geometry::shapes::icosphere(0, 1.0)),
    )
    .unwrap();
    std::fs::write(d.join("s2.lbssd"), model(2)).unwrap();
    // `match -o corr.txt --ply plys`: corr.txt and plys/tetra.ply exist, plys/other.ply is a
    // directory (the last of the three outputs).
    std::fs::write(d.join("corr.txt"), b"old correspondence\n").unwrap();
    std::fs::create_dir_all(d.join("plys/other.ply")).unwrap();
    std::fs::write(d.join("plys/tetra.ply"), b"old ply").unwrap();
    let before = tree(&d);
    let (code, stderr) = lbssd_in(
        &d,
        "match {d}/tetra.off {d}/other.off --model {d}/s2.lbssd -o {d}/corr.txt --ply {d}/plys",
    );
    assert_eq!(code, Some(1), "{stderr}");
    assert!(stderr.contains("other.ply"), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert_eq!(
        std::fs::read(d.join("corr.txt")).unwrap(),
        b"old correspondence\n"
    );
    assert_eq!(std::fs::read(d.join("plys/tetra.ply")).unwrap(), b"old ply");
    assert_eq!(tree(&d), before);
    // The first output fails (a directory at -o), after the job made the --ply folder and
    // staged both meshes there: the folder goes again.
    std::fs::create_dir_all(d.join("corr_dir.txt")).unwrap();
    let before = tree(&d);
    let (code, stderr) = lbssd_in(
        &d,
        "match {d}/tetra.off {d}/other.off --model {d}/s2.lbssd -o {d}/corr_dir.txt --ply {d}/new/plys",
    );
    assert_eq!(code, Some(1), "{stderr}");
    assert!(stderr.contains("corr_dir.txt"), "{stderr}");
    assert_eq!(tree(&d), before);
    // Without the obstacles the same command writes all three.
    std::fs::remove_dir_all(d.join("plys/other.ply")).unwrap();
    let (code, stderr) = lbssd_in(
        &d,
        "match {d}/tetra.off {d}/other.off --model {d}/s2.lbssd -o {d}/corr.txt --ply {d}/plys",
    );
    assert_eq!(code, Some(0), "{stderr}");
    assert_eq!(
        std::fs::read_to_string(d.join("corr.txt"))
            .unwrap()
            .lines()
            .count(),
        4
    );
    assert!(d.join("plys/other.ply").is_file());
    assert_ne!(std::fs::read(d.join("plys/tetra.ply")).unwrap(), b"old ply");
    // `spectrum -o X.spec --npz Y.npz` with a directory at Y.npz: no X.spec.
    std::fs::create_dir_all(d.join("busy.npz")).unwrap();
    let before = tree(&d);
    let (code, stderr) = lbssd_in(
        &d,
        "spectrum {d}/tetra.off -k 2 -o {d}/t.spec --npz {d}/busy.npz",
    );
    assert_eq!(code, Some(1), "{stderr}");
    assert!(stderr.contains("busy.npz"), "{stderr}");
    assert_eq!(tree(&d), before);
    // `export-web`: the pack, expected.json and the model go together; a folder where one of
    // them goes is refused (before the training), naming it, with nothing written.
    std::fs::create_dir_all(d.join("web/expected.json")).unwrap();
    let before = tree(&d);
    let (code, stderr) = lbssd_in(&d, "export-web -o {d}/web --quiet");
    assert_eq!(code, Some(1), "{stderr}");
    assert!(stderr.contains("expected.json: is a folder"), "{stderr}");
    assert_eq!(tree(&d), before);
    std::fs::write(d.join("webfile"), b"not a folder").unwrap();
    let before = tree(&d);
    let (code, stderr) = lbssd_in(&d, "export-web -o {d}/webfile --quiet");
    assert_eq!(code, Some(1), "{stderr}");
    assert!(stderr.contains("webfile: is not a folder"), "{stderr}");
    assert_eq!(tree(&d), before);
    // Two inputs with the same stem cannot share one PLY name: refused before any work.
    let (code, stderr) = lbssd_in(
        &d,
        "match {d}/tetra.off {d}/tetra.off --model {d}/s2.lbssd -o {d}/self.txt --ply {d}/plys",
    );
    assert_eq!(code, Some(2), "{stderr}");
    assert!(
        stderr.contains("both shapes would be written to tetra.ply"),
        "{stderr}"
    );
    assert!(!d.join("self.txt").exists());
}
