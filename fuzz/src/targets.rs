//! The fuzz targets. Each takes arbitrary bytes and panics only on a bug (see the crate docs).

use lbssd_core::{Code, Match, Model, SplineTap};
use lbssd_trainer::encoding::codes::Codes;
use lbssd_trainer::geometry::eigen::EigenParams;
use lbssd_trainer::geometry::mesh::{self, Format, LoadedMesh};
use lbssd_trainer::geometry::spectrum::{self, file as spectrum_file, SpectrumRecord};
use lbssd_trainer::learning::model::TrainedModel;
use std::path::Path;

const CRC64: crc::Crc<u64> = crc::Crc::<u64>::new(&crc::CRC_64_XZ);

/// ASCII OFF through `lbssd_trainer::geometry::mesh::parse`, then the operators (and, for tiny meshes, the
/// eigensolver) on whatever it accepts.
pub fn mesh_off(data: &[u8]) {
    mesh_target(data, Format::Off, "fuzz.off");
}

/// Wavefront OBJ, as [`mesh_off`].
pub fn mesh_obj(data: &[u8]) {
    mesh_target(data, Format::Obj, "fuzz.obj");
}

/// PLY (ASCII and both binary encodings), as [`mesh_off`].
pub fn mesh_ply(data: &[u8]) {
    mesh_target(data, Format::Ply, "fuzz.ply");
}

fn mesh_target(data: &[u8], format: Format, name: &str) {
    match mesh::parse(data, format, Path::new(name)) {
        Ok(m) => check_mesh(&m),
        Err(e) => {
            let msg = e.to_string();
            assert!(msg.starts_with(name), "error does not name the file: {msg}");
        }
    }
    // The extension-less path sniffs the format the same way `mesh::read` does.
    if let Some(f) = Format::sniff(data) {
        let _ = mesh::parse(data, f, Path::new("fuzz.bin"));
    }
}

/// What every accepted mesh satisfies, and what the geometry pipeline does with it.
fn check_mesh(m: &LoadedMesh) {
    let (v, f) = (&m.mesh.vertices, &m.mesh.faces);
    assert!(!v.is_empty() && !f.is_empty(), "empty mesh accepted");
    assert!(
        v.iter().flatten().all(|x| x.is_finite()),
        "non-finite coordinate accepted"
    );
    assert!(
        f.iter().flatten().all(|&i| (i as usize) < v.len()),
        "face index out of range accepted"
    );
    let area = m.mesh.area();
    assert!(area > 0.0 && area.is_finite(), "area {area} accepted");
    assert_eq!(
        mesh::MeshReport::analyze(&m.mesh).boundary_edges,
        m.report.boundary_edges
    );
    let _ = m.report.warnings();
    let _ = spectrum::mesh_checksum(&m.mesh);
    // Hostile geometry past the parser: degenerate, duplicate, isolated and non-manifold
    // elements all reach the operator builder; tiny meshes go on to the eigensolver.
    if v.len() > 400 || f.len() > 2000 {
        return;
    }
    let Ok(ops) = lbssd_trainer::geometry::operators::build(&m.mesh) else {
        return;
    };
    assert!(
        ops.mass.iter().all(|x| *x > 0.0 && x.is_finite()),
        "mass must be positive and finite"
    );
    assert!(
        ops.stiffness.data().iter().all(|x| x.is_finite()),
        "stiffness must be finite"
    );
    if v.len() <= 40 && v.len() >= 2 {
        let params = EigenParams {
            k: (v.len() - 1).min(4),
            block_size: 4,
            ..EigenParams::default()
        };
        if let Ok(s) = lbssd_trainer::geometry::eigen::solve(&ops.stiffness, &ops.mass, &params) {
            assert_eq!(s.values.len(), params.k);
            assert!(
                s.values.windows(2).all(|w| w[0] <= w[1]),
                "eigenvalues not ascending"
            );
            assert!(s.vectors.nrows() == v.len() && s.vectors.ncols() == params.k);
        }
    }
}

/// The header of a model file repaired around `data`: magic, a known version, zero flags, the
/// payload length and its CRC-32, so the bytes after the header reach the payload decoder.
pub fn repair_model(data: &[u8]) -> Vec<u8> {
    let mut b = data.to_vec();
    if b.len() < lbssd_core::HEADER_LEN {
        b.resize(lbssd_core::HEADER_LEN, 0);
    }
    b[..8].copy_from_slice(&lbssd_core::MAGIC);
    let version = u16::from_le_bytes([b[8], b[9]]);
    if version == 0 || version > lbssd_core::FORMAT_VERSION {
        b[8..10].copy_from_slice(&lbssd_core::FORMAT_VERSION.to_le_bytes());
    }
    b[10..12].fill(0);
    let payload_len = (b.len() - lbssd_core::HEADER_LEN) as u32;
    b[12..16].copy_from_slice(&payload_len.to_le_bytes());
    let crc = lbssd_core::crc32(&b[lbssd_core::HEADER_LEN..]);
    b[16..20].copy_from_slice(&crc.to_le_bytes());
    b
}

/// `lbssd_core::Model::from_bytes` as given and with the header repaired; an accepted model must
/// re-encode to a model equal to itself (core writer and the trainer's import/export), and must
/// encode finite inputs without error.
pub fn model(data: &[u8]) {
    check_model(data);
    check_model(&repair_model(data));
}

fn check_model(bytes: &[u8]) {
    let m = match Model::from_bytes(bytes) {
        Ok(m) => m,
        Err(e) => {
            let _ = e.to_string();
            return;
        }
    };
    let _ = m.summary().to_string();
    let mut buf = vec![0u8; m.encoded_len()];
    let written = m.write(&mut buf).expect("writing a decoded model");
    assert_eq!(written.len(), buf.len(), "encoded_len disagrees with write");
    let again = Model::from_bytes(&buf).expect("re-reading a written model");
    assert_eq!(again, m, "core write/read round trip changed the model");
    // The trainer's import (`TrainedModel::load`) and export.
    let host = TrainedModel::from_core(&m);
    let exported = host.to_bytes().expect("exporting an imported model");
    let back = Model::from_bytes(&exported).expect("re-reading an exported model");
    let int8 = m
        .layers()
        .iter()
        .any(|l| matches!(l.weights, lbssd_core::Weights::Int8 { .. }));
    if int8 {
        // The host model holds f32 weights: an int8 file comes back dequantised, same shape.
        assert_eq!(
            (back.bits(), back.eigenpairs(), back.layers().len()),
            (m.bits(), m.eigenpairs(), m.layers().len())
        );
    } else {
        assert_eq!(
            back, m,
            "trainer import/export round trip changed the model"
        );
    }
    // Finite inputs of the right shapes always encode.
    let s = m.eigenpairs();
    let eig: Vec<f32> = (0..s).map(|k| k as f32 * 0.37).collect();
    let mut taps = vec![SplineTap::default(); s];
    let mut wks = vec![0.0f32; m.wks_energies() * s];
    let basis = match m.shape_basis(&eig, &mut taps, &mut wks) {
        Ok(b) => b,
        // A WKS block needs a non-constant spectrum (s = 1 gives only λ = 0): documented.
        Err(lbssd_core::Error::DegenerateSpectrum) => return,
        Err(e) => panic!("basis of finite eigenvalues: {e:?}"),
    };
    let rows: Vec<f32> = (0..2 * s)
        .map(|k| ((k * 7919) % 13) as f32 * 0.1 - 0.6)
        .collect();
    encode_any(&m, basis, &rows, 2).expect("encoding finite rows");
}

/// Encodes `n` rows in the model's own width; returns the codes' little-endian bytes.
fn encode_any(
    m: &Model<'_>,
    basis: lbssd_core::ShapeBasis<'_>,
    rows: &[f32],
    n: usize,
) -> Result<Vec<u8>, lbssd_core::Error> {
    fn run<C: Code>(
        m: &Model<'_>,
        basis: lbssd_core::ShapeBasis<'_>,
        rows: &[f32],
        n: usize,
    ) -> Result<Vec<u8>, lbssd_core::Error> {
        let mut out = vec![C::ZERO; n];
        m.encode_rows(basis, rows, &mut out)?;
        let mut bytes = vec![0u8; n * C::BYTES];
        lbssd_core::write_codes(&out, &mut bytes)?;
        Ok(bytes)
    }
    match m.bits() {
        16 => run::<u16>(m, basis, rows, n),
        32 => run::<u32>(m, basis, rows, n),
        64 => run::<u64>(m, basis, rows, n),
        128 => run::<[u64; 2]>(m, basis, rows, n),
        192 => run::<[u64; 3]>(m, basis, rows, n),
        _ => run::<[u64; 4]>(m, basis, rows, n),
    }
}

/// A `.spec` file repaired around `data`: magic, version, known flags, `n`/`k` consistent with
/// the length (the input truncated to fit) and the CRC-64, so mutations reach the value checks.
pub fn repair_spectrum(data: &[u8]) -> Option<Vec<u8>> {
    let overhead = spectrum_file::HEADER_LEN + 8;
    let mut b = data.to_vec();
    if b.len() < overhead + 24 {
        return None;
    }
    b[..8].copy_from_slice(&spectrum_file::MAGIC);
    b[8..12].copy_from_slice(&spectrum_file::VERSION.to_le_bytes());
    let flags = u32::from_le_bytes([b[12], b[13], b[14], b[15]]) & 1;
    b[12..16].copy_from_slice(&flags.to_le_bytes());
    let width = if flags == 1 { 4 } else { 8 };
    let room = b.len() - overhead;
    let k = (u64::from_le_bytes(b[24..32].try_into().ok()?) % 4 + 1) as usize;
    let n = (room / k).checked_sub(16)? / width;
    if n <= k {
        return None;
    }
    b.truncate(overhead + k * (16 + n * width));
    b[16..24].copy_from_slice(&(n as u64).to_le_bytes());
    b[24..32].copy_from_slice(&(k as u64).to_le_bytes());
    let end = b.len() - 8;
    let crc = CRC64.checksum(&b[..end]);
    b[end..].copy_from_slice(&crc.to_le_bytes());
    Some(b)
}

/// `SpectrumRecord::from_bytes` as given and repaired; an accepted record re-serialises to
/// the same bytes.
pub fn spectrum(data: &[u8]) {
    check_spectrum(data);
    if let Some(r) = repair_spectrum(data) {
        check_spectrum(&r);
    }
}

fn check_spectrum(bytes: &[u8]) {
    let path = Path::new("fuzz.spec");
    match SpectrumRecord::from_bytes(bytes, path) {
        Ok(rec) => {
            assert!(rec.k() >= 1 && rec.k() < rec.n(), "k out of range accepted");
            assert_eq!(rec.residuals.len(), rec.k());
            let f32 = bytes[12] & 1 == 1;
            let p = if f32 {
                spectrum_file::Precision::F32
            } else {
                spectrum_file::Precision::F64
            };
            let out = rec.to_bytes(p).expect("serialising a read record");
            assert!(out == bytes, "spectrum round trip changed the bytes");
        }
        Err(e) => {
            let msg = e.to_string();
            assert!(
                msg.starts_with("fuzz.spec"),
                "error does not name the file: {msg}"
            );
        }
    }
}

/// A `.codes` file repaired around `data`: magic, version 1, a supported width, the count that
/// fits the payload (truncated to whole codes) and the CRC-32.
pub fn repair_codes(data: &[u8]) -> Vec<u8> {
    let mut b = data.to_vec();
    if b.len() < 20 {
        b.resize(20, 0);
    }
    b[..8].copy_from_slice(b"LBSSDCOD");
    b[8..10].copy_from_slice(&1u16.to_le_bytes());
    let bits = lbssd_core::SUPPORTED_BITS[usize::from(b[10]) % 6];
    b[10..12].copy_from_slice(&bits.to_le_bytes());
    let size = usize::from(bits) / 8;
    let n = (b.len() - 20) / size;
    b.truncate(20 + n * size);
    b[12..16].copy_from_slice(&(n as u32).to_le_bytes());
    let crc = lbssd_core::crc32(&b[20..]);
    b[16..20].copy_from_slice(&crc.to_le_bytes());
    b
}

/// `Codes::from_bytes` as given and repaired; accepted files round-trip exactly and match
/// against themselves at distance 0.
pub fn codes(data: &[u8]) {
    check_codes(data);
    check_codes(&repair_codes(data));
}

fn check_codes(bytes: &[u8]) {
    let path = Path::new("fuzz.codes");
    match Codes::from_bytes(bytes, path) {
        Ok(c) => {
            assert!(c.to_bytes() == bytes, "codes round trip changed the bytes");
            if !c.is_empty() && c.len() <= 64 {
                let m = c.nearest_in(&c).expect("matching a file against itself");
                assert!(m.iter().all(|m| m.distance == 0));
            }
        }
        Err(e) => {
            let msg = e.to_string();
            assert!(
                msg.starts_with("fuzz.codes"),
                "error does not name the file: {msg}"
            );
        }
    }
}

/// A cursor handing out values from the fuzz input (zeros once it is exhausted).
struct Bytes<'a>(&'a [u8]);

impl Bytes<'_> {
    fn u8(&mut self) -> u8 {
        match self.0.split_first() {
            Some((&b, rest)) => {
                self.0 = rest;
                b
            }
            None => 0,
        }
    }
    fn u16(&mut self) -> u16 {
        u16::from_le_bytes([self.u8(), self.u8()])
    }
    /// A float that is usually ordinary, sometimes extreme, NaN or infinite.
    fn f32(&mut self) -> f32 {
        const SPECIAL: [f32; 12] = [
            0.0,
            -0.0,
            1.0,
            -1.0,
            f32::MAX,
            f32::MIN,
            f32::MIN_POSITIVE,
            1e-40,
            1e30,
            f32::NAN,
            f32::INFINITY,
            f32::NEG_INFINITY,
        ];
        let b = self.u8();
        if b >= 244 {
            SPECIAL[usize::from(b - 244) % SPECIAL.len()]
        } else {
            (f32::from(b) - 122.0) / 37.0
        }
    }
}

/// How far [`encode_depth`] got with an input.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum EncodeDepth {
    /// `Model::new` / `Model::with_wks` refused the parts (an error, as it must be).
    Rejected,
    /// A model was built and round-tripped, but the shape basis was refused.
    Model,
    /// Rows went through the geometry vector, `forward` and the batch encoders.
    Encoded,
}

/// What the model of an [`encode_depth`] input held (for the seed corpus and its test).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct EncodeKind {
    /// Layers with int8 weights.
    pub int8_layers: usize,
    /// Layers in the model.
    pub layers: usize,
    /// WKS energies (0 without a WKS block).
    pub wks_energies: usize,
    /// Vertex rows encoded (0 unless the depth is [`EncodeDepth::Encoded`]).
    pub rows: usize,
}

/// The core's model constructor, encoder and the trainer's encoders with dimensions, weights and
/// inputs taken from the fuzz input: f32 and int8 (format v2) weights, per layer, with or without
/// a WKS input block, mismatched lengths, NaN, huge and negative scales, −128.
pub fn encode(data: &[u8]) {
    let _ = encode_depth(data);
}

/// Input layout (each value read in turn; zeros once the input is exhausted):
/// - `mode`: bit 0 any `bits` (u16) instead of a supported one, bit 1 any `s` (u16), bit 2 any
///   `m` (u16), bit 3 one width of the layer chain off by one, bit 4 a z-score, bit 5 a z-score
///   and geometry buffer off by one, bits 6–7 a length skew in the inputs (1: one eigenvalue too
///   many, 2: one tap or WKS weight too few, 3: one row value too many);
/// - `kind`: bits 0–1 the weights (0 f32, 1 int8, 2–3 a byte per layer chooses), bit 2 a WKS
///   block, bit 3 its energy count any u16 (else 0–11, 0 being invalid), bit 4 keep int8 −128
///   (else it becomes −127), bit 5 scales from the float table (NaN, negative, huge; else
///   `byte / 1024`), bit 6 the skew-2 buffer is the WKS one;
/// - then `bits`, `s`, `m`, the WKS energies, the hidden widths, the spline, each layer's weights
///   (f32 or int8 values then scales), bias and activation, the z-score, the eigenvalues and the
///   rows.
///
/// Returns how far the input got and what its model held.
pub fn encode_depth(data: &[u8]) -> (EncodeDepth, EncodeKind) {
    let mut d = Bytes(data);
    let mode = d.u8();
    let kind = d.u8();
    let bits = if mode & 1 == 0 {
        lbssd_core::SUPPORTED_BITS[usize::from(d.u8()) % 6]
    } else {
        d.u16()
    };
    let s = if mode & 2 == 0 {
        u16::from(d.u8() % 24) + 1
    } else {
        d.u16()
    };
    let m = if mode & 4 == 0 {
        u16::from(d.u8() % 20) + 4
    } else {
        d.u16()
    };
    let wks = if kind & 4 != 0 {
        let energies = if kind & 8 != 0 {
            d.u16()
        } else {
            u16::from(d.u8() % 12)
        };
        Some(lbssd_core::WksBlock { energies })
    } else {
        None
    };
    let energies = wks.map_or(0, |w| usize::from(w.energies));
    let hidden = usize::from(d.u8() % 4);
    let mut widths = vec![usize::from(m) + energies];
    for _ in 0..hidden {
        widths.push(usize::from(d.u8() % 40) + 1);
    }
    widths.push(usize::from(bits));
    if mode & 8 != 0 {
        // A corrupted chain: one width off by one.
        let i = usize::from(d.u8()) % widths.len();
        widths[i] = widths[i].wrapping_add(1);
    }
    let rejected = (EncodeDepth::Rejected, EncodeKind::default());
    // Keep the weight buffers small: a chain this wide cannot be valid anyway.
    if widths.iter().any(|&w| w > 300) {
        let spline = spline(&mut d, m);
        let made =
            lbssd_core::Model::with_wks(bits, s, spline, wks, lbssd_core::Normalization::None, &[]);
        assert!(made.is_err(), "a model without layers was accepted");
        return rejected;
    }
    let spline = spline(&mut d, m);
    let le = |v: &[f32]| -> Vec<u8> { v.iter().flat_map(|x| x.to_le_bytes()).collect() };
    let weights: Vec<(LayerWeights, Vec<u8>, lbssd_core::Activation)> = widths
        .windows(2)
        .map(|w| {
            let int8 = match kind & 3 {
                0 => false,
                1 => true,
                _ => d.u8() & 1 == 1,
            };
            let ws = if int8 {
                let values: Vec<u8> = (0..w[0] * w[1])
                    .map(|_| match d.u8() {
                        0x80 if kind & 16 == 0 => 0x81, // −128 → −127
                        b => b,
                    })
                    .collect();
                let scales: Vec<f32> = (0..w[1])
                    .map(|_| {
                        if kind & 32 != 0 {
                            d.f32()
                        } else {
                            f32::from(d.u8()) / 1024.0
                        }
                    })
                    .collect();
                LayerWeights::Int8 {
                    scales: le(&scales),
                    values,
                }
            } else {
                let ws: Vec<f32> = (0..w[0] * w[1]).map(|_| d.f32()).collect();
                LayerWeights::F32(le(&ws))
            };
            let bs: Vec<f32> = (0..w[1]).map(|_| d.f32()).collect();
            let act = match d.u8() % 3 {
                0 => lbssd_core::Activation::Identity,
                1 => lbssd_core::Activation::Tanh,
                _ => lbssd_core::Activation::Relu,
            };
            (ws, le(&bs), act)
        })
        .collect();
    let layers: Vec<lbssd_core::Layer<'_>> = widths
        .windows(2)
        .zip(&weights)
        .filter_map(|(w, (ws, bs, act))| {
            Some(lbssd_core::Layer {
                inputs: u16::try_from(w[0]).ok()?,
                outputs: u16::try_from(w[1]).ok()?,
                activation: *act,
                weights: match ws {
                    LayerWeights::F32(ws) => lbssd_core::F32Le::new(ws).ok()?.into(),
                    LayerWeights::Int8 { scales, values } => lbssd_core::Weights::Int8 {
                        scales: lbssd_core::F32Le::new(scales).ok()?,
                        values: lbssd_core::model::I8s::new(values),
                    },
                },
                bias: lbssd_core::F32Le::new(bs).ok()?,
            })
        })
        .collect();
    let zscore = if mode & 16 != 0 {
        let n = widths[0] + usize::from(mode & 32 != 0);
        let mean: Vec<f32> = (0..n).map(|_| d.f32()).collect();
        let inv: Vec<f32> = (0..n).map(|_| d.f32()).collect();
        Some((le(&mean), le(&inv)))
    } else {
        None
    };
    let normalization = match &zscore {
        None => lbssd_core::Normalization::None,
        Some((mean, inv)) => match (lbssd_core::F32Le::new(mean), lbssd_core::F32Le::new(inv)) {
            (Ok(mean), Ok(inv_std)) => lbssd_core::Normalization::ZScore { mean, inv_std },
            _ => return rejected,
        },
    };
    let Ok(model) = lbssd_core::Model::with_wks(bits, s, spline, wks, normalization, &layers)
    else {
        return rejected;
    };
    let mut what = EncodeKind {
        int8_layers: model
            .layers()
            .iter()
            .filter(|l| l.weights.is_int8())
            .count(),
        layers: model.layers().len(),
        wks_energies: model.wks_energies(),
        rows: 0,
    };
    // What `Model::with_wks` accepted is what was asked for, and what its validation promises.
    assert_eq!(model.wks(), wks);
    for l in model.layers() {
        if let lbssd_core::Weights::Int8 { scales, values } = l.weights {
            assert!(scales.iter().all(|x| x >= 0.0 && (x * 127.0).is_finite()));
            assert!(values.iter().all(|q| q != i8::MIN));
        }
        assert!(l.weights.iter().all(f32::is_finite), "a non-finite weight");
    }
    // A model that `Model::with_wks` accepts can be written and read back unchanged.
    let mut file = vec![0u8; model.encoded_len()];
    model.write(&mut file).expect("writing a constructed model");
    assert_eq!(Model::from_bytes(&file).expect("reading it back"), model);

    let s = usize::from(s);
    let skew = usize::from(mode >> 6); // 0: right lengths, else off by one somewhere
    let short_wks = skew == 2 && kind & 64 != 0 && wks.is_some();
    let eig: Vec<f32> = (0..s + usize::from(skew == 1)).map(|_| d.f32()).collect();
    let mut taps =
        vec![SplineTap::default(); s.saturating_sub(usize::from(skew == 2 && !short_wks))];
    let mut wks_buf = vec![
        0.0f32;
        model
            .wks_weights_len()
            .saturating_sub(usize::from(short_wks))
    ];
    let basis = match model.shape_basis(&eig, &mut taps, &mut wks_buf) {
        Ok(b) => b,
        Err(_) => return (EncodeDepth::Model, what),
    };
    assert_eq!(basis.taps.len(), s);
    assert_eq!(basis.wks.len(), model.wks_weights_len());
    if wks.is_some() {
        // Each energy's weights are a partition of unity over the eigenvalues it uses.
        for w in basis.wks.chunks_exact(s) {
            assert!(w.iter().all(|x| x.is_finite() && *x >= 0.0), "WKS weight");
            let sum: f32 = w.iter().sum();
            assert!((sum - 1.0).abs() < 1e-3, "WKS weights sum to {sum}");
        }
    }
    let n = usize::from(d.u8() % 6);
    let rows: Vec<f32> = (0..n * s + usize::from(skew == 3))
        .map(|_| d.f32())
        .collect();
    let mut g = vec![0.0f32; usize::from(m).saturating_sub(usize::from(mode & 32 != 0))];
    for row in rows.chunks(s.max(1)) {
        if let Ok(g) = model.geometry_vector(basis.taps, row, &mut g) {
            assert!(
                g.iter().all(|x| x.is_finite()),
                "non-finite geometry vector"
            );
        }
        let mut h = vec![0.0f32; usize::from(bits)];
        let _ = model.forward(basis, row, &mut h);
    }
    let batch = encode_any(&model, basis, &rows, n);
    if let Ok(bytes) = &batch {
        // The batch equals one-at-a-time encoding.
        for (v, row) in rows.chunks_exact(s).enumerate() {
            let one = encode_any(&model, basis, row, 1).expect("a row of a good batch");
            let w = one.len();
            assert!(
                bytes[v * w..(v + 1) * w] == one[..],
                "batch differs from single"
            );
        }
    }
    // The trainer's encoders (eigenvalues as f64, an n × k eigenvector matrix): the per-vertex
    // one agrees bit for bit; the batched one (f32 GEMMs, int8 weights dequantised, so not
    // bit-exact) gives a code per vertex of the model's width.
    let k = s + usize::from(skew == 1);
    let values: Vec<f64> = eig.iter().map(|&x| f64::from(x)).collect();
    let vectors = faer::Mat::from_fn(n, k, |i, j| {
        rows.get(i * s + j).copied().map_or(0.0, f64::from)
    });
    let host = Codes::encode_exact(&file, &values, vectors.as_ref());
    if let (Ok(c), Ok(bytes), 0) = (&host, &batch, skew) {
        assert!(
            c.to_bytes()[20..] == bytes[..],
            "trainer and core encodings differ"
        );
    }
    let batched = lbssd_trainer::encoding::batch::BatchEncoder::from_bytes(&file)
        .expect("a written model decodes")
        .encode(&values, vectors.as_ref());
    if let Ok(c) = batched {
        assert_eq!((c.len(), c.bits()), (n, usize::from(bits)));
    }
    if batch.is_ok() {
        what.rows = n;
        (EncodeDepth::Encoded, what)
    } else {
        (EncodeDepth::Model, what)
    }
}

/// One layer's weight bytes as the fuzz input chose them.
enum LayerWeights {
    F32(Vec<u8>),
    Int8 { scales: Vec<u8>, values: Vec<u8> },
}

/// The spline table: `bases` is `m` (the first layer's inputs), knots from the input.
fn spline(d: &mut Bytes<'_>, m: u16) -> lbssd_core::SplineTable {
    lbssd_core::SplineTable {
        bases: m,
        origin: d.f32() * 10.0,
        spacing: d.f32(),
    }
}

/// The Hamming matchers on codes taken from the fuzz input, each checked against brute force.
pub fn matching(data: &[u8]) {
    let Some((&head, rest)) = data.split_first() else {
        return;
    };
    match head % 6 {
        0 => matching_width::<u16>(head, rest),
        1 => matching_width::<u32>(head, rest),
        2 => matching_width::<u64>(head, rest),
        3 => matching_width::<[u64; 2]>(head, rest),
        4 => matching_width::<[u64; 3]>(head, rest),
        _ => matching_width::<[u64; 4]>(head, rest),
    }
}

fn matching_width<C: Code>(head: u8, rest: &[u8]) {
    let whole = rest.len() / C::BYTES * C::BYTES;
    let mut codes = vec![C::ZERO; whole / C::BYTES];
    let n = lbssd_core::read_codes(&rest[..whole], &mut codes).expect("whole codes");
    assert_eq!(n, codes.len());
    // Writing them back gives the same bytes.
    let mut back = vec![0u8; whole];
    lbssd_core::write_codes(&codes, &mut back).expect("room for the codes");
    assert!(back[..] == rest[..whole], "codes write/read round trip");
    if !rest.len().is_multiple_of(C::BYTES) {
        assert!(lbssd_core::read_codes(rest, &mut codes).is_err());
    }
    let split = (usize::from(head / 6) % (codes.len() + 1)).min(codes.len());
    let (db, queries) = codes.split_at(split);
    if db.is_empty() {
        assert_eq!(
            lbssd_core::nearest(&C::ZERO, db),
            Err(lbssd_core::Error::Empty)
        );
        assert!(lbssd_core::top_k::<C, 3>(&C::ZERO, db).is_err());
        return;
    }
    let brute = |q: &C| -> Match {
        let mut best = Match {
            distance: u32::MAX,
            index: 0,
        };
        for (i, c) in db.iter().enumerate() {
            let d = q.distance(c);
            if d < best.distance {
                best = Match {
                    distance: d,
                    index: i as u32,
                };
            }
        }
        best
    };
    let mut all = vec![Match::default(); queries.len()];
    lbssd_core::nearest_all(queries, db, &mut all).expect("nearest_all");
    let mut wrong = vec![Match::default(); queries.len() + 1];
    assert!(lbssd_core::nearest_all(queries, db, &mut wrong).is_err());
    for (q, got) in queries.iter().zip(&all) {
        let expected = brute(q);
        assert_eq!(lbssd_core::nearest(q, db).expect("nearest"), expected);
        assert_eq!(*got, expected, "nearest_all differs from brute force");
        let top = lbssd_core::top_k::<C, 5>(q, db).expect("top_k");
        assert_eq!(top.len(), db.len().min(5));
        assert_eq!(top[0], expected);
        assert!(top
            .windows(2)
            .all(|w| (w[0].distance, w[0].index) < (w[1].distance, w[1].index)));
        let mut counts = vec![0u32; C::BITS + 1];
        let c = lbssd_core::distance_counts(q, db, &mut counts).expect("counts");
        assert_eq!(c.iter().map(|&x| x as usize).sum::<usize>(), db.len());
        let mut short = vec![0u32; C::BITS];
        assert!(lbssd_core::distance_counts(q, db, &mut short).is_err());
        let target = usize::from(head) % (db.len() + 1);
        match lbssd_core::rank_of(q, db, target) {
            Ok(r) => {
                let dt = q.distance(&db[target]);
                let closer = db.iter().filter(|c| q.distance(c) < dt).count() as u32;
                let ties = db.iter().filter(|c| q.distance(c) == dt).count() as u32 - 1;
                assert_eq!((r.distance, r.closer, r.tied), (dt, closer, ties));
                assert!(r.best() <= r.worst());
            }
            Err(_) => assert_eq!(target, db.len()),
        }
        // Metric laws on a triple.
        let (a, b) = (&db[0], &db[db.len() - 1]);
        assert_eq!(q.distance(a), a.distance(q));
        assert_eq!(q.distance(q), 0);
        assert!(a.distance(b) <= a.distance(q) + q.distance(b));
        assert_eq!(lbssd_core::hamming(q, a), q.distance(a));
    }
    if !queries.is_empty() {
        let mut ba = vec![Match::default(); db.len()];
        lbssd_core::nearest_all(db, queries, &mut ba).expect("reverse nearest_all");
        for (a, b) in lbssd_core::mutual_pairs(&all, &ba) {
            assert_eq!(ba[b as usize].index, a);
            assert_eq!(all[a as usize].index, b);
        }
        // Arbitrary (out-of-range) match lists are skipped, not followed.
        let junk: Vec<Match> = rest
            .iter()
            .map(|&x| Match {
                distance: 0,
                index: u32::from(x) * 1000,
            })
            .collect();
        let _ = lbssd_core::mutual_pairs(&junk, &all).count();
    }
}
