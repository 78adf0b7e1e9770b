//! Per-vertex binary descriptors of one shape on the host: encoding a spectrum with a model
//! (through `lbssd-core`'s encoder, so the bits are those a microcontroller or the browser
//! computes), matching two shapes, and the `.codes` file.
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

use crate::export::TrainedModel;
use faer::MatRef;
use lbssd_core::{Code, Match, Model};
use rayon::prelude::*;
use std::path::{Path, PathBuf};

/// Errors of encoding, matching and the `.codes` file.
#[derive(Debug, thiserror::Error)]
pub enum CodesError {
    /// The core encoder or matcher rejected the input (dimension mismatch, NaN, …).
    #[error("{0}")]
    Core(#[from] lbssd_core::Error),
    /// The spectrum has fewer eigenpairs than the model consumes.
    #[error("the model needs {needed} eigenpairs, the spectrum has {found}")]
    TooFewEigenpairs {
        /// The model's `s`.
        needed: usize,
        /// The spectrum's `k`.
        found: usize,
    },
    /// The two code sets have different widths.
    #[error("cannot match {0}-bit codes against {1}-bit codes")]
    WidthMismatch(usize, usize),
    /// Reading or writing a file failed.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// A `.codes` file is invalid; the text says what is wrong.
    #[error("{path}: {what}")]
    Invalid {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        what: String,
    },
}

/// One shape's descriptors, in the width the model produces.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Codes {
    /// 16-bit codes.
    B16(Vec<u16>),
    /// 32-bit codes.
    B32(Vec<u32>),
    /// 64-bit codes.
    B64(Vec<u64>),
    /// 128-bit codes.
    B128(Vec<[u64; 2]>),
    /// 192-bit codes.
    B192(Vec<[u64; 3]>),
    /// 256-bit codes.
    B256(Vec<[u64; 4]>),
}

/// Runs `$body` with `$v` bound to the typed code vector of `$codes`.
macro_rules! with_codes {
    ($codes:expr, $v:ident => $body:expr) => {
        match $codes {
            Codes::B16($v) => $body,
            Codes::B32($v) => $body,
            Codes::B64($v) => $body,
            Codes::B128($v) => $body,
            Codes::B192($v) => $body,
            Codes::B256($v) => $body,
        }
    };
}

fn encode_typed<C: Code + Send>(
    model: &Model<'_>,
    taps: lbssd_core::ShapeBasis<'_>,
    rows: &[f32],
    s: usize,
) -> Result<Vec<C>, lbssd_core::Error> {
    rows.par_chunks(s * 256)
        .map(|block| {
            let mut out = vec![C::ZERO; block.len() / s];
            model.encode_rows(taps, block, &mut out)?;
            Ok(out)
        })
        .collect::<Result<Vec<Vec<C>>, _>>()
        .map(|v| v.concat())
}

impl Codes {
    /// Encodes every vertex of a shape: `values` are its unit-area eigenvalues and `vectors` its
    /// `#V × k` M-orthonormal eigenvectors (`k ≥ s`; the first `s` are used). Encoding goes
    /// through `lbssd_core::Model::encode_rows` in parallel blocks.
    ///
    /// # Errors
    /// [`CodesError::TooFewEigenpairs`]; [`CodesError::Core`] for non-finite input.
    pub fn encode(
        model_bytes: &[u8],
        values: &[f64],
        vectors: MatRef<'_, f64>,
    ) -> Result<Codes, CodesError> {
        let model = Model::from_bytes(model_bytes)?;
        let s = model.eigenpairs();
        if values.len() < s || vectors.ncols() < s {
            return Err(CodesError::TooFewEigenpairs {
                needed: s,
                found: values.len().min(vectors.ncols()),
            });
        }
        let eig: Vec<f32> = values[..s].iter().map(|v| *v as f32).collect();
        let mut taps = vec![lbssd_core::SplineTap::default(); s];
        let mut wks = vec![0.0f32; model.wks_weights_len()];
        let taps = model.shape_basis(&eig, &mut taps, &mut wks)?;
        let n = vectors.nrows();
        let mut rows = vec![0.0f32; n * s];
        for (x, row) in rows.chunks_exact_mut(s).enumerate() {
            for (k, r) in row.iter_mut().enumerate() {
                *r = vectors[(x, k)] as f32;
            }
        }
        Ok(match model.bits() {
            16 => Codes::B16(encode_typed(&model, taps, &rows, s)?),
            32 => Codes::B32(encode_typed(&model, taps, &rows, s)?),
            64 => Codes::B64(encode_typed(&model, taps, &rows, s)?),
            128 => Codes::B128(encode_typed(&model, taps, &rows, s)?),
            192 => Codes::B192(encode_typed(&model, taps, &rows, s)?),
            _ => Codes::B256(encode_typed(&model, taps, &rows, s)?),
        })
    }

    /// [`Codes::encode`] with a host model (exported to bytes first).
    ///
    /// # Errors
    /// As [`Codes::encode`], and the export's format errors as [`CodesError::Invalid`].
    pub fn encode_with(
        model: &TrainedModel,
        values: &[f64],
        vectors: MatRef<'_, f64>,
    ) -> Result<Codes, CodesError> {
        let bytes = model.to_bytes().map_err(|e| CodesError::Invalid {
            path: PathBuf::from("<model>"),
            what: e.to_string(),
        })?;
        Codes::encode(&bytes, values, vectors)
    }

    /// Bits per code.
    pub fn bits(&self) -> usize {
        match self {
            Codes::B16(_) => 16,
            Codes::B32(_) => 32,
            Codes::B64(_) => 64,
            Codes::B128(_) => 128,
            Codes::B192(_) => 192,
            Codes::B256(_) => 256,
        }
    }

    /// Number of codes (vertices).
    pub fn len(&self) -> usize {
        with_codes!(self, v => v.len())
    }

    /// `true` when there are no codes.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// For every code of `self`, its nearest code in `db` (lowest index among equals), through
    /// [`crate::fastmatch`] (identical to `lbssd_core::nearest`, SIMD and all cores).
    ///
    /// # Errors
    /// [`CodesError::WidthMismatch`]; [`CodesError::Core`] for an empty `db`.
    pub fn nearest_in(&self, db: &Codes) -> Result<Vec<Match>, CodesError> {
        use crate::fastmatch::nearest_all as run;
        Ok(match (self, db) {
            (Codes::B16(q), Codes::B16(d)) => run(q, d)?,
            (Codes::B32(q), Codes::B32(d)) => run(q, d)?,
            (Codes::B64(q), Codes::B64(d)) => run(q, d)?,
            (Codes::B128(q), Codes::B128(d)) => run(q, d)?,
            (Codes::B192(q), Codes::B192(d)) => run(q, d)?,
            (Codes::B256(q), Codes::B256(d)) => run(q, d)?,
            _ => return Err(CodesError::WidthMismatch(self.bits(), db.bits())),
        })
    }

    /// Expected ranks of the true matches (`truth[q]` in `db`) and top-1 matches, for CMC curves
    /// (as [`crate::eval::ranks_binary`], with the top-1 matches from [`crate::fastmatch`]).
    ///
    /// # Errors
    /// [`CodesError::WidthMismatch`].
    ///
    /// # Panics
    /// When a truth index is out of range or `db` is empty.
    pub fn ranks_in(&self, db: &Codes, truth: &[u32]) -> Result<crate::eval::Ranks, CodesError> {
        fn run<C: crate::fastmatch::FastCode>(
            q: &[C],
            d: &[C],
            truth: &[u32],
        ) -> Result<crate::eval::Ranks, CodesError> {
            assert_eq!(q.len(), truth.len(), "one truth index per query");
            let top1 = crate::fastmatch::nearest_all(q, d)?
                .into_iter()
                .map(|m| m.index)
                .collect();
            let expected = q
                .par_iter()
                .zip(truth.par_iter())
                .map(|(x, &t)| {
                    lbssd_core::rank_of(x, d, t as usize)
                        .expect("truth index in range")
                        .expected()
                })
                .collect();
            Ok(crate::eval::Ranks {
                expected,
                top1,
                candidates: d.len(),
            })
        }
        match (self, db) {
            (Codes::B16(q), Codes::B16(d)) => run(q, d, truth),
            (Codes::B32(q), Codes::B32(d)) => run(q, d, truth),
            (Codes::B64(q), Codes::B64(d)) => run(q, d, truth),
            (Codes::B128(q), Codes::B128(d)) => run(q, d, truth),
            (Codes::B192(q), Codes::B192(d)) => run(q, d, truth),
            (Codes::B256(q), Codes::B256(d)) => run(q, d, truth),
            _ => Err(CodesError::WidthMismatch(self.bits(), db.bits())),
        }
    }

    /// Every entry of `db` at the minimum Hamming distance from code `q` of `self`
    /// ([`crate::eval::tied_minima_binary`]); empty when the widths differ or `db` is empty.
    ///
    /// # Panics
    /// When `q` is out of range.
    pub fn tied_minima_in(&self, q: usize, db: &Codes) -> Vec<u32> {
        use crate::eval::tied_minima_binary as run;
        match (self, db) {
            (Codes::B16(a), Codes::B16(d)) => run(&a[q], d),
            (Codes::B32(a), Codes::B32(d)) => run(&a[q], d),
            (Codes::B64(a), Codes::B64(d)) => run(&a[q], d),
            (Codes::B128(a), Codes::B128(d)) => run(&a[q], d),
            (Codes::B192(a), Codes::B192(d)) => run(&a[q], d),
            (Codes::B256(a), Codes::B256(d)) => run(&a[q], d),
            _ => Vec::new(),
        }
    }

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
        crate::atomic::write_bytes_atomic(path, &self.to_bytes()).map_err(|source| CodesError::Io {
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
    use crate::nn::{Act, Mlp, SplitMix};
    use faer::Mat;

    fn setup(bits: usize) -> (TrainedModel, Vec<f64>, Mat<f64>) {
        let model = TrainedModel {
            eigenpairs: 20,
            spline: lbssd_core::SplineTable {
                bases: 10,
                origin: -15.0,
                spacing: 5.0,
            },
            wks_energies: None,
            zscore: None,
            mlp: Mlp::new(&[10, 16, bits], Act::Tanh, bits as u64),
        };
        let mut rng = SplitMix(1);
        let values: Vec<f64> = (0..25).map(|k| 1.5 * k as f64).collect();
        let vectors = Mat::from_fn(300, 25, |_, _| rng.normal());
        (model, values, vectors)
    }

    #[test]
    fn encode_match_and_file_round_trip_for_every_width() {
        for bits in [16, 32, 64, 128, 192, 256] {
            let (model, values, vectors) = setup(bits);
            let codes = Codes::encode_with(&model, &values, vectors.as_ref()).unwrap();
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
    fn fast_ranks_and_matches_equal_the_core_ones() {
        for bits in [16, 64] {
            let (model, values, vectors) = setup(bits);
            let a = Codes::encode_with(&model, &values, vectors.as_ref()).unwrap();
            let mut rng = SplitMix(7);
            let shuffled = Mat::from_fn(300, 25, |i, j| {
                vectors[((i * 7) % 300, j)] + 0.1 * rng.normal()
            });
            let b = Codes::encode_with(&model, &values, shuffled.as_ref()).unwrap();
            let truth: Vec<u32> = (0..300).map(|i| ((i * 7) % 300) as u32).collect();
            let got = a.ranks_in(&b, &truth).unwrap();
            let want = match (&a, &b) {
                (Codes::B16(q), Codes::B16(d)) => crate::eval::ranks_binary(q, d, &truth),
                (Codes::B64(q), Codes::B64(d)) => crate::eval::ranks_binary(q, d, &truth),
                _ => unreachable!(),
            };
            assert_eq!(got, want);
        }
    }

    #[test]
    fn bad_codes_files_name_the_problem() {
        let (model, values, vectors) = setup(32);
        let codes = Codes::encode_with(&model, &values, vectors.as_ref()).unwrap();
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
        let other = Codes::encode_with(&m64, &v, e.as_ref()).unwrap();
        assert!(codes.nearest_in(&other).is_err());
        // Too few eigenpairs.
        let short = Mat::from_fn(10, 5, |_, _| 1.0);
        assert!(matches!(
            Codes::encode_with(&model, &values[..5], short.as_ref()),
            Err(CodesError::TooFewEigenpairs {
                needed: 20,
                found: 5
            })
        ));
    }
}
