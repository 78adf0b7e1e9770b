//! A user's own collection: a folder of meshes and a JSON manifest naming the classes, the
//! shapes, the training shapes and the test pairs, with the ground truth either "same vertex id
//! within a class" or per-mesh correspondence files to a class-wide template (`.vts`). This
//! module owns the manifest format, its validation (every error names the file, the entry or
//! line, and what is wrong: [`ManifestError`]), reading `.vts` files ([`read_vts`]), turning
//! a collection into a prepared split with its template correspondences ([`UserCollection::split`])
//! and exporting the generated worm collection of `lbssd demo --export-collection`
//! ([`export_worms`]). The format and a walk-through are in `docs/collections.md`.
//!
//! **`.vts` convention** (the correspondence files of public shape-matching collections such as
//! the remeshed FAUST and SCAPE): line `t` (1-based line number) of `shape.vts` holds the
//! 1-based id of the vertex of `shape` at which template point `t` lands. Every shape of a class
//! has one line per template point (the same count); the map need not be injective or onto.
//! The true match of query "A's vertex at template point `t`" is "B's vertex at template point
//! `t`"; inside the trainer the ids are 0-based ([`crate::learning::data::Templates`]).

use super::error::ExperimentError;
use super::prepare::prepare;
use super::protocol::Split;
use crate::formats::atomic::Transaction;
use crate::geometry::mesh::{self, Mesh, MeshError};
use crate::geometry::shapes::worm::{worm, WormParams};
use crate::geometry::spectrum::PreparedShape;
use crate::learning::recipe::{Recipe, TrainConfig};
use rayon::prelude::*;
use serde::Deserialize;
use std::io::Write;
use std::path::{Path, PathBuf};

/// How a collection states its ground truth (the manifest's `ground_truth`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
pub enum GroundTruth {
    /// `"same-vertex-id"`: within a class, vertex `i` of every shape corresponds to vertex `i`
    /// of every other (all shapes of a class have the same vertex count).
    #[serde(rename = "same-vertex-id")]
    SameVertexId,
    /// `"template"`: every shape has a `.vts` correspondence file to its class's template.
    #[serde(rename = "template")]
    Template,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ManifestFile {
    #[serde(default)]
    name: Option<String>,
    ground_truth: GroundTruth,
    classes: Vec<String>,
    shapes: Vec<ShapeEntry>,
    train: Vec<String>,
    test_pairs: Vec<[String; 2]>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ShapeEntry {
    name: String,
    class: String,
    mesh: PathBuf,
    #[serde(default)]
    correspondence: Option<PathBuf>,
}

/// Why a collection cannot be used. Every variant names the manifest (or the file) and the
/// entry concerned.
#[derive(Debug, thiserror::Error)]
pub enum ManifestError {
    /// The manifest or a correspondence file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The manifest is not valid JSON of the expected shape.
    #[error("{path}: line {line}, column {column}: {message}")]
    Json {
        /// The manifest.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// What serde_json reported.
        message: String,
    },
    /// An entry of the manifest is unusable (a duplicate or malformed name, an unknown class or
    /// shape, a shape both trained on and tested, an empty list, …).
    #[error("{path}: {entry}: {what}")]
    Entry {
        /// The manifest.
        path: PathBuf,
        /// Which entry, as a JSON path (`shapes[3] "worm3"`, `test_pairs[0]`).
        entry: String,
        /// What is wrong.
        what: String,
    },
    /// A shape's mesh file does not exist.
    #[error("{path}: shapes[{index}] {name:?}: mesh {mesh} does not exist")]
    MissingMesh {
        /// The manifest.
        path: PathBuf,
        /// Index in `shapes`.
        index: usize,
        /// The shape.
        name: String,
        /// The mesh path (resolved against the manifest's folder).
        mesh: PathBuf,
    },
    /// A mesh could not be read.
    #[error(transparent)]
    Mesh(#[from] MeshError),
    /// A line of a correspondence file is not a vertex id of its mesh.
    #[error("{path}: line {line}: {what}")]
    Correspondence {
        /// The `.vts` file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// What is wrong.
        what: String,
    },
    /// A correspondence file has another number of template points than its class's first.
    #[error(
        "{path}: {found} template points, but {first} (the first {class:?} shape's) has \
         {expected}: every shape of a class needs one line per template point"
    )]
    CorrespondenceLength {
        /// The `.vts` file.
        path: PathBuf,
        /// Its line count.
        found: usize,
        /// The class.
        class: String,
        /// The first correspondence file of the class.
        first: PathBuf,
        /// Its line count.
        expected: usize,
    },
    /// A test pair (or a training shape) has no ground truth.
    #[error("{path}: {entry}: no ground truth: {why}")]
    NoGroundTruth {
        /// The manifest.
        path: PathBuf,
        /// Which entry (`test_pairs[2] ["a", "b"]`, `train[0] "a"`).
        entry: String,
        /// Why.
        why: String,
    },
}

/// One shape of a loaded collection.
#[derive(Clone, Debug)]
pub struct CollectionShape {
    /// Its name (letters, digits, `-`, `_`, `.`), unique in the collection.
    pub name: String,
    /// Its class.
    pub class: String,
    /// The mesh file, resolved against the manifest's folder.
    pub path: PathBuf,
    /// The mesh.
    pub mesh: Mesh,
    /// Its template correspondence, 0-based (`template[t]`: the vertex at template point `t`);
    /// `None` for the same-vertex-id ground truth.
    pub template: Option<Vec<u32>>,
}

/// A validated collection ([`UserCollection::load`]).
#[derive(Clone, Debug)]
pub struct UserCollection {
    /// The manifest file.
    pub manifest: PathBuf,
    /// The collection's name (the output file stem of `lbssd eval`): the manifest's `name`, or
    /// its file stem.
    pub name: String,
    /// How the ground truth is given.
    pub ground_truth: GroundTruth,
    /// Every shape, in manifest order.
    pub shapes: Vec<CollectionShape>,
    /// The training shapes (indices into `shapes`), in manifest order.
    pub train: Vec<usize>,
    /// The test pairs (indices into `shapes`): every query of the first against the second.
    pub test_pairs: Vec<(usize, usize)>,
}

/// A collection prepared for training and evaluation: the split and each shape's template
/// correspondence (`None` everywhere for the same-vertex-id ground truth).
#[derive(Clone, Debug)]
pub struct CollectionSplit {
    /// Training shapes, test shapes (in order of first appearance in `test_pairs`) and pairs.
    pub split: Split,
    /// Template correspondence of each training shape.
    pub train_templates: Vec<Option<Vec<u32>>>,
    /// Template correspondence of each test shape.
    pub test_templates: Vec<Option<Vec<u32>>>,
}

fn valid_name(name: &str) -> bool {
    !name.is_empty()
        && name.len() <= 100
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.'))
        && !name.starts_with('.')
}

/// Reads a `.vts` correspondence file for a mesh of `vertices` vertices: one 1-based vertex id
/// per line (surrounding spaces and a final newline allowed; no blank or other lines), returned
/// 0-based.
///
/// # Errors
/// [`ManifestError::Io`]; [`ManifestError::Correspondence`] naming the line of an entry that
/// is not an integer, is 0 (ids are 1-based) or exceeds `vertices`, or of a blank line; an empty
/// file.
pub fn read_vts(path: &Path, vertices: usize) -> Result<Vec<u32>, ManifestError> {
    let text = std::fs::read_to_string(path).map_err(|source| ManifestError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let bad = |line: usize, what: String| ManifestError::Correspondence {
        path: path.to_path_buf(),
        line,
        what,
    };
    let mut out = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line = i + 1;
        let s = raw.trim();
        if s.is_empty() {
            return Err(bad(line, "blank line (one vertex id per line)".into()));
        }
        let id: u64 = s.parse().map_err(|_| {
            bad(
                line,
                format!("{s:?} is not a vertex id (a positive integer)"),
            )
        })?;
        if id == 0 {
            return Err(bad(line, "vertex id 0: ids are 1-based".into()));
        }
        if id > vertices as u64 {
            return Err(bad(
                line,
                format!("vertex id {id} is out of range: the mesh has {vertices} vertices"),
            ));
        }
        out.push((id - 1) as u32);
    }
    if out.is_empty() {
        return Err(bad(
            1,
            "empty file: one vertex id per template point".into(),
        ));
    }
    Ok(out)
}

impl UserCollection {
    /// Reads and validates a manifest, every mesh it names and (for `"template"` ground truth)
    /// every correspondence file. Relative paths are resolved against the manifest's folder; a
    /// shape without a `correspondence` entry uses `<mesh without extension>.vts` when it
    /// exists.
    ///
    /// # Errors
    /// [`ManifestError`]: unreadable or malformed JSON (line and column), an invalid or
    /// duplicate name, an unknown class or shape, a shape both trained on and tested, no
    /// training shape or test pair, a missing or unreadable mesh, a correspondence file with a
    /// bad line or the wrong number of lines, a correspondence file with the same-vertex-id
    /// ground truth, a test pair across classes, of one shape with itself, or whose shapes
    /// lack ground truth (no correspondence file, different vertex counts under same-vertex-id).
    pub fn load(manifest: &Path) -> Result<UserCollection, ManifestError> {
        let path = manifest.to_path_buf();
        let text = std::fs::read_to_string(manifest).map_err(|source| ManifestError::Io {
            path: path.clone(),
            source,
        })?;
        let file: ManifestFile = serde_json::from_str(&text).map_err(|e| ManifestError::Json {
            path: path.clone(),
            line: e.line(),
            column: e.column(),
            message: e.to_string(),
        })?;
        let entry = |entry: String, what: String| ManifestError::Entry {
            path: path.clone(),
            entry,
            what,
        };
        let name = match &file.name {
            Some(n) => n.clone(),
            None => manifest
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default(),
        };
        if !valid_name(&name) {
            return Err(entry(
                "name".into(),
                format!(
                    "{name:?}: a collection name is 1–100 letters, digits, '-', '_' or '.' \
                     (it names the output files)"
                ),
            ));
        }
        for (i, c) in file.classes.iter().enumerate() {
            if c.trim().is_empty() {
                return Err(entry(format!("classes[{i}]"), "empty class name".into()));
            }
            if file.classes[..i].contains(c) {
                return Err(entry(
                    format!("classes[{i}] {c:?}"),
                    "duplicate class".into(),
                ));
            }
        }
        let base = manifest.parent().unwrap_or(Path::new("")).to_path_buf();
        let mut shapes: Vec<CollectionShape> = Vec::with_capacity(file.shapes.len());
        let mut first_vts: Vec<(String, PathBuf, usize)> = Vec::new(); // class, file, length
        for (i, s) in file.shapes.iter().enumerate() {
            let here = format!("shapes[{i}] {:?}", s.name);
            if !valid_name(&s.name) {
                return Err(entry(
                    here,
                    "a shape name is 1–100 letters, digits, '-', '_' or '.' (not starting with \
                     '.')"
                        .into(),
                ));
            }
            if let Some(j) = shapes.iter().position(|p| p.name == s.name) {
                return Err(entry(here, format!("duplicate name (also shapes[{j}])")));
            }
            if !file.classes.contains(&s.class) {
                return Err(entry(
                    here,
                    format!(
                        "unknown class {:?} (the manifest's classes: {})",
                        s.class,
                        file.classes.join(", ")
                    ),
                ));
            }
            let mesh_path = base.join(&s.mesh);
            if !mesh_path.is_file() {
                return Err(ManifestError::MissingMesh {
                    path: path.clone(),
                    index: i,
                    name: s.name.clone(),
                    mesh: mesh_path,
                });
            }
            let mesh = mesh::read(&mesh_path)?.mesh;
            let n = mesh.vertices.len();
            let template = match file.ground_truth {
                GroundTruth::SameVertexId => {
                    if s.correspondence.is_some() {
                        return Err(entry(
                            here,
                            "a correspondence file with \"ground_truth\": \"same-vertex-id\" \
                             (use \"template\", or drop the entry)"
                                .into(),
                        ));
                    }
                    if let Some(first) = shapes.iter().find(|p| p.class == s.class) {
                        if first.mesh.vertices.len() != n {
                            return Err(ManifestError::NoGroundTruth {
                                path: path.clone(),
                                entry: here,
                                why: format!(
                                    "{} has {n} vertices but {} of the same class {:?} has {}: \
                                     the same-vertex-id ground truth needs equal vertex counts \
                                     (give .vts files with \"ground_truth\": \"template\")",
                                    mesh_path.display(),
                                    first.name,
                                    s.class,
                                    first.mesh.vertices.len()
                                ),
                            });
                        }
                    }
                    None
                }
                GroundTruth::Template => {
                    let vts = match &s.correspondence {
                        Some(c) => Some(base.join(c)),
                        None => Some(mesh_path.with_extension("vts")).filter(|p| p.is_file()),
                    };
                    match vts {
                        Some(vts) => {
                            let t = read_vts(&vts, n)?;
                            match first_vts.iter().find(|f| f.0 == s.class) {
                                Some((class, first, len)) if *len != t.len() => {
                                    return Err(ManifestError::CorrespondenceLength {
                                        path: vts,
                                        found: t.len(),
                                        class: class.clone(),
                                        first: first.clone(),
                                        expected: *len,
                                    })
                                }
                                Some(_) => {}
                                None => first_vts.push((s.class.clone(), vts, t.len())),
                            }
                            Some(t)
                        }
                        None => None,
                    }
                }
            };
            shapes.push(CollectionShape {
                name: s.name.clone(),
                class: s.class.clone(),
                path: mesh_path,
                mesh,
                template,
            });
        }
        let find = |name: &str, here: String| {
            shapes
                .iter()
                .position(|p| p.name == name)
                .ok_or_else(|| entry(here, format!("unknown shape {name:?} (not in shapes)")))
        };
        let lacks_truth = |s: &CollectionShape| {
            file.ground_truth == GroundTruth::Template && s.template.is_none()
        };
        let no_vts_why = |s: &CollectionShape| {
            format!(
                "{:?} has no correspondence file (no \"correspondence\" entry and no {})",
                s.name,
                s.path.with_extension("vts").display()
            )
        };
        let mut train = Vec::with_capacity(file.train.len());
        for (i, n) in file.train.iter().enumerate() {
            let here = format!("train[{i}] {n:?}");
            let s = find(n, here.clone())?;
            if train.contains(&s) {
                return Err(entry(here, "listed twice".into()));
            }
            if lacks_truth(&shapes[s]) {
                return Err(ManifestError::NoGroundTruth {
                    path: path.clone(),
                    entry: here,
                    why: no_vts_why(&shapes[s]),
                });
            }
            train.push(s);
        }
        if train.is_empty() {
            return Err(entry("train".into(), "no training shapes".into()));
        }
        let mut test_pairs = Vec::with_capacity(file.test_pairs.len());
        for (i, [a, b]) in file.test_pairs.iter().enumerate() {
            let here = format!("test_pairs[{i}] [{a:?}, {b:?}]");
            let (ia, ib) = (find(a, here.clone())?, find(b, here.clone())?);
            if ia == ib {
                return Err(entry(here, "a shape paired with itself".into()));
            }
            if test_pairs.contains(&(ia, ib)) {
                return Err(entry(here, "listed twice".into()));
            }
            for s in [ia, ib] {
                if train.contains(&s) {
                    return Err(entry(
                        here,
                        format!(
                            "{:?} is also a training shape: test shapes are never trained on",
                            shapes[s].name
                        ),
                    ));
                }
                if lacks_truth(&shapes[s]) {
                    return Err(ManifestError::NoGroundTruth {
                        path: path.clone(),
                        entry: here,
                        why: no_vts_why(&shapes[s]),
                    });
                }
            }
            if shapes[ia].class != shapes[ib].class {
                return Err(ManifestError::NoGroundTruth {
                    path: path.clone(),
                    entry: here,
                    why: format!(
                        "the shapes are of different classes ({:?} and {:?}); ground truth \
                         exists only within a class",
                        shapes[ia].class, shapes[ib].class
                    ),
                });
            }
            test_pairs.push((ia, ib));
        }
        if test_pairs.is_empty() {
            return Err(entry("test_pairs".into(), "no test pairs".into()));
        }
        Ok(UserCollection {
            manifest: path,
            name,
            ground_truth: file.ground_truth,
            shapes,
            train,
            test_pairs,
        })
    }

    /// The training configuration of `recipe` at `bits` bits: a user's collection trains with
    /// [`TrainConfig::transfer_recipe`] (the recipe for other people's meshes) by default, the
    /// paper's recipe when asked.
    pub fn recipe(recipe: Recipe, bits: usize) -> TrainConfig {
        match recipe {
            Recipe::Default => TrainConfig::transfer_recipe(bits),
            Recipe::Paper => TrainConfig::paper_recipe(bits),
        }
    }

    /// The shapes tested on, in order of first appearance in the test pairs.
    pub fn test_shapes(&self) -> Vec<usize> {
        let mut out: Vec<usize> = Vec::new();
        for &(a, b) in &self.test_pairs {
            for s in [a, b] {
                if !out.contains(&s) {
                    out.push(s);
                }
            }
        }
        out
    }

    /// Prepares the split: `k`-eigenpair unit-area spectra of the training and test shapes
    /// (cached under `cache` when given, [`prepare`]), the test pairs as indices into the test
    /// shapes, and the template correspondences.
    ///
    /// # Errors
    /// [`ExperimentError`] naming the shape whose spectrum failed.
    pub fn split(
        &self,
        k: usize,
        cache: Option<&Path>,
    ) -> Result<CollectionSplit, ExperimentError> {
        let test_ids = self.test_shapes();
        let prep = |ids: &[usize]| -> Result<Vec<PreparedShape>, ExperimentError> {
            ids.par_iter()
                .map(|&i| {
                    let s = &self.shapes[i];
                    prepare(&s.name, &s.class, s.mesh.clone(), k, cache, 1)
                })
                .collect()
        };
        let train = prep(&self.train)?;
        let test = prep(&test_ids)?;
        let pos = |s: usize| test_ids.iter().position(|&t| t == s).expect("a test shape");
        let pairs = self
            .test_pairs
            .iter()
            .map(|&(a, b)| (pos(a), pos(b)))
            .collect();
        let templates = |ids: &[usize]| -> Vec<Option<Vec<u32>>> {
            ids.iter()
                .map(|&i| self.shapes[i].template.clone())
                .collect()
        };
        Ok(CollectionSplit {
            train_templates: templates(&self.train),
            test_templates: templates(&test_ids),
            split: Split { train, test, pairs },
        })
    }

    /// One sentence on the collection, for the report.
    pub fn describe(&self) -> String {
        let classes: Vec<&str> = {
            let mut c: Vec<&str> = Vec::new();
            for s in &self.shapes {
                if !c.contains(&s.class.as_str()) {
                    c.push(&s.class);
                }
            }
            c
        };
        format!(
            "collection {} ({}): {} training shapes, {} test pairs, classes {}, ground truth {}",
            self.name,
            self.manifest.display(),
            self.train.len(),
            self.test_pairs.len(),
            classes.join(", "),
            match self.ground_truth {
                GroundTruth::SameVertexId => "same vertex id",
                GroundTruth::Template => "template correspondences (.vts)",
            }
        )
    }
}

/// `mesh` with its vertices in a random order (Fisher–Yates with the core's SplitMix64 from
/// `seed`) and its faces renumbered to match, with the template correspondence
/// `template[t]`: the new (0-based) id of original vertex `t`.
pub fn shuffle_vertices(mesh: &Mesh, seed: u64) -> (Mesh, Vec<u32>) {
    let n = mesh.vertices.len();
    // order[j]: the original vertex written j-th.
    let mut order: Vec<u32> = (0..n as u32).collect();
    let mut rng = lbssd_core::SplitMix64(seed);
    for i in (1..n).rev() {
        order.swap(i, rng.below(i + 1));
    }
    let mut template = vec![0u32; n];
    for (j, &v) in order.iter().enumerate() {
        template[v as usize] = j as u32;
    }
    let shuffled = Mesh {
        vertices: order.iter().map(|&v| mesh.vertices[v as usize]).collect(),
        faces: mesh
            .faces
            .iter()
            .map(|f| f.map(|v| template[v as usize]))
            .collect(),
    };
    (shuffled, template)
}

/// What [`export_worms`] writes.
#[derive(Clone, Debug)]
pub struct ExportedCollection {
    /// The manifest.
    pub manifest: PathBuf,
    /// Meshes written.
    pub meshes: usize,
}

/// Stages the generated collection of `lbssd demo --export-collection DIR` in `tx`: `train +
/// test` procedural worm poses (the demo's family, shape seed `seed`), each with its vertices
/// in a different random order (so "same vertex id" is **not** the ground truth) and faces
/// renumbered to match, as `DIR/meshes/wormN.off`; their correspondence files
/// `DIR/meshes/wormN.vts` to the template "the worm's vertices in generation order" (line `t`:
/// the 1-based id of the vertex generated `t`-th); and `DIR/manifest.json` training on the first
/// `train` poses and testing every ordered pair of the others.
///
/// # Errors
/// The I/O error of staging a file.
pub fn export_worms(
    dir: &Path,
    worm_params: &WormParams,
    (train, test): (u32, u32),
    seed: u64,
    tx: &mut Transaction,
) -> std::io::Result<ExportedCollection> {
    let meshes_dir = dir.join("meshes");
    tx.create_dir_all(&meshes_dir)?;
    let poses: Vec<u32> = (0..train + test).collect();
    let mut shapes_json = Vec::new();
    for &p in &poses {
        let m = worm(worm_params, p, seed);
        let (shuffled, new_id) =
            shuffle_vertices(&m, seed ^ (0x9e37_79b9_7f4a_7c15 ^ u64::from(p)));
        let name = format!("worm{p}");
        tx.write(&meshes_dir.join(format!("{name}.off")), |w| {
            mesh::write_off_to(w, &shuffled)
        })?;
        tx.write(&meshes_dir.join(format!("{name}.vts")), |w| {
            for &j in &new_id {
                writeln!(w, "{}", j + 1)?;
            }
            Ok(())
        })?;
        shapes_json.push(serde_json::json!({
            "name": name,
            "class": "worm",
            "mesh": format!("meshes/{name}.off"),
            "correspondence": format!("meshes/{name}.vts"),
        }));
    }
    let test_names: Vec<String> = (train..train + test).map(|p| format!("worm{p}")).collect();
    let pairs: Vec<[&String; 2]> = test_names
        .iter()
        .flat_map(|a| {
            test_names
                .iter()
                .filter(move |b| *b != a)
                .map(move |b| [a, b])
        })
        .collect();
    let manifest = serde_json::json!({
        "name": "worms",
        "ground_truth": "template",
        "classes": ["worm"],
        "shapes": shapes_json,
        "train": (0..train).map(|p| format!("worm{p}")).collect::<Vec<_>>(),
        "test_pairs": pairs,
    });
    let path = dir.join("manifest.json");
    let text = serde_json::to_string_pretty(&manifest).map_err(std::io::Error::other)?;
    tx.write_bytes(&path, format!("{text}\n").as_bytes())?;
    Ok(ExportedCollection {
        manifest: path,
        meshes: poses.len(),
    })
}
