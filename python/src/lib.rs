//! `lbssd._native`, the native module of the `lbssd` Python package: thin PyO3 bindings over
//! `lbssd-geometry` (meshes, operators, spectra, geodesics), `lbssd-core` and the trainer's
//! library (models, the batched encoder, `fastmatch`, training on the SCAPE/TOSCA protocols,
//! the collection job). The Python layer (`lbssd/__init__.py`) adds SciPy matrices, docstrings
//! and argument defaults; the conventions are stated there and in `docs/python.md`.
//!
//! Every array argument is checked in [`arrays`]; every error becomes an `lbssd._errors`
//! exception ([`errors`]); every call that can take more than a few milliseconds runs without
//! the GIL on a pool of `threads` workers and stops on Ctrl-C ([`run`]).

mod arrays;
mod errors;
mod run;

use errors::{Error, Kind};
use lbssd_geometry::eigen::EigenParams;
use lbssd_trainer::encoding::batch::BatchEncoder;
use lbssd_trainer::encoding::codes::Codes;
use lbssd_trainer::encoding::fastmatch;
use lbssd_trainer::evaluation::collection::{self as coll, MeshStatus};
use numpy::ndarray::{Array1, Array2, ShapeBuilder};
use numpy::{IntoPyArray, PyArray1, PyArray2};
use pyo3::prelude::*;
use std::path::PathBuf;

type Py1<'py, T> = Bound<'py, PyArray1<T>>;
type Py2<'py, T> = Bound<'py, PyArray2<T>>;

/// An `(n, k)` faer matrix as a Fortran-ordered NumPy array (one copy, no transposition).
fn mat_to_numpy<'py>(py: Python<'py>, m: faer::MatRef<'_, f64>) -> Py2<'py, f64> {
    let (n, k) = (m.nrows(), m.ncols());
    let mut v = Vec::with_capacity(n * k);
    for c in 0..k {
        v.extend((0..n).map(|r| m[(r, c)]));
    }
    Array2::from_shape_vec((n, k).f(), v)
        .expect("length matches the shape")
        .into_pyarray(py)
}

/// Reads a mesh file (`.off`, `.obj`, `.ply`; the format from the extension or the first bytes).
#[pyfunction]
fn read_mesh<'py>(py: Python<'py>, path: PathBuf) -> PyResult<(Py2<'py, f64>, Py2<'py, i64>)> {
    let loaded = py
        .detach(|| lbssd_geometry::mesh::read(&path))
        .map_err(Error::from)?;
    let m = loaded.mesh;
    let v: Vec<f64> = m.vertices.iter().flatten().copied().collect();
    let f: Vec<i64> = m.faces.iter().flatten().map(|&i| i64::from(i)).collect();
    let v = Array2::from_shape_vec((m.vertices.len(), 3), v).expect("n × 3");
    let f = Array2::from_shape_vec((m.faces.len(), 3), f).expect("m × 3");
    Ok((v.into_pyarray(py), f.into_pyarray(py)))
}

/// The CSC arrays of `L` and the diagonal of `M`.
type OperatorParts<'py> = (Py1<'py, f64>, Py1<'py, i64>, Py1<'py, i64>, Py1<'py, f64>);

fn operator_parts<'py>(
    py: Python<'py>,
    ops: &lbssd_geometry::operators::Operators,
) -> OperatorParts<'py> {
    let l = &ops.stiffness;
    let data = l.data().to_vec();
    let indices: Vec<i64> = l.indices().iter().map(|&i| i as i64).collect();
    let indptr: Vec<i64> = l.indptr().raw_storage().iter().map(|&i| i as i64).collect();
    (
        Array1::from(data).into_pyarray(py),
        Array1::from(indices).into_pyarray(py),
        Array1::from(indptr).into_pyarray(py),
        Array1::from(ops.mass.clone()).into_pyarray(py),
    )
}

/// `(L data, L indices, L indptr, M diagonal, area_scale)` of the cotangent operators.
#[pyfunction]
#[pyo3(signature = (v, f, unit_area = true))]
fn operators<'py>(
    py: Python<'py>,
    v: &Bound<'py, PyAny>,
    f: &Bound<'py, PyAny>,
    unit_area: bool,
) -> PyResult<(OperatorParts<'py>, f64)> {
    let mesh = arrays::mesh(v, f)?;
    let params = lbssd_geometry::operators::OperatorParams {
        unit_area,
        ..Default::default()
    };
    let ops = py
        .detach(|| lbssd_geometry::operators::build_with(&mesh, &params))
        .map_err(Error::from)?;
    Ok((operator_parts(py, &ops), ops.area_scale))
}

/// The spectrum's arrays as the Python layer receives them.
type SpectrumParts<'py> = (
    Py1<'py, f64>,
    Py2<'py, f64>,
    Py1<'py, f64>,
    f64,
    Option<OperatorParts<'py>>,
);

/// `(values, vectors, residuals, area_scale, operator parts or None)` of the unit-area mesh.
#[pyfunction]
#[pyo3(signature = (v, f, k = 300, threads = None, shift = -0.01, operators = false))]
fn spectrum<'py>(
    py: Python<'py>,
    v: &Bound<'py, PyAny>,
    f: &Bound<'py, PyAny>,
    k: usize,
    threads: Option<usize>,
    shift: f64,
    operators: bool,
) -> PyResult<SpectrumParts<'py>> {
    let mesh = arrays::mesh(v, f)?;
    let threads = run::thread_count(threads)?;
    let params = EigenParams {
        k,
        shift,
        threads,
        ..EigenParams::default()
    };
    let c = run::detached(py, threads, || {
        lbssd_geometry::spectrum::compute(&mesh, &params)
    })?
    .map_err(Error::from)?;
    let rec = &c.record;
    Ok((
        Array1::from(rec.values.clone()).into_pyarray(py),
        mat_to_numpy(py, rec.vectors.as_ref()),
        Array1::from(rec.residuals.clone()).into_pyarray(py),
        c.operators.area_scale,
        operators.then(|| operator_parts(py, &c.operators)),
    ))
}

/// Heat-method distances `(n, len(sources))` in the mesh's units.
#[pyfunction]
#[pyo3(signature = (v, f, sources, threads = None))]
fn heat_geodesics<'py>(
    py: Python<'py>,
    v: &Bound<'py, PyAny>,
    f: &Bound<'py, PyAny>,
    sources: &Bound<'py, PyAny>,
    threads: Option<usize>,
) -> PyResult<Py2<'py, f64>> {
    let mesh = arrays::mesh(v, f)?;
    let (src, _) = arrays::index_array("sources", sources, &[None], "(s,)")?;
    let n = mesh.vertices.len();
    let src: Vec<usize> = src
        .iter()
        .map(|&s| {
            usize::try_from(s).ok().filter(|&s| s < n).ok_or_else(|| {
                Error::new(
                    Kind::Geodesic,
                    format!("source vertex {s} is out of range (the mesh has {n} vertices)"),
                )
            })
        })
        .collect::<Result<_, _>>()?;
    let threads = run::thread_count(threads)?;
    let d = run::detached(py, threads, || {
        let solver = lbssd_geometry::geodesic::HeatGeodesics::new(&mesh)?;
        solver.distances(&src)
    })?
    .map_err(Error::from)?;
    Ok(mat_to_numpy(py, d.as_ref()))
}

/// A `dim × n` column-per-vertex f32 matrix as `(n, dim)` C order (the same memory).
fn per_vertex<'py>(py: Python<'py>, m: nalgebra::DMatrix<f32>) -> Py2<'py, f32> {
    let (dim, n) = m.shape();
    Array2::from_shape_vec((n, dim), m.as_slice().to_vec())
        .expect("n × dim")
        .into_pyarray(py)
}

fn check_count(count: usize, evals: &[f64]) -> Result<(), Error> {
    if count == 0 {
        return Err(Error::new(Kind::Array, "count must be at least 1"));
    }
    if evals.len() < 2 || !evals.windows(2).all(|w| w[0] <= w[1]) {
        return Err(Error::new(
            Kind::Array,
            "evals must hold at least 2 eigenvalues in ascending order (as spectrum returns them)",
        ));
    }
    Ok(())
}

/// A spectral descriptor of every vertex, `(n, count)` float32.
fn descriptor<'py>(
    py: Python<'py>,
    evals: &Bound<'py, PyAny>,
    evecs: &Bound<'py, PyAny>,
    count: usize,
    f: fn(&[f64], faer::MatRef<'_, f64>, usize) -> nalgebra::DMatrix<f32>,
) -> PyResult<Py2<'py, f32>> {
    let (values, vectors) = arrays::spectrum(evals, evecs)?;
    check_count(count, &values)?;
    let m = py.detach(|| f(&values, vectors.as_ref(), count));
    Ok(per_vertex(py, m))
}

/// Scaled HKS `(n, count)` float32 (pyFM's `auto_HKS` conventions).
#[pyfunction]
#[pyo3(signature = (evals, evecs, count = 100))]
fn hks<'py>(
    py: Python<'py>,
    evals: &Bound<'py, PyAny>,
    evecs: &Bound<'py, PyAny>,
    count: usize,
) -> PyResult<Py2<'py, f32>> {
    descriptor(
        py,
        evals,
        evecs,
        count,
        lbssd_trainer::encoding::descriptors::hks,
    )
}

/// Scaled WKS `(n, count)` float32 (pyFM's `auto_WKS` conventions).
#[pyfunction]
#[pyo3(signature = (evals, evecs, count = 100))]
fn wks<'py>(
    py: Python<'py>,
    evals: &Bound<'py, PyAny>,
    evecs: &Bound<'py, PyAny>,
    count: usize,
) -> PyResult<Py2<'py, f32>> {
    descriptor(
        py,
        evals,
        evecs,
        count,
        lbssd_trainer::encoding::descriptors::wks,
    )
}

/// A descriptor model (`.lbssd`): see `lbssd.Model` in Python.
#[pyclass(module = "lbssd._native", frozen)]
struct Model {
    bytes: Vec<u8>,
    encoder: BatchEncoder,
    path: Option<PathBuf>,
}

impl Model {
    fn from_bytes(bytes: Vec<u8>, path: Option<PathBuf>) -> Result<Model, Error> {
        let encoder = BatchEncoder::from_bytes(&bytes).map_err(|source| {
            let name = path.clone().unwrap_or_else(|| PathBuf::from("<model>"));
            Error::from(lbssd_trainer::learning::model::ExportError::Invalid { path: name, source })
        })?;
        Ok(Model {
            bytes,
            encoder,
            path,
        })
    }

    fn core(&self) -> lbssd_core::Model<'_> {
        lbssd_core::Model::from_bytes(&self.bytes).expect("checked when loaded")
    }
}

/// The codes' bytes as `(n, r/8)` uint8 in the core's byte order.
fn codes_to_numpy<'py>(py: Python<'py>, c: &Codes) -> Py2<'py, u8> {
    let bytes = c.to_bytes()[20..].to_vec();
    Array2::from_shape_vec((c.len(), c.bits() / 8), bytes)
        .expect("n × r/8")
        .into_pyarray(py)
}

#[pymethods]
impl Model {
    /// Reads a model file.
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<Model> {
        let bytes = py.detach(|| std::fs::read(&path)).map_err(|source| {
            Error::from(lbssd_trainer::learning::model::ExportError::Io {
                path: path.clone(),
                source,
            })
        })?;
        Ok(Model::from_bytes(bytes, Some(path))?)
    }

    /// A model from a file's bytes.
    #[staticmethod]
    fn from_bytes_(bytes: Vec<u8>) -> PyResult<Model> {
        Ok(Model::from_bytes(bytes, None)?)
    }

    /// The file's bytes.
    fn to_bytes<'py>(&self, py: Python<'py>) -> Bound<'py, pyo3::types::PyBytes> {
        pyo3::types::PyBytes::new(py, &self.bytes)
    }

    /// Writes the model file atomically.
    fn save(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        py.detach(|| lbssd_trainer::formats::atomic::write_bytes_atomic(&path, &self.bytes))
            .map_err(|e| Error::file(format!("{}: {e}", path.display()), &path, &e))?;
        Ok(())
    }

    #[getter]
    fn bits(&self) -> usize {
        self.encoder.bits()
    }

    #[getter]
    fn eigenpairs(&self) -> usize {
        self.encoder.eigenpairs()
    }

    #[getter]
    fn path(&self) -> Option<PathBuf> {
        self.path.clone()
    }

    /// `(bases, origin, spacing, wks_energies or None, layer sizes)`.
    fn summary(&self) -> (u16, f32, f32, Option<u16>, Vec<usize>) {
        let m = self.core();
        let sp = m.spline();
        let mut sizes: Vec<usize> = m
            .layers()
            .first()
            .map(|l| vec![usize::from(l.inputs)])
            .unwrap_or_default();
        sizes.extend(m.layers().iter().map(|l| usize::from(l.outputs)));
        (
            sp.bases,
            sp.origin,
            sp.spacing,
            m.wks().map(|w| w.energies),
            sizes,
        )
    }

    /// Codes `(n, r/8)` uint8 of every vertex.
    #[pyo3(signature = (evals, evecs, exact = false, threads = None))]
    fn encode<'py>(
        &self,
        py: Python<'py>,
        evals: &Bound<'py, PyAny>,
        evecs: &Bound<'py, PyAny>,
        exact: bool,
        threads: Option<usize>,
    ) -> PyResult<Py2<'py, u8>> {
        let (values, vectors) = arrays::spectrum(evals, evecs)?;
        let threads = run::thread_count(threads)?;
        // The exact encoder is about 20× slower: stoppable with Ctrl-C.
        let codes = if exact {
            run::detached(py, threads, || {
                Codes::encode_exact(&self.bytes, &values, vectors.as_ref())
            })?
        } else {
            run::detached_short(py, threads, || {
                self.encoder.encode(&values, vectors.as_ref())
            })?
        }
        .map_err(Error::from)?;
        Ok(codes_to_numpy(py, &codes))
    }

    fn __repr__(&self) -> String {
        let m = self.core();
        let from = self.path.as_ref().map_or(String::new(), |p| {
            format!(", path={:?}", p.display().to_string())
        });
        format!(
            "lbssd.Model(bits={}, eigenpairs={}, bases={}, wks={}{from})",
            m.bits(),
            m.eigenpairs(),
            m.spline().bases,
            m.wks().map_or(0, |w| w.energies)
        )
    }
}

/// Typed codes of `(n, w)` bytes, little-endian.
fn words<const W: usize, T>(bytes: &[u8], f: impl Fn([u8; W]) -> T) -> Vec<T> {
    bytes
        .chunks_exact(W)
        .map(|c| f(c.try_into().expect("W bytes")))
        .collect()
}

fn wide<const N: usize>(bytes: &[u8]) -> Vec<[u64; N]> {
    bytes
        .chunks_exact(8 * N)
        .map(|c| {
            std::array::from_fn(|i| {
                u64::from_le_bytes(c[8 * i..8 * i + 8].try_into().expect("8 bytes"))
            })
        })
        .collect()
}

/// Top-k of every query: `(index, distance)` flattened row-major, and the k used.
fn match_typed<C: fastmatch::FastCode>(
    q: &[C],
    db: &[C],
    k: usize,
) -> Result<(Vec<lbssd_core::Match>, usize), lbssd_core::Error> {
    if k == 1 {
        fastmatch::nearest_all(q, db).map(|m| (m, 1))
    } else {
        fastmatch::top_k_all(q, db, k)
    }
}

/// `(index (n, k) int64, distance (n, k) int32, k)`: every code of `a` against `b`.
#[pyfunction]
#[pyo3(signature = (a, b, k = 1, threads = None))]
#[allow(clippy::type_complexity)]
fn match_codes<'py>(
    py: Python<'py>,
    a: &Bound<'py, PyAny>,
    b: &Bound<'py, PyAny>,
    k: usize,
    threads: Option<usize>,
) -> PyResult<(Py2<'py, i64>, Py2<'py, i32>)> {
    let (qa, na, wa) = arrays::codes_array("codes_a", a)?;
    let (qb, nb, wb) = arrays::codes_array("codes_b", b)?;
    if wa != wb {
        return Err(Error::new(
            Kind::Codes,
            format!(
                "cannot match {}-bit codes against {}-bit codes",
                8 * wa,
                8 * wb
            ),
        )
        .into());
    }
    check_code_width(wa)?;
    if k == 0 {
        return Err(Error::new(Kind::Array, "k must be at least 1").into());
    }
    if nb == 0 {
        return Err(Error::new(Kind::Codes, "codes_b is empty: nothing to match against").into());
    }
    let threads = run::thread_count(threads)?;
    let (m, k) = run::detached_short(py, threads, || match wa {
        2 => match_typed(
            &words::<2, _>(&qa, u16::from_le_bytes),
            &words::<2, _>(&qb, u16::from_le_bytes),
            k,
        ),
        4 => match_typed(
            &words::<4, _>(&qa, u32::from_le_bytes),
            &words::<4, _>(&qb, u32::from_le_bytes),
            k,
        ),
        8 => match_typed(
            &words::<8, _>(&qa, u64::from_le_bytes),
            &words::<8, _>(&qb, u64::from_le_bytes),
            k,
        ),
        16 => match_typed(&wide::<2>(&qa), &wide::<2>(&qb), k),
        24 => match_typed(&wide::<3>(&qa), &wide::<3>(&qb), k),
        32 => match_typed(&wide::<4>(&qa), &wide::<4>(&qb), k),
        _ => unreachable!("checked below"),
    })?
    .map_err(|e| Error::new(Kind::Codes, e.to_string()))?;
    let index: Vec<i64> = m.iter().map(|m| i64::from(m.index)).collect();
    let dist: Vec<i32> = m.iter().map(|m| m.distance as i32).collect();
    Ok((
        Array2::from_shape_vec((na, k), index)
            .expect("n × k")
            .into_pyarray(py),
        Array2::from_shape_vec((na, k), dist)
            .expect("n × k")
            .into_pyarray(py),
    ))
}

/// A shape for [`correspond`], its faces' orientation checked when the cue is on.
fn map_shape<'s>(
    mesh: &'s lbssd_geometry::mesh::Mesh,
    values: &'s [f64],
    vectors: &'s faer::Mat<f64>,
    name: &str,
    orientation: bool,
) -> Result<lbssd_trainer::evaluation::mapping::MapShape<'s>, Error> {
    let s = lbssd_trainer::evaluation::mapping::MapShape::new(mesh, values, vectors.as_ref())
        .map_err(|e| Error::new(Kind::Mesh, format!("mesh {name}: {e}")))?;
    if orientation {
        s.orientation.require_consistent().map_err(|e| {
            Error::new(
                Kind::Mesh,
                format!("mesh {name}: {e} (pass orientation=False for such meshes)"),
            )
        })?;
    }
    Ok(s)
}

/// `(map (n_a,) int64, initial map (n_a,) int64, mirrored)`: the dense map A → B of
/// `lbssd correspond` (codes of the batched encoder → initial Hamming map → ZoomOut refinement
/// with the orientation cue); see `lbssd.correspond`.
#[pyfunction]
#[pyo3(signature = (
    v_a, f_a, v_b, f_b, model, spectrum_a = None, spectrum_b = None, refine = true,
    orientation = true, k_start = 20, k_end = 120, step = 5, samples = 0, local_from = 90,
    threads = None
))]
#[allow(clippy::too_many_arguments, clippy::type_complexity)]
fn correspond<'py>(
    py: Python<'py>,
    v_a: &Bound<'py, PyAny>,
    f_a: &Bound<'py, PyAny>,
    v_b: &Bound<'py, PyAny>,
    f_b: &Bound<'py, PyAny>,
    model: &Model,
    spectrum_a: Option<(Bound<'py, PyAny>, Bound<'py, PyAny>)>,
    spectrum_b: Option<(Bound<'py, PyAny>, Bound<'py, PyAny>)>,
    refine: bool,
    orientation: bool,
    k_start: usize,
    k_end: usize,
    step: usize,
    samples: usize,
    local_from: usize,
    threads: Option<usize>,
) -> PyResult<(Py1<'py, i64>, Py1<'py, i64>, bool)> {
    use lbssd_trainer::evaluation::mapping::{self, CorrespondParams, OrientationCue};
    if refine && (k_start == 0 || step == 0 || k_end < k_start) {
        return Err(Error::new(
            Kind::Array,
            format!(
                "k_start={k_start}, k_end={k_end}, step={step}: need 1 <= k_start <= k_end and step >= 1"
            ),
        )
        .into());
    }
    let params = CorrespondParams {
        refine: refine.then(|| lbssd_geometry::refine::ZoomOutParams {
            k_start,
            k_end,
            step,
            samples,
            local_from,
            ..Default::default()
        }),
        cue: orientation.then(OrientationCue::default),
        start: mapping::RefineStart::default(),
    };
    let mesh_a = arrays::mesh(v_a, f_a)?;
    let mesh_b = arrays::mesh(v_b, f_b)?;
    let k = if refine {
        k_end.max(model.encoder.eigenpairs())
    } else {
        model.encoder.eigenpairs()
    };
    let given = |s: &Option<(Bound<'py, PyAny>, Bound<'py, PyAny>)>, name: &str, n: usize| {
        s.as_ref()
            .map(|(e, v)| {
                let (values, vectors) = arrays::spectrum(e, v)?;
                if vectors.nrows() != n || vectors.ncols() < k {
                    return Err(Error::new(
                        Kind::Array,
                        format!(
                            "{name}: evecs is ({}, {}), the mesh has {n} vertices and the map needs {k} eigenpairs",
                            vectors.nrows(),
                            vectors.ncols()
                        ),
                    ));
                }
                Ok((values, vectors))
            })
            .transpose()
    };
    let sa = given(&spectrum_a, "spectrum_a", mesh_a.vertices.len())?;
    let sb = given(&spectrum_b, "spectrum_b", mesh_b.vertices.len())?;
    let threads = run::thread_count(threads)?;
    let result = run::detached(py, threads, || -> Result<_, Error> {
        let eigen = EigenParams {
            k,
            threads,
            ..EigenParams::default()
        };
        let spectrum = |s: Option<(Vec<f64>, faer::Mat<f64>)>, mesh| match s {
            Some(s) => Ok(s),
            None => lbssd_geometry::spectrum::compute(mesh, &eigen)
                .map(|c| (c.record.values, c.record.vectors))
                .map_err(Error::from),
        };
        let (va, xa) = spectrum(sa, &mesh_a)?;
        let (vb, xb) = spectrum(sb, &mesh_b)?;
        let a = map_shape(&mesh_a, &va, &xa, "A", orientation)?;
        let b = map_shape(&mesh_b, &vb, &xb, "B", orientation)?;
        let ca = model
            .encoder
            .encode(&va, xa.as_ref())
            .map_err(Error::from)?;
        let cb = model
            .encoder
            .encode(&vb, xb.as_ref())
            .map_err(Error::from)?;
        let c = mapping::correspond(
            &a,
            &b,
            mapping::Start::Codes(&ca),
            mapping::Start::Codes(&cb),
            &params,
        );
        lbssd_geometry::interrupt::check().map_err(Error::from)?;
        c.map_err(|e| Error::new(Kind::Codes, e.to_string()))
    })??;
    let to_py = |m: &[u32]| Array1::from_iter(m.iter().map(|&i| i64::from(i))).into_pyarray(py);
    Ok((
        to_py(&result.map),
        to_py(&result.initial),
        result.orientation.is_mirrored(),
    ))
}

/// Checks the code width before [`match_codes`] dispatches on it.
#[pyfunction]
fn check_code_width(bytes: usize) -> PyResult<()> {
    if [2, 4, 8, 16, 24, 32].contains(&bytes) {
        Ok(())
    } else {
        Err(Error::new(
            Kind::Array,
            format!(
                "codes have {bytes} bytes per row ({} bits); lbssd matches 16, 32, 64, 128, 192 or 256-bit codes",
                8 * bytes
            ),
        )
        .into())
    }
}

/// Trains a model on a protocol of the SCAPE/TOSCA data.
#[pyfunction]
#[pyo3(signature = (data, dataset, bits, recipe, pairs, epochs, cache, seed, threads))]
#[allow(clippy::too_many_arguments)]
fn train_protocol(
    py: Python<'_>,
    data: PathBuf,
    dataset: &str,
    bits: usize,
    recipe: &str,
    pairs: Option<usize>,
    epochs: Option<usize>,
    cache: Option<PathBuf>,
    seed: Option<u64>,
    threads: Option<usize>,
) -> PyResult<Model> {
    use lbssd_trainer::evaluation::protocol::Protocol;
    let protocol: Protocol =
        dataset
            .parse()
            .map_err(|e: lbssd_trainer::evaluation::protocol::UnknownProtocol| {
                Error::new(Kind::Dataset, format!("dataset {e}"))
            })?;
    let recipe = recipe_and_bits(recipe, bits)?;
    let threads = run::thread_count(threads)?;
    let bytes = run::detached(py, threads, || -> Result<Vec<u8>, Error> {
        let dataset_error = |e: &dyn std::fmt::Display| Error::new(Kind::Dataset, e.to_string());
        let ds = lbssd_trainer::evaluation::dataset::Dataset::open(&data)
            .map_err(|e| dataset_error(&e))?;
        let split = protocol.split(&ds, cache.as_deref()).map_err(|e| {
            if lbssd_geometry::interrupt::requested() {
                Error::Interrupted
            } else {
                dataset_error(&e)
            }
        })?;
        let mut cfg = protocol.recipe(recipe, bits);
        overrides(&mut cfg, pairs, epochs, seed);
        let data = lbssd_trainer::learning::data::training_data(&split.train, &cfg)
            .map_err(|e| dataset_error(&e))?;
        let (model, _) = lbssd_trainer::learning::fit::train_lbssd(&data, &cfg, &mut |_| {});
        lbssd_geometry::interrupt::check()?;
        Ok(model.to_bytes()?)
    })??;
    Ok(Model::from_bytes(bytes, None)?)
}

/// The recipe of `recipe`, and `bits` checked against the widths the core supports.
fn recipe_and_bits(
    recipe: &str,
    bits: usize,
) -> Result<lbssd_trainer::learning::recipe::Recipe, Error> {
    let recipe = recipe
        .parse()
        .map_err(|e: lbssd_trainer::learning::recipe::UnknownRecipe| {
            Error::new(Kind::Dataset, format!("recipe {e}"))
        })?;
    if !u16::try_from(bits).is_ok_and(|b| lbssd_core::SUPPORTED_BITS.contains(&b)) {
        return Err(Error::new(
            Kind::Array,
            format!("bits {bits}: must be 16, 32, 64, 128, 192 or 256"),
        ));
    }
    Ok(recipe)
}

/// `train(pairs=, epochs=, seed=)` over the recipe's values.
fn overrides(
    cfg: &mut lbssd_trainer::learning::recipe::TrainConfig,
    pairs: Option<usize>,
    epochs: Option<usize>,
    seed: Option<u64>,
) {
    if let Some(p) = pairs {
        cfg.pairs = p;
    }
    if let Some(e) = epochs {
        cfg.epochs = e;
    }
    if let Some(s) = seed {
        cfg.seed = s;
    }
}

/// A model trained on the training shapes of a user's collection (`lbssd train --manifest`):
/// the transfer recipe unless `recipe="paper"`, references drawn per shape from the ground
/// truth (same vertex id, or `.vts` template points).
#[pyfunction]
#[pyo3(signature = (manifest, bits, recipe, pairs, epochs, cache, seed, threads))]
#[allow(clippy::too_many_arguments)]
fn train_manifest(
    py: Python<'_>,
    manifest: PathBuf,
    bits: usize,
    recipe: &str,
    pairs: Option<usize>,
    epochs: Option<usize>,
    cache: Option<PathBuf>,
    seed: Option<u64>,
    threads: Option<usize>,
) -> PyResult<Model> {
    use lbssd_trainer::evaluation::manifest::{ManifestError, UserCollection};
    let recipe = recipe_and_bits(recipe, bits)?;
    let threads = run::thread_count(threads)?;
    let bytes = run::detached(py, threads, || -> Result<Vec<u8>, Error> {
        let c = UserCollection::load(&manifest).map_err(|e| match &e {
            ManifestError::Io { path, source } => Error::file(e.to_string(), path, source),
            _ => Error::new(Kind::Dataset, e.to_string()),
        })?;
        let mut cfg = UserCollection::recipe(recipe, bits);
        overrides(&mut cfg, pairs, epochs, seed);
        // Training needs the training shapes only (as `lbssd train`).
        let c = UserCollection {
            test_pairs: Vec::new(),
            ..c
        };
        let split = c.split(cfg.eigenpairs, cache.as_deref()).map_err(|e| {
            if lbssd_geometry::interrupt::requested() {
                Error::Interrupted
            } else {
                Error::new(Kind::Dataset, e.to_string())
            }
        })?;
        let data = lbssd_trainer::learning::data::training_data_with(
            &split.split.train,
            &split.train_templates,
            &cfg,
        )
        .map_err(|e| Error::new(Kind::Dataset, e.to_string()))?;
        let (model, _) = lbssd_trainer::learning::fit::train_lbssd(&data, &cfg, &mut |_| {});
        lbssd_geometry::interrupt::check()?;
        Ok(model.to_bytes()?)
    })??;
    Ok(Model::from_bytes(bytes, None)?)
}

/// An untrained model with random weights (tests and examples; its codes are deterministic but
/// carry no learned meaning): `bases` spline bases over `[0, lambda_max]`, layers
/// `bases → 100 → 80 → bits`, tanh.
#[pyfunction]
#[pyo3(signature = (bits = 32, eigenpairs = 300, bases = 150, lambda_max = 3650.0, seed = 1))]
fn random_model(
    bits: usize,
    eigenpairs: usize,
    bases: u16,
    lambda_max: f32,
    seed: u64,
) -> PyResult<Model> {
    use lbssd_trainer::learning::model::TrainedModel;
    use lbssd_trainer::learning::nn::{Act, Mlp};
    if bases < 4 || lambda_max.is_nan() || lambda_max <= 0.0 {
        return Err(Error::new(
            Kind::Model,
            "random_model needs bases >= 4 and lambda_max > 0",
        )
        .into());
    }
    let spacing = lambda_max / (f32::from(bases) - 3.0);
    let m = TrainedModel {
        eigenpairs,
        spline: lbssd_core::SplineTable {
            bases,
            origin: -3.0 * spacing,
            spacing,
        },
        wks_energies: None,
        zscore: None,
        mlp: Mlp::new(&[usize::from(bases), 100, 80, bits], Act::Tanh, seed),
    };
    let bytes = m.to_bytes().map_err(Error::from)?;
    Ok(Model::from_bytes(bytes, None)?)
}

/// `(root, entries)` of a collection folder or manifest.
#[pyfunction]
fn collection_entries(path: PathBuf) -> PyResult<(PathBuf, Vec<String>)> {
    let c = coll::Collection::open(&path).map_err(Error::from)?;
    Ok((c.root, c.entries))
}

/// `(index, count)` of an `i/n` shard.
#[pyfunction]
fn parse_shard(text: &str) -> PyResult<(usize, usize)> {
    let s: coll::Shard = text
        .parse()
        .map_err(|e: coll::BadShard| Error::new(Kind::Array, e.to_string()))?;
    Ok((s.index, s.count))
}

/// The outputs `(codes, spec, error)` of `entry` under `out`.
#[pyfunction]
fn collection_outputs(out: PathBuf, entry: &str) -> (PathBuf, PathBuf, PathBuf, PathBuf) {
    let o = coll::OutputPaths::new(&out, entry);
    (o.codes, o.spec, o.error, o.map)
}

/// The map parameters of a collection's template: `lbssd correspond`'s defaults, with or
/// without the orientation cue.
fn template_params(orientation: bool) -> lbssd_trainer::evaluation::mapping::CorrespondParams {
    use lbssd_trainer::evaluation::mapping::{CorrespondParams, OrientationCue};
    CorrespondParams {
        cue: orientation.then(OrientationCue::default),
        ..CorrespondParams::default()
    }
}

/// A collection's template: its mesh, spectrum and codes, prepared once
/// (`lbssd_trainer::evaluation::collection::Template`).
#[pyclass(module = "lbssd._native", frozen)]
struct Template {
    inner: coll::Template,
}

#[pymethods]
impl Template {
    /// Reads the template mesh at `path` and computes its spectrum (the larger of `k`, the
    /// model's eigenpairs and the refinement's 120) and codes, as `lbssd collection --template`.
    #[staticmethod]
    #[pyo3(signature = (path, model, orientation = true, k = None, threads = 1))]
    fn load(
        py: Python<'_>,
        path: PathBuf,
        model: PyRef<'_, Model>,
        orientation: bool,
        k: Option<usize>,
        threads: usize,
    ) -> PyResult<Template> {
        let threads = run::thread_count(Some(threads))?;
        let eigen = EigenParams {
            threads,
            ..EigenParams::default()
        };
        let encoder: &BatchEncoder = &model.encoder;
        let inner = run::detached(py, threads, || {
            coll::Template::load(&path, encoder, template_params(orientation), k, &eigen)
        })?
        .map_err(Error::from)?;
        Ok(Template { inner })
    }

    /// The template at `path` with the spectrum `(evals (k,), evecs (n, k))` of
    /// [`Template::spectrum`] (computed once elsewhere, e.g. by a Dask client): the mesh is
    /// read again, the codes recomputed (milliseconds), the eigensolver not run.
    #[staticmethod]
    #[pyo3(signature = (path, model, evals, evecs, orientation = true))]
    fn with_spectrum(
        py: Python<'_>,
        path: PathBuf,
        model: PyRef<'_, Model>,
        evals: &Bound<'_, PyAny>,
        evecs: &Bound<'_, PyAny>,
        orientation: bool,
    ) -> PyResult<Template> {
        let (values, vectors) = arrays::spectrum(evals, evecs)?;
        let encoder: &BatchEncoder = &model.encoder;
        let inner = run::detached(py, 1, || -> Result<coll::Template, Error> {
            let mesh = lbssd_geometry::mesh::read(&path)
                .map_err(coll::TemplateError::from)?
                .mesh;
            Ok(coll::Template::with_spectrum(
                &path,
                mesh,
                values,
                vectors,
                encoder,
                template_params(orientation),
            )?)
        })??;
        Ok(Template { inner })
    }

    /// `(evals (k,), evecs (n, k))` of the template, float64.
    fn spectrum<'py>(&self, py: Python<'py>) -> (Py1<'py, f64>, Py2<'py, f64>) {
        (
            Array1::from(self.inner.values.clone()).into_pyarray(py),
            mat_to_numpy(py, self.inner.vectors.as_ref()),
        )
    }

    /// Vertices of the template (lines of every map file).
    #[getter]
    fn vertices(&self) -> usize {
        self.inner.mesh.vertices.len()
    }

    /// Whether the maps use the orientation cue.
    #[getter]
    fn orientation(&self) -> bool {
        self.inner.params.cue.is_some()
    }

    /// The template's mesh file.
    #[getter]
    fn path(&self) -> PathBuf {
        self.inner.path.clone()
    }
}

/// One mesh of a collection: `(status, vertices, spectrum_seconds, map_seconds, seconds,
/// message)` with status `done`, `skipped` or `failed`; with `template`, the template → mesh
/// map too.
#[pyfunction]
#[pyo3(signature = (mesh, out, entry, model, spec = false, k = None, threads = 1, template = None))]
#[allow(clippy::too_many_arguments)]
fn process_mesh(
    py: Python<'_>,
    mesh: PathBuf,
    out: PathBuf,
    entry: &str,
    model: PyRef<'_, Model>,
    spec: bool,
    k: Option<usize>,
    threads: usize,
    template: Option<PyRef<'_, Template>>,
) -> PyResult<(String, usize, f64, f64, f64, String)> {
    let threads = run::thread_count(Some(threads))?;
    let outputs = coll::OutputPaths::new(&out, entry);
    let opts = coll::ProcessOptions {
        spec,
        k,
        eigen: EigenParams {
            threads,
            ..EigenParams::default()
        },
        ..coll::ProcessOptions::default()
    };
    let encoder: &BatchEncoder = &model.encoder;
    let template = template.as_ref().map(|t| &t.inner);
    let status = run::detached(py, threads, || {
        coll::process(&mesh, &outputs, encoder, &opts, template)
    })?;
    Ok(match status {
        MeshStatus::Done {
            vertices,
            spectrum_seconds,
            map_seconds,
            seconds,
        } => (
            "done".into(),
            vertices,
            spectrum_seconds,
            map_seconds,
            seconds,
            String::new(),
        ),
        MeshStatus::Skipped => ("skipped".into(), 0, 0.0, 0.0, 0.0, String::new()),
        MeshStatus::Failed(m) => ("failed".into(), 0, 0.0, 0.0, 0.0, m),
        MeshStatus::Interrupted => return Err(Error::Interrupted.into()),
    })
}

/// Removes the stale temporary files of killed writers under `out`; returns how many.
#[pyfunction]
fn remove_stale_temporaries(out: PathBuf) -> PyResult<usize> {
    coll::remove_stale_temporaries(&out)
        .map_err(|e| Error::file(format!("{}: {e}", out.display()), &out, &e).into())
}

/// A `.codes` file as `(n, r/8)` uint8.
#[pyfunction]
fn read_codes<'py>(py: Python<'py>, path: PathBuf) -> PyResult<Py2<'py, u8>> {
    let c = py.detach(|| Codes::load(&path)).map_err(Error::from)?;
    Ok(codes_to_numpy(py, &c))
}

/// The native module.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(read_mesh, m)?)?;
    m.add_function(wrap_pyfunction!(operators, m)?)?;
    m.add_function(wrap_pyfunction!(spectrum, m)?)?;
    m.add_function(wrap_pyfunction!(heat_geodesics, m)?)?;
    m.add_function(wrap_pyfunction!(hks, m)?)?;
    m.add_function(wrap_pyfunction!(wks, m)?)?;
    m.add_function(wrap_pyfunction!(match_codes, m)?)?;
    m.add_function(wrap_pyfunction!(correspond, m)?)?;
    m.add_function(wrap_pyfunction!(check_code_width, m)?)?;
    m.add_function(wrap_pyfunction!(train_protocol, m)?)?;
    m.add_function(wrap_pyfunction!(train_manifest, m)?)?;
    m.add_function(wrap_pyfunction!(random_model, m)?)?;
    m.add_function(wrap_pyfunction!(collection_entries, m)?)?;
    m.add_function(wrap_pyfunction!(collection_outputs, m)?)?;
    m.add_function(wrap_pyfunction!(parse_shard, m)?)?;
    m.add_function(wrap_pyfunction!(process_mesh, m)?)?;
    m.add_function(wrap_pyfunction!(remove_stale_temporaries, m)?)?;
    m.add_function(wrap_pyfunction!(read_codes, m)?)?;
    m.add_class::<Model>()?;
    m.add_class::<Template>()?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
