"""lbssd: learned binary spectral shape descriptors for 3D shape correspondence.

NumPy arrays in and out; the work runs in Rust without the GIL, on ``threads`` cores (``None``:
every core), and stops on Ctrl-C (``KeyboardInterrupt``, no output written).

Conventions (the same as the ``lbssd`` command line; ``docs/conventions.md``):

- ``V``: ``(n, 3)`` float64 vertex positions; ``F``: ``(m, 3)`` integer triangles, 0-based.
- ``L`` is the **positive semi-definite** cotangent stiffness (``L_ij = -(cot a + cot b)/2``,
  ``L_ii = -sum_j L_ij``; geometry-central's and robust-laplacian's sign, libigl's ``-L``);
  ``M`` the **lumped barycentric** mass (a third of the adjacent triangle areas). Both are of
  the mesh scaled to **unit total area** (positions times ``area_scale = 1/sqrt(area)``):
  eigenvalues in the mesh's own units are ``evals * area_scale**2``.
- Eigenpairs solve ``L phi = lambda M phi``: ``evals`` ascending ``(k,)``; ``evecs`` ``(n, k)``
  **M-orthonormal** (``evecs.T @ M @ evecs == I``, not ``evecs.T @ evecs``), each column signed
  so that its entry of largest magnitude is positive.
- Codes: ``uint8`` ``(n, r/8)``; byte ``j`` bit ``b`` (``(codes[:, j] >> b) & 1``) is output unit
  ``8j + b`` of the network (bit ``i`` is 1 when unit ``i``'s pre-activation is > 0): the core's
  little-endian order, readable by ``faiss.IndexBinaryFlat(r)`` as is.
- Matching maps **every row of ``codes_a`` to a row of ``codes_b``** (``index[i]`` is a vertex of
  B), ties to the lowest index, like ``lbssd match A B``. pyFM's ``p2p_21`` is the same direction
  for ``match(codes_2, codes_1)``.
"""

from __future__ import annotations

import os
from typing import Optional, Tuple, Union

import numpy as np

from . import _native
from ._errors import (
    ArrayError,
    CodesError,
    DatasetError,
    EigenError,
    FileError,
    GeodesicError,
    LbssdError,
    MeshError,
    ModelError,
)

__version__: str = _native.__version__

PathLike = Union[str, "os.PathLike[str]"]

__all__ = [
    "read_mesh",
    "operators",
    "spectrum",
    "heat_geodesics",
    "hks",
    "wks",
    "Model",
    "match",
    "correspond",
    "train",
    "LbssdError",
    "ArrayError",
    "MeshError",
    "FileError",
    "ModelError",
    "EigenError",
    "CodesError",
    "GeodesicError",
    "DatasetError",
]


def read_mesh(path: PathLike) -> Tuple[np.ndarray, np.ndarray]:
    """Read a mesh file (``.off``, ``.obj``, ``.ply`` ASCII or binary).

    Returns ``(V, F)``: ``V`` ``(n, 3)`` float64 in the file's units and order (vertex ids stay
    aligned with ground truth), ``F`` ``(m, 3)`` int64, polygons fan-triangulated.

    Raises :class:`MeshError` (file and line or byte offset, what is wrong) or
    :class:`FileError` (missing or unreadable file).
    """
    return _native.read_mesh(os.fspath(path))


def _sparse(parts, n: int):
    import scipy.sparse as sp

    data, indices, indptr, mass = parts
    L = sp.csc_array((data, indices, indptr), shape=(n, n))
    M = sp.csc_array(
        (mass, np.arange(n, dtype=np.int64), np.arange(n + 1, dtype=np.int64)), shape=(n, n)
    )
    return L, M


def operators(V: np.ndarray, F: np.ndarray, unit_area: bool = True):
    """The cotangent stiffness ``L`` and lumped mass ``M`` as ``scipy.sparse.csc_array``.

    Returns ``(L, M, area_scale)``. With ``unit_area`` (the default, what :func:`spectrum`
    uses) the mesh is scaled by ``area_scale = 1/sqrt(area)`` first, so ``M.sum() == 1``;
    ``L`` does not change with scale. Both ``(n, n)``, symmetric; ``L`` PSD with
    ``L @ ones == 0``. Vertices in no face of non-zero area get ``L_vv = 1`` and a tiny mass
    (decoupled, see ``lbssd_geometry::operators``). Needs SciPy.
    """
    parts, scale = _native.operators(V, F, unit_area)
    L, M = _sparse(parts, len(V))
    return L, M, scale


def spectrum(
    V: np.ndarray,
    F: np.ndarray,
    k: int = 300,
    threads: Optional[int] = None,
    *,
    operators: bool = False,
    shift: float = -0.01,
):
    """The ``k`` smallest Laplace–Beltrami eigenpairs of the unit-area mesh.

    Solves ``L phi = lambda M phi`` (PSD cotangent ``L``, lumped barycentric ``M`` of the mesh
    scaled to unit area) by shift-invert block Lanczos, the same solver and defaults as
    ``lbssd spectrum`` (``shift`` σ < 0). Every pair is checked: relative residual
    ``|L phi - lambda M phi| / (lambda |M phi|)`` at most 1e-8 (about 1e-10 in practice) and
    ``max |Phi^T M Phi - I|`` at most 1e-8, else :class:`EigenError`.

    Returns ``(evals, evecs)``: ``evals`` ``(k,)`` float64 ascending (``evals[0]`` ≈ 0);
    ``evecs`` ``(n, k)`` float64, Fortran order, **M-orthonormal**, each column signed so its
    largest-magnitude entry is positive. With ``operators=True``: ``(evals, evecs, L, M)`` with
    ``L``, ``M`` the unit-area ``scipy.sparse.csc_array`` operators the eigenpairs belong to
    (``scipy.sparse.linalg.eigsh(L, k, M, sigma=shift)`` gives the same eigenvalues).

    ``threads``: cores of the eigensolver (``None``: all); on 2 or more the spectrum is split
    into slices solved in parallel. Raises :class:`ArrayError` for a bad ``V``/``F`` array,
    :class:`MeshError` for a bad mesh (face index out of range, NaN coordinate, zero area),
    :class:`EigenError` (for example ``k >= n``).
    """
    values, vectors, _res, _scale, parts = _native.spectrum(
        V, F, k, threads, shift, operators
    )
    if not operators:
        return values, vectors
    L, M = _sparse(parts, len(V))
    return values, vectors, L, M


def heat_geodesics(
    V: np.ndarray, F: np.ndarray, sources, threads: Optional[int] = None
) -> np.ndarray:
    """Heat-method geodesic distances (Crane et al. 2013, ``t = mean edge length²``).

    ``sources``: 0-based vertex ids (any integer array or sequence). Returns ``(n, len(sources))``
    float64 in the **mesh's own units**, column ``j`` the distances from ``sources[j]``
    (``0`` there; ``inf`` on other connected components). Both matrices are factored once for
    all sources. Raises :class:`GeodesicError` for a source out of range.
    """
    return _native.heat_geodesics(V, F, np.asarray(sources), threads)


def hks(evals: np.ndarray, evecs: np.ndarray, count: int = 100) -> np.ndarray:
    """Scaled heat kernel signature ``(n, count)`` float32, pyFM's ``auto_HKS`` conventions:
    times ``geomspace(4 ln 10 / lambda_max, 4 ln 10 / lambda_1, count)`` (``lambda_1`` the first
    non-zero eigenvalue), each time column divided by ``sum_k exp(-t lambda_k)``."""
    return _native.hks(evals, evecs, count)


def wks(evals: np.ndarray, evecs: np.ndarray, count: int = 100) -> np.ndarray:
    """Scaled wave kernel signature ``(n, count)`` float32, pyFM's ``auto_WKS`` conventions:
    ``e = log lambda`` over the non-zero eigenvalues, ``sigma = 7 (e_max - e_min) / count``,
    energies ``linspace(e_min + 2 sigma, e_max - 2 sigma, count)``, each energy column divided
    by its weight sum."""
    return _native.wks(evals, evecs, count)


class Model:
    """A trained descriptor model (an ``.lbssd`` file).

    ``bits`` (``r``) and ``eigenpairs`` (``s``, the eigenpairs it reads) describe it;
    :meth:`encode` gives every vertex's code. Load with :meth:`load`, train with
    :func:`train`.
    """

    __slots__ = ("_m",)

    def __init__(self, native: "_native.Model"):
        self._m = native

    @classmethod
    def load(cls, path: PathLike) -> "Model":
        """Read a model file. Raises :class:`ModelError` (not a valid model: the core's reason)
        or :class:`FileError`."""
        return cls(_native.Model.load(os.fspath(path)))

    @classmethod
    def from_bytes(cls, data: bytes) -> "Model":
        """A model from the bytes of a model file."""
        return cls(_native.Model.from_bytes_(bytes(data)))

    def to_bytes(self) -> bytes:
        """The model file's bytes."""
        return self._m.to_bytes()

    def save(self, path: PathLike) -> None:
        """Write the model file (atomically: a temporary file renamed into place)."""
        self._m.save(os.fspath(path))

    @property
    def bits(self) -> int:
        """Code width ``r`` in bits (16, 32, 64, 128, 192 or 256)."""
        return self._m.bits

    @property
    def eigenpairs(self) -> int:
        """Eigenpairs ``s`` per shape the model reads (``spectrum(..., k >= s)``)."""
        return self._m.eigenpairs

    def encode(
        self,
        evals: np.ndarray,
        evecs: np.ndarray,
        *,
        exact: bool = False,
        threads: Optional[int] = None,
    ) -> np.ndarray:
        """Codes of every vertex, ``uint8`` ``(n, bits/8)`` in the core's byte order.

        ``evals`` ``(k,)`` and ``evecs`` ``(n, k)`` (C or Fortran order) are a **unit-area**
        spectrum as :func:`spectrum` returns it, ``k >= eigenpairs`` (the first ``eigenpairs``
        are used). ``exact=False`` (default): the batched host encoder of ``lbssd encode``
        (fewer than 0.1% of bits may differ from the core's where a pre-activation is within
        rounding of 0); ``exact=True``: bit for bit what ``lbssd-core`` computes on a
        microcontroller or in the browser, about 20× slower. Raises :class:`CodesError` (too
        few eigenpairs) or :class:`ArrayError`.
        """
        return self._m.encode(evals, evecs, exact, threads)

    def __repr__(self) -> str:
        return repr(self._m)


def match(
    codes_a: np.ndarray,
    codes_b: np.ndarray,
    k: int = 1,
    threads: Optional[int] = None,
) -> Tuple[np.ndarray, np.ndarray]:
    """Hamming nearest neighbours of every row of ``codes_a`` among the rows of ``codes_b``.

    Both ``uint8`` ``(n, r/8)`` with the same ``r`` in {16, 32, 64, 128, 192, 256}. Returns
    ``(index, distance)``: for ``k == 1`` shape ``(n_a,)``, else ``(n_a, k')`` best first with
    ``k' = min(k, n_b)``; ``index`` int64 rows of ``codes_b``, ``distance`` int32 bits. Ties go
    to the lowest index (FAISS's ``IndexBinaryFlat`` returns the same distances; among equal
    distances its order may differ). SIMD (AVX-512 / AVX2) on ``threads`` cores.
    """
    index, distance = _native.match_codes(codes_a, codes_b, k, threads)
    if k == 1:
        return index[:, 0], distance[:, 0]
    return index, distance


def correspond(
    V_a: np.ndarray,
    F_a: np.ndarray,
    V_b: np.ndarray,
    F_b: np.ndarray,
    model: Model,
    *,
    spectrum_a: Optional[Tuple[np.ndarray, np.ndarray]] = None,
    spectrum_b: Optional[Tuple[np.ndarray, np.ndarray]] = None,
    refine: bool = True,
    orientation: bool = True,
    k_start: int = 20,
    k_end: int = 120,
    step: int = 5,
    samples: int = 0,
    local_from: int = 90,
    threads: Optional[int] = None,
    return_info: bool = False,
):
    """The dense map A → B of ``lbssd correspond``: ``map`` ``(n_a,)`` int64, the 0-based vertex
    of B that each vertex of A (in A's order) maps to.

    The codes of ``model`` (batched encoder, as :meth:`Model.encode`) give the initial Hamming
    map; ZoomOut refinement (``refine``) starts from the pointwise map of a functional map fitted
    to the codes and the orientation cue (``lbssd correspond``'s default ``--start fmap``), then
    grows the spectral basis from ``k_start`` to ``k_end`` eigenfunctions by ``step``, iterating
    on ``samples`` farthest points of A (0: every vertex); from a basis of ``local_from`` on,
    each step on every vertex searches only the vertices of B within 3 edge rings of the previous
    image (0: all of B at every step). The orientation cue (``orientation``, reflection-odd descriptors) keeps the map
    from flipping left and right; it needs both meshes' faces consistently oriented, else
    :class:`MeshError` names the mesh (pass ``orientation=False`` for such meshes).

    ``spectrum_a``/``spectrum_b``: ``(evals, evecs)`` of :func:`spectrum` to reuse (unit-area,
    M-orthonormal, at least ``max(k_end, model.eigenpairs)`` columns), else they are computed.
    With ``return_info``, returns ``(map, initial_map, mirrored)``: the raw Hamming map and
    whether the final map turns most of A's area over (a mirror map). Runs without the GIL on
    ``threads`` cores; Ctrl-C stops it. See ``docs/correspondence.md``.
    """
    m, initial, mirrored = _native.correspond(
        V_a, F_a, V_b, F_b, model._m, spectrum_a, spectrum_b,
        refine, orientation, k_start, k_end, step, samples, local_from, threads,
    )
    if return_info:
        return m, initial, mirrored
    return m


def train(
    *,
    data: Optional[PathLike] = None,
    dataset: str = "scape",
    manifest: Optional[PathLike] = None,
    bits: int = 32,
    recipe: str = "default",
    pairs: Optional[int] = None,
    epochs: Optional[int] = None,
    cache: Optional[PathLike] = None,
    seed: Optional[int] = None,
    threads: Optional[int] = None,
) -> Model:
    """Train a model as ``lbssd train`` does: on a protocol's training shapes (``data=``) or on
    a user's own collection (``manifest=``); exactly one of the two.

    ``data``: the folder holding ``scape/`` and ``tosca/``; ``dataset``: ``scape``, ``tosca``
    or ``scape-humans``. ``manifest``: a collection's JSON manifest (``docs/collections.md``:
    training shapes, classes, ground truth as same vertex id or ``.vts`` template files); it
    trains with the transfer recipe unless ``recipe="paper"``. ``recipe``: ``default`` or
    ``paper`` (``docs/training.md``); ``pairs``/``epochs``/``seed`` override the recipe's;
    ``cache``: a folder for the shapes' spectra (reused between runs). Raises
    :class:`DatasetError` (a bad data folder, protocol or manifest: the file, entry or line and
    what is wrong) or :class:`FileError` (a manifest that cannot be read).
    """
    if (data is None) == (manifest is None):
        raise TypeError("train() needs exactly one of data= (with dataset=) and manifest=")
    path = lambda p: None if p is None else os.fspath(p)
    if manifest is not None:
        native = _native.train_manifest(
            os.fspath(manifest), bits, recipe, pairs, epochs, path(cache), seed, threads
        )
    else:
        native = _native.train_protocol(
            os.fspath(data), dataset, bits, recipe, pairs, epochs, path(cache), seed, threads
        )
    return Model(native)
