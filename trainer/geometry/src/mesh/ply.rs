//! PLY reader: `format ascii 1.0`, `binary_little_endian 1.0` and `binary_big_endian 1.0`.
//!
//! Uses the `vertex` element's `x`, `y`, `z` properties (any scalar type) and the `face`
//! element's `vertex_indices` (or `vertex_index`) list; every other property and element is read
//! past. Header errors give a line number; binary body errors give a byte offset, ASCII body errors a
//! line number.

use super::error::{Location, MeshErrorKind};
use super::text::{checked_index, fan, shown, tokens};
use super::{Mesh, Parsed};

type Failure = (Location, MeshErrorKind);

/// The header must end within this many bytes.
const MAX_HEADER_BYTES: usize = 1 << 16;

#[derive(Clone, Copy, Debug, PartialEq)]
enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Scalar {
    fn from_name(name: &[u8]) -> Option<Scalar> {
        Some(match name {
            b"char" | b"int8" => Scalar::I8,
            b"uchar" | b"uint8" => Scalar::U8,
            b"short" | b"int16" => Scalar::I16,
            b"ushort" | b"uint16" => Scalar::U16,
            b"int" | b"int32" => Scalar::I32,
            b"uint" | b"uint32" => Scalar::U32,
            b"float" | b"float32" => Scalar::F32,
            b"double" | b"float64" => Scalar::F64,
            _ => return None,
        })
    }

    fn size(self) -> usize {
        match self {
            Scalar::I8 | Scalar::U8 => 1,
            Scalar::I16 | Scalar::U16 => 2,
            Scalar::I32 | Scalar::U32 | Scalar::F32 => 4,
            Scalar::F64 => 8,
        }
    }

    fn is_integer(self) -> bool {
        !matches!(self, Scalar::F32 | Scalar::F64)
    }
}

#[derive(Debug)]
enum Kind {
    Scalar(Scalar),
    List { count: Scalar, item: Scalar },
}

#[derive(Debug)]
struct Property {
    name: Vec<u8>,
    kind: Kind,
}

#[derive(Debug)]
struct Element {
    name: Vec<u8>,
    count: u64,
    line: usize,
    properties: Vec<Property>,
}

#[derive(Clone, Copy, PartialEq)]
enum Encoding {
    Ascii,
    Little,
    Big,
}

pub(crate) fn parse(bytes: &[u8]) -> Result<Parsed, Failure> {
    let (encoding, elements, body_start, header_lines) = parse_header(bytes)?;
    let body = &bytes[body_start..];

    // Check every declared count against the bytes the body can hold before allocating anything.
    let mut need: u128 = 0;
    for e in &elements {
        let per: u128 = e
            .properties
            .iter()
            .map(|p| match (encoding, &p.kind) {
                (Encoding::Ascii, _) => 2, // a digit and a separator
                (_, Kind::Scalar(s)) => s.size() as u128,
                (_, Kind::List { count, .. }) => count.size() as u128,
            })
            .sum::<u128>()
            .max(1);
        let max = (body.len() as u128).saturating_sub(need) / per;
        if u128::from(e.count) > max {
            return Err((
                Location::Line(e.line),
                MeshErrorKind::ClaimTooLarge {
                    what: if e.name == b"vertex" {
                        "vertices"
                    } else if e.name == b"face" {
                        "faces"
                    } else {
                        "elements"
                    },
                    claimed: e.count,
                    max: max as u64,
                },
            ));
        }
        need += u128::from(e.count) * per;
    }

    let vertex_el = elements.iter().find(|e| e.name == b"vertex");
    let nv = vertex_el.map_or(0, |e| e.count);
    if nv > u64::from(u32::MAX) {
        let line = vertex_el.map_or(1, |e| e.line);
        return Err((
            Location::Line(line),
            MeshErrorKind::ClaimTooLarge {
                what: "vertices",
                claimed: nv,
                max: u64::from(u32::MAX),
            },
        ));
    }
    let mut xyz = [usize::MAX; 3];
    if let Some(v) = vertex_el {
        for (slot, name) in xyz.iter_mut().zip([&b"x"[..], b"y", b"z"]) {
            *slot = v
                .properties
                .iter()
                .position(|p| p.name == name && matches!(p.kind, Kind::Scalar(_)))
                .ok_or_else(|| {
                    (
                        Location::Line(v.line),
                        MeshErrorKind::Unsupported(format!(
                            "vertex element has no scalar property '{}'",
                            shown(name)
                        )),
                    )
                })?;
        }
    }

    let mut reader = Body::new(body, body_start as u64, header_lines + 1, encoding);
    let mut vertices = Vec::with_capacity(nv as usize);
    let mut faces = Vec::new();
    let mut polygon = Vec::new();
    let mut polygons_triangulated = 0;
    let mut list_values = Vec::new();
    for e in &elements {
        let is_vertex = e.name == b"vertex";
        let index_prop = if e.name == b"face" {
            e.properties.iter().position(|p| {
                (p.name == b"vertex_indices" || p.name == b"vertex_index")
                    && matches!(p.kind, Kind::List { item, .. } if item.is_integer())
            })
        } else {
            None
        };
        if e.name == b"face" && index_prop.is_none() {
            return Err((
                Location::Line(e.line),
                MeshErrorKind::Unsupported(
                    "face element has no integer list 'vertex_indices'".into(),
                ),
            ));
        }
        if index_prop.is_some() {
            faces.reserve(e.count as usize);
        }
        for k in 0..e.count {
            let mut p = [0.0; 3];
            for (pi, prop) in e.properties.iter().enumerate() {
                match prop.kind {
                    Kind::Scalar(s) => {
                        let x = reader.scalar(s, "vertex property")?;
                        if is_vertex {
                            if let Some(c) = xyz.iter().position(|&j| j == pi) {
                                p[c] = x;
                            }
                        }
                    }
                    Kind::List { count, item } => {
                        let at = reader.location();
                        let n = reader.scalar(count, "list length")?;
                        if !(n >= 0.0 && n.fract() == 0.0) {
                            return Err((
                                at,
                                MeshErrorKind::NotANumber {
                                    field: "list length",
                                    token: n.to_string(),
                                },
                            ));
                        }
                        let n = n as u64;
                        reader.check_room(n, item)?;
                        list_values.clear();
                        for _ in 0..n {
                            let at = reader.location();
                            list_values.push((at, reader.scalar(item, "list entry")?));
                        }
                        if Some(pi) == index_prop {
                            if n < 3 {
                                return Err((at, MeshErrorKind::FaceTooSmall(n)));
                            }
                            polygon.clear();
                            for &(at, v) in &list_values {
                                // Integer types only (checked above), so `v` is an exact integer.
                                polygon.push(checked_index(v as i64, nv).map_err(|e| (at, e))?);
                            }
                            if fan(&polygon, &mut faces) {
                                polygons_triangulated += 1;
                            }
                        }
                    }
                }
            }
            if is_vertex {
                if !p.iter().all(|x| x.is_finite()) {
                    return Err((reader.location(), MeshErrorKind::NonFinite { vertex: k }));
                }
                vertices.push(p);
            }
        }
    }
    reader.finish()?;
    Ok(Parsed {
        mesh: Mesh { vertices, faces },
        polygons_triangulated,
        notes: Vec::new(),
    })
}

/// The encoding, the elements, the body's byte offset and the header's line count.
fn parse_header(bytes: &[u8]) -> Result<(Encoding, Vec<Element>, usize, usize), Failure> {
    let mut pos = 0;
    let mut line_no = 0;
    let mut encoding = None;
    let mut elements: Vec<Element> = Vec::new();
    loop {
        if pos >= bytes.len() || pos > MAX_HEADER_BYTES {
            return Err((
                Location::Line(line_no.max(1)),
                MeshErrorKind::BadHeader("no 'end_header' line".into()),
            ));
        }
        let rest = &bytes[pos..];
        let end = rest.iter().position(|&b| b == b'\n').unwrap_or(rest.len());
        let line = &rest[..end];
        pos += (end + 1).min(rest.len());
        line_no += 1;
        let here = |msg: String| (Location::Line(line_no), MeshErrorKind::BadHeader(msg));
        let t: Vec<&[u8]> = tokens(line).collect();
        if line_no == 1 {
            if t.as_slice() != [b"ply"] {
                return Err(here("first line must be 'ply'".into()));
            }
            continue;
        }
        match t.first().copied() {
            None | Some(b"comment") | Some(b"obj_info") => {}
            Some(b"format") => {
                encoding = Some(match (t.get(1).copied(), t.get(2).copied()) {
                    (Some(b"ascii"), Some(b"1.0")) => Encoding::Ascii,
                    (Some(b"binary_little_endian"), Some(b"1.0")) => Encoding::Little,
                    (Some(b"binary_big_endian"), Some(b"1.0")) => Encoding::Big,
                    _ => return Err(here(format!("unsupported format line {:?}", shown(line)))),
                });
            }
            Some(b"element") => {
                let (Some(name), Some(count), None) = (t.get(1), t.get(2), t.get(3)) else {
                    return Err(here("expected 'element NAME COUNT'".into()));
                };
                let count = super::text::parse_u64(count, "element count")
                    .map_err(|e| (Location::Line(line_no), e))?;
                if elements.iter().any(|e| e.name == *name) {
                    return Err(here(format!("element {:?} declared twice", shown(name))));
                }
                elements.push(Element {
                    name: name.to_vec(),
                    count,
                    line: line_no,
                    properties: Vec::new(),
                });
            }
            Some(b"property") => {
                let Some(el) = elements.last_mut() else {
                    return Err(here("property before any element".into()));
                };
                let bad_type =
                    |name: &[u8]| here(format!("unknown property type {:?}", shown(name)));
                let (kind, name) = match t.as_slice() {
                    [_, b"list", c, i, name] => {
                        let count = Scalar::from_name(c).ok_or_else(|| bad_type(c))?;
                        let item = Scalar::from_name(i).ok_or_else(|| bad_type(i))?;
                        if !count.is_integer() {
                            return Err(here("list length type must be an integer".into()));
                        }
                        (Kind::List { count, item }, name)
                    }
                    [_, ty, name] => (
                        Kind::Scalar(Scalar::from_name(ty).ok_or_else(|| bad_type(ty))?),
                        name,
                    ),
                    _ => {
                        return Err(here(
                            "expected 'property TYPE NAME' or 'property list T T NAME'".into(),
                        ))
                    }
                };
                el.properties.push(Property {
                    name: name.to_vec(),
                    kind,
                });
            }
            Some(b"end_header") => break,
            Some(other) => return Err(here(format!("unknown header keyword {:?}", shown(other)))),
        }
    }
    let Some(encoding) = encoding else {
        return Err((
            Location::Line(line_no),
            MeshErrorKind::BadHeader("no 'format' line".into()),
        ));
    };
    Ok((encoding, elements, pos, line_no))
}

/// A cursor over the body, ASCII tokens or binary values.
struct Body<'a> {
    bytes: &'a [u8],
    /// Offset of `bytes` in the file, for error locations.
    base: u64,
    pos: usize,
    line: usize,
    encoding: Encoding,
}

impl<'a> Body<'a> {
    fn new(bytes: &'a [u8], base: u64, first_line: usize, encoding: Encoding) -> Self {
        Self {
            bytes,
            base,
            pos: 0,
            line: first_line,
            encoding,
        }
    }

    fn location(&self) -> Location {
        match self.encoding {
            Encoding::Ascii => Location::Line(self.line),
            _ => Location::Byte(self.base + self.pos as u64),
        }
    }

    /// Fails unless `n` more values of type `item` can still be in the body.
    fn check_room(&self, n: u64, item: Scalar) -> Result<(), Failure> {
        let per = match self.encoding {
            Encoding::Ascii => 2,
            _ => item.size() as u64,
        };
        let max = (self.bytes.len() - self.pos) as u64 / per;
        if n > max {
            return Err((
                self.location(),
                MeshErrorKind::ClaimTooLarge {
                    what: "list entries",
                    claimed: n,
                    max,
                },
            ));
        }
        Ok(())
    }

    fn scalar(&mut self, s: Scalar, field: &'static str) -> Result<f64, Failure> {
        match self.encoding {
            Encoding::Ascii => self.ascii(s, field),
            e => {
                let at = self.location();
                let size = s.size();
                let Some(raw) = self.bytes.get(self.pos..self.pos + size) else {
                    return Err((at, MeshErrorKind::MissingField(field)));
                };
                self.pos += size;
                let mut b = [0u8; 8];
                b[..size].copy_from_slice(raw);
                if e == Encoding::Big {
                    b[..size].reverse();
                }
                Ok(match s {
                    Scalar::I8 => f64::from(b[0] as i8),
                    Scalar::U8 => f64::from(b[0]),
                    Scalar::I16 => f64::from(i16::from_le_bytes([b[0], b[1]])),
                    Scalar::U16 => f64::from(u16::from_le_bytes([b[0], b[1]])),
                    Scalar::I32 => f64::from(i32::from_le_bytes([b[0], b[1], b[2], b[3]])),
                    Scalar::U32 => f64::from(u32::from_le_bytes([b[0], b[1], b[2], b[3]])),
                    Scalar::F32 => f64::from(f32::from_le_bytes([b[0], b[1], b[2], b[3]])),
                    Scalar::F64 => f64::from_le_bytes(b),
                })
            }
        }
    }

    fn ascii(&mut self, s: Scalar, field: &'static str) -> Result<f64, Failure> {
        while let Some(&b) = self.bytes.get(self.pos) {
            if !b.is_ascii_whitespace() {
                break;
            }
            if b == b'\n' {
                self.line += 1;
            }
            self.pos += 1;
        }
        let at = self.location();
        let rest = &self.bytes[self.pos..];
        let len = rest
            .iter()
            .position(|b| b.is_ascii_whitespace())
            .unwrap_or(rest.len());
        if len == 0 {
            return Err((at, MeshErrorKind::MissingField(field)));
        }
        let tok = &rest[..len];
        self.pos += len;
        let bad = || {
            (
                at,
                MeshErrorKind::NotANumber {
                    field,
                    token: shown(tok),
                },
            )
        };
        let text = std::str::from_utf8(tok).map_err(|_| bad())?;
        if s.is_integer() {
            let v: i64 = text.parse().map_err(|_| bad())?;
            let (lo, hi) = match s {
                Scalar::I8 => (i8::MIN as i64, i8::MAX as i64),
                Scalar::U8 => (0, u8::MAX as i64),
                Scalar::I16 => (i16::MIN as i64, i16::MAX as i64),
                Scalar::U16 => (0, u16::MAX as i64),
                Scalar::I32 => (i32::MIN as i64, i32::MAX as i64),
                _ => (0, u32::MAX as i64),
            };
            if !(lo..=hi).contains(&v) {
                return Err(bad());
            }
            Ok(v as f64)
        } else {
            text.parse().map_err(|_| bad())
        }
    }

    /// Fails if anything but whitespace follows the last element.
    fn finish(mut self) -> Result<(), Failure> {
        match self.encoding {
            Encoding::Ascii => {
                while let Some(&b) = self.bytes.get(self.pos) {
                    if !b.is_ascii_whitespace() {
                        let rest = &self.bytes[self.pos..];
                        let end = rest
                            .iter()
                            .position(|b| b.is_ascii_whitespace())
                            .unwrap_or(rest.len());
                        return Err((
                            self.location(),
                            MeshErrorKind::TrailingData(shown(&rest[..end])),
                        ));
                    }
                    if b == b'\n' {
                        self.line += 1;
                    }
                    self.pos += 1;
                }
                Ok(())
            }
            _ if self.pos < self.bytes.len() => Err((
                self.location(),
                MeshErrorKind::TrailingData(format!("{} bytes", self.bytes.len() - self.pos)),
            )),
            _ => Ok(()),
        }
    }
}
