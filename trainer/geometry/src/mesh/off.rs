//! ASCII OFF reader.
//!
//! Layout: a header keyword (`OFF`, or `COFF`/`NOFF`/`CNOFF`, whose extra per-vertex fields are
//! ignored), the counts `#V #F [#E]` (on the header line or the next), `#V` lines of `x y z`,
//! then `#F` lines of `n i1 … in` (0-based indices; trailing colour fields ignored). `#` starts a
//! comment; blank lines are skipped.

use super::error::{Location, MeshErrorKind};
use super::text::{checked_index, fan, parse_f64, parse_i64, parse_u64, shown, tokens, Lines};
use super::{Mesh, Parsed};

type Failure = (Location, MeshErrorKind);

/// Fewest bytes a vertex line can take (`0 0 0\n`) and a face line (`3 0 0 0\n`).
const MIN_VERTEX_BYTES: u128 = 6;
const MIN_FACE_BYTES: u128 = 8;

pub(crate) fn parse(bytes: &[u8]) -> Result<Parsed, Failure> {
    let mut lines = Lines::new(bytes);
    let Some((first, header)) = lines.next() else {
        return Err((Location::Line(1), MeshErrorKind::MissingField("OFF header")));
    };
    let mut toks = tokens(header);
    let keyword = toks.next().unwrap_or_default();
    if !matches!(keyword, b"OFF" | b"COFF" | b"NOFF" | b"CNOFF") {
        return Err((
            Location::Line(first),
            MeshErrorKind::BadHeader(format!("expected OFF, found {:?}", shown(keyword))),
        ));
    }
    let extra_fields = keyword != b"OFF";
    // Counts may follow the keyword on the same line, or come on the next content line.
    let mut counts: Vec<&[u8]> = toks.collect();
    let mut counts_line = first;
    if counts.is_empty() {
        let Some((n, l)) = lines.next() else {
            return Err((
                Location::Line(lines.line() + 1),
                MeshErrorKind::MissingField("vertex and face counts"),
            ));
        };
        counts = tokens(l).collect();
        counts_line = n;
    }
    let at = |e| (Location::Line(counts_line), e);
    let nv = parse_u64(
        counts
            .first()
            .ok_or_else(|| at(MeshErrorKind::MissingField("vertex count")))?,
        "vertex count",
    )
    .map_err(at)?;
    let nf = parse_u64(
        counts
            .get(1)
            .ok_or_else(|| at(MeshErrorKind::MissingField("face count")))?,
        "face count",
    )
    .map_err(at)?;
    if let Some(ne) = counts.get(2) {
        parse_u64(ne, "edge count").map_err(at)?;
    }
    if counts.len() > 3 {
        return Err(at(MeshErrorKind::TrailingData(shown(counts[3]))));
    }
    // Never trust the counts before comparing them with what the rest of the file can hold.
    let room = lines.remaining() as u128;
    let max_v = (room / MIN_VERTEX_BYTES).min(u64::from(u32::MAX) as u128) as u64;
    if nv > max_v {
        return Err(at(MeshErrorKind::ClaimTooLarge {
            what: "vertices",
            claimed: nv,
            max: max_v,
        }));
    }
    let max_f = ((room - u128::from(nv) * MIN_VERTEX_BYTES) / MIN_FACE_BYTES) as u64;
    if nf > max_f {
        return Err(at(MeshErrorKind::ClaimTooLarge {
            what: "faces",
            claimed: nf,
            max: max_f,
        }));
    }

    let mut vertices = Vec::with_capacity(nv as usize);
    for k in 0..nv {
        let Some((n, l)) = lines.next() else {
            return Err((
                Location::Line(lines.line()),
                MeshErrorKind::Truncated {
                    what: "vertices",
                    expected: nv,
                    found: k,
                },
            ));
        };
        let mut t = tokens(l);
        let mut p = [0.0; 3];
        for x in &mut p {
            let tok = t
                .next()
                .ok_or((Location::Line(n), MeshErrorKind::MissingField("coordinate")))?;
            *x = parse_f64(tok, "coordinate").map_err(|e| (Location::Line(n), e))?;
        }
        if !p.iter().all(|x| x.is_finite()) {
            return Err((Location::Line(n), MeshErrorKind::NonFinite { vertex: k }));
        }
        if t.next().is_some() && !extra_fields {
            return Err((
                Location::Line(n),
                MeshErrorKind::TrailingData("more than 3 coordinates on a vertex line".into()),
            ));
        }
        vertices.push(p);
    }

    let mut faces = Vec::with_capacity(nf as usize);
    let mut polygon = Vec::new();
    let mut polygons_triangulated = 0;
    for k in 0..nf {
        let Some((n, l)) = lines.next() else {
            return Err((
                Location::Line(lines.line()),
                MeshErrorKind::Truncated {
                    what: "faces",
                    expected: nf,
                    found: k,
                },
            ));
        };
        let here = |e| (Location::Line(n), e);
        let mut t = tokens(l);
        let count = parse_u64(
            t.next()
                .ok_or(here(MeshErrorKind::MissingField("face size")))?,
            "face size",
        )
        .map_err(here)?;
        if count < 3 {
            return Err(here(MeshErrorKind::FaceTooSmall(count)));
        }
        polygon.clear();
        for _ in 0..count {
            // A line can hold no more indices than it has tokens, so `count` never drives
            // an allocation beyond the line's length.
            let tok = t
                .next()
                .ok_or(here(MeshErrorKind::MissingField("face vertex index")))?;
            let i = parse_i64(tok, "face vertex index").map_err(here)?;
            polygon.push(checked_index(i, nv).map_err(here)?);
        }
        // Remaining tokens are an optional face colour, which OFF allows.
        if fan(&polygon, &mut faces) {
            polygons_triangulated += 1;
        }
    }
    if let Some((n, l)) = lines.next() {
        return Err((
            Location::Line(n),
            MeshErrorKind::TrailingData(shown(l.trim_ascii())),
        ));
    }
    let mut notes = Vec::new();
    if extra_fields {
        notes.push(format!(
            "{} header: extra per-vertex fields ignored",
            shown(keyword)
        ));
    }
    Ok(Parsed {
        mesh: Mesh { vertices, faces },
        polygons_triangulated,
        notes,
    })
}
