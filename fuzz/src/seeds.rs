//! The seed corpus: small valid files of every format and a few hostile ones, all generated
//! (procedural shapes, synthetic models and spectra; never the licensed data).

use lbssd_core::SplitMix64;
use lbssd_trainer::encoding::codes::Codes;
use lbssd_trainer::geometry::mesh::Mesh;
use lbssd_trainer::geometry::shapes;
use lbssd_trainer::geometry::spectrum::{Precision, SpectrumRecord};
use lbssd_trainer::learning::model::TrainedModel;
use lbssd_trainer::learning::nn::{Act, Mlp};

/// A named seed input.
pub type Seed = (String, Vec<u8>);

fn s(name: &str, bytes: impl Into<Vec<u8>>) -> Seed {
    (name.to_string(), bytes.into())
}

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

fn off_text(m: &Mesh) -> String {
    let mut t = format!("OFF\n{} {} 0\n", m.vertices.len(), m.faces.len());
    for p in &m.vertices {
        t += &format!("{} {} {}\n", p[0], p[1], p[2]);
    }
    for f in &m.faces {
        t += &format!("3 {} {} {}\n", f[0], f[1], f[2]);
    }
    t
}

fn obj_text(m: &Mesh) -> String {
    let mut t = String::from("# generated\no shape\n");
    for p in &m.vertices {
        t += &format!("v {} {} {}\n", p[0], p[1], p[2]);
    }
    for f in &m.faces {
        t += &format!("f {} {} {}\n", f[0] + 1, f[1] + 1, f[2] + 1);
    }
    t
}

fn ply_ascii(m: &Mesh) -> String {
    let mut t = format!(
        "ply\nformat ascii 1.0\ncomment generated\nelement vertex {}\nproperty float x\nproperty float y\nproperty float z\nelement face {}\nproperty list uchar int vertex_indices\nend_header\n",
        m.vertices.len(),
        m.faces.len()
    );
    for p in &m.vertices {
        t += &format!("{} {} {}\n", p[0], p[1], p[2]);
    }
    for f in &m.faces {
        t += &format!("3 {} {} {}\n", f[0], f[1], f[2]);
    }
    t
}

/// Binary PLY: `double` (or `float`) positions and an optional `uchar` colour, `uchar`/`int`
/// index lists (or `ushort`/`uint`), and an extra `edge` element to be skipped.
fn ply_binary(m: &Mesh, big: bool, float: bool, extra: bool) -> Vec<u8> {
    let fmt = if big {
        "binary_big_endian"
    } else {
        "binary_little_endian"
    };
    let ty = if float { "float" } else { "double" };
    let mut h = format!(
        "ply\nformat {fmt} 1.0\nelement vertex {}\n",
        m.vertices.len()
    );
    for c in ["x", "y", "z"] {
        h += &format!("property {ty} {c}\n");
    }
    if extra {
        h += "property uchar red\n";
    }
    let list = if extra { "ushort uint" } else { "uchar int" };
    h += &format!(
        "element face {}\nproperty list {list} vertex_indices\n",
        m.faces.len()
    );
    if extra {
        h += "element edge 1\nproperty int vertex1\nproperty int vertex2\n";
    }
    h += "end_header\n";
    let mut b = h.into_bytes();
    let put = |b: &mut Vec<u8>, le: &[u8]| {
        let mut x = le.to_vec();
        if big {
            x.reverse();
        }
        b.extend_from_slice(&x);
    };
    for p in &m.vertices {
        for &x in p {
            if float {
                put(&mut b, &(x as f32).to_le_bytes());
            } else {
                put(&mut b, &x.to_le_bytes());
            }
        }
        if extra {
            b.push(200);
        }
    }
    for f in &m.faces {
        if extra {
            put(&mut b, &3u16.to_le_bytes());
        } else {
            b.push(3);
        }
        for &i in f {
            put(&mut b, &i.to_le_bytes());
        }
    }
    if extra {
        put(&mut b, &0i32.to_le_bytes());
        put(&mut b, &1i32.to_le_bytes());
    }
    b
}

/// Hostile meshes as OFF text (the same shapes become OBJ and PLY seeds too).
fn hostile_meshes() -> Vec<(&'static str, Mesh)> {
    let tri = |a: [f64; 3], b: [f64; 3], c: [f64; 3]| Mesh {
        vertices: vec![a, b, c],
        faces: vec![[0, 1, 2]],
    };
    let mut disconnected = tetra();
    let shifted: Vec<[f64; 3]> = tetra()
        .vertices
        .iter()
        .map(|p| [p[0] + 5.0, p[1], p[2]])
        .collect();
    disconnected.vertices.extend(shifted);
    disconnected
        .faces
        .extend(tetra().faces.iter().map(|f| f.map(|i| i + 4)));
    let mut isolated = tetra();
    isolated.vertices.push([9.0, 9.0, 9.0]);
    let mut duplicate = tetra();
    duplicate.vertices.push([0.0, 0.0, 0.0]);
    duplicate.faces.push([4, 1, 2]);
    let mut zero_face = tetra();
    zero_face.faces.push([0, 0, 1]);
    vec![
        (
            "single_triangle",
            tri([0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]),
        ),
        ("collinear", tri([0.0; 3], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0])),
        ("disconnected", disconnected),
        ("isolated_vertex", isolated),
        ("duplicate_vertex", duplicate),
        ("zero_area_face", zero_face),
        ("rectangle", shapes::rectangle(2.0, 1.0, 3, 2)),
        ("icosphere1", shapes::icosphere(1, 1.0)),
        ("torus", shapes::torus(2.0, 0.5, 6, 4)),
    ]
}

/// The seeds of the target called `target` (empty for an unknown name).
pub fn seeds(target: &str) -> Vec<Seed> {
    match target {
        "mesh_off" => mesh_off(),
        "mesh_obj" => mesh_obj(),
        "mesh_ply" => mesh_ply(),
        "model" => models(),
        "spectrum" => spectra(),
        "codes" => codes(),
        "encode" => [random("encode", 12, 600), encode_structured()].concat(),
        "matching" => random("matching", 12, 400),
        _ => Vec::new(),
    }
}

fn mesh_off() -> Vec<Seed> {
    let mut v = vec![
        s("tetra.off", off_text(&tetra())),
        s(
            "quad_comments.off",
            "# a quad\nOFF 4 1 0 # counts on the header line\n0 0 0\n1 0 0\n\n1 1 0\n0 1 0\n4 0 1 2 3 255 0 0\n",
        ),
        s(
            "coff.off",
            "COFF\n3 1 3\n0 0 0 255 0 0 255\n1 0 0 0 255 0 255\n0 1 0 0 0 255 255\n3 0 1 2\n",
        ),
        s("claims_1e12.off", "OFF\n1000000000000 1000000000000 0\n0 0 0\n"),
        s("nan.off", "OFF\n3 1 0\nnan 0 0\n1 0 0\n0 1 0\n3 0 1 2\n"),
        s("truncated.off", "OFF\n4 4 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1"),
    ];
    v.extend(
        hostile_meshes()
            .into_iter()
            .map(|(n, m)| s(&format!("{n}.off"), off_text(&m))),
    );
    v
}

fn mesh_obj() -> Vec<Seed> {
    let mut v = vec![
        s("tetra.obj", obj_text(&tetra())),
        s(
            "corners.obj",
            "mtllib x.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0 1.0\nv 0 1 0 0.5 0.5 0.5\nvt 0 0\nvn 0 0 1\ng quad\ns off\nf 1/1/1 2//1 3/1 4\nf -4 -2 -1\nl 1 2\n",
        ),
        s("claims.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 1000000000000\n"),
        s("inf.obj", "v inf 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"),
    ];
    v.extend(
        hostile_meshes()
            .into_iter()
            .map(|(n, m)| s(&format!("{n}.obj"), obj_text(&m))),
    );
    v
}

fn mesh_ply() -> Vec<Seed> {
    let t = tetra();
    let ico = shapes::icosphere(1, 1.0);
    let mut v = vec![
        s("tetra_ascii.ply", ply_ascii(&t)),
        s("tetra_le.ply", ply_binary(&t, false, false, false)),
        s("tetra_be_extra.ply", ply_binary(&t, true, true, true)),
        s("ico_le_float.ply", ply_binary(&ico, false, true, false)),
        s(
            "claims_1e12.ply",
            "ply\nformat binary_little_endian 1.0\nelement vertex 1000000000000\nproperty float x\nproperty float y\nproperty float z\nelement face 1000000000000\nproperty list uint int vertex_indices\nend_header\n\0\0\0\0",
        ),
    ];
    v.extend(
        hostile_meshes()
            .into_iter()
            .take(6)
            .map(|(n, m)| s(&format!("{n}.ply"), ply_ascii(&m))),
    );
    v
}

/// A small host model exported to bytes.
fn model_bytes(
    bits: usize,
    s: usize,
    m: usize,
    hidden: &[usize],
    zscore: bool,
    seed: u64,
) -> Vec<u8> {
    model_wks(bits, s, m, None, hidden, zscore, seed)
}

/// As [`model_bytes`], with `wks` WKS energies appended to the `m` spline inputs (format v2).
fn model_wks(
    bits: usize,
    s: usize,
    m: usize,
    wks: Option<u16>,
    hidden: &[usize],
    zscore: bool,
    seed: u64,
) -> Vec<u8> {
    let inputs = m + usize::from(wks.unwrap_or(0));
    let mut sizes = vec![inputs];
    sizes.extend_from_slice(hidden);
    sizes.push(bits);
    let mut rng = SplitMix64(seed);
    let model = TrainedModel {
        eigenpairs: s,
        spline: lbssd_core::SplineTable {
            bases: m as u16,
            origin: -3.0,
            spacing: 1.5,
        },
        wks_energies: wks,
        zscore: zscore.then(|| {
            (
                (0..inputs).map(|_| rng.uniform() as f32).collect(),
                (0..inputs).map(|_| 1.0 + rng.uniform() as f32).collect(),
            )
        }),
        mlp: Mlp::new(&sizes, Act::Tanh, seed),
    };
    model.to_bytes().expect("a valid seed model")
}

/// Public so the hostile-input tests can build the same small models.
pub fn model_seed(bits: usize, s: usize) -> Vec<u8> {
    model_bytes(bits, s, 6, &[8], true, bits as u64)
}

/// `f32_model` (a model file) with every layer's weights quantised to int8 (format v2).
fn int8(f32_model: &[u8]) -> Vec<u8> {
    let m = lbssd_core::Model::from_bytes(f32_model).expect("a valid seed model");
    let quantised: Vec<(Vec<u8>, Vec<u8>)> = m
        .layers()
        .iter()
        .map(|l| {
            let w: Vec<f32> = match &l.weights {
                lbssd_core::Weights::F32(w) => w.iter().collect(),
                lbssd_core::Weights::Int8 { .. } => unreachable!("seed models are f32"),
            };
            let inputs = usize::from(l.inputs);
            let mut scales = Vec::new();
            let mut values = Vec::new();
            for row in w.chunks(inputs) {
                let max = row.iter().fold(0.0f32, |a, x| a.max(x.abs()));
                let scale = max / 127.0;
                scales.extend_from_slice(&scale.to_le_bytes());
                values.extend(row.iter().map(|x| {
                    let q = if scale > 0.0 {
                        (x / scale).round()
                    } else {
                        0.0
                    };
                    q.clamp(-127.0, 127.0) as i8 as u8
                }));
            }
            (scales, values)
        })
        .collect();
    let layers: Vec<lbssd_core::Layer<'_>> = m
        .layers()
        .iter()
        .zip(&quantised)
        .map(|(l, (scales, values))| lbssd_core::Layer {
            weights: lbssd_core::Weights::Int8 {
                scales: lbssd_core::F32Le::new(scales).expect("whole f32s"),
                values: lbssd_core::model::I8s::new(values),
            },
            ..*l
        })
        .collect();
    let q = lbssd_core::Model::with_wks(
        m.bits() as u16,
        m.eigenpairs() as u16,
        m.spline(),
        m.wks(),
        *m.normalization(),
        &layers,
    )
    .expect("a valid int8 model");
    let mut out = vec![0u8; q.encoded_len()];
    q.write(&mut out).expect("room for the model");
    out
}

fn models() -> Vec<Seed> {
    vec![
        s(
            "v2_b32_s6_wks4.lbssd",
            model_wks(32, 6, 5, Some(4), &[7], true, 11),
        ),
        s(
            "v2_b64_s8_int8.lbssd",
            int8(&model_bytes(64, 8, 7, &[9], true, 12)),
        ),
        s(
            "v2_b16_s5_wks3_int8.lbssd",
            int8(&model_wks(16, 5, 4, Some(3), &[6], false, 13)),
        ),
        s("b16_s4_m5.lbssd", model_bytes(16, 4, 5, &[], false, 1)),
        s("b32_s6_zscore.lbssd", model_seed(32, 6)),
        s(
            "b64_s8_2hidden.lbssd",
            model_bytes(64, 8, 7, &[9, 5], true, 3),
        ),
        s("b128_s5.lbssd", model_bytes(128, 5, 4, &[3], false, 4)),
        s("b192_s3.lbssd", model_bytes(192, 3, 4, &[2], true, 5)),
        s(
            "b256_s12_3hidden.lbssd",
            model_bytes(256, 12, 6, &[4, 3, 2], false, 6),
        ),
        s(
            "header_only.lbssd",
            model_seed(16, 4)[..lbssd_core::HEADER_LEN].to_vec(),
        ),
    ]
}

/// A synthetic spectrum record (`n × k`, values ascending); not an actual eigenbasis.
pub fn spectrum_seed(n: usize, k: usize, checksum: u64) -> SpectrumRecord {
    let mut rng = SplitMix64(n as u64 * 31 + k as u64);
    SpectrumRecord {
        values: (0..k).map(|j| j as f64 * 2.5).collect(),
        residuals: (0..k).map(|_| 1e-12).collect(),
        vectors: faer::Mat::from_fn(n, k, |_, _| rng.normal()),
        area_scale: 0.75,
        mesh_checksum: checksum,
        shift: -0.01,
        max_residual: 1e-12,
        orthogonality_error: 1e-14,
    }
}

fn spectra() -> Vec<Seed> {
    let b = |n, k, p| {
        spectrum_seed(n, k, 0xfeed)
            .to_bytes(p)
            .expect("seed spectrum")
    };
    vec![
        s("n8_k3_f64.spec", b(8, 3, Precision::F64)),
        s("n8_k3_f32.spec", b(8, 3, Precision::F32)),
        s("n5_k1_f64.spec", b(5, 1, Precision::F64)),
        s("n20_k6_f32.spec", b(20, 6, Precision::F32)),
    ]
}

fn codes() -> Vec<Seed> {
    let mut rng = SplitMix64(99);
    let mut r = || rng.next_u64();
    vec![
        s(
            "b16.codes",
            Codes::B16((0..7).map(|_| r() as u16).collect()).to_bytes(),
        ),
        s(
            "b32.codes",
            Codes::B32((0..5).map(|_| r() as u32).collect()).to_bytes(),
        ),
        s(
            "b64.codes",
            Codes::B64((0..4).map(|_| r()).collect()).to_bytes(),
        ),
        s(
            "b128.codes",
            Codes::B128((0..3).map(|_| [r(), r()]).collect()).to_bytes(),
        ),
        s(
            "b192.codes",
            Codes::B192((0..2).map(|_| [r(), r(), r()]).collect()).to_bytes(),
        ),
        s(
            "b256.codes",
            Codes::B256((0..2).map(|_| [r(), r(), r(), r()]).collect()).to_bytes(),
        ),
        s("empty_b64.codes", Codes::B64(Vec::new()).to_bytes()),
    ]
}

/// `count` pseudo-random inputs of up to `max` bytes (structure comes from the target's reader).
fn random(target: &str, count: usize, max: usize) -> Vec<Seed> {
    let mut rng = SplitMix64(target.len() as u64 * 1_000_003);
    (0..count)
        .map(|i| {
            let len = 1 + rng.below(max);
            let mut b: Vec<u8> = (0..len).map(|_| rng.next_u64() as u8).collect();
            // Half the seeds take the well-formed path of `encode` (mode 0: supported width,
            // small s and m, right lengths).
            if i % 2 == 0 {
                b[0] = 0;
            }
            s(&format!("random{i:02}.bin"), b)
        })
        .collect()
}

/// Inputs of the `encode` target that build an accepted model and encode rows with it, two of
/// each kind: int8 weights, int8 and f32 layers mixed, a WKS block with f32 weights, and a WKS
/// block with int8 weights (the first found by a fixed-seed search over random inputs with the
/// `kind` byte set, so regenerating gives the same files).
pub fn encode_structured() -> Vec<Seed> {
    use crate::targets::{encode_depth, EncodeDepth};
    // (name, kind byte, wanted: int8 layers (0 none, 1 all, 2 some but not all), WKS block)
    let kinds: [(&str, u8, u8, bool); 4] = [
        ("int8", 0b0000_0001, 1, false),
        ("mixed", 0b0000_0010, 2, false),
        ("wks_f32", 0b0000_0100, 0, true),
        ("wks_int8", 0b0000_0101, 1, true),
    ];
    let mut rng = SplitMix64(0x1b55d_e4c0de);
    let mut out = Vec::new();
    for (name, kind, int8, wks) in kinds {
        let mut found = 0;
        for _ in 0..200_000 {
            let len = 24 + rng.below(400);
            let mut b: Vec<u8> = (0..len).map(|_| rng.next_u64() as u8).collect();
            // Supported width, small s, m, E; a z-score half the time; right lengths.
            b[0] = if found == 0 { 0 } else { 16 };
            b[1] = kind;
            let (depth, what) = encode_depth(&b);
            let has_int8 = match what.int8_layers {
                0 => 0,
                n if n == what.layers => 1,
                _ => 2,
            };
            if depth == EncodeDepth::Encoded
                && what.rows > 0
                && has_int8 == int8
                && (what.wks_energies > 0) == wks
            {
                out.push(s(&format!("{name}{found}.bin"), b));
                found += 1;
                if found == 2 {
                    break;
                }
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::targets::{encode_depth, EncodeDepth};

    /// The `encode` corpus reaches the encoder with int8 layers (all and some), with a WKS block
    /// on f32 and on int8 weights, and with vertex rows.
    #[test]
    fn encode_seeds_cover_int8_and_wks_models() {
        let seeds = encode_structured();
        assert_eq!(seeds.len(), 8, "two seeds of each kind");
        let mut int8_all = false;
        let mut mixed = false;
        let mut wks_f32 = false;
        let mut wks_int8 = false;
        for (name, bytes) in &seeds {
            let (depth, what) = encode_depth(bytes);
            assert_eq!(depth, EncodeDepth::Encoded, "{name}");
            assert!(what.rows > 0, "{name}");
            let all = what.int8_layers == what.layers;
            int8_all |= all && what.wks_energies == 0;
            mixed |= what.int8_layers > 0 && !all;
            wks_f32 |= what.wks_energies > 0 && what.int8_layers == 0;
            wks_int8 |= what.wks_energies > 0 && all;
        }
        assert!(int8_all && mixed && wks_f32 && wks_int8);
    }
}
