//! A user's scan collection processed mesh by mesh: the list of meshes (a folder or a manifest),
//! its shards (`i/n`, for Slurm array jobs and cluster workers), and the per-mesh job (spectrum →
//! codes → optionally the dense map from a template, and the `.spec`), written atomically and
//! resumable. `lbssd collection` (the CLI) and the Python package's `lbssd.batch` (Dask workers)
//! both run [`process`] on every mesh, so a collection half-done by one can be finished by the
//! other.
//!
//! Owns: [`Collection`] (listing and the manifest format), [`Shard`], [`OutputPaths`] (where a
//! mesh's outputs go), [`Template`] (the template's spectrum and codes, computed once per run),
//! [`process`] and [`MeshStatus`], [`remove_stale_temporaries`].
//!
//! # Inputs
//! - A **folder**: every `.off`, `.obj` and `.ply` file under it (recursively, any case),
//!   sorted by relative path (bytewise), hidden files and folders (names starting with `.`)
//!   skipped.
//! - A **manifest**: a UTF-8 text file, one mesh path per line, relative to the manifest's
//!   folder; blank lines and lines starting with `#` are ignored; surrounding whitespace is
//!   trimmed. Entries keep the manifest's order. An absolute path, a `..` component, a
//!   duplicate entry or an extension other than `.off`/`.obj`/`.ply` is an error naming the
//!   line. A listed mesh that is missing is not an error here: [`process`] records it as that
//!   mesh's failure, like any unreadable mesh.
//!
//! # Outputs
//! For the entry `a/b.off` under the output folder `OUT`: `OUT/a/b.off.codes` (the `.codes`
//! format, the batched encoder's bits), `OUT/a/b.off.spec` when asked, `OUT/a/b.off.map` with a
//! [`Template`], and on failure `OUT/a/b.off.error` (one line: the message `lbssd` would print).
//! The full entry name is kept so that `x.off` and `x.ply` never share outputs. A mesh's outputs
//! are committed together (a [`Transaction`]): a mesh has all or none, and a process killed
//! mid-write leaves at most a hidden temporary file (`.b.off.codes.<pid>.<n>.tmp`), never a
//! partial output; [`remove_stale_temporaries`] sweeps those once no worker is writing.
//!
//! # The template map
//! `OUT/a/b.off.map` is the dense map **template → mesh** of `lbssd correspond TEMPLATE MESH`
//! (the same function, [`crate::evaluation::mapping::correspond`], the same defaults): one line
//! per vertex of the template, in the template's vertex order, holding the 0-based id of its
//! image on the mesh. So `V_mesh[map]` is every scan in the template's vertex order and with its
//! connectivity, the arrays a lab stacks into one `(scans, #V_template, 3)` tensor; the map
//! `mesh → template` (one line per vertex of the scan, for carrying a scan's own data to the
//! template) is `lbssd correspond MESH TEMPLATE`. Each mesh's spectrum then has
//! `max(k, s, k_end)` eigenpairs ([`eigenpairs`]).
//!
//! # Resuming
//! A mesh whose outputs all exist is [`MeshStatus::Skipped`] without being read. A failed mesh
//! is retried by the next run (its `.error` file is removed when it succeeds). Whether a `.map`
//! belongs to the current template is not recorded: a run with another template needs another
//! output folder.

use crate::encoding::batch::BatchEncoder;
use crate::encoding::codes::{Codes, CodesError};
use crate::evaluation::mapping::{correspond, CorrespondParams, MapError, MapShape, Start};
use crate::formats::atomic::Transaction;
use crate::geometry::eigen::EigenParams;
use crate::geometry::mesh::{Mesh, MeshError};
use crate::geometry::refine::{check_orientation, OrientationError, OrientationReport};
use crate::geometry::spectrum::{ComputeError, Precision};
use faer::Mat;
use std::path::{Component, Path, PathBuf};
use std::time::Instant;

/// Mesh file extensions a collection picks up (compared case-insensitively).
pub const MESH_EXTENSIONS: [&str; 3] = ["off", "obj", "ply"];

/// Why a collection could not be listed.
#[derive(Debug, thiserror::Error)]
pub enum CollectionError {
    /// The folder or manifest could not be read.
    #[error("{path}: {source}")]
    Io {
        /// The folder or file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// A manifest line is unusable.
    #[error("{path}: line {line}: {what}")]
    Manifest {
        /// The manifest.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// What is wrong.
        what: String,
    },
    /// The folder or manifest lists no mesh.
    #[error("{0}: no mesh (.off, .obj, .ply) in this collection")]
    Empty(PathBuf),
}

/// The meshes of a collection: paths relative to [`Collection::root`], `/`-separated.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Collection {
    /// The folder the entries are relative to (the folder itself, or the manifest's folder).
    pub root: PathBuf,
    /// Relative mesh paths, in processing order.
    pub entries: Vec<String>,
}

fn is_mesh_name(name: &str) -> bool {
    Path::new(name)
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| MESH_EXTENSIONS.contains(&e.to_ascii_lowercase().as_str()))
}

impl Collection {
    /// A folder (every mesh under it) or a manifest file (see the module docs).
    ///
    /// # Errors
    /// [`CollectionError`] naming the folder, the manifest and its line.
    pub fn open(path: &Path) -> Result<Collection, CollectionError> {
        if path.is_dir() {
            Collection::from_folder(path)
        } else {
            Collection::from_manifest(path)
        }
    }

    /// Every mesh file under `dir`, sorted by relative path.
    ///
    /// # Errors
    /// [`CollectionError::Io`] when a folder cannot be read; [`CollectionError::Empty`].
    pub fn from_folder(dir: &Path) -> Result<Collection, CollectionError> {
        fn walk(dir: &Path, rel: &str, out: &mut Vec<String>) -> Result<(), CollectionError> {
            let io = |source| CollectionError::Io {
                path: dir.to_path_buf(),
                source,
            };
            for entry in std::fs::read_dir(dir).map_err(io)? {
                let entry = entry.map_err(io)?;
                let name = entry.file_name().to_string_lossy().into_owned();
                if name.starts_with('.') {
                    continue;
                }
                let child = if rel.is_empty() {
                    name.clone()
                } else {
                    format!("{rel}/{name}")
                };
                let kind = entry.file_type().map_err(io)?;
                let path = entry.path();
                if kind.is_dir() || (kind.is_symlink() && path.is_dir()) {
                    walk(&path, &child, out)?;
                } else if is_mesh_name(&name) {
                    out.push(child);
                }
            }
            Ok(())
        }
        let mut entries = Vec::new();
        walk(dir, "", &mut entries)?;
        entries.sort();
        if entries.is_empty() {
            return Err(CollectionError::Empty(dir.to_path_buf()));
        }
        Ok(Collection {
            root: dir.to_path_buf(),
            entries,
        })
    }

    /// The meshes a manifest lists (see the module docs for the format).
    ///
    /// ```
    /// use lbssd_trainer::evaluation::collection::Collection;
    /// let dir = std::env::temp_dir().join(format!("lbssd-doc-manifest-{}", std::process::id()));
    /// std::fs::create_dir_all(&dir).unwrap();
    /// let manifest = dir.join("scans.txt");
    /// std::fs::write(&manifest, "# two scans\nscan1.off\n\nsub/scan2.PLY\nscan1.off\n").unwrap();
    /// let e = Collection::from_manifest(&manifest).unwrap_err();
    /// assert!(e.to_string().ends_with("scans.txt: line 5: scan1.off is listed twice (first on line 2)"));
    /// std::fs::write(&manifest, "scan1.off\nsub/scan2.PLY\n").unwrap();
    /// let c = Collection::from_manifest(&manifest).unwrap();
    /// assert_eq!(c.entries, ["scan1.off", "sub/scan2.PLY"]);
    /// # std::fs::remove_dir_all(&dir).unwrap();
    /// ```
    ///
    /// # Errors
    /// [`CollectionError::Io`], [`CollectionError::Manifest`] (absolute path, `..`, duplicate,
    /// not a mesh extension, not UTF-8), [`CollectionError::Empty`].
    pub fn from_manifest(path: &Path) -> Result<Collection, CollectionError> {
        let bytes = std::fs::read(path).map_err(|source| CollectionError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let bad = |line: usize, what: String| CollectionError::Manifest {
            path: path.to_path_buf(),
            line,
            what,
        };
        let text = std::str::from_utf8(&bytes).map_err(|e| {
            let line = 1 + bytes[..e.valid_up_to()]
                .iter()
                .filter(|b| **b == b'\n')
                .count();
            bad(line, "not UTF-8 text".into())
        })?;
        let mut entries: Vec<String> = Vec::new();
        let mut first_line = std::collections::HashMap::new();
        for (i, raw) in text.lines().enumerate() {
            let line = i + 1;
            let entry = raw.trim();
            if entry.is_empty() || entry.starts_with('#') {
                continue;
            }
            let p = Path::new(entry);
            if p.is_absolute() || entry.starts_with('/') {
                return Err(bad(
                    line,
                    format!(
                        "{entry}: absolute path (entries are relative to the manifest's folder)"
                    ),
                ));
            }
            if p.components().any(|c| matches!(c, Component::ParentDir)) {
                return Err(bad(
                    line,
                    format!(
                        "{entry}: '..' is not allowed (outputs must stay inside the output folder)"
                    ),
                ));
            }
            if !is_mesh_name(entry) {
                return Err(bad(
                    line,
                    format!("{entry}: not a mesh file (expected .off, .obj or .ply)"),
                ));
            }
            let entry = entry.replace('\\', "/");
            if let Some(first) = first_line.insert(entry.clone(), line) {
                return Err(bad(
                    line,
                    format!("{entry} is listed twice (first on line {first})"),
                ));
            }
            entries.push(entry);
        }
        if entries.is_empty() {
            return Err(CollectionError::Empty(path.to_path_buf()));
        }
        Ok(Collection {
            root: path.parent().unwrap_or(Path::new("")).to_path_buf(),
            entries,
        })
    }

    /// The entries of `shard`, in order (see [`Shard::contains`]).
    pub fn shard(&self, shard: Shard) -> Vec<&str> {
        self.entries
            .iter()
            .enumerate()
            .filter(|(i, _)| shard.contains(*i))
            .map(|(_, e)| e.as_str())
            .collect()
    }

    /// The mesh file of `entry`.
    pub fn mesh_path(&self, entry: &str) -> PathBuf {
        self.root.join(entry)
    }
}

/// Shard `index` of `count` (`0 ≤ index < count`): the entries whose position `j` in the
/// collection has `j mod count == index` (round robin, so shards get similar mixes of large and
/// small meshes). Written `i/n`; with a Slurm array `--array=0-(n−1)`, shard
/// `$SLURM_ARRAY_TASK_ID/n`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    /// This shard, `0 ≤ index < count`.
    pub index: usize,
    /// Number of shards, `≥ 1`.
    pub count: usize,
}

impl Shard {
    /// The whole collection (`0/1`).
    pub const ALL: Shard = Shard { index: 0, count: 1 };

    /// Whether the entry at position `j` belongs to this shard.
    pub fn contains(self, j: usize) -> bool {
        j % self.count == self.index
    }
}

/// A `--shard` value that is not `i/n` with `0 ≤ i < n`.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("shard {0:?}: expected i/n with 0 <= i < n (for example 0/4), 0-based like a Slurm array 0-(n-1)")]
pub struct BadShard(pub String);

impl std::str::FromStr for Shard {
    type Err = BadShard;

    /// Parses `i/n`.
    fn from_str(s: &str) -> Result<Shard, BadShard> {
        let bad = || BadShard(s.to_string());
        let (i, n) = s.split_once('/').ok_or_else(bad)?;
        let index: usize = i.trim().parse().map_err(|_| bad())?;
        let count: usize = n.trim().parse().map_err(|_| bad())?;
        if count == 0 || index >= count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }
}

/// Where one mesh's outputs go (see the module docs).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct OutputPaths {
    /// `OUT/<entry>.codes`.
    pub codes: PathBuf,
    /// `OUT/<entry>.spec`.
    pub spec: PathBuf,
    /// `OUT/<entry>.error`.
    pub error: PathBuf,
    /// `OUT/<entry>.map`: the template → mesh map (see the module docs).
    pub map: PathBuf,
}

impl OutputPaths {
    /// The outputs of `entry` under `out`.
    pub fn new(out: &Path, entry: &str) -> OutputPaths {
        let base = out.join(entry);
        let with = |ext: &str| {
            let mut s = base.clone().into_os_string();
            s.push(ext);
            PathBuf::from(s)
        };
        OutputPaths {
            codes: with(".codes"),
            spec: with(".spec"),
            error: with(".error"),
            map: with(".map"),
        }
    }

    /// Whether every output of a successful run exists (`spec`: whether the `.spec` is one;
    /// `map`: whether the template map is).
    pub fn complete(&self, spec: bool, map: bool) -> bool {
        self.codes.is_file() && (!spec || self.spec.is_file()) && (!map || self.map.is_file())
    }
}

/// The hint of an orientation failure, for a template and for a mesh.
pub const NO_ORIENTATION_HINT: &str =
    "`lbssd collection --no-orientation` (lbssd.batch: orientation=False) maps without the orientation cue";

/// Why a collection's [`Template`] could not be prepared (the run stops before any mesh).
#[derive(Debug, thiserror::Error)]
pub enum TemplateError {
    /// The template mesh could not be read (the message names the file).
    #[error("template: {0}")]
    Mesh(#[from] MeshError),
    /// Its spectrum could not be computed.
    #[error("template {path}: {source}")]
    Compute {
        /// The template mesh.
        path: PathBuf,
        /// Why.
        source: ComputeError,
    },
    /// A given spectrum does not fit the template (rows, eigenpairs).
    #[error("template {path}: {what}")]
    Spectrum {
        /// The template mesh.
        path: PathBuf,
        /// What is wrong.
        what: String,
    },
    /// Its codes could not be computed (a spectrum the model cannot encode).
    #[error("template {path}: {source}")]
    Codes {
        /// The template mesh.
        path: PathBuf,
        /// Why.
        source: CodesError,
    },
    /// Its operators could not be built.
    #[error("template {path}: {source}")]
    Map {
        /// The template mesh.
        path: PathBuf,
        /// Why.
        source: MapError,
    },
    /// Its faces are not consistently oriented and the orientation cue is on.
    #[error("template {path}: {source}; {NO_ORIENTATION_HINT}")]
    Orientation {
        /// The template mesh.
        path: PathBuf,
        /// What is wrong.
        source: OrientationError,
    },
}

/// Eigenpairs of each mesh's spectrum: the larger of `k` (`None`: 0), the model's `s` and, with
/// a template (`map`: its refinement), the refinement's `k_end`.
pub fn eigenpairs(
    encoder: &BatchEncoder,
    k: Option<usize>,
    map: Option<&CorrespondParams>,
) -> usize {
    let k_end = map.and_then(|p| p.refine).map_or(0, |z| z.k_end);
    k.unwrap_or(0).max(encoder.eigenpairs()).max(k_end)
}

/// The template of a collection: its mesh, spectrum, codes, mass and face orientation, prepared
/// once per run (per worker process in `lbssd.batch`, from a spectrum computed once by the
/// client) and reused for every mesh's map (see the module docs for the direction).
#[derive(Clone, Debug)]
pub struct Template {
    /// The template's mesh file.
    pub path: PathBuf,
    /// Its mesh.
    pub mesh: Mesh,
    /// Its unit-area eigenvalues, ascending ([`eigenpairs`] of them).
    pub values: Vec<f64>,
    /// Its `#V × k` M-orthonormal eigenvectors.
    pub vectors: Mat<f64>,
    /// Its codes (the batched encoder's, as for every mesh).
    pub codes: Codes,
    mass: Vec<f64>,
    orientation: OrientationReport,
    /// How each map is made (`lbssd correspond`'s defaults unless changed).
    pub params: CorrespondParams,
}

impl Template {
    /// Reads the template at `path` and computes its spectrum (`eigen`, its `k` replaced by
    /// [`eigenpairs`]`(encoder, k, Some(&params))`) and codes.
    ///
    /// # Errors
    /// [`TemplateError`] naming the template: unreadable, a spectrum the solver cannot
    /// compute, inconsistently oriented faces with the cue on.
    pub fn load(
        path: &Path,
        encoder: &BatchEncoder,
        params: CorrespondParams,
        k: Option<usize>,
        eigen: &EigenParams,
    ) -> Result<Template, TemplateError> {
        let mesh = crate::geometry::mesh::read(path)?.mesh;
        let eigen = EigenParams {
            k: eigenpairs(encoder, k, Some(&params)),
            ..eigen.clone()
        };
        let c = crate::geometry::spectrum::compute(&mesh, &eigen).map_err(|source| {
            TemplateError::Compute {
                path: path.to_path_buf(),
                source,
            }
        })?;
        Template::with_spectrum(
            path,
            mesh,
            c.record.values,
            c.record.vectors,
            encoder,
            params,
        )
    }

    /// The template `mesh` (read from `path`) with its precomputed spectrum, which must have a
    /// row per vertex and at least the refinement's `k_end` eigenpairs (the one [`Self::load`]
    /// computes, made elsewhere: `lbssd.batch` computes it once and sends it to every worker).
    ///
    /// # Errors
    /// [`TemplateError`] as [`Self::load`], and [`TemplateError::Spectrum`] for a spectrum of
    /// the wrong size.
    pub fn with_spectrum(
        path: &Path,
        mesh: Mesh,
        values: Vec<f64>,
        vectors: Mat<f64>,
        encoder: &BatchEncoder,
        params: CorrespondParams,
    ) -> Result<Template, TemplateError> {
        let path = path.to_path_buf();
        let need = eigenpairs(encoder, None, Some(&params));
        if vectors.nrows() != mesh.vertices.len() || vectors.ncols() != values.len() {
            return Err(TemplateError::Spectrum {
                path,
                what: format!(
                    "a spectrum of {} eigenvalues and {}×{} eigenvectors for a mesh of {} vertices",
                    values.len(),
                    vectors.nrows(),
                    vectors.ncols(),
                    mesh.vertices.len()
                ),
            });
        }
        if values.len() < need {
            return Err(TemplateError::Spectrum {
                path,
                what: format!(
                    "{} eigenpairs; the model and the refinement need {need}",
                    values.len()
                ),
            });
        }
        let codes = encoder
            .encode(&values, vectors.as_ref())
            .map_err(|source| TemplateError::Codes {
                path: path.clone(),
                source,
            })?;
        let (mass, orientation) = {
            let shape = MapShape::new(&mesh, &values, vectors.as_ref()).map_err(|source| {
                TemplateError::Map {
                    path: path.clone(),
                    source,
                }
            })?;
            (shape.mass, shape.orientation)
        };
        if params.cue.is_some() {
            orientation
                .require_consistent()
                .map_err(|source| TemplateError::Orientation {
                    path: path.clone(),
                    source,
                })?;
        }
        Ok(Template {
            path,
            mesh,
            values,
            vectors,
            codes,
            mass,
            orientation,
            params,
        })
    }

    /// The template as side A of [`correspond`].
    fn shape(&self) -> MapShape<'_> {
        MapShape {
            mesh: &self.mesh,
            values: &self.values,
            vectors: self.vectors.as_ref(),
            mass: self.mass.clone(),
            orientation: self.orientation.clone(),
        }
    }
}

/// Options of [`process`].
#[derive(Clone, Debug, PartialEq)]
pub struct ProcessOptions {
    /// Also write the spectrum (`.spec`).
    pub spec: bool,
    /// Precision of the `.spec` eigenvectors (default `f32`: half the size, what encoding uses).
    pub precision: Precision,
    /// Eigenpairs to compute: `None` (the default) = the model's `s` (with a template: and the
    /// refinement's `k_end`); a larger value keeps more in the `.spec` (a smaller one is raised,
    /// see [`eigenpairs`]).
    pub k: Option<usize>,
    /// Eigensolver parameters (shift, threads, …); its `k` is replaced by [`Self::k`]'s.
    pub eigen: EigenParams,
}

impl Default for ProcessOptions {
    fn default() -> Self {
        ProcessOptions {
            spec: false,
            precision: Precision::F32,
            k: None,
            eigen: EigenParams::default(),
        }
    }
}

/// What [`process`] did with one mesh.
#[derive(Clone, Debug, PartialEq)]
pub enum MeshStatus {
    /// Outputs written.
    Done {
        /// Vertices of the mesh.
        vertices: usize,
        /// Wall time of the spectrum, seconds.
        spectrum_seconds: f64,
        /// Wall time of the template map (odd descriptors, initial map, refinement), seconds; 0
        /// without a template.
        map_seconds: f64,
        /// Wall time of read + spectrum + encode + map + write, seconds.
        seconds: f64,
    },
    /// Its outputs existed already; nothing was read.
    Skipped,
    /// It failed; the message (also in the `.error` file) names the file and the problem.
    Failed(String),
    /// [`crate::geometry::interrupt::request`] stopped it; nothing was written or recorded.
    Interrupted,
}

/// Spectrum → codes (→ the map from `template` → `.spec`) of the mesh at `mesh` into `out`,
/// unless they exist. Never returns the mesh's own errors (unreadable, no spectrum,
/// inconsistently oriented faces with the cue, …): they become [`MeshStatus::Failed`] and the
/// `.error` file, so a collection run goes on. The outputs are committed together; the `.error`
/// file of an earlier failure is removed once they are in place.
pub fn process(
    mesh: &Path,
    out: &OutputPaths,
    encoder: &BatchEncoder,
    opts: &ProcessOptions,
    template: Option<&Template>,
) -> MeshStatus {
    if out.complete(opts.spec, template.is_some()) {
        return MeshStatus::Skipped;
    }
    let t = Instant::now();
    match run_one(mesh, out, encoder, opts, template) {
        Ok((vertices, spectrum_seconds, map_seconds)) => {
            let _ = std::fs::remove_file(&out.error);
            MeshStatus::Done {
                vertices,
                spectrum_seconds,
                map_seconds,
                seconds: t.elapsed().as_secs_f64(),
            }
        }
        Err(_) if crate::geometry::interrupt::requested() => MeshStatus::Interrupted,
        Err(message) => {
            // Best effort: a failure record that cannot be written must not stop the run (the
            // status still carries the message).
            if let Some(dir) = out.error.parent() {
                let _ = std::fs::create_dir_all(dir);
            }
            let _ = crate::formats::atomic::write_bytes_atomic(
                &out.error,
                format!("{message}\n").as_bytes(),
            );
            MeshStatus::Failed(message)
        }
    }
}

/// The work of [`process`]; errors as the message `lbssd` prints.
fn run_one(
    mesh: &Path,
    out: &OutputPaths,
    encoder: &BatchEncoder,
    opts: &ProcessOptions,
    template: Option<&Template>,
) -> Result<(usize, f64, f64), String> {
    let loaded = crate::geometry::mesh::read(mesh).map_err(|e| e.to_string())?;
    let params = EigenParams {
        k: eigenpairs(encoder, opts.k, template.map(|t| &t.params)),
        ..opts.eigen.clone()
    };
    let t = Instant::now();
    let c = crate::geometry::spectrum::compute(&loaded.mesh, &params)
        .map_err(|e| format!("{}: {e}", mesh.display()))?;
    let spectrum_seconds = t.elapsed().as_secs_f64();
    let codes = encoder
        .encode(&c.record.values, c.record.vectors.as_ref())
        .map_err(|e| format!("{}: {e}", mesh.display()))?;
    let t = Instant::now();
    let map = match template {
        Some(template) => {
            let shape = MapShape {
                mesh: &loaded.mesh,
                values: &c.record.values,
                vectors: c.record.vectors.as_ref(),
                mass: c.operators.mass.clone(),
                orientation: check_orientation(&loaded.mesh),
            };
            if template.params.cue.is_some() {
                shape
                    .orientation
                    .require_consistent()
                    .map_err(|e| format!("{}: {e}; {NO_ORIENTATION_HINT}", mesh.display()))?;
            }
            let r = correspond(
                &template.shape(),
                &shape,
                Start::Codes(&template.codes),
                Start::Codes(&codes),
                &template.params,
            )
            .map_err(|e| format!("{}: map from the template: {e}", mesh.display()))?;
            Some(r.map)
        }
        None => None,
    };
    let map_seconds = if map.is_some() {
        t.elapsed().as_secs_f64()
    } else {
        0.0
    };
    crate::geometry::interrupt::check().map_err(|e| e.to_string())?;
    let mut tx = Transaction::new();
    if let Some(dir) = out.codes.parent() {
        tx.create_dir_all(dir)
            .map_err(|e| format!("{}: {e}", dir.display()))?;
    }
    tx.write_bytes(&out.codes, &codes.to_bytes())
        .map_err(|e| format!("{}: {e}", out.codes.display()))?;
    if let Some(map) = &map {
        crate::formats::correspondence::stage_map(&mut tx, &out.map, map)
            .map_err(|e| format!("{}: {e}", out.map.display()))?;
    }
    if opts.spec {
        crate::formats::spec::stage(&mut tx, &c.record, &out.spec, opts.precision)
            .map_err(|e| e.to_string())?;
    }
    tx.commit().map_err(|e| e.to_string())?;
    Ok((loaded.mesh.vertices.len(), spectrum_seconds, map_seconds))
}

/// Removes the hidden temporary files (`.<name>.<pid>.<n>.tmp`) of writes that never finished
/// under `out` (a worker killed mid-write); returns how many. Call it only when no process is
/// writing into `out` (after a run): it cannot tell a dead writer's file from a live one's.
///
/// # Errors
/// The I/O error of listing a folder.
pub fn remove_stale_temporaries(out: &Path) -> std::io::Result<usize> {
    let mut removed = 0;
    if !out.is_dir() {
        return Ok(0);
    }
    for entry in std::fs::read_dir(out)? {
        let entry = entry?;
        let name = entry.file_name().to_string_lossy().into_owned();
        let path = entry.path();
        if entry.file_type()?.is_dir() {
            removed += remove_stale_temporaries(&path)?;
        } else if name.starts_with('.')
            && name.ends_with(".tmp")
            && std::fs::remove_file(&path).is_ok()
        {
            removed += 1;
        }
    }
    Ok(removed)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("lbssd-coll-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn shards_partition_the_collection_round_robin() {
        let c = Collection {
            root: PathBuf::new(),
            entries: (0..10).map(|i| format!("m{i}.off")).collect(),
        };
        let mut seen: Vec<&str> = Vec::new();
        for i in 0..3 {
            let s: Shard = format!("{i}/3").parse().unwrap();
            let part = c.shard(s);
            assert!(part.len() == 3 || part.len() == 4);
            seen.extend(part);
        }
        seen.sort();
        let mut all: Vec<&str> = c.entries.iter().map(String::as_str).collect();
        all.sort();
        assert_eq!(seen, all);
        assert_eq!(c.shard(Shard::ALL).len(), 10);
        for bad in ["3/3", "1", "a/2", "0/0", "-1/2"] {
            assert!(bad.parse::<Shard>().is_err(), "{bad}");
        }
    }

    #[test]
    fn a_folder_lists_meshes_recursively_sorted_skipping_hidden_and_other_files() {
        let d = scratch("folder");
        for f in [
            "b.off",
            "a/c.PLY",
            "a/readme.txt",
            ".hidden/x.off",
            "a/.y.obj",
            "z.obj",
        ] {
            let p = d.join(f);
            std::fs::create_dir_all(p.parent().unwrap()).unwrap();
            std::fs::write(p, b"").unwrap();
        }
        let c = Collection::open(&d).unwrap();
        assert_eq!(c.entries, ["a/c.PLY", "b.off", "z.obj"]);
        let empty = scratch("empty");
        assert!(matches!(
            Collection::open(&empty),
            Err(CollectionError::Empty(_))
        ));
        std::fs::remove_dir_all(&d).unwrap();
        std::fs::remove_dir_all(&empty).unwrap();
    }

    #[test]
    fn manifest_errors_name_the_line() {
        let d = scratch("manifest");
        let m = d.join("list.txt");
        for (text, line, what) in [
            ("a.off\n/abs/b.off\n", 2, "absolute path"),
            ("# c\n\nx/../../b.off\n", 3, "'..' is not allowed"),
            ("a.off\nb.stl\n", 2, "not a mesh file"),
            ("a.off\n  a.off  \n", 2, "listed twice (first on line 1)"),
        ] {
            std::fs::write(&m, text).unwrap();
            let e = Collection::from_manifest(&m).unwrap_err().to_string();
            assert!(e.contains(&format!("line {line}: ")), "{e}");
            assert!(e.contains(what), "{e}");
        }
        std::fs::write(&m, "# nothing\n").unwrap();
        assert!(Collection::from_manifest(&m)
            .unwrap_err()
            .to_string()
            .contains("no mesh"));
        std::fs::write(&m, b"a.off\n\xff\n").unwrap();
        assert!(Collection::from_manifest(&m)
            .unwrap_err()
            .to_string()
            .contains("line 2: not UTF-8"));
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn outputs_keep_the_whole_entry_name() {
        let o = OutputPaths::new(Path::new("out"), "a/x.off");
        assert_eq!(o.codes, Path::new("out/a/x.off.codes"));
        assert_eq!(o.spec, Path::new("out/a/x.off.spec"));
        assert_eq!(o.error, Path::new("out/a/x.off.error"));
        assert_ne!(OutputPaths::new(Path::new("out"), "a/x.ply").codes, o.codes);
    }

    #[test]
    fn stale_temporaries_are_swept_and_outputs_kept() {
        let d = scratch("stale");
        std::fs::create_dir_all(d.join("a")).unwrap();
        std::fs::write(d.join("a/.x.off.codes.123.0.tmp"), b"half").unwrap();
        std::fs::write(d.join("a/x.off.codes"), b"whole").unwrap();
        assert_eq!(remove_stale_temporaries(&d).unwrap(), 1);
        assert!(d.join("a/x.off.codes").exists());
        assert_eq!(remove_stale_temporaries(&d.join("missing")).unwrap(), 0);
        std::fs::remove_dir_all(&d).unwrap();
    }

    /// The learning fixtures' untrained 16-bit model on 20 eigenpairs, as the batched encoder.
    fn encoder() -> BatchEncoder {
        let (m, _, _) = crate::learning::model::fixtures::setup(16);
        BatchEncoder::from_bytes(&m.to_bytes().unwrap()).unwrap()
    }

    #[test]
    fn process_writes_skips_records_failures_and_retries_them() {
        let d = scratch("process");
        let mesh = d.join("in/sphere.off");
        std::fs::create_dir_all(mesh.parent().unwrap()).unwrap();
        let mut bytes = Vec::new();
        crate::geometry::mesh::write_off_to(
            &mut bytes,
            &crate::geometry::shapes::icosphere(2, 1.0),
        )
        .unwrap();
        std::fs::write(&mesh, &bytes).unwrap();
        let out = OutputPaths::new(&d.join("out"), "in/sphere.off");
        let opts = ProcessOptions {
            spec: true,
            ..ProcessOptions::default()
        };
        let enc = encoder();
        // A broken mesh first: a failure record naming the file and line, no outputs.
        std::fs::write(&mesh, b"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 5\n").unwrap();
        let MeshStatus::Failed(msg) = process(&mesh, &out, &enc, &opts, None) else {
            panic!("a bad mesh must fail");
        };
        assert!(
            msg.contains("sphere.off: line 6: vertex index 5 is out of range"),
            "{msg}"
        );
        assert_eq!(std::fs::read_to_string(&out.error).unwrap().trim(), msg);
        assert!(!out.codes.exists() && !out.spec.exists());
        // Mended: the retry writes both outputs and removes the record.
        std::fs::write(&mesh, &bytes).unwrap();
        let MeshStatus::Done { vertices, .. } = process(&mesh, &out, &enc, &opts, None) else {
            panic!("the mended mesh must be processed");
        };
        assert_eq!(vertices, 162);
        assert!(!out.error.exists());
        let codes = crate::encoding::codes::Codes::load(&out.codes).unwrap();
        assert_eq!((codes.len(), codes.bits()), (162, 16));
        let rec = crate::geometry::spectrum::SpectrumRecord::read(&out.spec).unwrap();
        assert_eq!(rec.values.len(), 20);
        // Done once: skipped without reading the mesh (now unreadable).
        std::fs::write(&mesh, b"garbage").unwrap();
        assert_eq!(process(&mesh, &out, &enc, &opts, None), MeshStatus::Skipped);
        // A missing mesh is a failure of that mesh, not of the run.
        let gone = OutputPaths::new(&d.join("out"), "gone.off");
        assert!(matches!(
            process(&d.join("gone.off"), &gone, &enc, &opts, None),
            MeshStatus::Failed(m) if m.contains("gone.off")
        ));
        std::fs::remove_dir_all(&d).unwrap();
    }
}
