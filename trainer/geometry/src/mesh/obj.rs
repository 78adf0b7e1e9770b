//! Wavefront OBJ reader: `v x y z [w | r g b]` and `f a b c …` statements.
//!
//! Face corners may be `i`, `i/t`, `i//n` or `i/t/n`; only the position index `i` is used. `i` is
//! 1-based, or negative for "counted back from the last vertex defined so far"; a corner may only
//! refer to a vertex defined before it (as the OBJ specification requires). Every other statement
//! (`vt`, `vn`, `o`, `g`, `s`, `usemtl`, `mtllib`, `l`, `p`, …) is ignored and listed in the
//! report's notes.

use super::error::{Location, MeshErrorKind};
use super::text::{checked_index, fan, parse_f64, parse_i64, shown, tokens, Lines};
use super::{Mesh, Parsed};
use std::collections::BTreeMap;

type Failure = (Location, MeshErrorKind);

pub(crate) fn parse(bytes: &[u8]) -> Result<Parsed, Failure> {
    let mut vertices: Vec<[f64; 3]> = Vec::new();
    let mut faces = Vec::new();
    let mut polygon = Vec::new();
    let mut polygons_triangulated = 0;
    let mut ignored: BTreeMap<String, usize> = BTreeMap::new();
    for (n, line) in Lines::new(bytes) {
        let here = |e| (Location::Line(n), e);
        if line.trim_ascii_end().ends_with(b"\\") {
            return Err(here(MeshErrorKind::Unsupported(
                "line continuation with '\\'".into(),
            )));
        }
        let mut t = tokens(line);
        let Some(keyword) = t.next() else { continue };
        match keyword {
            b"v" => {
                let mut p = [0.0; 3];
                for x in &mut p {
                    let tok = t
                        .next()
                        .ok_or(here(MeshErrorKind::MissingField("coordinate")))?;
                    *x = parse_f64(tok, "coordinate").map_err(here)?;
                }
                if !p.iter().all(|x| x.is_finite()) {
                    return Err(here(MeshErrorKind::NonFinite {
                        vertex: vertices.len() as u64,
                    }));
                }
                if vertices.len() > u32::MAX as usize {
                    return Err(here(MeshErrorKind::ClaimTooLarge {
                        what: "vertices",
                        claimed: vertices.len() as u64 + 1,
                        max: u64::from(u32::MAX) + 1,
                    }));
                }
                vertices.push(p);
            }
            b"f" => {
                polygon.clear();
                let count = vertices.len() as u64;
                for corner in t {
                    let position = corner.split(|&b| b == b'/').next().unwrap_or_default();
                    let i = parse_i64(position, "face vertex index").map_err(here)?;
                    let zero_based = match i {
                        i if i > 0 => i - 1,
                        i if i < 0 => count as i64 + i,
                        _ => {
                            return Err(here(MeshErrorKind::IndexOutOfRange {
                                index: 0,
                                vertex_count: count,
                            }))
                        }
                    };
                    let v = checked_index(zero_based, count).map_err(|_| {
                        here(MeshErrorKind::IndexOutOfRange {
                            index: i,
                            vertex_count: count,
                        })
                    })?;
                    polygon.push(v);
                }
                if polygon.len() < 3 {
                    return Err(here(MeshErrorKind::FaceTooSmall(polygon.len() as u64)));
                }
                if fan(&polygon, &mut faces) {
                    polygons_triangulated += 1;
                }
            }
            other => *ignored.entry(shown(other)).or_default() += 1,
        }
    }
    let notes = ignored
        .into_iter()
        .map(|(k, c)| format!("ignored {c} OBJ '{k}' statement(s)"))
        .collect();
    Ok(Parsed {
        mesh: Mesh { vertices, faces },
        polygons_triangulated,
        notes,
    })
}
