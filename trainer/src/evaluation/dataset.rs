//! The SCAPE / TOSCA benchmark layout (`shared/data`, see its README) and its ground truth.
//!
//! ```text
//! ROOT/scape/Meshes/mesh000.off … mesh071.off     one class, "scape" (feature key "1")
//! ROOT/scape/Corrs/1.pid
//! ROOT/tosca/Meshes/<class><n>.off               class = the alphabetic prefix: cat, centaur,
//! ROOT/tosca/Corrs/<class>.pid                   david, dog, gorilla, horse, michael, wolf
//! ```
//!
//! **Ground truth: within one class, vertex `i` of one shape corresponds to vertex `i` of every
//! other shape** (the identity on vertex ids); shapes of different classes do not correspond, and
//! in particular david and michael are different classes although they have the same vertex count.
//! Each shape has its own faces (connectivity differs between poses).
//!
//! The data is never copied into this repository: tests look it up with [`data_root`] and skip
//! (printing why) when it is absent.

use crate::geometry::mesh::decimate::{decimate, DecimateError, Decimation};
use crate::geometry::mesh::{self, Mesh, MeshError};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Environment variable naming the data root (the folder holding `scape/` and `tosca/`).
pub const DATA_ENV: &str = "LBSSD_DATA";

/// The class name given to every SCAPE shape.
pub const SCAPE_CLASS: &str = "scape";

/// Where the benchmark data is: `$LBSSD_DATA` if it is set and names a directory, else
/// `<workspace>/../shared/data` if that exists (the workspace is where this crate was built), else
/// `None`.
pub fn data_root() -> Option<PathBuf> {
    if let Some(dir) = std::env::var_os(DATA_ENV) {
        let dir = PathBuf::from(dir);
        if dir.is_dir() {
            return Some(dir);
        }
    }
    let default = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/data");
    default.is_dir().then_some(default)
}

/// Which benchmark collection a shape belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Collection {
    /// SCAPE: 71 poses of one person, 12,500 vertices, metres.
    Scape,
    /// TOSCA hi-res: 8 classes here, roughly centimetres.
    Tosca,
}

/// One mesh file of the benchmark.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Shape {
    /// The file stem, e.g. `mesh018` or `horse5`.
    pub name: String,
    /// The correspondence class, e.g. `scape`, `horse`, `michael`.
    pub class: String,
    /// The pose number within the class (`18` for `mesh018`, `5` for `horse5`).
    pub index: u32,
    /// The collection.
    pub collection: Collection,
    /// Path of the `.off` file.
    pub path: PathBuf,
}

/// The ground-truth map between two shapes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GroundTruth {
    /// Same class: vertex `i` ↔ vertex `i`.
    SameVertexIds,
    /// Different classes: no correspondence is known.
    None,
}

/// The shapes found under a data root, grouped by class.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Dataset {
    /// The root that was scanned.
    pub root: PathBuf,
    /// Class name → its shapes, ordered by pose number.
    pub classes: BTreeMap<String, Vec<Shape>>,
}

/// Why a dataset could not be opened or a file in it read.
#[derive(Debug, thiserror::Error)]
pub enum DatasetError {
    /// Neither `scape/Meshes` nor `tosca/Meshes` exists under the root.
    #[error("{}: no scape/Meshes or tosca/Meshes folder", .0.display())]
    NotADataset(PathBuf),
    /// Listing a folder or reading a file failed.
    #[error("{}: {source}", path.display())]
    Io {
        /// The folder or file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// A `.pid` feature file line is malformed.
    #[error("{}: line {line}: {problem}", path.display())]
    BadFeatureFile {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// What is wrong.
        problem: String,
    },
    /// No class of that name.
    #[error("no class {0:?} in the dataset")]
    UnknownClass(String),
    /// [`load_class`] was given no shapes.
    #[error("no shapes to load")]
    EmptyClass,
    /// A mesh file could not be read.
    #[error(transparent)]
    Mesh(#[from] MeshError),
    /// A pose's vertex count differs from the first pose's, so ids cannot correspond.
    #[error("{shape} has {found} vertices, the first pose of its class has {expected}")]
    VertexCountMismatch {
        /// The shape's name.
        shape: String,
        /// The first pose's vertex count.
        expected: usize,
        /// This pose's.
        found: usize,
    },
    /// Decimating the first pose failed.
    #[error("decimating {shape}: {source}")]
    Decimate {
        /// The shape's name.
        shape: String,
        /// The cause.
        source: DecimateError,
    },
}

/// The meshes of one class, ready for correspondence: vertex `i` of every mesh is the same point.
#[derive(Clone, Debug, PartialEq)]
pub struct ClassMeshes {
    /// The shapes, in the order given.
    pub shapes: Vec<Shape>,
    /// One mesh per shape, in the same order. When decimated, all share the same faces.
    pub meshes: Vec<Mesh>,
    /// The compatible decimation applied (made on the first shape), if any: decimated vertex `i`
    /// is original vertex `decimation.kept[i]`.
    pub decimation: Option<Decimation>,
}

/// Reads the meshes of `shapes` (normally one class, e.g. [`Dataset::class`]) and, when
/// `max_vertices` is given and the class has more vertices than that, applies the same
/// compatible decimation to every pose: the first shape is simplified to `max_vertices`
/// vertices ([`decimate`]), and every pose keeps those vertex ids with that connectivity, so the
/// same-vertex-id ground truth stays exact. Without decimation each mesh keeps its own faces.
///
/// # Errors
/// [`DatasetError::EmptyClass`], [`DatasetError::Mesh`] for a file that does not load,
/// [`DatasetError::VertexCountMismatch`] if the poses' vertex counts differ, and
/// [`DatasetError::Decimate`] (e.g. for `max_vertices < 4`).
pub fn load_class(
    shapes: &[Shape],
    max_vertices: Option<usize>,
) -> Result<ClassMeshes, DatasetError> {
    let first = shapes.first().ok_or(DatasetError::EmptyClass)?;
    let mut meshes = Vec::with_capacity(shapes.len());
    for s in shapes {
        let m = mesh::read(&s.path)?.mesh;
        if let Some(m0) = meshes.first().map(|m: &Mesh| m.vertices.len()) {
            if m.vertices.len() != m0 {
                return Err(DatasetError::VertexCountMismatch {
                    shape: s.name.clone(),
                    expected: m0,
                    found: m.vertices.len(),
                });
            }
        }
        meshes.push(m);
    }
    let n = meshes[0].vertices.len();
    let decimation = match max_vertices {
        Some(target) if n > target => {
            let d = decimate(&meshes[0], target).map_err(|source| DatasetError::Decimate {
                shape: first.name.clone(),
                source,
            })?;
            for (m, s) in meshes.iter_mut().zip(shapes) {
                *m = d.apply(m).map_err(|source| DatasetError::Decimate {
                    shape: s.name.clone(),
                    source,
                })?;
            }
            Some(d)
        }
        _ => None,
    };
    Ok(ClassMeshes {
        shapes: shapes.to_vec(),
        meshes,
        decimation,
    })
}

impl Dataset {
    /// Scans `root` (see the [module docs](self) for the layout). `.off` files whose names do not
    /// fit the layout (no alphabetic prefix or no number) are ignored.
    ///
    /// # Errors
    /// [`DatasetError::NotADataset`] if neither collection folder exists;
    /// [`DatasetError::Io`] if one cannot be listed.
    pub fn open(root: impl AsRef<Path>) -> Result<Dataset, DatasetError> {
        let root = root.as_ref().to_path_buf();
        let mut classes: BTreeMap<String, Vec<Shape>> = BTreeMap::new();
        let mut found = false;
        for (collection, dir) in [
            (Collection::Scape, root.join("scape/Meshes")),
            (Collection::Tosca, root.join("tosca/Meshes")),
        ] {
            if !dir.is_dir() {
                continue;
            }
            found = true;
            let io = |source| DatasetError::Io {
                path: dir.clone(),
                source,
            };
            for entry in std::fs::read_dir(&dir).map_err(io)? {
                let path = entry.map_err(io)?.path();
                if !path
                    .extension()
                    .is_some_and(|e| e.eq_ignore_ascii_case("off"))
                {
                    continue;
                }
                let Some(stem) = path.file_stem().and_then(|s| s.to_str()) else {
                    continue;
                };
                let Some((prefix, index)) = split_name(stem) else {
                    continue;
                };
                let class = match collection {
                    Collection::Scape => SCAPE_CLASS.to_string(),
                    Collection::Tosca => prefix.to_string(),
                };
                classes.entry(class.clone()).or_default().push(Shape {
                    name: stem.to_string(),
                    class,
                    index,
                    collection,
                    path,
                });
            }
        }
        if !found {
            return Err(DatasetError::NotADataset(root));
        }
        for shapes in classes.values_mut() {
            shapes.sort_by(|a, b| (a.index, &a.name).cmp(&(b.index, &b.name)));
        }
        Ok(Dataset { root, classes })
    }

    /// The shapes of `class`, ordered by pose number (empty for an unknown class).
    pub fn class(&self, class: &str) -> &[Shape] {
        self.classes.get(class).map_or(&[], Vec::as_slice)
    }

    /// Every shape, by class then pose number.
    pub fn shapes(&self) -> impl Iterator<Item = &Shape> {
        self.classes.values().flatten()
    }

    /// The shape with file stem `name`, if present.
    pub fn find(&self, name: &str) -> Option<&Shape> {
        self.shapes().find(|s| s.name == name)
    }

    /// The sparse semantic feature points of `class` (`Corrs/<key>.pid`, 0-based vertex ids; the
    /// key is `1` for SCAPE, the class name for TOSCA).
    ///
    /// # Errors
    /// [`DatasetError::UnknownClass`], [`DatasetError::Io`], or
    /// [`DatasetError::BadFeatureFile`] for a line whose first field is not a vertex id.
    pub fn feature_points(&self, class: &str) -> Result<Vec<u32>, DatasetError> {
        let first = self
            .class(class)
            .first()
            .ok_or_else(|| DatasetError::UnknownClass(class.to_string()))?;
        let path = match first.collection {
            Collection::Scape => self.root.join("scape/Corrs/1.pid"),
            Collection::Tosca => self.root.join(format!("tosca/Corrs/{class}.pid")),
        };
        let text = std::fs::read_to_string(&path).map_err(|source| DatasetError::Io {
            path: path.clone(),
            source,
        })?;
        let mut ids = Vec::new();
        for (k, line) in text.lines().enumerate() {
            let Some(tok) = line.split_whitespace().next() else {
                continue;
            };
            let id = tok.parse().map_err(|_| DatasetError::BadFeatureFile {
                path: path.clone(),
                line: k + 1,
                problem: format!("{tok:?} is not a vertex id"),
            })?;
            ids.push(id);
        }
        Ok(ids)
    }
}

/// The ground truth between two shapes: the identity on vertex ids within a class, none across.
pub fn ground_truth(a: &Shape, b: &Shape) -> GroundTruth {
    if a.class == b.class {
        GroundTruth::SameVertexIds
    } else {
        GroundTruth::None
    }
}

/// Splits `horse14` into `("horse", 14)`; `None` unless the name is letters then digits.
fn split_name(stem: &str) -> Option<(&str, u32)> {
    let digits = stem.find(|c: char| c.is_ascii_digit())?;
    let (prefix, number) = stem.split_at(digits);
    if prefix.is_empty() || !prefix.chars().all(|c| c.is_ascii_alphabetic()) {
        return None;
    }
    if !number.chars().all(|c| c.is_ascii_digit()) {
        return None;
    }
    Some((prefix, number.parse().ok()?))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_split_into_class_and_pose() {
        assert_eq!(split_name("horse14"), Some(("horse", 14)));
        assert_eq!(split_name("mesh000"), Some(("mesh", 0)));
        assert_eq!(split_name("michael0"), Some(("michael", 0)));
        assert_eq!(split_name("dog"), None);
        assert_eq!(split_name("12"), None);
        assert_eq!(split_name("cat1b"), None);
        assert_eq!(split_name("hor-se1"), None);
    }

    #[test]
    fn a_fake_layout_is_grouped_sorted_and_matched() {
        let root = std::env::temp_dir().join(format!("lbssd-dataset-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        for dir in ["scape/Meshes", "scape/Corrs", "tosca/Meshes", "tosca/Corrs"] {
            std::fs::create_dir_all(root.join(dir)).unwrap();
        }
        for f in [
            "scape/Meshes/mesh002.off",
            "scape/Meshes/mesh000.off",
            "tosca/Meshes/cat10.off",
            "tosca/Meshes/cat2.off",
            "tosca/Meshes/david0.off",
            "tosca/Meshes/michael0.off",
            "tosca/Meshes/notes.txt",
        ] {
            std::fs::write(root.join(f), b"").unwrap();
        }
        std::fs::write(root.join("tosca/Corrs/cat.pid"), "5 0 0 0\n7 0 0 0\n").unwrap();
        std::fs::write(root.join("scape/Corrs/1.pid"), "3 0 0 0\nx 0 0 0\n").unwrap();
        let ds = Dataset::open(&root).unwrap();
        let names: Vec<_> = ds.shapes().map(|s| s.name.as_str()).collect();
        assert_eq!(
            names,
            ["cat2", "cat10", "david0", "michael0", "mesh000", "mesh002"]
        );
        assert_eq!(ds.class("scape").len(), 2);
        let (d, m) = (ds.find("david0").unwrap(), ds.find("michael0").unwrap());
        assert_eq!(ground_truth(d, m), GroundTruth::None);
        let (c2, c10) = (&ds.class("cat")[0], &ds.class("cat")[1]);
        assert_eq!(ground_truth(c2, c10), GroundTruth::SameVertexIds);
        assert_eq!(ds.feature_points("cat").unwrap(), vec![5, 7]);
        assert!(matches!(
            ds.feature_points("scape"),
            Err(DatasetError::BadFeatureFile { line: 2, .. })
        ));
        assert!(matches!(
            ds.feature_points("wolf"),
            Err(DatasetError::UnknownClass(_))
        ));
        assert!(matches!(
            Dataset::open(root.join("scape")),
            Err(DatasetError::NotADataset(_))
        ));
        std::fs::remove_dir_all(&root).unwrap();
    }

    #[test]
    fn a_class_is_loaded_and_decimated_compatibly() {
        let root = std::env::temp_dir().join(format!("lbssd-class-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        std::fs::create_dir_all(root.join("tosca/Meshes")).unwrap();
        // Three "poses" of one sphere: same vertex ids, different positions and face order.
        let base = crate::geometry::shapes::icosphere(3, 1.0);
        for (k, stretch) in [1.0, 1.5, 0.7].into_iter().enumerate() {
            let mut m = base.clone();
            for p in &mut m.vertices {
                p[2] *= stretch;
            }
            m.faces.rotate_left(k * 100);
            crate::formats::mesh::write_off(root.join(format!("tosca/Meshes/blob{k}.off")), &m)
                .unwrap();
        }
        std::fs::write(
            root.join("tosca/Meshes/odd0.off"),
            "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n",
        )
        .unwrap();
        let ds = Dataset::open(&root).unwrap();
        let class = load_class(ds.class("blob"), Some(300)).unwrap();
        let d = class.decimation.as_ref().unwrap();
        assert_eq!(d.kept.len(), 300);
        for (k, m) in class.meshes.iter().enumerate() {
            assert_eq!(m.faces, d.faces);
            let stretch = [1.0, 1.5, 0.7][k];
            for (i, &v) in d.kept.iter().enumerate() {
                let p = base.vertices[v as usize];
                assert_eq!(m.vertices[i], [p[0], p[1], p[2] * stretch]);
            }
        }
        // No decimation needed: own faces kept.
        let full = load_class(ds.class("blob"), Some(10_000)).unwrap();
        assert!(full.decimation.is_none());
        assert_eq!(full.meshes[1].faces[0], base.faces[100]);
        assert!(matches!(
            load_class(&[], None),
            Err(DatasetError::EmptyClass)
        ));
        let mixed = [ds.class("blob")[0].clone(), ds.class("odd")[0].clone()];
        assert!(matches!(
            load_class(&mixed, None),
            Err(DatasetError::VertexCountMismatch {
                expected: 642,
                found: 3,
                ..
            })
        ));
        assert!(matches!(
            load_class(ds.class("blob"), Some(2)),
            Err(DatasetError::Decimate { .. })
        ));
        std::fs::remove_dir_all(&root).unwrap();
    }
}
