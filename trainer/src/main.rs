//! `lbssd`: the command-line front end. Parses arguments, calls the library, maps errors to exit
//! codes. All logic lives in the `lbssd_trainer` library.
//!
//! Exit codes: 0 success; 1 input or I/O error (unreadable mesh, bad file, write failure);
//! 2 usage error (from the argument parser); 3 numerical failure (the eigensolver did not converge
//! or its residual check failed).

use anyhow::Context;
use clap::{Parser, Subcommand};
use lbssd_trainer::eigen::EigenParams;
use lbssd_trainer::spectrum_file::{self, ComputeError, Precision};
use std::path::PathBuf;
use std::process::ExitCode;

/// Learned binary spectral shape descriptors.
#[derive(Parser)]
#[command(name = "lbssd", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Print a model file's header: bits, eigenpairs, spline table, layer sizes.
    Inspect {
        /// Path of a `.lbssd` model file.
        model: PathBuf,
    },
    /// Compute the k smallest Laplace–Beltrami eigenpairs of a mesh (unit-area cotangent
    /// Laplacian, lumped barycentric mass, M-orthonormal eigenvectors) and store them.
    Spectrum {
        /// Mesh file (.off, .obj, .ply).
        mesh: PathBuf,
        /// Number of eigenpairs.
        #[arg(short, default_value_t = 300)]
        k: usize,
        /// Output `.spec` file.
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// Also write L, M, eigenvalues and eigenvectors as an uncompressed NumPy `.npz`.
        #[arg(long)]
        npz: Option<PathBuf>,
        /// Store eigenvectors as f32 in the `.spec` file (half the size).
        #[arg(long)]
        f32: bool,
        /// Shift σ of the shift-invert (must be negative).
        #[arg(long, default_value_t = -0.01, allow_hyphen_values = true)]
        shift: f64,
        /// Threads for the dense products and solves.
        #[arg(long, default_value_t = 1)]
        threads: usize,
        /// Lanczos block size.
        #[arg(long, default_value_t = 16)]
        block: usize,
        /// Krylov subspace dimension before a restart (default: chosen from k).
        #[arg(long)]
        subspace: Option<usize>,
    },
    /// Heat-method geodesic distances (mesh units) from the given source vertices, written as an
    /// `#V × #sources` float64 `.npy` (Fortran order), one column per source.
    Geodesics {
        /// Mesh file (.off, .obj, .ply).
        mesh: PathBuf,
        /// Source vertex (0-based); repeat for several.
        #[arg(short, long = "source", required = true)]
        sources: Vec<usize>,
        /// Output `.npy` file.
        #[arg(short, long)]
        output: PathBuf,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Inspect { model } => inspect(&model),
        Command::Geodesics {
            mesh,
            sources,
            output,
        } => geodesics(&mesh, &sources, &output),
        Command::Spectrum {
            mesh,
            k,
            output,
            npz,
            f32,
            shift,
            threads,
            block,
            subspace,
        } => {
            let params = EigenParams {
                k,
                shift,
                threads,
                block_size: block,
                subspace_dim: subspace,
                ..Default::default()
            };
            spectrum(&mesh, &params, output, npz, f32)
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("lbssd: error: {e:#}");
            if e.downcast_ref::<ComputeError>()
                .is_some_and(|c| matches!(c, ComputeError::Eigen(_)))
            {
                ExitCode::from(3)
            } else {
                ExitCode::from(1)
            }
        }
    }
}

fn inspect(path: &std::path::Path) -> anyhow::Result<()> {
    let bytes = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    let model = lbssd_core::Model::from_bytes(&bytes)
        .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    println!("{}", model.summary());
    Ok(())
}

fn spectrum(
    mesh_path: &std::path::Path,
    params: &EigenParams,
    output: Option<PathBuf>,
    npz: Option<PathBuf>,
    f32: bool,
) -> anyhow::Result<()> {
    if output.is_none() && npz.is_none() {
        anyhow::bail!("nothing to write: give -o OUT.spec and/or --npz OUT.npz");
    }
    let loaded = lbssd_trainer::mesh::read(mesh_path)?;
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
    let c = spectrum_file::compute(mesh, params)?;
    println!("operators: {:.3} s", c.operator_seconds);
    println!(
        "eigenpairs: {} in {:.3} s (max residual {:.2e}, orthogonality error {:.2e}, restarts {}, factor nnz {})",
        c.record.k(),
        c.eigen_seconds,
        c.record.max_residual,
        c.record.orthogonality_error,
        c.stats.restarts,
        c.stats.factor_nnz
    );
    if let Some(out) = output {
        let precision = if f32 { Precision::F32 } else { Precision::F64 };
        c.record.write(&out, precision)?;
        println!("wrote {}", out.display());
    }
    if let Some(out) = npz {
        spectrum_file::write_npz(
            &out,
            &c.operators.stiffness,
            &c.operators.mass,
            Some(&c.record),
            c.operators.area_scale,
            c.record.mesh_checksum,
        )?;
        println!("wrote {}", out.display());
    }
    Ok(())
}

fn geodesics(
    mesh_path: &std::path::Path,
    sources: &[usize],
    output: &std::path::Path,
) -> anyhow::Result<()> {
    let mesh = lbssd_trainer::mesh::read(mesh_path)?.mesh;
    let t = std::time::Instant::now();
    let solver = lbssd_trainer::geodesic::HeatGeodesics::new(&mesh)?;
    let d = solver.distances(sources)?;
    println!(
        "geodesics: {} sources on {} vertices in {:.3} s",
        sources.len(),
        mesh.vertices.len(),
        t.elapsed().as_secs_f64()
    );
    spectrum_file::write_npy(output, &d)?;
    println!("wrote {}", output.display());
    Ok(())
}
