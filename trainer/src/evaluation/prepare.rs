//! Shapes ready for evaluation: a mesh's unit-area spectrum, computed once and cached as a
//! `.spec` file keyed by the mesh checksum ([`prepare`]).

use super::error::ExperimentError;
use crate::formats::spec;
use crate::geometry::eigen::EigenParams;
use crate::geometry::mesh::Mesh;
use crate::geometry::spectrum::{mesh_checksum, Precision, PreparedShape, SpectrumRecord};
use std::path::{Path, PathBuf};

/// Computes (or loads from `cache`) the `k`-eigenpair unit-area spectrum of `mesh`. The cache
/// file is `<cache>/<name>-<mesh checksum>-k<k>.spec`, so a changed mesh is never served a stale
/// spectrum.
///
/// # Errors
/// [`ExperimentError::Spectrum`] or [`ExperimentError::Cache`].
pub fn prepare(
    name: &str,
    class: &str,
    mesh: Mesh,
    k: usize,
    cache: Option<&Path>,
    threads: usize,
) -> Result<PreparedShape, ExperimentError> {
    let checksum = mesh_checksum(&mesh);
    let path: Option<PathBuf> =
        cache.map(|dir| dir.join(format!("{name}-{checksum:016x}-k{k}.spec")));
    if let Some(p) = path.as_ref().filter(|p| p.exists()) {
        let rec = SpectrumRecord::read(p).map_err(|source| ExperimentError::Cache {
            shape: name.into(),
            source,
        })?;
        if rec.mesh_checksum == checksum && rec.k() == k && rec.n() == mesh.vertices.len() {
            return Ok(PreparedShape {
                name: name.into(),
                class: class.into(),
                mesh,
                values: rec.values,
                vectors: rec.vectors,
                area_scale: rec.area_scale,
            });
        }
    }
    let params = EigenParams {
        k,
        threads,
        ..EigenParams::default()
    };
    let computed = crate::geometry::spectrum::compute(&mesh, &params).map_err(|source| {
        ExperimentError::Spectrum {
            shape: name.into(),
            source,
        }
    })?;
    if let Some(p) = &path {
        if let Some(dir) = p.parent() {
            let _ = std::fs::create_dir_all(dir);
        }
        spec::write(&computed.record, p, Precision::F64).map_err(|source| {
            ExperimentError::Cache {
                shape: name.into(),
                source,
            }
        })?;
    }
    let rec = computed.record;
    Ok(PreparedShape {
        name: name.into(),
        class: class.into(),
        mesh,
        values: rec.values,
        vectors: rec.vectors,
        area_scale: rec.area_scale,
    })
}
