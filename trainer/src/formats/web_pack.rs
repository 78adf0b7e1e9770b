//! The web pack (`.lbssdweb`): two or more shapes, their spectra and a model in one binary file
//! for the browser demo (`web/index.html`). The format only: what the demo packs is
//! `crate::evaluation::web_demo`'s.
//!
//! # Layout (version 1, all integers little-endian)
//! | offset | size | field |
//! |---|---|---|
//! | 0 | 8 | magic `LBSSDWEB` |
//! | 8 | 2 | format version `u16` ([`VERSION`]) |
//! | 10 | 2 | flags `u16`, must be 0 (reserved) |
//! | 12 | 4 | section count `u32` |
//! | 16 | 16 × count | section table: per section `tag` (4 ASCII bytes), `offset` `u32` (from the file start, a multiple of 8), `length` `u32` (bytes), CRC-32 (ISO-HDLC, the zlib CRC) `u32` of the section's bytes |
//! | … | | the sections, in table order, each at its offset; zero padding between them |
//!
//! Sections ([`tag`]):
//! - `META` (exactly one): UTF-8 JSON object describing the pack (title, notes, provenance).
//! - `MODL` (exactly one): a `.lbssd` model file (see `lbssd_core::model`).
//! - `SHAP` (one or more, in order; the demo matches shape 0 against shape 1):
//!   `n` vertices `u32`, `f` faces `u32`, `s` eigenpairs `u32`, name length `u32` (bytes), the
//!   UTF-8 name zero-padded to a multiple of 4, then `n × 3` `f32` positions (x, y, z; the mesh's
//!   own units), `f × 3` `u32` vertex indices (triangles), `s` `f32` eigenvalues (unit-area shape,
//!   ascending), `n × s` `f32` eigenvector entries row-major (vertex `v`'s row at `v·s`;
//!   M-orthonormal on the unit-area shape). Every array starts 4-byte aligned, so a reader can
//!   view them in place.
//! - `GTRU` (optional, at most one): the ground truth, `n₀` `u32`: for each vertex of shape 0 the
//!   corresponding vertex of shape 1.
//!
//! Readers reject unknown versions, non-zero flags, sections that overlap the table or the file
//! end, misaligned offsets, CRC mismatches, and missing or repeated required sections; unknown
//! tags are skipped (they may be added without a version change).

use crate::geometry::mesh::Mesh;
use lbssd_core::crc32;

/// The 8 bytes every web pack starts with.
pub const MAGIC: [u8; 8] = *b"LBSSDWEB";
/// The format version this build writes and reads.
pub const VERSION: u16 = 1;
/// Bytes before the section table.
pub const HEADER_LEN: usize = 16;
/// Bytes per section-table entry.
pub const ENTRY_LEN: usize = 16;
/// Alignment of every section's offset.
pub const SECTION_ALIGN: usize = 8;

/// Section tags.
pub mod tag {
    /// JSON metadata.
    pub const META: [u8; 4] = *b"META";
    /// The model file.
    pub const MODEL: [u8; 4] = *b"MODL";
    /// One shape with its spectrum.
    pub const SHAPE: [u8; 4] = *b"SHAP";
    /// Ground-truth correspondence from shape 0 to shape 1.
    pub const GROUND_TRUTH: [u8; 4] = *b"GTRU";
}

/// Why a pack could not be written or read.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WebPackError {
    /// The bytes do not start with [`MAGIC`].
    #[error("not an lbssd web pack (bad magic)")]
    BadMagic,
    /// A version this build does not read.
    #[error("unsupported web pack version {0} (this build reads {VERSION})")]
    UnsupportedVersion(u16),
    /// The header, table or a section does not fit in the file, or is malformed.
    #[error("malformed web pack: {0}")]
    Malformed(&'static str),
    /// A section's CRC-32 does not match its bytes.
    #[error("web pack section {index} ({tag}) is corrupted: CRC-32 mismatch")]
    Checksum {
        /// Section index in the table.
        index: usize,
        /// Its tag as text.
        tag: String,
    },
    /// Data to write is inconsistent (sizes that do not agree, sizes beyond `u32`).
    #[error("cannot write web pack: {0}")]
    Invalid(&'static str),
}

/// One shape of a pack: mesh and spectrum in `f32`.
#[derive(Clone, Debug, PartialEq)]
pub struct PackShape {
    /// A short human-readable name.
    pub name: String,
    /// Vertex positions, `n`, in the mesh's own units.
    pub positions: Vec<[f32; 3]>,
    /// Triangles, `f`, 0-based vertex indices.
    pub faces: Vec<[u32; 3]>,
    /// The first `s` eigenvalues of the unit-area shape, ascending.
    pub eigenvalues: Vec<f32>,
    /// `n × s` eigenvector entries, row-major (vertex `v`'s row at `v·s`), M-orthonormal.
    pub rows: Vec<f32>,
}

impl PackShape {
    /// The shape of `mesh` with its first `s` eigenpairs (`values` ascending, `vectors` `n × k`
    /// with `k ≥ s`, column `j` for `values[j]`), rounded to `f32`.
    ///
    /// # Errors
    /// [`WebPackError::Invalid`] when `s` exceeds the eigenpairs given or the vector rows differ
    /// from the vertex count.
    pub fn from_spectrum(
        name: &str,
        mesh: &Mesh,
        values: &[f64],
        vectors: faer::MatRef<'_, f64>,
        s: usize,
    ) -> Result<Self, WebPackError> {
        let n = mesh.vertices.len();
        if s == 0 || s > values.len() || s > vectors.ncols() {
            return Err(WebPackError::Invalid("s exceeds the eigenpairs given"));
        }
        if vectors.nrows() != n {
            return Err(WebPackError::Invalid(
                "eigenvector rows differ from the vertex count",
            ));
        }
        let mut rows = Vec::with_capacity(n * s);
        for v in 0..n {
            rows.extend((0..s).map(|j| vectors[(v, j)] as f32));
        }
        Ok(Self {
            name: name.to_owned(),
            positions: mesh
                .vertices
                .iter()
                .map(|p| [p[0] as f32, p[1] as f32, p[2] as f32])
                .collect(),
            faces: mesh.faces.clone(),
            eigenvalues: values[..s].iter().map(|&l| l as f32).collect(),
            rows,
        })
    }

    fn section(&self) -> Result<Vec<u8>, WebPackError> {
        let n = self.positions.len();
        let s = self.eigenvalues.len();
        if self.rows.len() != n * s {
            return Err(WebPackError::Invalid("rows are not vertices × eigenpairs"));
        }
        if self.faces.iter().flatten().any(|&i| i as usize >= n) {
            return Err(WebPackError::Invalid("a face index is out of range"));
        }
        let u = |x: usize| u32::try_from(x).map_err(|_| WebPackError::Invalid("size beyond u32"));
        let mut out = Vec::new();
        for x in [n, self.faces.len(), s, self.name.len()] {
            out.extend(u(x)?.to_le_bytes());
        }
        out.extend(self.name.as_bytes());
        out.resize(out.len().next_multiple_of(4), 0);
        out.extend(
            self.positions
                .iter()
                .flatten()
                .flat_map(|x| x.to_le_bytes()),
        );
        out.extend(self.faces.iter().flatten().flat_map(|x| x.to_le_bytes()));
        out.extend(self.eigenvalues.iter().flat_map(|x| x.to_le_bytes()));
        out.extend(self.rows.iter().flat_map(|x| x.to_le_bytes()));
        Ok(out)
    }

    fn parse(b: &[u8]) -> Result<Self, WebPackError> {
        let bad = WebPackError::Malformed("shape section too short");
        let word = |i: usize| -> Result<u32, WebPackError> {
            let w = b.get(4 * i..4 * i + 4).ok_or(bad.clone())?;
            Ok(u32::from_le_bytes([w[0], w[1], w[2], w[3]]))
        };
        let (n, f, s, name_len) = (
            word(0)? as usize,
            word(1)? as usize,
            word(2)? as usize,
            word(3)? as usize,
        );
        let name = b.get(16..16 + name_len).ok_or(bad.clone())?;
        let name = std::str::from_utf8(name)
            .map_err(|_| WebPackError::Malformed("shape name is not UTF-8"))?
            .to_owned();
        let mut at = 16 + name_len.next_multiple_of(4);
        let mut take = |count: usize| -> Result<Vec<[u8; 4]>, WebPackError> {
            let bytes = b.get(at..at + 4 * count).ok_or(bad.clone())?;
            at += 4 * count;
            Ok(bytes
                .chunks_exact(4)
                .map(|c| [c[0], c[1], c[2], c[3]])
                .collect())
        };
        let pos = take(3 * n)?;
        let faces = take(3 * f)?;
        let eig = take(s)?;
        let rows = take(n * s)?;
        if at != b.len() {
            return Err(WebPackError::Malformed("bytes after a shape's rows"));
        }
        let f32s = |v: Vec<[u8; 4]>| v.into_iter().map(f32::from_le_bytes).collect::<Vec<_>>();
        let p = f32s(pos);
        let fi: Vec<u32> = faces.into_iter().map(u32::from_le_bytes).collect();
        if fi.iter().any(|&i| i as usize >= n) {
            return Err(WebPackError::Malformed("a face index is out of range"));
        }
        Ok(Self {
            name,
            positions: p.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect(),
            faces: fi.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect(),
            eigenvalues: f32s(eig),
            rows: f32s(rows),
        })
    }
}

/// A whole pack in memory.
#[derive(Clone, Debug, PartialEq)]
pub struct WebPack {
    /// The `META` section: a JSON object (the caller is responsible for valid JSON).
    pub meta_json: String,
    /// The `MODL` section: a `.lbssd` model file.
    pub model: Vec<u8>,
    /// The `SHAP` sections, in order (at least one).
    pub shapes: Vec<PackShape>,
    /// The `GTRU` section: for each vertex of shape 0 its vertex in shape 1.
    pub ground_truth: Option<Vec<u32>>,
}

impl WebPack {
    /// Serialises the pack (layout in the module docs).
    ///
    /// # Errors
    /// [`WebPackError::Invalid`] for no shapes, inconsistent sizes, a ground truth whose length
    /// is not shape 0's vertex count or that points past shape 1, or sizes beyond `u32`.
    pub fn to_bytes(&self) -> Result<Vec<u8>, WebPackError> {
        if self.shapes.is_empty() {
            return Err(WebPackError::Invalid("a pack needs at least one shape"));
        }
        let mut sections: Vec<([u8; 4], Vec<u8>)> = vec![
            (tag::META, self.meta_json.as_bytes().to_vec()),
            (tag::MODEL, self.model.clone()),
        ];
        for shape in &self.shapes {
            sections.push((tag::SHAPE, shape.section()?));
        }
        if let Some(gt) = &self.ground_truth {
            let n0 = self.shapes[0].positions.len();
            let n1 = self.shapes.get(1).map_or(0, |s| s.positions.len());
            if gt.len() != n0 || gt.iter().any(|&j| j as usize >= n1) {
                return Err(WebPackError::Invalid(
                    "ground truth must map every vertex of shape 0 into shape 1",
                ));
            }
            sections.push((
                tag::GROUND_TRUTH,
                gt.iter().flat_map(|x| x.to_le_bytes()).collect(),
            ));
        }
        let u = |x: usize| u32::try_from(x).map_err(|_| WebPackError::Invalid("size beyond u32"));
        let mut out = Vec::new();
        out.extend(MAGIC);
        out.extend(VERSION.to_le_bytes());
        out.extend(0u16.to_le_bytes());
        out.extend(u(sections.len())?.to_le_bytes());
        let mut offset = (HEADER_LEN + ENTRY_LEN * sections.len()).next_multiple_of(SECTION_ALIGN);
        for (t, body) in &sections {
            out.extend(t);
            out.extend(u(offset)?.to_le_bytes());
            out.extend(u(body.len())?.to_le_bytes());
            out.extend(crc32(body).to_le_bytes());
            offset = (offset + body.len()).next_multiple_of(SECTION_ALIGN);
        }
        for (_, body) in &sections {
            out.resize(out.len().next_multiple_of(SECTION_ALIGN), 0);
            out.extend(body);
        }
        Ok(out)
    }

    /// Parses and checks a pack (see the module docs for what is rejected).
    ///
    /// # Errors
    /// [`WebPackError::BadMagic`], [`WebPackError::UnsupportedVersion`],
    /// [`WebPackError::Malformed`], [`WebPackError::Checksum`].
    pub fn from_bytes(b: &[u8]) -> Result<Self, WebPackError> {
        if b.get(..8) != Some(&MAGIC[..]) {
            return Err(WebPackError::BadMagic);
        }
        let short = WebPackError::Malformed("file too short for its header or table");
        let word = |at: usize| -> Result<u32, WebPackError> {
            let w = b.get(at..at + 4).ok_or(short.clone())?;
            Ok(u32::from_le_bytes([w[0], w[1], w[2], w[3]]))
        };
        let version = u16::from_le_bytes([b[8], *b.get(9).ok_or(short.clone())?]);
        if version != VERSION {
            return Err(WebPackError::UnsupportedVersion(version));
        }
        if b.get(10..12) != Some(&[0, 0][..]) {
            return Err(WebPackError::Malformed("reserved flags are not zero"));
        }
        let count = word(12)? as usize;
        let table_end = HEADER_LEN + ENTRY_LEN * count;
        if table_end > b.len() {
            return Err(short);
        }
        let (mut meta, mut model, mut shapes, mut gt) = (None, None, Vec::new(), None);
        for index in 0..count {
            let e = HEADER_LEN + ENTRY_LEN * index;
            let t: [u8; 4] = [b[e], b[e + 1], b[e + 2], b[e + 3]];
            let (off, len, crc) = (word(e + 4)? as usize, word(e + 8)? as usize, word(e + 12)?);
            if off % SECTION_ALIGN != 0 || off < table_end {
                return Err(WebPackError::Malformed("misaligned or overlapping section"));
            }
            let body = b
                .get(off..off + len)
                .ok_or(WebPackError::Malformed("section past the end of the file"))?;
            if crc32(body) != crc {
                return Err(WebPackError::Checksum {
                    index,
                    tag: String::from_utf8_lossy(&t).into_owned(),
                });
            }
            let dup = WebPackError::Malformed("a single-instance section is repeated");
            match t {
                tag::META => {
                    let text = std::str::from_utf8(body)
                        .map_err(|_| WebPackError::Malformed("META is not UTF-8"))?;
                    if meta.replace(text.to_owned()).is_some() {
                        return Err(dup);
                    }
                }
                tag::MODEL => {
                    let previous = model.replace(body.to_vec());
                    if previous.is_some() {
                        return Err(dup);
                    }
                }
                tag::SHAPE => shapes.push(PackShape::parse(body)?),
                tag::GROUND_TRUTH => {
                    if body.len() % 4 != 0 {
                        return Err(WebPackError::Malformed(
                            "GTRU length is not a multiple of 4",
                        ));
                    }
                    let v = body
                        .chunks_exact(4)
                        .map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                        .collect();
                    if gt.replace(v).is_some() {
                        return Err(dup);
                    }
                }
                _ => {} // unknown sections are skipped
            }
        }
        if shapes.is_empty() {
            return Err(WebPackError::Malformed("no SHAP section"));
        }
        Ok(Self {
            meta_json: meta.ok_or(WebPackError::Malformed("no META section"))?,
            model: model.ok_or(WebPackError::Malformed("no MODL section"))?,
            shapes,
            ground_truth: gt,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tiny() -> WebPack {
        WebPack {
            meta_json: "{\"title\": \"t\"}".into(),
            model: vec![1, 2, 3],
            shapes: vec![
                PackShape {
                    name: "ab".into(),
                    positions: vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
                    faces: vec![[0, 1, 2]],
                    eigenvalues: vec![0.0, 5.5],
                    rows: vec![1.0, 0.5, 1.0, -0.5, 1.0, 0.25],
                },
                PackShape {
                    name: "second".into(),
                    positions: vec![[0.0, 0.0, 1.0], [1.0, 0.0, 1.0], [0.0, 1.0, 1.0]],
                    faces: vec![[2, 1, 0]],
                    eigenvalues: vec![0.0, 6.0],
                    rows: vec![1.0, 0.1, 1.0, 0.2, 1.0, 0.3],
                },
            ],
            ground_truth: Some(vec![2, 1, 0]),
        }
    }

    #[test]
    fn round_trips_and_pins_the_header() {
        let p = tiny();
        let b = p.to_bytes().unwrap();
        assert_eq!(&b[..8], b"LBSSDWEB");
        assert_eq!(&b[8..16], &[1, 0, 0, 0, 5, 0, 0, 0]);
        assert_eq!(&b[16..20], b"META");
        // first section right after the 16 + 5·16 = 96-byte table
        assert_eq!(u32::from_le_bytes(b[20..24].try_into().unwrap()), 96);
        for e in 0..5 {
            let off = u32::from_le_bytes(b[16 + 16 * e + 4..16 + 16 * e + 8].try_into().unwrap());
            assert_eq!(off % 8, 0);
        }
        assert_eq!(WebPack::from_bytes(&b).unwrap(), p);
    }

    #[test]
    fn rejects_corruption_and_bad_headers() {
        let b = tiny().to_bytes().unwrap();
        let mut c = b.clone();
        let last = c.len() - 1;
        c[last] ^= 1;
        assert!(matches!(
            WebPack::from_bytes(&c),
            Err(WebPackError::Checksum { index: 4, .. })
        ));
        let mut v = b.clone();
        v[8] = 2;
        assert_eq!(
            WebPack::from_bytes(&v),
            Err(WebPackError::UnsupportedVersion(2))
        );
        assert_eq!(
            WebPack::from_bytes(b"LBSSDMDL"),
            Err(WebPackError::BadMagic)
        );
        assert!(matches!(
            WebPack::from_bytes(&b[..b.len() - 1]),
            Err(WebPackError::Malformed(_))
        ));
        let mut bad = tiny();
        bad.ground_truth = Some(vec![0, 1, 3]);
        assert!(bad.to_bytes().is_err());
        let mut bad = tiny();
        bad.shapes[0].rows.pop();
        assert!(bad.to_bytes().is_err());
    }
}
