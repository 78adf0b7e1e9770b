//! The shape inputs of `lbssd encode` and `lbssd match`: a mesh (its spectrum computed), a
//! mesh with its precomputed `.spec` (checked against the mesh), or a `.spec` alone.

use super::error::{JobError, UsageError};
use crate::geometry::eigen::EigenParams;
use crate::geometry::mesh::Mesh;
use crate::geometry::spectrum::SpectrumRecord;
use std::path::Path;

/// Reads a shape's spectrum: a `.spec` file as is, or a mesh whose spectrum is computed with
/// `k` eigenpairs, or (with `spectrum`) a mesh and its precomputed `.spec`, which must belong to
/// it (same mesh checksum and vertex count). Returns the mesh too when the input was one.
///
/// # Errors
/// [`JobError`] naming the file; [`crate::geometry::spectrum::SpectrumFileError::MeshMismatch`] for
/// a spectrum of another mesh; [`JobError::Usage`] for `spectrum` given with a `.spec` input.
pub fn load_spectrum(
    path: &Path,
    spectrum: Option<&Path>,
    k: usize,
) -> Result<LoadedSpectrum, JobError> {
    let is_spec = path.extension().is_some_and(|e| e == "spec");
    if is_spec {
        if spectrum.is_some() {
            return Err(JobError::from(UsageError(format!(
                "{}: a precomputed spectrum goes with a mesh input, not a .spec",
                path.display()
            ))));
        }
        let rec = SpectrumRecord::read(path)?;
        return Ok(LoadedSpectrum {
            mesh: None,
            values: rec.values,
            vectors: rec.vectors,
        });
    }
    let mesh = crate::geometry::mesh::read(path)?.mesh;
    if let Some(spec) = spectrum {
        let rec = SpectrumRecord::read(spec)?;
        rec.check_mesh(&mesh, spec)?;
        return Ok(LoadedSpectrum {
            mesh: Some(mesh),
            values: rec.values,
            vectors: rec.vectors,
        });
    }
    let params = EigenParams {
        k,
        ..Default::default()
    };
    let c =
        crate::geometry::spectrum::compute(&mesh, &params).map_err(|source| JobError::Compute {
            path: path.to_path_buf(),
            source,
        })?;
    Ok(LoadedSpectrum {
        mesh: Some(mesh),
        values: c.record.values,
        vectors: c.record.vectors,
    })
}

/// Both shapes of a pair, each as [`load_spectrum`] reads it (`a`, `b`: the input and its
/// optional precomputed `.spec`), side by side where two threads are available. Each spectrum
/// is still computed on one thread, so the results are those of two calls in turn; a pair of
/// 12,500-vertex meshes then takes one solve's time instead of two (the solve is only about 1.6×
/// faster on two threads than on one), at twice one solve's peak memory.
///
/// # Errors
/// As [`load_spectrum`]; when both inputs fail, A's error (the one two calls in turn report).
pub fn load_spectra(
    a: (&Path, Option<&Path>),
    b: (&Path, Option<&Path>),
    k: usize,
) -> Result<(LoadedSpectrum, LoadedSpectrum), JobError> {
    let (sa, sb) = rayon::join(|| load_spectrum(a.0, a.1, k), || load_spectrum(b.0, b.1, k));
    Ok((sa?, sb?))
}

/// A shape's spectrum as [`load_spectrum`] found it.
#[derive(Clone, Debug)]
pub struct LoadedSpectrum {
    /// The mesh, when the input was a mesh.
    pub mesh: Option<Mesh>,
    /// Unit-area eigenvalues.
    pub values: Vec<f64>,
    /// `#V × k` eigenvectors.
    pub vectors: faer::Mat<f64>,
}
