//! The `lbssd` command line's flags: every subcommand's arguments with their help text
//! (parsed by clap in `main.rs`; each subcommand runs in its own module of [`super`]).

use crate::evaluation::protocol::Protocol;
use crate::learning::recipe::Recipe;
use clap::{Args, Parser, Subcommand};
use std::path::PathBuf;

/// Learned binary spectral shape descriptors.
#[derive(Parser)]
#[command(name = "lbssd", version, about)]
pub struct Cli {
    /// The subcommand.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Subcommand)]
pub enum Command {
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
        /// Instead of running the demo, write the generated worm collection into this folder
        /// (meshes with shuffled vertex orders, .vts correspondences, manifest.json) for `lbssd
        /// train|eval --manifest` (see docs/collections.md).
        #[arg(long, value_name = "DIR", conflicts_with = "data")]
        export_collection: Option<PathBuf>,
        // Progress display (`--quiet`, `--log`); undocumented here so clap adds no heading.
        #[allow(missing_docs)]
        #[command(flatten)]
        ui: Ui,
    },
    /// Train an LBSSD model on the protocol's (or `--manifest` collection's) training shapes and
    /// write a `.lbssd` model file.
    Train {
        /// Data root holding scape/ and tosca/.
        #[arg(long, required_unless_present = "manifest")]
        data: Option<PathBuf>,
        /// Protocol: `scape`, `tosca` or `scape-humans` (trained on SCAPE, tested on TOSCA's
        /// david and michael; see `lbssd_trainer::evaluation::protocol`).
        #[arg(long, default_value = "scape")]
        dataset: Protocol,
        /// A collection of one's own instead of a protocol: a JSON manifest naming meshes,
        /// classes, training shapes and test pairs, with same-vertex-id or .vts template ground
        /// truth (docs/collections.md). Trains with the transfer recipe unless `--recipe paper`.
        #[arg(long, value_name = "FILE", conflicts_with_all = ["data", "dataset"])]
        manifest: Option<PathBuf>,
        /// Descriptor bits (16, 32, 64, 128, 192, 256).
        #[arg(long, default_value_t = 32)]
        bits: usize,
        /// `default` (hinge, z-score, Adam; per protocol, see docs/training.md) or `paper`
        /// (Eq. 9 as written, gradient descent).
        #[arg(long, default_value = "default")]
        recipe: Recipe,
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
        // Progress display (`--quiet`, `--log`); undocumented here so clap adds no heading.
        #[allow(missing_docs)]
        #[command(flatten)]
        ui: Ui,
    },
    /// Fit and evaluate methods on the protocol's (or `--manifest` collection's) test pairs;
    /// write CSV, markdown and SVG plots.
    Eval {
        /// Data root holding scape/ and tosca/.
        #[arg(long, required_unless_present = "manifest")]
        data: Option<PathBuf>,
        /// Protocol: `scape`, `tosca` or `scape-humans` (trained on SCAPE, tested on TOSCA's
        /// david and michael; see `lbssd_trainer::evaluation::protocol`).
        #[arg(long, default_value = "scape")]
        dataset: Protocol,
        /// A collection of one's own instead of a protocol: a JSON manifest naming meshes,
        /// classes, training shapes and test pairs, with same-vertex-id or .vts template ground
        /// truth (docs/collections.md). Trains with the transfer recipe unless `--recipe paper`.
        #[arg(long, value_name = "FILE", conflicts_with_all = ["data", "dataset"])]
        manifest: Option<PathBuf>,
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
        #[arg(long, default_value = "default")]
        recipe: Recipe,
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
        /// Skip the map rows (the raw, refined and oriented LBSSD maps and the refined WKS
        /// maps, scored by geodesic error and failure rate; see docs/correspondence.md).
        #[arg(long)]
        no_maps: bool,
        // Progress display (`--quiet`, `--log`); undocumented here so clap adds no heading.
        #[allow(missing_docs)]
        #[command(flatten)]
        ui: Ui,
    },
    /// Encode every vertex of a mesh (or a `.spec` spectrum) into a `.codes` file, with the fast
    /// batched host encoder (`BatchEncoder`; fewer than 0.1% of the bits may differ from the
    /// bit-exact `lbssd-core` encoder a microcontroller or the browser runs, where a
    /// pre-activation lies within rounding of zero).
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
        /// Also write the last layer's pre-activations (the values whose signs are the bits),
        /// `#V × r` float64 `.npy`, row `v` = vertex `v`: how close each bit is to flipping.
        #[arg(long)]
        pre_activations: Option<PathBuf>,
    },
    /// Match every vertex of A to B by Hamming distance (raw top-1, lowest index among ties):
    /// one line per vertex of A, `matched_vertex hamming_distance`. Codes come from the batched
    /// host encoder, as in `lbssd encode`.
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
        /// Matching backend: auto (this CPU's fastest), avx512, avx2, neon or portable; all
        /// give the same matches.
        #[arg(long, default_value = "auto")]
        backend: String,
    },
    /// A dense correspondence from A to B: codes (batched encoder), the initial Hamming map,
    /// ZoomOut refinement (the basis growing from --k-start to --k-end eigenfunctions) with the
    /// orientation cue (reflection-odd descriptors; both meshes need consistently oriented
    /// faces). Writes one line per vertex of A, in A's vertex order: the 0-based index of its
    /// image on B.
    Correspond {
        /// Mesh A (.off, .obj, .ply): every vertex of A gets a line.
        a: PathBuf,
        /// Mesh B: the map's images are vertices of B.
        b: PathBuf,
        /// Model file.
        #[arg(long)]
        model: PathBuf,
        /// Output map file (written atomically).
        #[arg(short, long)]
        output: PathBuf,
        /// Also write both meshes as PLY into this folder, coloured so matched vertices share a
        /// colour.
        #[arg(long)]
        ply: Option<PathBuf>,
        /// The raw Hamming map, not refined (and without the orientation cue).
        #[arg(long)]
        raw: bool,
        /// Refine without the orientation cue (intrinsic only: a left/right mirror map is then
        /// as likely as the right one; for meshes whose faces are not consistently oriented).
        #[arg(long)]
        no_orientation: bool,
        /// Where the refinement starts: `pointwise` (the nearest-code map), `fmap` (the map of a
        /// functional map fitted to the codes and the orientation cue), `best` (both, keeping
        /// the refined map with the lower final ZoomOut energy) or `select` (the `fmap` start
        /// with and without the orientation-operator term, each refined A → B and B → A,
        /// keeping the one whose two maps are more cycle-consistent: 4 ZoomOut runs instead of
        /// 1; validated but not adopted). See docs/correspondence.md.
        #[arg(long, value_parser = crate::evaluation::mapping::RefineStart::NAMES)]
        start: Option<String>,
        /// Weight of the orientation-preserving operator term (Ren et al. 2018) in the fitted
        /// functional map of the `fmap`, `best` and `select` starts (0: off, the fit before
        /// 2026-12-23; ignored with --no-orientation). See docs/correspondence.md.
        #[arg(long, default_value_t = crate::geometry::refine::mapping::DEFAULT_ORIENT_WEIGHT)]
        orient_weight: f64,
        /// Eigenfunctions of the first refinement step.
        #[arg(long, default_value_t = 20)]
        k_start: usize,
        /// Eigenfunctions of the last refinement step.
        #[arg(long, default_value_t = 120)]
        k_end: usize,
        /// Eigenfunctions added per step.
        #[arg(long, default_value_t = 5)]
        step: usize,
        /// Vertices of A the refinement iterates on (Euclidean farthest points; 0 = every
        /// vertex, the default; the browser page uses 2000); the last step maps every vertex.
        #[arg(long, default_value_t = crate::geometry::refine::zoomout::ZoomOutParams::default().samples)]
        samples: usize,
        /// The basis size from which each refinement step (on every vertex) searches only the
        /// vertices of B within 3 edge rings of the previous image instead of all of B (0 = all
        /// of B at every step, the default before 2026-12-24). See docs/correspondence.md.
        #[arg(long, default_value_t = crate::geometry::refine::zoomout::ZoomOutParams::default().local_from)]
        local_from: usize,
        /// A precomputed `.spec` of mesh A (checked against it).
        #[arg(long)]
        spectrum_a: Option<PathBuf>,
        /// A precomputed `.spec` of mesh B (checked against it).
        #[arg(long)]
        spectrum_b: Option<PathBuf>,
    },
    /// Write the browser demo's pack (`.lbssdweb`, see `lbssd_trainer::formats::web_pack`): an
    /// LBSSD model trained by `lbssd demo`'s procedural protocol (with --data: the SCAPE
    /// protocol; such a pack must never be redistributed) with two of its test shapes, the
    /// model's expected accuracy from the protocol's evaluation, and the native core's results
    /// on the pair (`expected.json`) that the browser test checks the page against.
    ExportWeb {
        /// Output directory; it gets `demo.lbssdweb` and `expected.json` (the page reads `web/demo`).
        #[arg(short, long, default_value = "web/demo")]
        output: PathBuf,
        /// Data root holding scape/: pack a SCAPE-trained model and a SCAPE test pair instead
        /// (local use only: the data's licence forbids redistribution).
        #[arg(long)]
        data: Option<PathBuf>,
        /// Descriptor bits of the packed model.
        #[arg(long, default_value_t = 32)]
        bits: usize,
        // Progress display (`--quiet`, `--log`); undocumented here so clap adds no heading.
        #[allow(missing_docs)]
        #[command(flatten)]
        ui: Ui,
    },
    /// Benchmarks next to their peers (FAISS, the core, scipy/numpy), printed as Markdown.
    Bench(BenchArgs),
    /// Process a scan collection mesh by mesh: spectrum, then codes (and the `.spec` with
    /// `--spec`), into `OUT/<entry>.codes`; meshes already done are skipped, a failed mesh is
    /// recorded in `OUT/<entry>.error` and the run goes on (exit code 1 at the end if any failed).
    /// `--shard i/n` takes every n-th mesh from the i-th (0-based), for Slurm array jobs.
    Collection(CollectionArgs),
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

/// `lbssd collection`'s arguments (see `lbssd_trainer::evaluation::collection`).
#[derive(Args, Clone, Debug)]
pub struct CollectionArgs {
    /// A folder (every .off/.obj/.ply under it, sorted) or a manifest (one mesh path per line,
    /// relative to the manifest's folder; `#` comments).
    pub input: PathBuf,
    /// Model file.
    #[arg(long)]
    pub model: PathBuf,
    /// Output folder.
    #[arg(short, long)]
    pub output: PathBuf,
    /// This job's share `i/n`: the meshes at positions j with j mod n = i (0-based).
    #[arg(long, default_value = "0/1")]
    pub shard: String,
    /// Also write each mesh's spectrum (`.spec`, f32 eigenvectors).
    #[arg(long)]
    pub spec: bool,
    /// Eigenpairs per mesh (default: the model's).
    #[arg(short)]
    pub k: Option<usize>,
    /// Threads of each mesh's eigensolver and encoder.
    #[arg(long, default_value_t = 1)]
    pub threads: usize,
    /// Also map the template (a mesh) onto every mesh, as `lbssd correspond TEMPLATE MESH`
    /// does: `OUT/<entry>.map`, one line per template vertex, its image on the mesh.
    #[arg(long)]
    pub template: Option<PathBuf>,
    /// With --template: refine without the orientation cue (for meshes whose faces are not
    /// consistently oriented; a mirror map is then as likely as the right one).
    #[arg(long, requires = "template")]
    pub no_orientation: bool,
}

/// Progress display options shared by the training commands.
#[derive(clap::Args, Clone, Debug, Default)]
pub struct Ui {
    /// No progress bar and no log lines (errors are still printed).
    #[arg(long)]
    pub quiet: bool,
    /// Append one JSON object per training step to this file.
    #[arg(long)]
    pub log: Option<PathBuf>,
}

/// `lbssd bench`: throughput next to its peers, printed as Markdown.
#[derive(Args, Debug)]
pub struct BenchArgs {
    /// Which benchmark.
    #[command(subcommand)]
    pub what: BenchCommand,
}

/// The benchmarks.
#[derive(Subcommand, Debug)]
pub enum BenchCommand {
    /// All-pairs Hamming matching (top-1 and top-k) against faiss.IndexBinaryFlat.
    Match(MatchArgs),
    /// Encoding throughput (batched vs core vs numpy) and descriptor formation per shape.
    Encode(EncodeArgs),
    /// Training pairs/s and wall time of the default and paper recipes.
    Train(TrainArgs),
    /// Peak resident memory of spectrum + encode + match on one mesh (default TOSCA michael0).
    Memory(MemoryArgs),
    /// `lbssd correspond` next to pyFM's full pipeline on a protocol's test pairs: map quality
    /// by the same geodesic metric, wall time per pair (scripts/bench_correspond.sh).
    Correspond(CorrespondArgs),
}

/// Options of `lbssd bench correspond`.
#[derive(Args, Debug)]
pub struct CorrespondArgs {
    /// Data root holding scape/ and tosca/.
    #[arg(long)]
    pub data: PathBuf,
    /// Protocol whose test pairs are run: `scape`, `tosca` or `scape-humans`.
    #[arg(long, default_value = "scape")]
    pub dataset: Protocol,
    /// LBSSD model (repeat for several; one row each).
    #[arg(long = "model", required = true)]
    pub models: Vec<PathBuf>,
    /// At most this many test pairs.
    #[arg(long)]
    pub pairs: Option<usize>,
    /// Spectrum cache of the protocol's shapes.
    #[arg(long, default_value = "out/cache")]
    pub cache: PathBuf,
    /// Scratch folder for the meshes and maps.
    #[arg(long, default_value = "target/bench-correspond")]
    pub out: PathBuf,
    /// A Python interpreter with pyfmaps (scripts/bench_correspond.sh makes one); without it
    /// only lbssd runs.
    #[arg(long)]
    pub python: Option<PathBuf>,
    /// The pyFM side's script.
    #[arg(long, default_value = "scripts/bench_correspond.py")]
    pub script: PathBuf,
    /// Also write the figures to this CSV file.
    #[arg(long)]
    pub csv: Option<PathBuf>,
}

/// Options of `lbssd bench train`.
#[derive(Args, Debug)]
pub struct TrainArgs {
    /// Time on the procedural worm demo even when SCAPE is there.
    #[arg(long)]
    pub demo: bool,
    /// Recipes to time.
    #[arg(long, value_delimiter = ',', default_value = "default,paper")]
    pub recipes: Vec<Recipe>,
    /// Descriptor bits.
    #[arg(long, default_value_t = 32)]
    pub bits: usize,
    /// Override the recipes' pair count.
    #[arg(long)]
    pub pairs: Option<usize>,
    /// Override the recipes' epochs.
    #[arg(long)]
    pub epochs: Option<usize>,
    /// Spectrum cache folder (SCAPE).
    #[arg(long, default_value = "out/cache")]
    pub cache: PathBuf,
    /// Also write the figures to this CSV file.
    #[arg(long)]
    pub csv: Option<PathBuf>,
}

/// Options of `lbssd bench memory`.
#[derive(Args, Debug)]
pub struct MemoryArgs {
    /// The mesh (default: TOSCA michael0 from the data folder).
    #[arg(long)]
    pub mesh: Option<PathBuf>,
    /// Eigenpairs.
    #[arg(short, default_value_t = 300)]
    pub k: usize,
    /// Internal: run the stages in this process on this mesh and print their peaks.
    #[arg(long, hide = true)]
    pub child: Option<PathBuf>,
    /// Also write the figures to this CSV file.
    #[arg(long)]
    pub csv: Option<PathBuf>,
}

/// Options of `lbssd bench encode`.
#[derive(Args, Debug)]
pub struct EncodeArgs {
    /// Vertices of the synthetic throughput test.
    #[arg(long, default_value_t = 100_000)]
    pub vertices: usize,
    /// Thread counts (0 = one per core).
    #[arg(long, value_delimiter = ',', default_value = "1,0")]
    pub threads: Vec<usize>,
    /// Timed runs per figure (the best is kept).
    #[arg(long, default_value_t = 3)]
    pub repeat: usize,
    /// A Python interpreter with numpy and scipy for the peers.
    #[arg(long)]
    pub python: Option<PathBuf>,
    /// Meshes for descriptor formation (default: SCAPE mesh018 when the data is there).
    #[arg(long = "mesh")]
    pub meshes: Vec<PathBuf>,
    /// Skip descriptor formation per shape.
    #[arg(long)]
    pub no_shapes: bool,
    /// Also write the figures to this CSV file.
    #[arg(long)]
    pub csv: Option<PathBuf>,
}

/// Options of `lbssd bench match`.
#[derive(Args, Debug)]
pub struct MatchArgs {
    /// Square sizes n (n queries × n database codes).
    #[arg(long, value_delimiter = ',', default_value = "10000,50000")]
    pub sizes: Vec<usize>,
    /// Code widths (16, 32, 64).
    #[arg(long, value_delimiter = ',', default_value = "16,32,64")]
    pub bits: Vec<usize>,
    /// Neighbours per query.
    #[arg(long = "k", value_delimiter = ',', default_value = "1,10")]
    pub ks: Vec<usize>,
    /// Thread counts (0 = one per core).
    #[arg(long, value_delimiter = ',', default_value = "1,0")]
    pub threads: Vec<usize>,
    /// Matching backends to measure, each in its own rows with FAISS at the same SIMD level:
    /// auto (this CPU's fastest), avx512, avx2, neon, portable.
    #[arg(long = "backend", value_delimiter = ',', default_value = "auto")]
    pub backends: Vec<String>,
    /// Timed runs per figure (the best is kept).
    #[arg(long, default_value_t = 3)]
    pub repeat: usize,
    /// A Python interpreter with faiss-cpu (`scripts/bench_match.sh` makes one); without it the
    /// FAISS columns stay empty.
    #[arg(long)]
    pub python: Option<PathBuf>,
    /// The FAISS side's script.
    #[arg(long)]
    pub script: Option<PathBuf>,
    /// Also write the figures to this CSV file.
    #[arg(long)]
    pub csv: Option<PathBuf>,
}
