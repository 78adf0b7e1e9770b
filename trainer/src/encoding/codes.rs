//! Per-vertex binary descriptors of one shape on the host ([`Codes`]): the **bit-exact**
//! encoder ([`Codes::encode_exact`], through `lbssd-core`'s per-vertex encoder, so the bits are
//! those a microcontroller or the browser computes) and matching two shapes through
//! [`super::fastmatch`]. The fast batched encoder, whose bits may differ near zero, is
//! [`super::batch::BatchEncoder`]; the `.codes` file is `crate::formats::codes`.

use faer::MatRef;
use lbssd_core::{Code, Match, Model};
use rayon::prelude::*;
use std::path::PathBuf;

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
pub(crate) use with_codes;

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
    /// Encodes every vertex of a shape, **bit for bit as `lbssd-core` does** on a
    /// microcontroller or in the browser: `model_bytes` is a `.lbssd` file, `values` the
    /// shape's unit-area eigenvalues and `vectors` its `#V × k` M-orthonormal eigenvectors
    /// (`k ≥ s`; the first `s` are used). Runs `lbssd_core::Model::encode_rows` in parallel
    /// blocks of vertices; about 20× slower than [`super::batch::BatchEncoder`], which may flip
    /// bits whose pre-activation is within rounding of zero.
    ///
    /// # Errors
    /// [`CodesError::TooFewEigenpairs`]; [`CodesError::Core`] for non-finite input.
    pub fn encode_exact(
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

    /// The codes as a `#V × r` matrix of signs: entry `(v, i)` is `+1` when bit `i` of vertex
    /// `v`'s code is set, `−1` otherwise (bit order as in `lbssd_core`). For two such rows `a`,
    /// `b`, `‖a − b‖² = 4 · Hamming distance`, so Euclidean nearest neighbours over these rows are
    /// Hamming nearest neighbours (what the refinement's initial map uses).
    pub fn signs(&self) -> faer::Mat<f64> {
        let r = self.bits();
        with_codes!(self, v => faer::Mat::from_fn(v.len(), r, |x, i| {
            if v[x].bit(i) { 1.0 } else { -1.0 }
        }))
    }

    /// The codes at `indices`, in that order (an index may repeat): the query codes of a test
    /// pair whose ground truth names only some vertices (template points).
    ///
    /// # Panics
    /// When an index is out of range.
    pub fn select(&self, indices: &[u32]) -> Codes {
        macro_rules! pick {
            ($variant:ident, $v:expr) => {
                Codes::$variant(indices.iter().map(|&i| $v[i as usize]).collect())
            };
        }
        match self {
            Codes::B16(v) => pick!(B16, v),
            Codes::B32(v) => pick!(B32, v),
            Codes::B64(v) => pick!(B64, v),
            Codes::B128(v) => pick!(B128, v),
            Codes::B192(v) => pick!(B192, v),
            Codes::B256(v) => pick!(B256, v),
        }
    }

    /// For every code of `self`, its nearest code in `db` (lowest index among equals), through
    /// [`super::fastmatch`] (identical to `lbssd_core::nearest`, SIMD and all cores).
    ///
    /// # Errors
    /// [`CodesError::WidthMismatch`]; [`CodesError::Core`] for an empty `db`.
    pub fn nearest_in(&self, db: &Codes) -> Result<Vec<Match>, CodesError> {
        self.nearest_in_with(db, super::fastmatch::Backend::detect())
    }

    /// [`Codes::nearest_in`] on a chosen matching backend (the same results on every backend;
    /// one this CPU lacks runs the portable loop).
    ///
    /// # Errors
    /// As [`Codes::nearest_in`].
    pub fn nearest_in_with(
        &self,
        db: &Codes,
        backend: super::fastmatch::Backend,
    ) -> Result<Vec<Match>, CodesError> {
        use super::fastmatch::nearest_all_with as run;
        Ok(match (self, db) {
            (Codes::B16(q), Codes::B16(d)) => run(backend, q, d)?,
            (Codes::B32(q), Codes::B32(d)) => run(backend, q, d)?,
            (Codes::B64(q), Codes::B64(d)) => run(backend, q, d)?,
            (Codes::B128(q), Codes::B128(d)) => run(backend, q, d)?,
            (Codes::B192(q), Codes::B192(d)) => run(backend, q, d)?,
            (Codes::B256(q), Codes::B256(d)) => run(backend, q, d)?,
            _ => return Err(CodesError::WidthMismatch(self.bits(), db.bits())),
        })
    }
}
