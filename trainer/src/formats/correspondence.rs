//! Correspondence text files, written atomically ([`super::atomic`]): `lbssd match`'s one line
//! per vertex of A, `"<matched vertex of B> <Hamming distance>"`, and `lbssd correspond`'s map
//! file, one line per vertex of A holding its image on B ([`stage_map`]); both in A's vertex
//! order, 0-based ids.

use super::atomic::{write_atomic, Transaction};
use lbssd_core::Match;
use std::io::Write;
use std::path::Path;

/// Writes one line per vertex of A, `"<matched vertex of B> <Hamming distance>"`, in A's vertex
/// order, atomically.
///
/// # Errors
/// The I/O error of writing `path`.
pub fn write_correspondence(path: &Path, matches: &[Match]) -> std::io::Result<()> {
    write_atomic(path, |w| correspondence_body(w, matches))
}

/// [`write_correspondence`] staged in `tx`: the file appears when `tx` is committed.
///
/// # Errors
/// The I/O error of writing the temporary file.
pub fn stage_correspondence(
    tx: &mut Transaction,
    path: &Path,
    matches: &[Match],
) -> std::io::Result<()> {
    tx.write(path, |w| correspondence_body(w, matches))
}

fn correspondence_body(w: &mut impl Write, matches: &[Match]) -> std::io::Result<()> {
    for m in matches {
        writeln!(w, "{} {}", m.index, m.distance)?;
    }
    Ok(())
}

/// Stages a map `A → B` in `tx`: one line per vertex of A, in A's vertex order, holding the
/// 0-based index of its image on B (the `lbssd correspond` output).
///
/// # Errors
/// The I/O error of writing the temporary file.
pub fn stage_map(tx: &mut Transaction, path: &Path, map: &[u32]) -> std::io::Result<()> {
    tx.write(path, |w| {
        for j in map {
            writeln!(w, "{j}")?;
        }
        Ok(())
    })
}
