//! `lbssd spectrum`: a mesh's unit-area operators and `k` smallest eigenpairs, written as `.spec`
//! and/or `.npz` (both or neither).

use super::error::{JobError, UsageError};
use crate::formats::atomic::Transaction;
use crate::formats::{numpy, spec};
use crate::geometry::eigen::EigenParams;
use crate::geometry::spectrum::Precision;
use std::path::{Path, PathBuf};

/// Computes the spectrum of the mesh at `mesh_path` with `params` and writes it to `output`
/// (`.spec`, `f32` eigenvectors when `f32`) and/or `npz`, printing what it did.
///
/// # Errors
/// [`UsageError`] when there is nothing to write; the mesh's, solver's and writes' errors.
pub fn run(
    mesh_path: &Path,
    params: &EigenParams,
    output: Option<PathBuf>,
    npz: Option<PathBuf>,
    f32: bool,
) -> Result<(), JobError> {
    if output.is_none() && npz.is_none() {
        return Err(
            UsageError("nothing to write: give -o OUT.spec and/or --npz OUT.npz".into()).into(),
        );
    }
    let loaded = crate::geometry::mesh::read(mesh_path)?;
    for w in loaded.report.warnings() {
        eprintln!("lbssd: warning: {}: {w}", mesh_path.display());
    }
    let mesh = &loaded.mesh;
    println!(
        "mesh: {} ({} vertices, {} faces)",
        mesh_path.display(),
        mesh.vertices.len(),
        mesh.faces.len()
    );
    let c =
        crate::geometry::spectrum::compute(mesh, params).map_err(|source| JobError::Compute {
            path: mesh_path.to_path_buf(),
            source,
        })?;
    println!("operators: {:.3} s", c.operator_seconds);
    println!(
        "eigenpairs: {} in {:.3} s (max residual {:.2e}, orthogonality error {:.2e}, restarts {}, factor nnz {}, slices {}, power {}, basis {}, operator columns {}, shift {:.4})",
        c.record.k(),
        c.eigen_seconds,
        c.record.max_residual,
        c.record.orthogonality_error,
        c.stats.restarts,
        c.stats.factor_nnz,
        c.stats.slices,
        c.stats.power,
        c.stats.subspace_dim,
        c.stats.operator_columns,
        c.stats.shift
    );
    // `-o` and `--npz` together: both files or neither.
    let mut tx = Transaction::new();
    if let Some(out) = &output {
        let precision = if f32 { Precision::F32 } else { Precision::F64 };
        spec::stage(&mut tx, &c.record, out, precision)?;
    }
    if let Some(out) = &npz {
        numpy::stage_npz(
            &mut tx,
            out,
            &c.operators.stiffness,
            &c.operators.mass,
            Some(&c.record),
            c.operators.area_scale,
            c.record.mesh_checksum,
        )?;
    }
    for out in tx.commit()? {
        println!("wrote {}", out.display());
    }
    Ok(())
}
