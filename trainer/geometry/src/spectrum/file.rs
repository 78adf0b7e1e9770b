//! Spectrum files (`.spec`): eigenpairs plus the metadata that ties them to a mesh, so training
//! and encoding never recompute them: the layout, the encoder and the checked decoder.
//!
//! # `.spec` format, version 1 (all integers and floats little-endian)
//!
//! | offset | size | field |
//! |---|---|---|
//! | 0 | 8 | magic `b"LBSSDSPC"` |
//! | 8 | 4 | version `u32` = 1 |
//! | 12 | 4 | flags `u32`: bit 0 set = eigenvectors stored as `f32`, clear = `f64`; other bits 0 |
//! | 16 | 8 | `n` = vertex count `u64` |
//! | 24 | 8 | `k` = eigenpair count `u64` (`1 ≤ k < n`) |
//! | 32 | 8 | area scale `f64` (positions were multiplied by it before assembly; λ in the mesh's units = λ·scale²) |
//! | 40 | 8 | mesh checksum `u64`, see [`mesh_checksum`] |
//! | 48 | 8 | shift σ used by the solver `f64` |
//! | 56 | 8 | max relative residual `f64` |
//! | 64 | 8 | orthogonality error `max|ΦᵀMΦ − I|` `f64` |
//! | 72 | 8 | reserved, 0 (readers reject other values) |
//! | 80 | 8k | eigenvalues `f64`, ascending |
//! | 80 + 8k | 8k | per-pair relative residuals `f64` |
//! | 80 + 16k | 8nk or 4nk | eigenvectors, column-major `n × k` (column j = eigenvector j, M-orthonormal) |
//! | end − 8 | 8 | CRC-64/XZ of every preceding byte |
//!
//! Files are written atomically by the trainer (`lbssd_trainer::formats::spec`: to a temporary
//! file in the target's directory, flushed, then renamed over the target), so a reader never
//! sees a half-written file. This crate only encodes and decodes the bytes.

use super::{mesh_checksum, CRC64};
use crate::eigen::Spectrum;
use crate::mesh::Mesh;
use faer::Mat;
use std::path::{Path, PathBuf};

/// First 8 bytes of every `.spec` file.
pub const MAGIC: [u8; 8] = *b"LBSSDSPC";

/// The format version this code writes and reads.
pub const VERSION: u32 = 1;

/// Size of the fixed header in bytes.
pub const HEADER_LEN: usize = 80;

const FLAG_F32: u32 = 1;

/// How eigenvectors are stored on disk.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Precision {
    /// 8 bytes per entry, lossless (default).
    #[default]
    F64,
    /// 4 bytes per entry; relative rounding 6e-8, enough for descriptors, halves the file.
    F32,
}

/// Errors reading or writing spectrum and NumPy files.
#[derive(Debug, thiserror::Error)]
pub enum SpectrumFileError {
    /// The operating system refused a read, write or rename.
    #[error("{path}: {source}")]
    Io {
        /// The file involved.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The file does not start with [`MAGIC`].
    #[error("{path}: not a spectrum file (bad magic)")]
    BadMagic {
        /// The file.
        path: PathBuf,
    },
    /// The file's version is not [`VERSION`].
    #[error("{path}: unsupported spectrum file version {version} (this build reads {VERSION})")]
    UnsupportedVersion {
        /// The file.
        path: PathBuf,
        /// Version found.
        version: u32,
    },
    /// The file is shorter (or longer) than its header says.
    #[error("{path}: truncated or oversized: header implies {expected} bytes, file has {actual}")]
    Truncated {
        /// The file.
        path: PathBuf,
        /// Size implied by `n`, `k` and the flags.
        expected: u64,
        /// Actual size.
        actual: u64,
    },
    /// The header is inconsistent (unknown flags, `k ≥ n`, sizes overflowing).
    #[error("{path}: bad header: {reason}")]
    BadHeader {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: &'static str,
    },
    /// The trailing CRC-64 does not match the content: the file is corrupt.
    #[error("{path}: checksum mismatch (stored {stored:016x}, computed {computed:016x})")]
    ChecksumMismatch {
        /// The file.
        path: PathBuf,
        /// CRC stored in the file.
        stored: u64,
        /// CRC of the bytes read.
        computed: u64,
    },
    /// A stored value is unusable: a NaN or infinite number, a non-positive area scale, or
    /// eigenvalues out of ascending order (the file's CRC was valid, so it was written so).
    #[error("{path}: {what}")]
    BadValue {
        /// The file.
        path: PathBuf,
        /// Which value and what is wrong with it.
        what: String,
    },
    /// The spectrum belongs to another mesh: its stored [`mesh_checksum`] or vertex count differs
    /// from the mesh's.
    #[error(
        "{path}: spectrum is for a different mesh (mesh checksum {stored:016x}, {n} vertices; \
         the mesh has checksum {actual:016x}, {mesh_n} vertices)"
    )]
    MeshMismatch {
        /// The spectrum file.
        path: PathBuf,
        /// Checksum stored in the file.
        stored: u64,
        /// Vertex count of the file.
        n: usize,
        /// Checksum of the mesh it was paired with.
        actual: u64,
        /// Vertex count of that mesh.
        mesh_n: usize,
    },
    /// Data to write is inconsistent (vector rows ≠ n, an `.npz` member over 4 GiB, …).
    #[error("cannot write: {0}")]
    Invalid(&'static str),
}

/// A spectrum with the metadata stored next to it.
#[derive(Clone, Debug, PartialEq)]
pub struct SpectrumRecord {
    /// Eigenvalues, ascending, `k` (unit-area units when `area_scale ≠ 1`).
    pub values: Vec<f64>,
    /// Per-pair relative residuals, `k` (definition in [`crate::eigen::Spectrum::residuals`]).
    pub residuals: Vec<f64>,
    /// Eigenvectors, `n × k`, M-orthonormal, signed by the rule in [`crate::eigen`].
    pub vectors: Mat<f64>,
    /// Factor applied to positions before assembly (see [`crate::operators::Operators`]).
    pub area_scale: f64,
    /// [`mesh_checksum`] of the mesh the spectrum belongs to.
    pub mesh_checksum: u64,
    /// Shift σ the solver used.
    pub shift: f64,
    /// Max relative residual.
    pub max_residual: f64,
    /// `max|ΦᵀMΦ − I|`.
    pub orthogonality_error: f64,
}

impl SpectrumRecord {
    /// Bundles a solver result with its mesh's metadata.
    pub fn new(spectrum: &Spectrum, mesh_checksum: u64, area_scale: f64, shift: f64) -> Self {
        Self {
            values: spectrum.values.clone(),
            residuals: spectrum.residuals.clone(),
            vectors: spectrum.vectors.clone(),
            area_scale,
            mesh_checksum,
            shift,
            max_residual: spectrum.max_residual,
            orthogonality_error: spectrum.orthogonality_error,
        }
    }

    /// Vertex count `n`.
    pub fn n(&self) -> usize {
        self.vectors.nrows()
    }

    /// Eigenpair count `k`.
    pub fn k(&self) -> usize {
        self.values.len()
    }

    /// Serialises to the `.spec` byte layout (see the module docs).
    ///
    /// # Errors
    /// [`SpectrumFileError::Invalid`] when `values`, `residuals` and `vectors` disagree on `k`.
    pub fn to_bytes(&self, precision: Precision) -> Result<Vec<u8>, SpectrumFileError> {
        let (n, k) = (self.n(), self.k());
        if self.vectors.ncols() != k || self.residuals.len() != k {
            return Err(SpectrumFileError::Invalid(
                "values, residuals and vectors disagree on k",
            ));
        }
        let width = if precision == Precision::F32 { 4 } else { 8 };
        let mut out = Vec::with_capacity(HEADER_LEN + 16 * k + width * n * k + 8);
        out.extend_from_slice(&MAGIC);
        out.extend_from_slice(&VERSION.to_le_bytes());
        let flags = if precision == Precision::F32 {
            FLAG_F32
        } else {
            0
        };
        out.extend_from_slice(&flags.to_le_bytes());
        out.extend_from_slice(&(n as u64).to_le_bytes());
        out.extend_from_slice(&(k as u64).to_le_bytes());
        out.extend_from_slice(&self.area_scale.to_le_bytes());
        out.extend_from_slice(&self.mesh_checksum.to_le_bytes());
        for x in [self.shift, self.max_residual, self.orthogonality_error] {
            out.extend_from_slice(&x.to_le_bytes());
        }
        out.extend_from_slice(&0u64.to_le_bytes());
        for x in self.values.iter().chain(&self.residuals) {
            out.extend_from_slice(&x.to_le_bytes());
        }
        for j in 0..k {
            for i in 0..n {
                let v = self.vectors[(i, j)];
                match precision {
                    Precision::F64 => out.extend_from_slice(&v.to_le_bytes()),
                    Precision::F32 => out.extend_from_slice(&(v as f32).to_le_bytes()),
                }
            }
        }
        let crc = CRC64.checksum(&out);
        out.extend_from_slice(&crc.to_le_bytes());
        Ok(out)
    }

    /// Parses the `.spec` byte layout; `path` only names the source in errors.
    ///
    /// # Errors
    /// [`SpectrumFileError::BadMagic`], [`SpectrumFileError::UnsupportedVersion`],
    /// [`SpectrumFileError::BadHeader`], [`SpectrumFileError::Truncated`],
    /// [`SpectrumFileError::ChecksumMismatch`], [`SpectrumFileError::BadValue`] (NaN or infinite
    /// numbers, a non-positive area scale, eigenvalues out of order). Sizes are checked against
    /// the byte count before anything is allocated.
    pub fn from_bytes(bytes: &[u8], path: &Path) -> Result<Self, SpectrumFileError> {
        let p = || path.to_path_buf();
        let actual = bytes.len() as u64;
        if bytes.len() < 8 || bytes[..8] != MAGIC {
            return Err(SpectrumFileError::BadMagic { path: p() });
        }
        if bytes.len() < HEADER_LEN + 8 {
            return Err(SpectrumFileError::Truncated {
                path: p(),
                expected: (HEADER_LEN + 8) as u64,
                actual,
            });
        }
        let u32_at = |o: usize| u32::from_le_bytes(bytes[o..o + 4].try_into().unwrap_or([0; 4]));
        let u64_at = |o: usize| u64::from_le_bytes(bytes[o..o + 8].try_into().unwrap_or([0; 8]));
        let f64_at = |o: usize| f64::from_bits(u64_at(o));
        let version = u32_at(8);
        if version != VERSION {
            return Err(SpectrumFileError::UnsupportedVersion { path: p(), version });
        }
        let flags = u32_at(12);
        if flags & !FLAG_F32 != 0 {
            return Err(SpectrumFileError::BadHeader {
                path: p(),
                reason: "unknown flag bits",
            });
        }
        let width: u64 = if flags & FLAG_F32 != 0 { 4 } else { 8 };
        let (n64, k64) = (u64_at(16), u64_at(24));
        if u64_at(72) != 0 {
            return Err(SpectrumFileError::BadHeader {
                path: p(),
                reason: "reserved bytes 72..80 are not zero",
            });
        }
        if k64 == 0 || k64 >= n64 {
            return Err(SpectrumFileError::BadHeader {
                path: p(),
                reason: "need 1 ≤ k < n",
            });
        }
        let expected = n64
            .checked_mul(k64)
            .and_then(|nk| nk.checked_mul(width))
            .and_then(|v| v.checked_add(16 * k64))
            .and_then(|v| v.checked_add((HEADER_LEN + 8) as u64))
            .ok_or(SpectrumFileError::BadHeader {
                path: p(),
                reason: "n·k overflows",
            })?;
        if expected != actual {
            return Err(SpectrumFileError::Truncated {
                path: p(),
                expected,
                actual,
            });
        }
        let body = &bytes[..bytes.len() - 8];
        let stored = u64_at(bytes.len() - 8);
        let computed = CRC64.checksum(body);
        if stored != computed {
            return Err(SpectrumFileError::ChecksumMismatch {
                path: p(),
                stored,
                computed,
            });
        }
        let (n, k) = (n64 as usize, k64 as usize);
        let values: Vec<f64> = (0..k).map(|j| f64_at(HEADER_LEN + 8 * j)).collect();
        let residuals: Vec<f64> = (0..k).map(|j| f64_at(HEADER_LEN + 8 * (k + j))).collect();
        let base = HEADER_LEN + 16 * k;
        let vectors = if width == 8 {
            Mat::from_fn(n, k, |i, j| f64_at(base + 8 * (j * n + i)))
        } else {
            Mat::from_fn(n, k, |i, j| {
                let o = base + 4 * (j * n + i);
                f32::from_bits(u32_at(o)) as f64
            })
        };
        let record = Self {
            values,
            residuals,
            vectors,
            area_scale: f64_at(32),
            mesh_checksum: u64_at(40),
            shift: f64_at(48),
            max_residual: f64_at(56),
            orthogonality_error: f64_at(64),
        };
        record
            .check_values()
            .map_err(|what| SpectrumFileError::BadValue { path: p(), what })?;
        Ok(record)
    }

    /// What a usable record satisfies: every number finite, a positive area scale, ascending
    /// eigenvalues. The message names the first value that is not.
    fn check_values(&self) -> Result<(), String> {
        let scalars = [
            ("area scale", self.area_scale),
            ("shift", self.shift),
            ("max residual", self.max_residual),
            ("orthogonality error", self.orthogonality_error),
        ];
        if let Some((name, v)) = scalars.iter().find(|(_, v)| !v.is_finite()) {
            return Err(format!("{name} is {v}"));
        }
        if self.area_scale <= 0.0 {
            return Err(format!("area scale is {}, must be > 0", self.area_scale));
        }
        if let Some(j) = self.values.iter().position(|v| !v.is_finite()) {
            return Err(format!("eigenvalue {j} is {}", self.values[j]));
        }
        if let Some(j) = self.residuals.iter().position(|v| !v.is_finite()) {
            return Err(format!("residual {j} is {}", self.residuals[j]));
        }
        if let Some(j) = self.values.windows(2).position(|w| w[1] < w[0]) {
            return Err(format!(
                "eigenvalues not ascending: λ{} = {} > λ{} = {}",
                j,
                self.values[j],
                j + 1,
                self.values[j + 1]
            ));
        }
        for j in 0..self.k() {
            if let Some(i) = self.vectors.col(j).iter().position(|v| !v.is_finite()) {
                return Err(format!("eigenvector {j} is non-finite at vertex {i}"));
            }
        }
        Ok(())
    }

    /// Checks that this record belongs to `mesh` (same [`mesh_checksum`] and vertex count);
    /// `path` names the record's file in the error.
    ///
    /// # Errors
    /// [`SpectrumFileError::MeshMismatch`].
    pub fn check_mesh(&self, mesh: &Mesh, path: &Path) -> Result<(), SpectrumFileError> {
        let actual = mesh_checksum(mesh);
        if actual != self.mesh_checksum || self.n() != mesh.vertices.len() {
            return Err(SpectrumFileError::MeshMismatch {
                path: path.to_path_buf(),
                stored: self.mesh_checksum,
                n: self.n(),
                actual,
                mesh_n: mesh.vertices.len(),
            });
        }
        Ok(())
    }

    /// Reads a `.spec` file.
    ///
    /// # Errors
    /// [`SpectrumFileError::Io`] and those of [`from_bytes`](Self::from_bytes).
    pub fn read(path: &Path) -> Result<Self, SpectrumFileError> {
        let bytes = std::fs::read(path).map_err(|source| SpectrumFileError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_bytes(&bytes, path)
    }
}
