//! The shape inputs of `lbssd encode`, `lbssd match` and `lbssd correspond`: a mesh (its
//! spectrum computed), a mesh with its precomputed `.spec` (checked against the mesh), or a
//! `.spec` alone.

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
    read_input(path, spectrum)?.solve(k)
}

/// A shape input read from disk: its spectrum, or a mesh whose spectrum is still to be computed.
enum Input<'p> {
    /// A `.spec`, or a mesh with its checked `.spec`.
    Ready(LoadedSpectrum),
    /// A mesh (read from `path`) without a precomputed spectrum.
    Mesh(Mesh, &'p Path),
}

/// The reading and checking part of [`load_spectrum`]: every error it can give except the
/// solve's.
fn read_input<'p>(path: &'p Path, spectrum: Option<&Path>) -> Result<Input<'p>, JobError> {
    let is_spec = path.extension().is_some_and(|e| e == "spec");
    if is_spec {
        if spectrum.is_some() {
            return Err(JobError::from(UsageError(format!(
                "{}: a precomputed spectrum goes with a mesh input, not a .spec",
                path.display()
            ))));
        }
        let rec = SpectrumRecord::read(path)?;
        return Ok(Input::Ready(LoadedSpectrum {
            mesh: None,
            values: rec.values,
            vectors: rec.vectors,
        }));
    }
    let mesh = crate::geometry::mesh::read(path)?.mesh;
    if let Some(spec) = spectrum {
        let rec = SpectrumRecord::read(spec)?;
        rec.check_mesh(&mesh, spec)?;
        return Ok(Input::Ready(LoadedSpectrum {
            mesh: Some(mesh),
            values: rec.values,
            vectors: rec.vectors,
        }));
    }
    Ok(Input::Mesh(mesh, path))
}

impl Input<'_> {
    /// The spectrum, computed with `k` eigenpairs where it was not read.
    fn solve(self, k: usize) -> Result<LoadedSpectrum, JobError> {
        let (mesh, path) = match self {
            Input::Ready(s) => return Ok(s),
            Input::Mesh(mesh, path) => (mesh, path),
        };
        let params = EigenParams {
            k,
            ..Default::default()
        };
        let c = crate::geometry::spectrum::compute(&mesh, &params).map_err(|source| {
            JobError::Compute {
                path: path.to_path_buf(),
                source,
            }
        })?;
        Ok(LoadedSpectrum {
            mesh: Some(mesh),
            values: c.record.values,
            vectors: c.record.vectors,
        })
    }
}

/// Both shapes of a pair, each as [`load_spectrum`] reads it (`a`, `b`: the input and its
/// optional precomputed `.spec`). Both inputs are read and checked first, so a missing or
/// malformed file is reported before any solve; the spectra still to compute are then computed
/// side by side where two threads are available. Each spectrum
/// is still computed on one thread, so the results are those of two calls in turn; a pair of
/// 12,500-vertex meshes then takes one solve's time instead of two (the solve is only about 1.6×
/// faster on two threads than on one), at twice one solve's peak memory.
///
/// # Errors
/// As [`load_spectrum`]: the first reading error (A's before B's), else the first solve error
/// (A's before B's).
pub fn load_spectra(
    a: (&Path, Option<&Path>),
    b: (&Path, Option<&Path>),
    k: usize,
) -> Result<(LoadedSpectrum, LoadedSpectrum), JobError> {
    let (ia, ib) = (read_input(a.0, a.1)?, read_input(b.0, b.1)?);
    let (sa, sb) = rayon::join(|| ia.solve(k), || ib.solve(k));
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::shapes::icosphere;

    #[test]
    fn a_pair_reports_a_bad_file_before_any_solve() {
        let d = std::env::temp_dir().join(format!("lbssd-inputs-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        let a = d.join("a.off");
        crate::formats::mesh::write_off(&a, &icosphere(1, 1.0)).unwrap();
        let missing = d.join("missing.off");
        // A's solve would fail too (k above its 42 vertices), but B's missing file comes first:
        // the inputs are read before anything is solved.
        let err = load_spectra((&a, None), (&missing, None), 100).unwrap_err();
        assert!(err.to_string().contains("missing.off"), "{err}");
        // Both readable: A's solve error before B's.
        let err = load_spectra((&a, None), (&a, None), 100).unwrap_err();
        assert!(
            matches!(err, JobError::Compute { ref path, .. } if path == &a),
            "{err}"
        );
        // And a pair that solves: the same spectra as two calls in turn.
        let (sa, sb) = load_spectra((&a, None), (&a, None), 8).unwrap();
        let one = load_spectrum(&a, None, 8).unwrap();
        assert_eq!(sa.values, one.values);
        assert_eq!(sb.vectors, one.vectors);
        std::fs::remove_dir_all(&d).unwrap();
    }
}
