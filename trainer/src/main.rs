//! `lbssd`: the command-line front end. Parses arguments, calls the library, maps errors to exit
//! codes. All logic lives in the `lbssd_trainer` library.
//!
//! Exit codes: 0 success; 1 input or I/O error (unreadable mesh, bad file, write failure);
//! 2 usage error (from the argument parser); 3 numerical failure (the eigensolver did not converge
//! or its residual check failed); 130 interrupted by SIGINT (no output written).
//!
//! SIGINT (Ctrl-C) sets [`lbssd_trainer::interrupt`]'s flag: the eigensolver, training and
//! evaluation loops stop at their next poll and the job unwinds without writing its outputs. A
//! second SIGINT exits at once after removing the temporary files of writes in progress.

use anyhow::Context;
use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use lbssd_trainer::atomic::Transaction;
use lbssd_trainer::eigen::EigenParams;
use lbssd_trainer::experiment::Recipe;
use lbssd_trainer::jobs::{self, JobError, JsonlLog};
use lbssd_trainer::methods::MethodKind;
use lbssd_trainer::spectrum_file::{self, ComputeError, Precision};
use lbssd_trainer::train::Progress;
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
    /// Write a copy of a model with int8 weights (model format v2: per-row f32 scales,
    /// symmetric, round to nearest; biases, spline, WKS and z-score unchanged).
    Quantize {
        /// The `.lbssd` model to quantise.
        model: PathBuf,
        /// Output model file (written atomically).
        #[arg(short, long)]
        output: PathBuf,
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
        /// Spectrum slices run in parallel (0 = automatic: 1 on one thread, else one per
        /// thread but at most about k/75; 1 = the plain single-shift solve).
        #[arg(long, default_value_t = 0)]
        slices: usize,
        /// Power of the Lanczos operator of the plain solve and of the bottom spectrum slice
        /// (0 = automatic: the squared operator at the shift min(σ, −4π/area), falling back
        /// to power 1 at σ; 1; 2).
        #[arg(long, default_value_t = 0)]
        power: usize,
    },
    /// The main job on an embedded default: generate near-isometric shapes (or, with --data, run
    /// the SCAPE and TOSCA protocols), train LBSSD, fit the baselines, evaluate, and write the report, plots,
    /// trained models and a coloured correspondence.
    Demo {
        /// Output folder.
        #[arg(long, default_value = "out/demo")]
        out: PathBuf,
        /// Data root holding scape/ and tosca/ (run the SCAPE and TOSCA protocols instead of the demo).
        #[arg(long)]
        data: Option<PathBuf>,
        #[command(flatten)]
        ui: Ui,
    },
    /// Train an LBSSD model on the protocol's training shapes and write a `.lbssd` model file.
    Train {
        /// Data root holding scape/ and tosca/.
        #[arg(long)]
        data: PathBuf,
        /// Dataset: `scape`, `tosca` or `scape-humans` (trained on SCAPE, tested on TOSCA david/michael; see `lbssd_trainer::protocol`).
        #[arg(long, default_value = "scape")]
        dataset: String,
        /// Descriptor bits (16, 32, 64, 128, 192, 256).
        #[arg(long, default_value_t = 32)]
        bits: usize,
        /// `default` (hinge, z-score, Adam) or `paper` (Eq. 9 as written, gradient descent).
        #[arg(long, default_value = "default", value_parser = ["default", "paper"])]
        recipe: String,
        /// Training pairs (default: the recipe's).
        #[arg(long)]
        pairs: Option<usize>,
        /// Epochs (default: the recipe's).
        #[arg(long)]
        epochs: Option<usize>,
        /// Spectrum cache folder.
        #[arg(long, default_value = "out/cache")]
        cache: PathBuf,
        /// Output model file.
        #[arg(short, long)]
        output: PathBuf,
        /// Write the model with int8 weights (as `lbssd quantize` would; format v2, about a
        /// quarter of the weight bytes) instead of `f32`.
        #[arg(long)]
        int8: bool,
        #[command(flatten)]
        ui: Ui,
    },
    /// Fit and evaluate methods on the protocol's test pairs; write CSV, markdown and SVG plots.
    Eval {
        /// Data root holding scape/ and tosca/.
        #[arg(long)]
        data: PathBuf,
        /// Dataset: `scape`, `tosca` or `scape-humans` (trained on SCAPE, tested on TOSCA david/michael; see `lbssd_trainer::protocol`).
        #[arg(long, default_value = "scape")]
        dataset: String,
        /// Comma-separated methods: lbssd, ossd-lsh, hks-lsh, wks-lsh, hks, wks.
        #[arg(
            long,
            default_value = "lbssd,ossd-lsh,hks-lsh,wks-lsh,hks,wks",
            value_delimiter = ','
        )]
        methods: Vec<String>,
        /// Comma-separated bit counts of the binary methods.
        #[arg(long, default_value = "16,32,64", value_delimiter = ',')]
        bits: Vec<usize>,
        /// `default` or `paper` (the LBSSD recipe).
        #[arg(long, default_value = "default", value_parser = ["default", "paper"])]
        recipe: String,
        /// Training pairs (default: the recipe's).
        #[arg(long)]
        pairs: Option<usize>,
        /// Epochs (default: the recipe's).
        #[arg(long)]
        epochs: Option<usize>,
        /// Seeds per randomised method (LBSSD, OSSD-LSH, HKS-LSH, WKS-LSH): each is trained or
        /// fitted with seeds 1 … N in the same run; the report gives the mean over seeds and the
        /// min–max, `<dataset>_seeds.csv` one row per seed. HKS/WKS run once.
        #[arg(long, default_value_t = 1)]
        seeds: usize,
        /// Output folder.
        #[arg(long, default_value = "out/eval")]
        out: PathBuf,
        #[command(flatten)]
        ui: Ui,
    },
    /// Encode every vertex of a mesh (or a `.spec` spectrum) into a `.codes` file.
    Encode {
        /// Model file.
        #[arg(long)]
        model: PathBuf,
        /// Mesh (.off, .obj, .ply) or spectrum (.spec).
        input: PathBuf,
        /// Output `.codes` file.
        #[arg(short, long)]
        output: PathBuf,
        /// A precomputed `.spec` of the mesh input (checked against the mesh), used instead of
        /// computing the spectrum.
        #[arg(long)]
        spectrum: Option<PathBuf>,
    },
    /// Match every vertex of A to B: one line per vertex of A, `matched_vertex hamming_distance`.
    Match {
        /// Shape A (mesh or .spec).
        a: PathBuf,
        /// Shape B (mesh or .spec).
        b: PathBuf,
        /// Model file.
        #[arg(long)]
        model: PathBuf,
        /// Output correspondence file.
        #[arg(short, long)]
        output: PathBuf,
        /// Also write both meshes as PLY into this folder, coloured so matched vertices share a
        /// colour.
        #[arg(long)]
        ply: Option<PathBuf>,
        /// A precomputed `.spec` of mesh A (checked against it).
        #[arg(long)]
        spectrum_a: Option<PathBuf>,
        /// A precomputed `.spec` of mesh B (checked against it).
        #[arg(long)]
        spectrum_b: Option<PathBuf>,
    },
    /// Write the browser demo's pack (`.lbssdweb`, see `lbssd_trainer::web_pack`): the procedural
    /// pair with an untrained model until trained models are packed, plus the native core's
    /// results (`expected.json`) that the browser test checks the page against.
    ExportWeb {
        /// Output directory; it gets `demo.lbssdweb` and `expected.json` (the page reads `web/demo`).
        #[arg(short, long, default_value = "web/demo")]
        output: PathBuf,
        /// Icosphere subdivisions of the procedural shapes (4: 2,562 vertices).
        #[arg(long, default_value_t = 4)]
        subdivisions: u32,
        /// Eigenpairs per shape (the model's s).
        #[arg(short, default_value_t = 64)]
        k: usize,
    },
    /// Benchmarks next to their peers (FAISS, the core, scipy/numpy), printed as Markdown.
    Bench(lbssd_trainer::bench::cli::BenchArgs),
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

/// Progress display options shared by the training commands.
#[derive(clap::Args)]
struct Ui {
    /// No progress bar and no log lines (errors are still printed).
    #[arg(long)]
    quiet: bool,
    /// Append one JSON object per training step to this file.
    #[arg(long)]
    log: Option<PathBuf>,
}

fn recipe(name: &str) -> Recipe {
    if name == "paper" {
        Recipe::Paper
    } else {
        Recipe::Default
    }
}

/// Runs `job` with a progress bar (loss, pairs/s) and log lines on stderr, unless quiet; the
/// job stages its outputs in the transaction it is given, and they are committed together with
/// the `--log` file once it succeeds (all or nothing).
fn with_ui<T>(
    ui: &Ui,
    job: impl FnOnce(
        &mut Transaction,
        &mut dyn FnMut(&str),
        &mut dyn FnMut(&Progress),
    ) -> Result<T, JobError>,
) -> anyhow::Result<T> {
    let mut jsonl = match &ui.log {
        Some(p) => Some(JsonlLog::create(p)?),
        None => None,
    };
    let bar = if ui.quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(0)
    };
    bar.set_style(
        ProgressStyle::with_template("{bar:30} {pos}/{len} steps  {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let quiet = ui.quiet;
    let log_bar = bar.clone();
    let mut log = move |s: &str| {
        if quiet {
            return;
        }
        if log_bar.is_hidden() {
            // Not a terminal (CI, a pipe): indicatif drops println, so print plainly.
            eprintln!("{s}");
        } else {
            log_bar.println(s);
        }
    };
    let mut progress = |p: &Progress| {
        if bar.length() != Some(p.total_steps as u64) {
            bar.set_length(p.total_steps as u64);
            bar.reset();
        }
        bar.set_position(p.step as u64);
        bar.set_message(format!(
            "loss {:.4}  {:.0} pairs/s",
            p.loss.total(),
            p.pairs_per_second
        ));
        if let Some(j) = jsonl.as_mut() {
            j.record("lbssd", p);
        }
    };
    let mut outputs = Transaction::new();
    let out = job(&mut outputs, &mut log, &mut progress);
    bar.finish_and_clear();
    let out = out?;
    if let Some(j) = jsonl {
        j.stage(&mut outputs)?;
    }
    outputs.commit().map_err(JobError::from)?;
    Ok(out)
}

/// SIGINT: the first asks the running job to stop (see the module docs); the second exits now.
fn install_sigint_handler() {
    let installed = ctrlc::set_handler(|| {
        if lbssd_trainer::interrupt::requested() {
            lbssd_trainer::atomic::remove_pending();
            std::process::exit(i32::from(EXIT_INTERRUPTED));
        }
        lbssd_trainer::interrupt::request();
        eprintln!("lbssd: interrupted, stopping (Ctrl-C again quits at once)");
    });
    if let Err(e) = installed {
        eprintln!("lbssd: warning: no SIGINT handler ({e}); Ctrl-C stops the process at once");
    }
}

/// Exit code of a run stopped by SIGINT (128 + 2, the shell convention).
const EXIT_INTERRUPTED: u8 = 130;

fn main() -> ExitCode {
    let cli = Cli::parse();
    install_sigint_handler();
    let result = match cli.command {
        Command::Demo { out, data, ui } => with_ui(&ui, |outputs, log, progress| {
            jobs::demo(&out, data.as_deref(), outputs, log, progress)
        })
        .map(|o| report_outputs(&o)),
        Command::Train {
            data,
            dataset,
            bits,
            recipe: r,
            pairs,
            epochs,
            cache,
            output,
            int8,
            ui,
        } => with_ui(&ui, |outputs, log, progress| {
            jobs::train(
                &jobs::TrainOptions {
                    data,
                    dataset,
                    bits,
                    recipe: recipe(&r),
                    pairs,
                    epochs,
                    output: output.clone(),
                    cache: Some(cache),
                    int8,
                },
                outputs,
                log,
                progress,
            )
        })
        .map(|_| println!("wrote {}", output.display())),
        Command::Eval {
            data,
            dataset,
            methods,
            bits,
            recipe: r,
            pairs,
            epochs,
            seeds,
            out,
            ui,
        } => parse_methods(&methods).and_then(|methods| {
            let command = std::env::args().collect::<Vec<_>>().join(" ");
            with_ui(&ui, |outputs, log, progress| {
                jobs::eval(
                    &jobs::EvalOptions {
                        data,
                        dataset,
                        methods,
                        bits,
                        out,
                        recipe: recipe(&r),
                        pairs,
                        epochs,
                        seeds,
                        command,
                    },
                    outputs,
                    log,
                    progress,
                )
            })
            .map(|o| report_outputs(&o))
        }),
        Command::ExportWeb {
            output,
            subdivisions,
            k,
        } => export_web(&output, subdivisions, k),
        Command::Encode {
            model,
            input,
            output,
            spectrum,
        } => jobs::encode(&model, &input, spectrum.as_deref(), &output)
            .map(|c| {
                println!(
                    "wrote {} ({} codes of {} bits)",
                    output.display(),
                    c.len(),
                    c.bits()
                )
            })
            .map_err(Into::into),
        Command::Match {
            a,
            b,
            model,
            output,
            ply,
            spectrum_a,
            spectrum_b,
        } => jobs::match_meshes(
            &model,
            &a,
            &b,
            [spectrum_a.as_deref(), spectrum_b.as_deref()],
            &output,
            ply.as_deref(),
        )
        .map(|m| println!("wrote {} ({} matches)", output.display(), m.len()))
        .map_err(Into::into),
        Command::Inspect { model } => inspect(&model),
        Command::Quantize { model, output } => quantize(&model, &output),
        Command::Bench(args) => lbssd_trainer::bench::cli::run(args).map_err(Into::into),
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
            slices,
            power,
        } => {
            let params = EigenParams {
                k,
                shift,
                threads,
                block_size: block,
                subspace_dim: subspace,
                slices,
                power,
                ..Default::default()
            };
            spectrum(&mesh, &params, output, npz, f32)
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(_) if lbssd_trainer::interrupt::requested() => {
            eprintln!("lbssd: interrupted (SIGINT); no output was written");
            ExitCode::from(EXIT_INTERRUPTED)
        }
        Err(e) => {
            eprintln!("lbssd: error: {}", message(&e));
            ExitCode::from(exit_code(&e))
        }
    }
}

/// The error and its causes joined by `: `, leaving out a cause whose text the message already
/// holds (most of our errors print their source inside their own message).
fn message(e: &anyhow::Error) -> String {
    let mut out = String::new();
    for cause in e.chain() {
        let text = cause.to_string();
        if !out.contains(&text) {
            if !out.is_empty() {
                out.push_str(": ");
            }
            out.push_str(&text);
        }
    }
    out
}

/// 2 for usage errors, 3 for numerical failures of the eigensolver, 1 for everything else.
fn exit_code(e: &anyhow::Error) -> u8 {
    use lbssd_trainer::experiment::ExperimentError;
    let eigen = |c: &ComputeError| matches!(c, ComputeError::Eigen(_));
    if let Some(c) = e.downcast_ref::<ComputeError>() {
        return if eigen(c) { 3 } else { 1 };
    }
    match e.downcast_ref::<JobError>() {
        Some(JobError::Usage(_)) => 2,
        Some(JobError::Compute { source, .. }) if eigen(source) => 3,
        Some(JobError::Experiment(ExperimentError::Spectrum { source, .. })) if eigen(source) => 3,
        _ if e.to_string().starts_with("--methods") => 2,
        _ => 1,
    }
}

fn parse_methods(names: &[String]) -> anyhow::Result<Vec<MethodKind>> {
    names
        .iter()
        .map(|n| {
            MethodKind::parse(n.trim()).ok_or_else(|| {
                anyhow::anyhow!(
                    "--methods: unknown method {n:?} (lbssd, ossd-lsh, hks-lsh, wks-lsh, hks, wks)"
                )
            })
        })
        .collect()
}

fn report_outputs(o: &jobs::DemoOutputs) {
    for p in o.report.iter().chain(&o.models).chain(&o.correspondence) {
        println!("wrote {}", p.display());
    }
}

fn export_web(dir: &std::path::Path, subdivisions: u32, k: usize) -> anyhow::Result<()> {
    use lbssd_trainer::web_pack::{demo, DemoParams};
    let d = demo(&DemoParams {
        subdivisions,
        eigenpairs: k,
        ..DemoParams::default()
    })?;
    let bytes = d.pack.to_bytes()?;
    // Both files or neither: the page and its browser test read them as a pair.
    let mut tx = Transaction::new();
    tx.create_dir_all(dir)
        .with_context(|| format!("creating {}", dir.display()))?;
    let pack = dir.join("demo.lbssdweb");
    tx.write_bytes(&pack, &bytes)
        .with_context(|| format!("writing {}", pack.display()))?;
    let expected = dir.join("expected.json");
    tx.write_bytes(&expected, d.expected_json().as_bytes())
        .with_context(|| format!("writing {}", expected.display()))?;
    tx.commit().map_err(JobError::from)?;
    println!(
        "{}: {} bytes, {} + {} vertices, {} of {} top-1 matches correct, {} mutual",
        pack.display(),
        bytes.len(),
        d.codes_a.len(),
        d.codes_b.len(),
        d.correct,
        d.codes_a.len(),
        d.mutual
    );
    Ok(())
}

fn quantize(input: &std::path::Path, output: &std::path::Path) -> anyhow::Result<()> {
    let bytes = std::fs::read(input).with_context(|| format!("reading {}", input.display()))?;
    let q = lbssd_trainer::export::quantize_bytes(&bytes)
        .map_err(|e| anyhow::anyhow!("{}: {e}", input.display()))?;
    lbssd_trainer::atomic::write_bytes_atomic(output, &q)
        .with_context(|| format!("writing {}", output.display()))?;
    let model = lbssd_core::Model::from_bytes(&q)
        .map_err(|e| anyhow::anyhow!("{}: {e}", output.display()))?;
    println!("{} ({} -> {} bytes)", model.summary(), bytes.len(), q.len());
    Ok(())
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
        return Err(JobError::Usage(
            "nothing to write: give -o OUT.spec and/or --npz OUT.npz".into(),
        )
        .into());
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
    let c = spectrum_file::compute(mesh, params).map_err(|source| JobError::Compute {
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
        c.record.stage(&mut tx, out, precision)?;
    }
    if let Some(out) = &npz {
        spectrum_file::stage_npz(
            &mut tx,
            out,
            &c.operators.stiffness,
            &c.operators.mass,
            Some(&c.record),
            c.operators.area_scale,
            c.record.mesh_checksum,
        )?;
    }
    for out in tx.commit().map_err(JobError::from)? {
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
    println!(
        "mesh: {} ({} vertices, {} faces)",
        mesh_path.display(),
        mesh.vertices.len(),
        mesh.faces.len()
    );
    let t = std::time::Instant::now();
    let name = || mesh_path.display().to_string();
    // Both the factorisations and the solve (between batches of sources) poll the SIGINT flag:
    // an interruption returns an error here and nothing is written.
    let solver = lbssd_trainer::geodesic::HeatGeodesics::new(&mesh).with_context(name)?;
    let d = solver.distances(sources).with_context(name)?;
    println!(
        "geodesics: {} sources on {} vertices in {:.3} s",
        sources.len(),
        mesh.vertices.len(),
        t.elapsed().as_secs_f64()
    );
    lbssd_trainer::interrupt::check()?;
    spectrum_file::write_npy(output, &d)?;
    println!("wrote {}", output.display());
    Ok(())
}
