//! Line and token helpers shared by the text parsers.

use super::error::MeshErrorKind;

/// Content lines of a text buffer: `#` comments stripped, blank lines skipped, 1-based numbers.
pub(crate) struct Lines<'a> {
    bytes: &'a [u8],
    pos: usize,
    line: usize,
}

impl<'a> Lines<'a> {
    pub(crate) fn new(bytes: &'a [u8]) -> Self {
        Self {
            bytes,
            pos: 0,
            line: 0,
        }
    }

    /// The number of the last line read (0 before the first), i.e. where the file ended when
    /// [`Iterator::next`] returned `None`.
    pub(crate) fn line(&self) -> usize {
        self.line
    }

    /// Bytes not yet consumed.
    pub(crate) fn remaining(&self) -> usize {
        self.bytes.len() - self.pos
    }
}

impl<'a> Iterator for Lines<'a> {
    type Item = (usize, &'a [u8]);

    fn next(&mut self) -> Option<Self::Item> {
        while self.pos < self.bytes.len() {
            let rest = &self.bytes[self.pos..];
            let end = rest.iter().position(|&b| b == b'\n').unwrap_or(rest.len());
            self.pos += (end + 1).min(rest.len());
            self.line += 1;
            let mut content = &rest[..end];
            if let Some(hash) = content.iter().position(|&b| b == b'#') {
                content = &content[..hash];
            }
            if content.iter().any(|b| !b.is_ascii_whitespace()) {
                return Some((self.line, content));
            }
        }
        None
    }
}

/// Whitespace-separated tokens of one line.
pub(crate) fn tokens(line: &[u8]) -> impl Iterator<Item = &[u8]> {
    line.split(|b| b.is_ascii_whitespace())
        .filter(|t| !t.is_empty())
}

/// A token for an error message: lossy UTF-8, at most 40 characters.
pub(crate) fn shown(tok: &[u8]) -> String {
    String::from_utf8_lossy(tok).chars().take(40).collect()
}

pub(crate) fn parse_f64(tok: &[u8], field: &'static str) -> Result<f64, MeshErrorKind> {
    std::str::from_utf8(tok)
        .ok()
        .and_then(|s| s.parse::<f64>().ok())
        .ok_or_else(|| MeshErrorKind::NotANumber {
            field,
            token: shown(tok),
        })
}

pub(crate) fn parse_i64(tok: &[u8], field: &'static str) -> Result<i64, MeshErrorKind> {
    std::str::from_utf8(tok)
        .ok()
        .and_then(|s| s.parse::<i64>().ok())
        .ok_or_else(|| MeshErrorKind::NotANumber {
            field,
            token: shown(tok),
        })
}

pub(crate) fn parse_u64(tok: &[u8], field: &'static str) -> Result<u64, MeshErrorKind> {
    std::str::from_utf8(tok)
        .ok()
        .and_then(|s| s.parse::<u64>().ok())
        .ok_or_else(|| MeshErrorKind::NotANumber {
            field,
            token: shown(tok),
        })
}

/// A vertex index checked against `vertex_count` (which is at most `u32::MAX + 1`).
pub(crate) fn checked_index(index: i64, vertex_count: u64) -> Result<u32, MeshErrorKind> {
    match u32::try_from(index) {
        Ok(i) if u64::from(i) < vertex_count => Ok(i),
        _ => Err(MeshErrorKind::IndexOutOfRange {
            index,
            vertex_count,
        }),
    }
}

/// Fan-triangulates a polygon `(v0, vi, vi+1)`; returns whether it had more than three corners.
pub(crate) fn fan(polygon: &[u32], faces: &mut Vec<[u32; 3]>) -> bool {
    for k in 1..polygon.len().saturating_sub(1) {
        faces.push([polygon[0], polygon[k], polygon[k + 1]]);
    }
    polygon.len() > 3
}
