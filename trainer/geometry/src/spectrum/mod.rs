//! A mesh's spectrum end to end: unit-area cotangent operators ([`crate::operators`]), the `k`
//! smallest eigenpairs ([`crate::eigen`]), the record stored next to them (residuals, shift, the
//! mesh checksum that ties them to their mesh) and its `.spec` byte format ([`mod@file`]).
//!
//! Owns: [`compute`], [`mesh_checksum`], [`PreparedShape`] (a named mesh with its unit-area
//! spectrum, what training and evaluation consume) and the `.spec` layout. Imports only from
//! this crate's mesh, operators and eigen modules.

pub mod file;

pub use file::{Precision, SpectrumFileError, SpectrumRecord};

use crate::clock::Stopwatch;
use crate::mesh::Mesh;
use faer::Mat;

/// The CRC of mesh checksums and `.spec` files, slice-by-16 (a 32 KiB table; several times the
/// bytewise table's speed on the tens of megabytes of a `.spec`, the same checksum).
const CRC64: crc::Crc<u64, crc::Table<16>> = crc::Crc::<u64, crc::Table<16>>::new(&crc::CRC_64_XZ);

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
    /// The eigenpairs with their metadata, ready to be stored (`.spec`, [`mod@file`]).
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
    let t0 = Stopwatch::start();
    let operators = crate::operators::build(mesh)?;
    let operator_seconds = t0.seconds();
    let t1 = Stopwatch::start();
    let spectrum = crate::eigen::solve(&operators.stiffness, &operators.mass, params)?;
    let eigen_seconds = t1.seconds();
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

/// Tests' shorthand: [`compute`] with `k` eigenpairs and the default solver settings (panics on
/// an error, which a test set-up never expects).
#[cfg(test)]
pub(crate) fn computed(mesh: &Mesh, k: usize) -> Computed {
    compute(
        mesh,
        &crate::eigen::EigenParams {
            k,
            ..Default::default()
        },
    )
    .unwrap()
}

/// A shape ready for training and evaluation: its mesh and its unit-area spectrum.
#[derive(Clone, Debug)]
pub struct PreparedShape {
    /// Name (file stem or generated name).
    pub name: String,
    /// Correspondence class (shapes of one class share vertex ids).
    pub class: String,
    /// The mesh in its own units.
    pub mesh: Mesh,
    /// Unit-area eigenvalues, ascending.
    pub values: Vec<f64>,
    /// `#V × k` M-orthonormal eigenvectors of the unit-area shape.
    pub vectors: Mat<f64>,
    /// Factor `s` with `x_unit = s·x` (so unit-area lengths are `s` times mesh lengths).
    pub area_scale: f64,
}
