//! Spectrum files (`.spec`): eigenpairs plus the metadata that ties them to a mesh, so training
//! and encoding never recompute them; and a NumPy export (`.npz`).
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
//! Files are written atomically: to a temporary file in the target's directory, flushed, then
//! renamed over the target, so a reader never sees a half-written file.

use crate::eigen::Spectrum;
use crate::mesh::Mesh;
use faer::Mat;
use sprs::CsMat;
use std::path::{Path, PathBuf};

/// First 8 bytes of every `.spec` file.
pub const MAGIC: [u8; 8] = *b"LBSSDSPC";
/// The format version this code writes and reads.
pub const VERSION: u32 = 1;
/// Size of the fixed header in bytes.
pub const HEADER_LEN: usize = 80;
const FLAG_F32: u32 = 1;

const CRC64: crc::Crc<u64> = crc::Crc::<u64>::new(&crc::CRC_64_XZ);
const CRC32: crc::Crc<u32> = crc::Crc::<u32>::new(&crc::CRC_32_ISO_HDLC);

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
    /// Per-pair relative residuals, `k` (definition in [`Spectrum::residuals`]).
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

    /// Writes the record to `path` atomically (temporary file in the same directory + rename).
    ///
    /// # Errors
    /// [`SpectrumFileError::Io`] and those of [`to_bytes`](Self::to_bytes).
    pub fn write(&self, path: &Path, precision: Precision) -> Result<(), SpectrumFileError> {
        let bytes = self.to_bytes(precision)?;
        write_atomically(path, &bytes)
    }

    /// [`write`](Self::write) staged in `tx`: the file appears when `tx` is committed.
    ///
    /// # Errors
    /// As [`write`](Self::write).
    pub fn stage(
        &self,
        tx: &mut crate::atomic::Transaction,
        path: &Path,
        precision: Precision,
    ) -> Result<(), SpectrumFileError> {
        let bytes = self.to_bytes(precision)?;
        tx.write_bytes(path, &bytes)
            .map_err(|source| SpectrumFileError::Io {
                path: path.to_path_buf(),
                source,
            })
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

/// CRC-64/XZ of a mesh: over `#V` and `#F` as `u64`, then every vertex coordinate as `f64`
/// (x, y, z per vertex), then every face index as `u32`, all little-endian. Any change of
/// geometry, connectivity or order changes it (with overwhelming probability).
pub fn mesh_checksum(mesh: &Mesh) -> u64 {
    let mut d = CRC64.digest();
    d.update(&(mesh.vertices.len() as u64).to_le_bytes());
    d.update(&(mesh.faces.len() as u64).to_le_bytes());
    for v in &mesh.vertices {
        for x in v {
            d.update(&x.to_le_bytes());
        }
    }
    for f in &mesh.faces {
        for i in f {
            d.update(&i.to_le_bytes());
        }
    }
    d.finalize()
}

/// [`crate::atomic::write_bytes_atomic`] with this module's error type.
fn write_atomically(path: &Path, bytes: &[u8]) -> Result<(), SpectrumFileError> {
    crate::atomic::write_bytes_atomic(path, bytes).map_err(|source| SpectrumFileError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// One `.npy` array: `descr` is the NumPy dtype string (`<f8`, `<i8`, `<u8`), `shape` its shape,
/// `fortran` true for column-major data.
fn npy(descr: &str, shape: &[usize], fortran: bool, data: &[u8]) -> Vec<u8> {
    let shape_txt = match shape.len() {
        0 => "()".to_string(),
        1 => format!("({},)", shape[0]),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(|s| s.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    };
    let mut header = format!(
        "{{'descr': '{descr}', 'fortran_order': {}, 'shape': {shape_txt}, }}",
        if fortran { "True" } else { "False" }
    );
    // Magic (6) + version (2) + length (2) + header, padded with spaces to a multiple of 64,
    // ending in '\n' (NumPy format 1.0).
    let total = 10 + header.len() + 1;
    header.push_str(&" ".repeat((64 - total % 64) % 64));
    header.push('\n');
    let mut out = Vec::with_capacity(10 + header.len() + data.len());
    out.extend_from_slice(b"\x93NUMPY\x01\x00");
    out.extend_from_slice(&(header.len() as u16).to_le_bytes());
    out.extend_from_slice(header.as_bytes());
    out.extend_from_slice(data);
    out
}

/// Writes a dense matrix as a NumPy `.npy` file (`<f8`, Fortran order, shape `(rows, cols)`),
/// atomically.
///
/// # Errors
/// [`SpectrumFileError::Io`].
pub fn write_npy(path: &Path, m: &Mat<f64>) -> Result<(), SpectrumFileError> {
    let (r, c) = (m.nrows(), m.ncols());
    let data = le_f64((0..c).flat_map(|j| (0..r).map(move |i| m[(i, j)])));
    write_atomically(path, &npy("<f8", &[r, c], true, &data))
}

fn le_f64(xs: impl IntoIterator<Item = f64>) -> Vec<u8> {
    xs.into_iter().flat_map(|x| x.to_le_bytes()).collect()
}

fn le_i64(xs: impl IntoIterator<Item = usize>) -> Vec<u8> {
    xs.into_iter()
        .flat_map(|x| (x as i64).to_le_bytes())
        .collect()
}

/// A stored (uncompressed) zip archive of named members (no zip64: each member and the whole
/// archive must stay below 4 GiB).
fn zip_stored(members: &[(String, Vec<u8>)]) -> Result<Vec<u8>, SpectrumFileError> {
    let mut out = Vec::new();
    let mut central = Vec::new();
    // 1980-01-01 00:00 in DOS format: fixed so identical inputs give identical files.
    let (dos_time, dos_date) = (0u16, (1u16 << 5) | 1);
    for (name, data) in members {
        let size = u32::try_from(data.len())
            .map_err(|_| SpectrumFileError::Invalid("npz member larger than 4 GiB"))?;
        let offset = u32::try_from(out.len())
            .map_err(|_| SpectrumFileError::Invalid("npz archive larger than 4 GiB"))?;
        let crc = CRC32.checksum(data);
        let mut common = Vec::new();
        common.extend_from_slice(&20u16.to_le_bytes()); // version needed
        common.extend_from_slice(&0u16.to_le_bytes()); // flags
        common.extend_from_slice(&0u16.to_le_bytes()); // method: stored
        common.extend_from_slice(&dos_time.to_le_bytes());
        common.extend_from_slice(&dos_date.to_le_bytes());
        common.extend_from_slice(&crc.to_le_bytes());
        common.extend_from_slice(&size.to_le_bytes());
        common.extend_from_slice(&size.to_le_bytes());
        common.extend_from_slice(&(name.len() as u16).to_le_bytes());
        common.extend_from_slice(&0u16.to_le_bytes()); // extra length
        out.extend_from_slice(&0x0403_4b50u32.to_le_bytes());
        out.extend_from_slice(&common);
        out.extend_from_slice(name.as_bytes());
        out.extend_from_slice(data);
        central.extend_from_slice(&0x0201_4b50u32.to_le_bytes());
        central.extend_from_slice(&20u16.to_le_bytes()); // version made by
        central.extend_from_slice(&common);
        central.extend_from_slice(&0u16.to_le_bytes()); // comment length
        central.extend_from_slice(&0u16.to_le_bytes()); // disk number
        central.extend_from_slice(&0u16.to_le_bytes()); // internal attributes
        central.extend_from_slice(&0u32.to_le_bytes()); // external attributes
        central.extend_from_slice(&offset.to_le_bytes());
        central.extend_from_slice(name.as_bytes());
    }
    let cd_offset = u32::try_from(out.len())
        .map_err(|_| SpectrumFileError::Invalid("npz archive larger than 4 GiB"))?;
    let cd_len = central.len() as u32;
    out.extend_from_slice(&central);
    let count = members.len() as u16;
    out.extend_from_slice(&0x0605_4b50u32.to_le_bytes());
    out.extend_from_slice(&0u16.to_le_bytes());
    out.extend_from_slice(&0u16.to_le_bytes());
    out.extend_from_slice(&count.to_le_bytes());
    out.extend_from_slice(&count.to_le_bytes());
    out.extend_from_slice(&cd_len.to_le_bytes());
    out.extend_from_slice(&cd_offset.to_le_bytes());
    out.extend_from_slice(&0u16.to_le_bytes());
    Ok(out)
}

/// Writes an uncompressed `.npz` (a zip of `.npy` files, readable by `numpy.load`) holding:
///
/// - `L_data` (`<f8`), `L_indices`, `L_indptr` (`<i8`), `L_shape` (`<i8`, `(2,)`): the stiffness
///   in CSC form, so `scipy.sparse.csc_matrix((z["L_data"], z["L_indices"], z["L_indptr"]),
///   shape=tuple(z["L_shape"]))` rebuilds it;
/// - `M_diag` (`<f8`, `(n,)`): the lumped mass diagonal (`M = scipy.sparse.diags(z["M_diag"])`);
/// - `eigenvalues` (`<f8`, `(k,)`) and `eigenvectors` (`<f8`, `(n, k)`, Fortran order), when a
///   record is given; `residuals` (`<f8`, `(k,)`);
/// - `area_scale` (`<f8`, scalar) and `mesh_checksum` (`<u8`, scalar).
///
/// Written atomically like [`SpectrumRecord::write`].
///
/// # Errors
/// [`SpectrumFileError::Invalid`] if `stiffness` is not `n × n` with `n = mass.len()`, the
/// record's `n` differs, or a member exceeds 4 GiB; [`SpectrumFileError::Io`].
pub fn write_npz(
    path: &Path,
    stiffness: &CsMat<f64>,
    mass: &[f64],
    record: Option<&SpectrumRecord>,
    area_scale: f64,
    mesh_checksum: u64,
) -> Result<(), SpectrumFileError> {
    let bytes = npz_bytes(stiffness, mass, record, area_scale, mesh_checksum)?;
    write_atomically(path, &bytes)
}

/// [`write_npz`] staged in `tx`: the file appears when `tx` is committed.
///
/// # Errors
/// As [`write_npz`].
pub fn stage_npz(
    tx: &mut crate::atomic::Transaction,
    path: &Path,
    stiffness: &CsMat<f64>,
    mass: &[f64],
    record: Option<&SpectrumRecord>,
    area_scale: f64,
    mesh_checksum: u64,
) -> Result<(), SpectrumFileError> {
    let bytes = npz_bytes(stiffness, mass, record, area_scale, mesh_checksum)?;
    tx.write_bytes(path, &bytes)
        .map_err(|source| SpectrumFileError::Io {
            path: path.to_path_buf(),
            source,
        })
}

/// The bytes of [`write_npz`]'s archive.
fn npz_bytes(
    stiffness: &CsMat<f64>,
    mass: &[f64],
    record: Option<&SpectrumRecord>,
    area_scale: f64,
    mesh_checksum: u64,
) -> Result<Vec<u8>, SpectrumFileError> {
    let n = mass.len();
    if stiffness.rows() != n || stiffness.cols() != n {
        return Err(SpectrumFileError::Invalid("stiffness is not n × n"));
    }
    if record.is_some_and(|r| r.n() != n) {
        return Err(SpectrumFileError::Invalid("spectrum has a different n"));
    }
    let csc = if stiffness.is_csc() {
        stiffness.clone()
    } else {
        stiffness.to_csc()
    };
    let indptr: Vec<usize> = (0..=n).map(|c| csc.indptr().index(c)).collect();
    let mut members = vec![
        (
            "L_data.npy".to_string(),
            npy(
                "<f8",
                &[csc.nnz()],
                false,
                &le_f64(csc.data().iter().copied()),
            ),
        ),
        (
            "L_indices.npy".to_string(),
            npy(
                "<i8",
                &[csc.nnz()],
                false,
                &le_i64(csc.indices().iter().copied()),
            ),
        ),
        (
            "L_indptr.npy".to_string(),
            npy("<i8", &[n + 1], false, &le_i64(indptr)),
        ),
        (
            "L_shape.npy".to_string(),
            npy("<i8", &[2], false, &le_i64([n, n])),
        ),
        (
            "M_diag.npy".to_string(),
            npy("<f8", &[n], false, &le_f64(mass.iter().copied())),
        ),
        (
            "area_scale.npy".to_string(),
            npy("<f8", &[], false, &area_scale.to_le_bytes()),
        ),
        (
            "mesh_checksum.npy".to_string(),
            npy("<u8", &[], false, &mesh_checksum.to_le_bytes()),
        ),
    ];
    if let Some(r) = record {
        let k = r.k();
        members.push((
            "eigenvalues.npy".to_string(),
            npy("<f8", &[k], false, &le_f64(r.values.iter().copied())),
        ));
        members.push((
            "residuals.npy".to_string(),
            npy("<f8", &[k], false, &le_f64(r.residuals.iter().copied())),
        ));
        let data = le_f64((0..k).flat_map(|j| (0..n).map(move |i| r.vectors[(i, j)])));
        members.push((
            "eigenvectors.npy".to_string(),
            npy("<f8", &[n, k], true, &data),
        ));
    }
    zip_stored(&members)
}

/// Why [`compute`] failed.
#[derive(Debug, thiserror::Error)]
pub enum ComputeError {
    /// The operators could not be built (empty mesh, zero area, …).
    #[error("building the Laplacian: {0}")]
    Operators(#[from] crate::operators::OperatorError),
    /// The eigensolver failed or its result did not pass the residual check.
    #[error("eigensolver: {0}")]
    Eigen(#[from] crate::eigen::EigenError),
}

/// A mesh's operators, spectrum and how long each took.
#[derive(Clone, Debug)]
pub struct Computed {
    /// Unit-area cotangent stiffness and lumped mass.
    pub operators: crate::operators::Operators,
    /// The eigenpairs with their metadata, ready for [`SpectrumRecord::write`].
    pub record: SpectrumRecord,
    /// Solver diagnostics.
    pub stats: crate::eigen::SolveStats,
    /// Wall time of the operator assembly, seconds.
    pub operator_seconds: f64,
    /// Wall time of the eigensolve (factorisation included), seconds.
    pub eigen_seconds: f64,
}

/// The whole `lbssd spectrum` computation: unit-area operators of `mesh`
/// ([`crate::operators::build`]), then [`crate::eigen::solve`] with `params`.
///
/// # Errors
/// [`ComputeError::Operators`] or [`ComputeError::Eigen`].
pub fn compute(mesh: &Mesh, params: &crate::eigen::EigenParams) -> Result<Computed, ComputeError> {
    let t0 = std::time::Instant::now();
    let operators = crate::operators::build(mesh)?;
    let operator_seconds = t0.elapsed().as_secs_f64();
    let t1 = std::time::Instant::now();
    let spectrum = crate::eigen::solve(&operators.stiffness, &operators.mass, params)?;
    let eigen_seconds = t1.elapsed().as_secs_f64();
    let record = SpectrumRecord::new(
        &spectrum,
        mesh_checksum(mesh),
        operators.area_scale,
        spectrum.stats.shift,
    );
    Ok(Computed {
        operators,
        record,
        stats: spectrum.stats,
        operator_seconds,
        eigen_seconds,
    })
}
