//! The `.codes` file: one shape's per-vertex descriptors ([`Codes`]) on disk, written
//! atomically ([`super::atomic`]).
//!
//! # `.codes` file (version 1)
//! | offset | size | field |
//! |---|---|---|
//! | 0 | 8 | magic `LBSSDCOD` |
//! | 8 | 2 | version, `u16` LE (1) |
//! | 10 | 2 | bits `r`, `u16` LE (16, 32, 64, 128, 192 or 256) |
//! | 12 | 4 | vertex count `n`, `u32` LE |
//! | 16 | 4 | CRC-32 (ISO-HDLC) of the codes, `u32` LE |
//! | 20 | n·r/8 | the codes, vertex order, each little-endian (the core's bit order) |

use crate::encoding::codes::{with_codes, Codes, CodesError};
use lbssd_core::Code;
use std::path::Path;

impl Codes {
    /// The `.codes` file bytes.
    pub fn to_bytes(&self) -> Vec<u8> {
        let payload: Vec<u8> = with_codes!(self, v => {
            let mut out = vec![0u8; v.len() * self.bits() / 8];
            // Cannot fail: the buffer is exactly the codes' size.
            let _ = lbssd_core::write_codes(v, &mut out);
            out
        });
        let mut out = Vec::with_capacity(20 + payload.len());
        out.extend_from_slice(b"LBSSDCOD");
        out.extend_from_slice(&1u16.to_le_bytes());
        out.extend_from_slice(&(self.bits() as u16).to_le_bytes());
        out.extend_from_slice(&(self.len() as u32).to_le_bytes());
        out.extend_from_slice(&lbssd_core::crc32(&payload).to_le_bytes());
        out.extend_from_slice(&payload);
        out
    }

    /// Parses `.codes` bytes; `path` only labels errors.
    ///
    /// # Errors
    /// [`CodesError::Invalid`] naming what is wrong (magic, version, width, length, checksum).
    pub fn from_bytes(bytes: &[u8], path: &Path) -> Result<Codes, CodesError> {
        let bad = |what: String| CodesError::Invalid {
            path: path.to_path_buf(),
            what,
        };
        if bytes.len() < 20 {
            return Err(bad(format!(
                "truncated: {} bytes, header needs 20",
                bytes.len()
            )));
        }
        if &bytes[..8] != b"LBSSDCOD" {
            return Err(bad("not an lbssd codes file (bad magic)".into()));
        }
        let u16_at = |o: usize| u16::from_le_bytes([bytes[o], bytes[o + 1]]);
        let u32_at =
            |o: usize| u32::from_le_bytes([bytes[o], bytes[o + 1], bytes[o + 2], bytes[o + 3]]);
        if u16_at(8) != 1 {
            return Err(bad(format!("unsupported codes version {}", u16_at(8))));
        }
        let bits = usize::from(u16_at(10));
        let n = u32_at(12) as usize;
        let payload = &bytes[20..];
        if !matches!(bits, 16 | 32 | 64 | 128 | 192 | 256) {
            return Err(bad(format!("unsupported width {bits} bits")));
        }
        let expected = n as u64 * bits as u64 / 8;
        if payload.len() as u64 != expected {
            return Err(bad(format!(
                "header says {n} codes of {bits} bits ({expected} bytes), file holds {} bytes",
                payload.len()
            )));
        }
        let crc = lbssd_core::crc32(payload);
        if crc != u32_at(16) {
            return Err(bad(format!(
                "corrupted: CRC-32 stored {:#010x}, computed {crc:#010x}",
                u32_at(16)
            )));
        }
        fn read<C: Code>(payload: &[u8], n: usize) -> Result<Vec<C>, lbssd_core::Error> {
            let mut v = vec![C::ZERO; n];
            lbssd_core::read_codes(payload, &mut v)?;
            Ok(v)
        }
        Ok(match bits {
            16 => Codes::B16(read(payload, n)?),
            32 => Codes::B32(read(payload, n)?),
            64 => Codes::B64(read(payload, n)?),
            128 => Codes::B128(read(payload, n)?),
            192 => Codes::B192(read(payload, n)?),
            _ => Codes::B256(read(payload, n)?),
        })
    }

    /// Writes the `.codes` file atomically.
    ///
    /// # Errors
    /// [`CodesError::Io`].
    pub fn save(&self, path: &Path) -> Result<(), CodesError> {
        super::atomic::write_bytes_atomic(path, &self.to_bytes()).map_err(|source| CodesError::Io {
            path: path.to_path_buf(),
            source,
        })
    }

    /// Reads a `.codes` file.
    ///
    /// # Errors
    /// [`CodesError::Io`] or [`CodesError::Invalid`].
    pub fn load(path: &Path) -> Result<Codes, CodesError> {
        let bytes = std::fs::read(path).map_err(|source| CodesError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Codes::from_bytes(&bytes, path)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::learning::model::fixtures::setup;

    use faer::Mat;

    #[test]
    fn encode_match_and_file_round_trip_for_every_width() {
        for bits in [16, 32, 64, 128, 192, 256] {
            let (model, values, vectors) = setup(bits);
            let codes = model.encode_exact(&values, vectors.as_ref()).unwrap();
            assert_eq!((codes.bits(), codes.len()), (bits, 300));
            // Matching a shape against itself finds every vertex at distance 0 (or an identical
            // code with a lower index).
            let nn = codes.nearest_in(&codes).unwrap();
            assert!(nn.iter().all(|m| m.distance == 0));
            let bytes = codes.to_bytes();
            assert_eq!(bytes.len(), 20 + 300 * bits / 8);
            assert_eq!(Codes::from_bytes(&bytes, Path::new("x")).unwrap(), codes);
        }
    }

    #[test]
    fn bad_codes_files_name_the_problem() {
        let (model, values, vectors) = setup(32);
        let codes = model.encode_exact(&values, vectors.as_ref()).unwrap();
        let bytes = codes.to_bytes();
        let p = Path::new("shape.codes");
        let msg = |b: &[u8]| Codes::from_bytes(b, p).unwrap_err().to_string();
        assert!(msg(&bytes[..10]).contains("truncated"));
        assert!(msg(&bytes[..bytes.len() - 1]).contains("file holds"));
        let mut c = bytes.clone();
        c[40] ^= 1;
        assert!(msg(&c).contains("CRC-32"));
        let mut c = bytes.clone();
        c[0] = b'X';
        assert!(msg(&c).contains("bad magic"));
        let mut c = bytes.clone();
        c[10] = 17;
        assert!(msg(&c).contains("width"));
        assert!(msg(&c).starts_with("shape.codes: "));
        // Width mismatch in matching.
        let (m64, v, e) = setup(64);
        let other = m64.encode_exact(&v, e.as_ref()).unwrap();
        assert!(codes.nearest_in(&other).is_err());
        // Too few eigenpairs.
        let short = Mat::from_fn(10, 5, |_, _| 1.0);
        assert!(matches!(
            model.encode_exact(&values[..5], short.as_ref()),
            Err(CodesError::TooFewEigenpairs {
                needed: 20,
                found: 5
            })
        ));
    }
}
