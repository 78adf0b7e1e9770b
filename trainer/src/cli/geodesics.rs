//! `lbssd geodesics`: heat-method distances (mesh units) from source vertices, written as an
//! `#V × #sources` float64 `.npy` (Fortran order), one column per source.

use super::error::JobError;
use crate::geometry::geodesic::HeatGeodesics;
use std::path::Path;

/// Distances from `sources` on the mesh at `mesh_path`, written to `output`.
///
/// # Errors
/// The mesh's errors; [`JobError::Geodesic`] naming the mesh (a source out of range, a failed
/// factorisation, an interruption); the write's.
pub fn run(mesh_path: &Path, sources: &[usize], output: &Path) -> Result<(), JobError> {
    let mesh = crate::geometry::mesh::read(mesh_path)?.mesh;
    println!(
        "mesh: {} ({} vertices, {} faces)",
        mesh_path.display(),
        mesh.vertices.len(),
        mesh.faces.len()
    );
    let t = std::time::Instant::now();
    let named = |source| JobError::Geodesic {
        path: mesh_path.to_path_buf(),
        source,
    };
    // Both the factorisations and the solve (between batches of sources) poll the SIGINT flag:
    // an interruption returns an error here and nothing is written.
    let solver = HeatGeodesics::new(&mesh).map_err(named)?;
    let d = solver.distances(sources).map_err(named)?;
    println!(
        "geodesics: {} sources on {} vertices in {:.3} s",
        sources.len(),
        mesh.vertices.len(),
        t.elapsed().as_secs_f64()
    );
    crate::geometry::interrupt::check()?;
    crate::formats::numpy::write_npy(output, &d)?;
    println!("wrote {}", output.display());
    Ok(())
}
