//! Checked NumPy inputs: every array argument is validated here before Rust touches it (dtype,
//! shape, C order, finite values, face indices), so a bad array is an `lbssd.ArrayError` or
//! `lbssd.MeshError` naming the argument, never a crash. Arrays are only read: read-only arrays
//! are accepted, and nothing is written into a caller's array.

use crate::errors::{Error, Kind, Result};
use lbssd_geometry::mesh::Mesh;
use numpy::{
    dtype, Element, PyArrayDescrMethods, PyArrayDyn, PyArrayMethods, PyUntypedArray,
    PyUntypedArrayMethods,
};
use pyo3::prelude::*;

fn array_error(message: String) -> Error {
    Error::new(Kind::Array, message)
}

/// `obj` as a NumPy array, or an error naming `name`.
fn untyped<'a, 'py>(
    name: &str,
    obj: &'a Bound<'py, PyAny>,
) -> Result<&'a Bound<'py, PyUntypedArray>> {
    obj.cast::<PyUntypedArray>().map_err(|_| {
        let ty = obj
            .get_type()
            .name()
            .map(|n| n.to_string())
            .unwrap_or_else(|_| "?".into());
        array_error(format!(
            "{name} must be a numpy.ndarray, got {ty} (convert it with numpy.asarray)"
        ))
    })
}

/// NumPy's name of the dtype with its byte order (`<f4`, `>f8`, `|u1`).
fn dtype_name(a: &Bound<'_, PyUntypedArray>) -> String {
    a.dtype()
        .getattr("str")
        .and_then(|s| s.extract::<String>())
        .unwrap_or_else(|_| "?".into())
}

/// Checks rank, trailing shape and C order; `shape[i] = None` accepts any length.
fn check_layout(
    name: &str,
    a: &Bound<'_, PyUntypedArray>,
    shape: &[Option<usize>],
    what: &str,
) -> Result<Vec<usize>> {
    let got = a.shape().to_vec();
    let fits = got.len() == shape.len()
        && got
            .iter()
            .zip(shape)
            .all(|(g, w)| w.is_none_or(|w| *g == w));
    if !fits {
        return Err(array_error(format!(
            "{name} must have shape {what}, got {got:?}"
        )));
    }
    if !a.is_c_contiguous() {
        return Err(array_error(format!(
            "{name} is not C-contiguous (a slice or a transpose?): pass numpy.ascontiguousarray({name})"
        )));
    }
    Ok(got)
}

/// The contents of a C-contiguous array of exactly `T` (native byte order).
fn contents<T: Element + Copy>(
    name: &str,
    a: &Bound<'_, PyUntypedArray>,
    want: &str,
) -> Result<Vec<T>> {
    let py = a.py();
    if !a.dtype().is_equiv_to(&dtype::<T>(py)) {
        return Err(array_error(format!(
            "{name} must be a {want} array, got dtype {} (convert with {name}.astype(numpy.{want}))",
            dtype_name(a)
        )));
    }
    let typed = a
        .cast::<PyArrayDyn<T>>()
        .map_err(|e| array_error(format!("{name}: {e}")))?;
    let ro = typed
        .try_readonly()
        .map_err(|e| array_error(format!("{name}: {e}")))?;
    ro.as_slice()
        .map(<[T]>::to_vec)
        .map_err(|e| array_error(format!("{name}: {e}")))
}

/// A float64 array of the given shape, its values in C order (not checked for NaN).
fn f64_contents(
    name: &str,
    obj: &Bound<'_, PyAny>,
    shape: &[Option<usize>],
    what: &str,
) -> Result<(Vec<f64>, Vec<usize>)> {
    let a = untyped(name, obj)?;
    let dims = check_layout(name, a, shape, what)?;
    Ok((contents::<f64>(name, a, "float64")?, dims))
}

/// A float64 array of the given shape, its values in C order, all finite.
pub(crate) fn f64_array(
    name: &str,
    obj: &Bound<'_, PyAny>,
    shape: &[Option<usize>],
    what: &str,
) -> Result<(Vec<f64>, Vec<usize>)> {
    let (v, dims) = f64_contents(name, obj, shape, what)?;
    if let Some(i) = v.iter().position(|x| !x.is_finite()) {
        // Row-major position of entry i.
        let mut idx = vec![0; dims.len()];
        let mut rest = i;
        for (o, d) in idx.iter_mut().zip(&dims).rev() {
            *o = rest % d;
            rest /= d;
        }
        let idx: Vec<String> = idx.iter().map(usize::to_string).collect();
        return Err(array_error(format!(
            "{name}[{}] is {} (values must be finite)",
            idx.join(", "),
            v[i]
        )));
    }
    Ok((v, dims))
}

/// An integer array (any of int32, int64, uint32, uint64, int16, uint16) as `i64`s.
pub(crate) fn index_array(
    name: &str,
    obj: &Bound<'_, PyAny>,
    shape: &[Option<usize>],
    what: &str,
) -> Result<(Vec<i64>, Vec<usize>)> {
    let a = untyped(name, obj)?;
    let dims = check_layout(name, a, shape, what)?;
    let py = a.py();
    let d = a.dtype();
    let v: Vec<i64> = if d.is_equiv_to(&dtype::<i64>(py)) {
        contents::<i64>(name, a, "int64")?
    } else if d.is_equiv_to(&dtype::<i32>(py)) {
        contents::<i32>(name, a, "int32")?
            .into_iter()
            .map(i64::from)
            .collect()
    } else if d.is_equiv_to(&dtype::<u32>(py)) {
        contents::<u32>(name, a, "uint32")?
            .into_iter()
            .map(i64::from)
            .collect()
    } else if d.is_equiv_to(&dtype::<u64>(py)) {
        contents::<u64>(name, a, "uint64")?
            .into_iter()
            .map(|x| i64::try_from(x).unwrap_or(i64::MAX))
            .collect()
    } else if d.is_equiv_to(&dtype::<i16>(py)) {
        contents::<i16>(name, a, "int16")?
            .into_iter()
            .map(i64::from)
            .collect()
    } else if d.is_equiv_to(&dtype::<u16>(py)) {
        contents::<u16>(name, a, "uint16")?
            .into_iter()
            .map(i64::from)
            .collect()
    } else {
        return Err(array_error(format!(
            "{name} must be an integer array (int32, int64, uint32, …), got dtype {} (convert with {name}.astype(numpy.int64))",
            dtype_name(a)
        )));
    };
    Ok((v, dims))
}

/// A uint8 code array `(n, bytes)`.
pub(crate) fn codes_array(name: &str, obj: &Bound<'_, PyAny>) -> Result<(Vec<u8>, usize, usize)> {
    let a = untyped(name, obj)?;
    let dims = check_layout(name, a, &[None, None], "(n, bits/8)")?;
    let v = contents::<u8>(name, a, "uint8")?;
    Ok((v, dims[0], dims[1]))
}

/// `V` (`(n, 3)` float64) and `F` (`(m, 3)` integers) as a [`Mesh`], with the checks (and the
/// messages) of the operator builder: finite coordinates, indices in range, a face at least.
pub(crate) fn mesh(v: &Bound<'_, PyAny>, f: &Bound<'_, PyAny>) -> Result<Mesh> {
    let (pos, vdims) = f64_contents("V", v, &[None, Some(3)], "(n, 3)")?;
    if let Some(i) = pos.iter().position(|x| !x.is_finite()) {
        // A NaN is a mesh problem, stated as the CLI states it.
        return Err(Error::new(
            Kind::Mesh,
            format!("vertex {} has a non-finite coordinate", i / 3),
        ));
    }
    let (idx, fdims) = index_array("F", f, &[None, Some(3)], "(m, 3)")?;
    let n = vdims[0];
    if n == 0 || fdims[0] == 0 {
        return Err(Error::new(
            Kind::Mesh,
            format!("mesh is empty ({n} vertices, {} faces)", fdims[0]),
        ));
    }
    if u32::try_from(n).is_err() {
        return Err(Error::new(
            Kind::Mesh,
            format!("mesh has {n} vertices, more than u32 indices can address"),
        ));
    }
    let mut faces = Vec::with_capacity(fdims[0]);
    for (face, c) in idx.chunks_exact(3).enumerate() {
        let mut t = [0u32; 3];
        for (o, &i) in t.iter_mut().zip(c) {
            if i < 0 || i as u64 >= n as u64 {
                return Err(Error::new(
                    Kind::Mesh,
                    format!("face {face} refers to vertex {i}, but the mesh has {n} vertices"),
                ));
            }
            *o = i as u32;
        }
        faces.push(t);
    }
    let vertices = pos.chunks_exact(3).map(|p| [p[0], p[1], p[2]]).collect();
    Ok(Mesh { vertices, faces })
}

/// The eigenvalues `(k,)` and eigenvectors `(n, k)` float64 of a spectrum, as `(values, Φ)`.
pub(crate) fn spectrum(
    evals: &Bound<'_, PyAny>,
    evecs: &Bound<'_, PyAny>,
) -> Result<(Vec<f64>, faer::Mat<f64>)> {
    let (values, _) = f64_array("evals", evals, &[None], "(k,)")?;
    let (vecs, dims) = f64_array_any_order("evecs", evecs)?;
    if dims[1] != values.len() {
        return Err(array_error(format!(
            "evecs has {} columns but evals has {} values (evecs must be (n, k), one column per eigenvalue)",
            dims[1],
            values.len()
        )));
    }
    Ok((values, vecs))
}

/// An `(n, k)` float64 matrix in C or Fortran order (what `spectrum` returns is Fortran order,
/// and slicing its columns keeps it usable), all finite.
fn f64_array_any_order(name: &str, obj: &Bound<'_, PyAny>) -> Result<(faer::Mat<f64>, Vec<usize>)> {
    let a = untyped(name, obj)?;
    let dims = a.shape().to_vec();
    if dims.len() != 2 {
        return Err(array_error(format!(
            "{name} must have shape (n, k), got {dims:?}"
        )));
    }
    let (n, k) = (dims[0], dims[1]);
    let fortran = a.is_fortran_contiguous() && !a.is_c_contiguous();
    if !a.is_c_contiguous() && !fortran {
        return Err(array_error(format!(
            "{name} is neither C- nor Fortran-contiguous (a strided slice?): pass numpy.ascontiguousarray({name})"
        )));
    }
    // `contents` reads any contiguous buffer: C order, or Fortran order (column after column).
    let v = contents::<f64>(name, a, "float64")?;
    if let Some(i) = v.iter().position(|x| !x.is_finite()) {
        let (r, c) = if fortran {
            (i % n.max(1), i / n.max(1))
        } else {
            (i / k.max(1), i % k.max(1))
        };
        return Err(array_error(format!(
            "{name}[{r}, {c}] is {} (values must be finite)",
            v[i]
        )));
    }
    let m = if fortran {
        faer::Mat::from_fn(n, k, |r, c| v[c * n + r])
    } else {
        faer::Mat::from_fn(n, k, |r, c| v[r * k + c])
    };
    Ok((m, dims))
}
