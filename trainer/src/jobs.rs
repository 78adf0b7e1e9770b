//! The `lbssd` subcommands as library functions (`demo`, `train`, `eval`, `encode`, `match`):
//! the binary parses arguments and calls these; everything they write is written atomically.
//!
//! The jobs with several outputs are all-or-nothing: [`demo`], [`eval`] and [`train`] stage their
//! files in a caller's [`Transaction`] (so the caller can add its own, such as the `--log`
//! file, and commit them together); [`match_meshes`] commits its own. After an error or an
//! interruption none of a job's new files exists and files it would have replaced are intact.

use crate::atomic::{CommitError, Transaction};
use crate::codes::{Codes, CodesError};
use crate::correspond::{pair_colors, stage_correspondence};
use crate::dataset::Dataset;
use crate::demo::{run as run_demo, DemoConfig};
use crate::experiment::{
    run_benchmark, train_lbssd, training_data, ExperimentError, PreparedShape, Recipe, TrainConfig,
};
use crate::export::{ExportError, TrainedModel};
use crate::methods::{Fitted, MethodKind};
use crate::protocol::ProtocolError;
use crate::train::Progress;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Errors of a subcommand; each names the file or shape concerned.
#[derive(Debug, thiserror::Error)]
pub enum JobError {
    /// The pipeline failed.
    #[error(transparent)]
    Experiment(#[from] ExperimentError),
    /// The real-data split could not be loaded.
    #[error(transparent)]
    Protocol(#[from] ProtocolError),
    /// The dataset folder is unusable.
    #[error(transparent)]
    Dataset(#[from] crate::dataset::DatasetError),
    /// A model could not be written or read.
    #[error(transparent)]
    Export(#[from] ExportError),
    /// Encoding or matching failed.
    #[error(transparent)]
    Codes(#[from] CodesError),
    /// Encoding one input failed (too few eigenpairs for the model, non-finite values, …).
    #[error("{path}: {source}")]
    Encode {
        /// The input (mesh or spectrum file).
        path: PathBuf,
        /// Why.
        source: CodesError,
    },
    /// A mesh could not be read or written.
    #[error(transparent)]
    Mesh(#[from] crate::mesh::MeshError),
    /// A spectrum file could not be read.
    #[error(transparent)]
    Spectrum(#[from] crate::spectrum_file::SpectrumFileError),
    /// Computing a spectrum failed.
    #[error("{path}: {source}")]
    Compute {
        /// The mesh.
        path: PathBuf,
        /// Why.
        source: crate::spectrum_file::ComputeError,
    },
    /// Writing an output failed.
    #[error("{path}: {source}")]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// An argument is unusable; the text says why.
    #[error("{0}")]
    Usage(String),
    /// Interrupted by [`crate::interrupt::request`] (SIGINT in `lbssd`) before any output was
    /// written.
    #[error(transparent)]
    Interrupted(#[from] crate::interrupt::Interrupted),
}

impl From<CommitError> for JobError {
    fn from(e: CommitError) -> Self {
        match e {
            CommitError::Interrupted => JobError::Interrupted(crate::interrupt::Interrupted),
            CommitError::Io { path, source } => JobError::Io { path, source },
        }
    }
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> JobError + '_ {
    move |source| JobError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// A JSON-lines training log: one object per step with the loss terms, learning rate and speed.
/// Written like every other output: to a temporary file that [`JsonlLog::finish`] renames into
/// place, so a failed or interrupted run leaves no partial log.
pub struct JsonlLog {
    out: crate::atomic::AtomicFile,
    path: PathBuf,
}

impl JsonlLog {
    /// Starts the log (its temporary file next to `path`).
    ///
    /// # Errors
    /// [`JobError::Io`].
    pub fn create(path: &Path) -> Result<Self, JobError> {
        let out = crate::atomic::AtomicFile::create(path).map_err(io(path))?;
        Ok(JsonlLog {
            out,
            path: path.to_path_buf(),
        })
    }

    /// Moves the complete log into place (replacing an older file of that name).
    ///
    /// # Errors
    /// [`JobError::Io`].
    pub fn finish(self) -> Result<(), JobError> {
        let path = self.path;
        self.out.commit().map_err(io(&path))
    }

    /// Hands the complete log to `tx`, to be moved into place with the job's other outputs.
    ///
    /// # Errors
    /// [`JobError::Io`].
    pub fn stage(self, tx: &mut Transaction) -> Result<(), JobError> {
        let path = self.path;
        tx.adopt(self.out).map_err(io(&path))
    }

    /// Appends one step (I/O errors are ignored: the log must not stop training).
    pub fn record(&mut self, label: &str, p: &Progress) {
        let _ = writeln!(
            self.out.writer(),
            "{{\"model\":\"{label}\",\"epoch\":{},\"step\":{},\"total_steps\":{},\"loss\":{:.6e},\"positive\":{:.6e},\"negative\":{:.6e},\"quantization\":{:.6e},\"decay\":{:.6e},\"decorrelation\":{:.6e},\"lr\":{:.6e},\"pairs_per_second\":{:.1}}}",
            p.epoch,
            p.step,
            p.total_steps,
            p.loss.total(),
            p.loss.positive,
            p.loss.negative,
            p.loss.quantization,
            p.loss.decay,
            p.loss.decorrelation,
            p.lr,
            p.pairs_per_second
        );
    }
}

/// Where `lbssd demo` wrote its outputs.
#[derive(Clone, Debug)]
pub struct DemoOutputs {
    /// The report and plots.
    pub report: Vec<PathBuf>,
    /// The trained LBSSD models, one per width.
    pub models: Vec<PathBuf>,
    /// The correspondence of the first test pair and its coloured meshes.
    pub correspondence: Vec<PathBuf>,
}

/// Stages the report, models and first pair's correspondence of a run into `tx`; `place` is
/// the output folder and the file stem.
fn save_outputs(
    tx: &mut Transaction,
    place: (&Path, &str),
    title: &str,
    preamble: &str,
    results: &[crate::experiment::PairResult],
    fitted: &[(Fitted, usize)],
    pair: (&PreparedShape, &PreparedShape),
) -> Result<DemoOutputs, JobError> {
    let (out, stem) = place;
    crate::interrupt::check()?;
    let files =
        crate::report::stage_report(tx, out, stem, title, preamble, results).map_err(io(out))?;
    let mut models = Vec::new();
    let mut corr = Vec::new();
    for (f, bits) in fitted {
        if let Fitted::Lbssd(model) = f {
            let p = out.join(format!("{stem}-lbssd-{bits}.lbssd"));
            model.stage(tx, &p)?;
            models.push(p);
            if corr.is_empty() {
                corr = write_pair(tx, out, stem, model, pair.0, pair.1)?;
            }
        }
    }
    Ok(DemoOutputs {
        report: files.paths,
        models,
        correspondence: corr,
    })
}

/// Matches `a` against `b` with `model` and stages `<stem>-corr.txt` plus `<stem>-A.ply` and
/// `<stem>-B.ply` coloured so matched vertices share a colour.
fn write_pair(
    tx: &mut Transaction,
    out: &Path,
    stem: &str,
    model: &TrainedModel,
    a: &PreparedShape,
    b: &PreparedShape,
) -> Result<Vec<PathBuf>, JobError> {
    let ca = Codes::encode_with(model, &a.values, a.vectors.as_ref())?;
    let cb = Codes::encode_with(model, &b.values, b.vectors.as_ref())?;
    let ab = ca.nearest_in(&cb)?;
    let ba = cb.nearest_in(&ca)?;
    let corr = out.join(format!("{stem}-corr.txt"));
    stage_correspondence(tx, &corr, &ab).map_err(io(&corr))?;
    let (col_a, col_b) = pair_colors(&a.mesh, &ba);
    let pa = out.join(format!("{stem}-{}.ply", a.name));
    let pb = out.join(format!("{stem}-{}.ply", b.name));
    crate::mesh::stage_ply(tx, &pa, &a.mesh, Some(&col_a))?;
    crate::mesh::stage_ply(tx, &pb, &b.mesh, Some(&col_b))?;
    Ok(vec![corr, pa, pb])
}

/// `lbssd demo`: without `data`, the procedural demo (worm poses); with `data`, the SCAPE
/// and TOSCA protocols with the default recipe. Stages the report, plots, models and one
/// correspondence (per protocol) for `out` in `outputs`: nothing appears until the caller
/// commits it, so the whole demo is written or nothing is.
///
/// # Errors
/// Any [`JobError`].
pub fn demo(
    out: &Path,
    data: Option<&Path>,
    outputs: &mut Transaction,
    log: &mut dyn FnMut(&str),
    progress: &mut dyn FnMut(&Progress),
) -> Result<DemoOutputs, JobError> {
    outputs.create_dir_all(out).map_err(io(out))?;
    match data {
        None => {
            let cfg = DemoConfig::standard();
            let r = run_demo(&cfg, log)?;
            let preamble = format!(
                "Produced by `lbssd demo` (procedural worm poses: {} train, {} test, {} ordered test pairs; {} eigenpairs; {} training pairs).",
                cfg.train,
                cfg.test,
                cfg.test * (cfg.test - 1),
                cfg.eigenpairs,
                cfg.train_config.pairs
            );
            save_outputs(
                outputs,
                (out, "demo"),
                "Procedural worms",
                &preamble,
                &r.pairs,
                &r.fitted,
                (&r.test[0], &r.test[1]),
            )
        }
        Some(root) => {
            let options = |dataset: &str| EvalOptions {
                data: root.to_path_buf(),
                dataset: dataset.into(),
                methods: MethodKind::ALL.to_vec(),
                bits: vec![16, 32, 64],
                out: out.to_path_buf(),
                recipe: Recipe::Default,
                pairs: None,
                epochs: None,
                seeds: 1,
                command: "lbssd demo --data DIR".into(),
            };
            let scape = eval(&options("scape"), outputs, log, progress)?;
            if !root.join("tosca").is_dir() {
                log("no tosca/ under the data root: TOSCA protocol skipped");
                return Ok(scape);
            }
            let tosca = eval(&options("tosca"), outputs, log, progress)?;
            Ok(DemoOutputs {
                report: [scape.report, tosca.report].concat(),
                models: [scape.models, tosca.models].concat(),
                correspondence: [scape.correspondence, tosca.correspondence].concat(),
            })
        }
    }
}

/// The real-data protocols of [`crate::protocol`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Protocol {
    /// SCAPE: 12 training poses, 10 test pairs.
    Scape,
    /// TOSCA: every class decimated to 10k vertices, 23 within-class test pairs.
    Tosca,
    /// Generalisation: trained on SCAPE's training poses, tested on TOSCA's humans (david,
    /// michael0–6; 42 within-class pairs).
    Humans,
}

impl Protocol {
    /// Parses `scape` or `tosca`.
    ///
    /// # Errors
    /// [`JobError::Usage`] for anything else.
    pub fn parse(name: &str) -> Result<Self, JobError> {
        match name {
            "scape" => Ok(Protocol::Scape),
            "tosca" => Ok(Protocol::Tosca),
            "scape-humans" => Ok(Protocol::Humans),
            other => Err(JobError::Usage(format!(
                "--dataset {other}: must be scape, tosca or scape-humans"
            ))),
        }
    }
    /// File stem of the outputs.
    pub fn stem(self) -> &'static str {
        match self {
            Protocol::Scape => "scape",
            Protocol::Tosca => "tosca",
            Protocol::Humans => "scape-humans",
        }
    }
    /// Human-readable name.
    pub fn title(self) -> &'static str {
        match self {
            Protocol::Scape => "SCAPE",
            Protocol::Tosca => "TOSCA",
            Protocol::Humans => "SCAPE to TOSCA humans",
        }
    }
    /// Loads the split with 300-eigenpair spectra.
    ///
    /// # Errors
    /// [`JobError::Protocol`].
    pub fn split(
        self,
        ds: &Dataset,
        cache: Option<&Path>,
    ) -> Result<crate::protocol::Split, JobError> {
        Ok(match self {
            Protocol::Scape => crate::protocol::scape(ds, 300, cache)?,
            Protocol::Tosca => crate::protocol::tosca(ds, 300, cache, None)?,
            Protocol::Humans => crate::protocol::scape_to_humans(ds, 300, cache)?,
        })
    }
    /// The training configuration of `recipe` on this protocol at `bits` bits: the default
    /// recipe is [`TrainConfig::tosca_recipe`] on TOSCA, [`TrainConfig::transfer_recipe`] on
    /// SCAPE → TOSCA humans and [`TrainConfig::default_recipe`] on SCAPE; the paper's recipe is
    /// the same everywhere.
    pub fn recipe(self, recipe: Recipe, bits: usize) -> TrainConfig {
        match (recipe, self) {
            (Recipe::Default, Protocol::Tosca) => TrainConfig::tosca_recipe(bits),
            (Recipe::Default, Protocol::Humans) => TrainConfig::transfer_recipe(bits),
            (Recipe::Default, Protocol::Scape) => TrainConfig::default_recipe(bits),
            (Recipe::Paper, _) => TrainConfig::paper_recipe(bits),
        }
    }

    /// One sentence on the split, for the report.
    pub fn describe(self, split: &crate::protocol::Split) -> String {
        match self {
            Protocol::Scape => {
                "SCAPE: 12 training poses, the 10 pairs among meshes 018, 021, 035, 043, 057".into()
            }
            Protocol::Tosca => format!(
                "TOSCA, every class compatibly decimated to about {} vertices: {} training shapes, \
                 the {} within-class pairs among wolf0–2, centaur1–5 and horse5, 6, 10, 14, 17",
                crate::protocol::TOSCA_VERTICES,
                split.train.len(),
                split.pairs.len()
            ),
            Protocol::Humans => format!(
                "trained on SCAPE's 12 training poses, tested on TOSCA's humans (david0, 1, 6, \
                 10–13 and michael0–6, decimated to about {} vertices): {} within-class pairs",
                crate::protocol::TOSCA_VERTICES,
                split.pairs.len()
            ),
        }
    }
}

/// Options of `lbssd eval`.
#[derive(Clone, Debug)]
pub struct EvalOptions {
    /// The data root.
    pub data: PathBuf,
    /// `scape`, `tosca` or `scape-humans` ([`crate::protocol`]).
    pub dataset: String,
    /// Methods to compare.
    pub methods: Vec<MethodKind>,
    /// Bit counts for the binary methods.
    pub bits: Vec<usize>,
    /// Output folder (report, plots, models; spectra cached in `out/cache`).
    pub out: PathBuf,
    /// The LBSSD recipe.
    pub recipe: Recipe,
    /// Override the number of training pairs.
    pub pairs: Option<usize>,
    /// Override the number of epochs.
    pub epochs: Option<usize>,
    /// Seeds per randomised method (≥ 1): each is fitted with seeds `s₀ … s₀ + seeds − 1`,
    /// `s₀` the recipe's [`TrainConfig::seed`]; the report gives means over seeds and their
    /// min–max ([`crate::experiment::run_benchmark`], [`crate::report::write_report`]).
    pub seeds: usize,
    /// The command line to quote in the report.
    pub command: String,
}

/// `lbssd eval`: fits the methods on the protocol's training shapes and evaluates every test
/// pair; stages the report, plots, models and one correspondence for `opts.out` in `outputs`
/// (nothing appears until the caller commits it). The spectrum cache (`opts.out/cache`) is not
/// an output: it is written as it fills.
///
/// # Errors
/// Any [`JobError`]; [`JobError::Usage`] for an unsupported dataset or width, or
/// `opts.seeds = 0`.
pub fn eval(
    opts: &EvalOptions,
    outputs: &mut Transaction,
    log: &mut dyn FnMut(&str),
    progress: &mut dyn FnMut(&Progress),
) -> Result<DemoOutputs, JobError> {
    let dataset = Protocol::parse(&opts.dataset)?;
    if opts.seeds == 0 {
        return Err(JobError::Usage(
            "--seeds 0: must be at least 1 (each randomised method is fitted once per seed)".into(),
        ));
    }
    if let Some(b) = opts
        .bits
        .iter()
        .find(|b| !lbssd_core::SUPPORTED_BITS.contains(&(**b as u16)))
    {
        return Err(JobError::Usage(format!(
            "--bits {b}: must be 16, 32, 64, 128, 192 or 256"
        )));
    }
    outputs.create_dir_all(&opts.out).map_err(io(&opts.out))?;
    let ds = Dataset::open(&opts.data)?;
    let cache = opts.out.join("cache");
    log(&format!(
        "preparing {} spectra (cached under <out>/cache)",
        dataset.title()
    ));
    let split = dataset.split(&ds, Some(&cache))?;
    let mut cfg = dataset.recipe(opts.recipe, 32);
    if let Some(p) = opts.pairs {
        cfg.pairs = p;
    }
    if let Some(e) = opts.epochs {
        cfg.epochs = e;
    }
    let bench = run_benchmark(
        &split.train,
        &split.test,
        &split.pairs,
        &opts.methods,
        &opts.bits,
        &cfg,
        opts.seeds,
        1000,
        log,
        progress,
    )?;
    let seeds = if opts.seeds > 1 {
        format!(
            "; every randomised method fitted with seeds {}–{}, the real-valued ones once; \
             models and the correspondence are seed {}'s",
            cfg.seed,
            cfg.seed + opts.seeds as u64 - 1,
            cfg.seed
        )
    } else {
        String::new()
    };
    let preamble = format!(
        "Produced by `{}` ({}; {:?} recipe, {} training pairs, {} epochs{seeds}).",
        opts.command,
        dataset.describe(&split),
        opts.recipe,
        cfg.pairs,
        cfg.epochs
    );
    save_outputs(
        outputs,
        (&opts.out, dataset.stem()),
        dataset.title(),
        &preamble,
        &bench.results,
        &bench.fitted,
        (&split.test[0], &split.test[1]),
    )
}

/// Options of `lbssd train`.
#[derive(Clone, Debug)]
pub struct TrainOptions {
    /// The data root.
    pub data: PathBuf,
    /// `scape` or `tosca` ([`crate::protocol`]).
    pub dataset: String,
    /// Descriptor bits.
    pub bits: usize,
    /// The recipe.
    pub recipe: Recipe,
    /// Override the number of training pairs.
    pub pairs: Option<usize>,
    /// Override the number of epochs.
    pub epochs: Option<usize>,
    /// Where the model goes.
    pub output: PathBuf,
    /// Spectrum cache folder.
    pub cache: Option<PathBuf>,
    /// Write int8 weights ([`crate::export::quantize_bytes`]) instead of `f32`.
    pub int8: bool,
}

/// `lbssd train`: trains an LBSSD model on the protocol's training shapes and stages it in
/// `outputs` (it appears when the caller commits).
///
/// # Errors
/// Any [`JobError`]; [`JobError::Usage`] for an unsupported dataset or width.
pub fn train(
    opts: &TrainOptions,
    outputs: &mut Transaction,
    log: &mut dyn FnMut(&str),
    progress: &mut dyn FnMut(&Progress),
) -> Result<crate::experiment::TrainSummary, JobError> {
    if !lbssd_core::SUPPORTED_BITS.contains(&(opts.bits as u16)) {
        return Err(JobError::Usage(format!(
            "--bits {}: must be 16, 32, 64, 128, 192 or 256",
            opts.bits
        )));
    }
    let dataset = Protocol::parse(&opts.dataset)?;
    let ds = Dataset::open(&opts.data)?;
    log("preparing spectra");
    let split = dataset.split(&ds, opts.cache.as_deref())?;
    let mut cfg = dataset.recipe(opts.recipe, opts.bits);
    if let Some(p) = opts.pairs {
        cfg.pairs = p;
    }
    if let Some(e) = opts.epochs {
        cfg.epochs = e;
    }
    log("building training data");
    let data = training_data(&split.train, &cfg)?;
    let (model, summary) = train_lbssd(&data, &cfg, progress);
    // Training stops early when interrupted: never save that model.
    crate::interrupt::check()?;
    if opts.int8 {
        model.stage_int8(outputs, &opts.output)?;
    } else {
        model.stage(outputs, &opts.output)?;
    }
    log(&format!(
        "trained {}{} ({} pairs, {:.1} s)",
        opts.output.display(),
        if opts.int8 { ", int8 weights" } else { "" },
        summary.pairs,
        summary.seconds
    ));
    Ok(summary)
}

/// Reads a shape's spectrum: a `.spec` file as is, or a mesh whose spectrum is computed with
/// `k` eigenpairs, or (with `spectrum`) a mesh and its precomputed `.spec`, which must belong to
/// it (same mesh checksum and vertex count). Returns the mesh too when the input was one.
///
/// # Errors
/// [`JobError`] naming the file; [`crate::spectrum_file::SpectrumFileError::MeshMismatch`] for
/// a spectrum of another mesh; [`JobError::Usage`] for `spectrum` given with a `.spec` input.
pub fn load_spectrum(
    path: &Path,
    spectrum: Option<&Path>,
    k: usize,
) -> Result<LoadedSpectrum, JobError> {
    let is_spec = path.extension().is_some_and(|e| e == "spec");
    if is_spec {
        if spectrum.is_some() {
            return Err(JobError::Usage(format!(
                "{}: a precomputed spectrum goes with a mesh input, not a .spec",
                path.display()
            )));
        }
        let rec = crate::spectrum_file::SpectrumRecord::read(path)?;
        return Ok(LoadedSpectrum {
            mesh: None,
            values: rec.values,
            vectors: rec.vectors,
        });
    }
    let mesh = crate::mesh::read(path)?.mesh;
    if let Some(spec) = spectrum {
        let rec = crate::spectrum_file::SpectrumRecord::read(spec)?;
        rec.check_mesh(&mesh, spec)?;
        return Ok(LoadedSpectrum {
            mesh: Some(mesh),
            values: rec.values,
            vectors: rec.vectors,
        });
    }
    let params = crate::eigen::EigenParams {
        k,
        ..Default::default()
    };
    let c = crate::spectrum_file::compute(&mesh, &params).map_err(|source| JobError::Compute {
        path: path.to_path_buf(),
        source,
    })?;
    Ok(LoadedSpectrum {
        mesh: Some(mesh),
        values: c.record.values,
        vectors: c.record.vectors,
    })
}

/// A shape's spectrum as [`load_spectrum`] found it.
#[derive(Clone, Debug)]
pub struct LoadedSpectrum {
    /// The mesh, when the input was a mesh.
    pub mesh: Option<crate::mesh::Mesh>,
    /// Unit-area eigenvalues.
    pub values: Vec<f64>,
    /// `#V × k` eigenvectors.
    pub vectors: faer::Mat<f64>,
}

/// `lbssd encode`: the codes of every vertex of `input` (a mesh or a `.spec`; a mesh with its
/// precomputed `spectrum`) under `model`.
///
/// # Errors
/// [`JobError`] naming the file.
pub fn encode(
    model: &Path,
    input: &Path,
    spectrum: Option<&Path>,
    output: &Path,
) -> Result<Codes, JobError> {
    let m = TrainedModel::load(model)?;
    let s = load_spectrum(input, spectrum, m.eigenpairs)?;
    let codes = encode_shape(&m, &s, spectrum.unwrap_or(input))?;
    crate::interrupt::check()?;
    codes.save(output)?;
    Ok(codes)
}

/// Encodes one loaded shape with the batched encoder ([`crate::batch_encode`]); errors name
/// `path` (the spectrum's source).
fn encode_shape(m: &TrainedModel, s: &LoadedSpectrum, path: &Path) -> Result<Codes, JobError> {
    crate::batch_encode::encode_with(m, &s.values, s.vectors.as_ref()).map_err(|source| {
        JobError::Encode {
            path: path.to_path_buf(),
            source,
        }
    })
}

/// `<stem of the input>.ply`, the name of a shape's coloured mesh in `lbssd match --ply`.
fn ply_name(input: &Path) -> String {
    let stem = input
        .file_stem()
        .map_or("shape".into(), |s| s.to_string_lossy().into_owned());
    format!("{stem}.ply")
}

/// `lbssd match`: for every vertex of shape `a`, its match on shape `b` and the Hamming distance,
/// written to `output`; with `ply_dir`, both meshes coloured so matched vertices share a colour.
/// `spectra` are optional precomputed spectra of mesh inputs `a` and `b` (see [`load_spectrum`]).
/// Every input is checked before the first file is written, and the files are committed together
/// (a [`Transaction`]): after an error none of them is new and none it would replace is changed.
///
/// # Errors
/// [`JobError`] naming the file.
pub fn match_meshes(
    model: &Path,
    a: &Path,
    b: &Path,
    spectra: [Option<&Path>; 2],
    output: &Path,
    ply_dir: Option<&Path>,
) -> Result<Vec<lbssd_core::Match>, JobError> {
    let m = TrainedModel::load(model)?;
    let sa = load_spectrum(a, spectra[0], m.eigenpairs)?;
    let sb = load_spectrum(b, spectra[1], m.eigenpairs)?;
    if ply_dir.is_some() && (sa.mesh.is_none() || sb.mesh.is_none()) {
        return Err(JobError::Usage(
            "--ply needs mesh inputs (a .spec file has no faces)".into(),
        ));
    }
    if ply_dir.is_some() && ply_name(a) == ply_name(b) {
        return Err(JobError::Usage(format!(
            "--ply: both shapes would be written to {} (rename one input)",
            ply_name(a)
        )));
    }
    let ca = encode_shape(&m, &sa, spectra[0].unwrap_or(a))?;
    let cb = encode_shape(&m, &sb, spectra[1].unwrap_or(b))?;
    let ab = ca.nearest_in(&cb)?;
    let colours = match (ply_dir, &sa.mesh) {
        (Some(_), Some(ma)) => Some(pair_colors(ma, &cb.nearest_in(&ca)?)),
        _ => None,
    };
    crate::interrupt::check()?;
    let mut tx = Transaction::new();
    stage_correspondence(&mut tx, output, &ab).map_err(io(output))?;
    if let (Some(dir), Some((col_a, col_b)), Some(ma), Some(mb)) =
        (ply_dir, colours, &sa.mesh, &sb.mesh)
    {
        tx.create_dir_all(dir).map_err(io(dir))?;
        crate::mesh::stage_ply(&mut tx, dir.join(ply_name(a)), ma, Some(&col_a))?;
        crate::mesh::stage_ply(&mut tx, dir.join(ply_name(b)), mb, Some(&col_b))?;
    }
    tx.commit()?;
    Ok(ab)
}
