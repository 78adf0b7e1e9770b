"""Bad input: a clear, typed exception naming the argument or file, never a crash."""

import numpy as np
import pytest

import lbssd
from conftest import icosphere, write_off

V0, F0 = icosphere(1)


@pytest.mark.parametrize(
    "V, F, match",
    [
        (V0.astype(np.float32), F0, "V must be a float64 array, got dtype <f4"),
        (V0.tolist(), F0, "V must be a numpy.ndarray, got list"),
        (V0[:, :2].copy(), F0, r"V must have shape \(n, 3\), got \[42, 2\]"),
        (V0[::2], F0, "V is not C-contiguous"),
        (np.asfortranarray(V0), F0, "V is not C-contiguous"),
        (V0, F0.astype(np.float64), "F must be an integer array"),
        (V0, F0[:, :2].copy(), r"F must have shape \(m, 3\)"),
        (V0, F0.ravel(), r"F must have shape \(m, 3\)"),
        (V0.astype(">f8"), F0, "V must be a float64 array, got dtype >f8"),
    ],
)
def test_bad_arrays_raise_array_error(V, F, match):
    with pytest.raises(lbssd.ArrayError, match=match) as e:
        lbssd.spectrum(V, F, k=5)
    assert isinstance(e.value, TypeError) and isinstance(e.value, ValueError)


def test_bad_meshes_raise_mesh_error_with_the_clis_message():
    bad = F0.copy()
    bad[3, 1] = 42
    with pytest.raises(lbssd.MeshError, match="face 3 refers to vertex 42, but the mesh has 42 vertices"):
        lbssd.spectrum(V0, bad, k=5)
    neg = F0.astype(np.int32)
    neg[0, 0] = -1
    with pytest.raises(lbssd.MeshError, match="face 0 refers to vertex -1"):
        lbssd.heat_geodesics(V0, neg, [0])
    nan = V0.copy()
    nan[7, 2] = np.nan
    with pytest.raises(lbssd.MeshError, match="vertex 7 has a non-finite coordinate"):
        lbssd.spectrum(nan, F0, k=5)
    with pytest.raises(lbssd.MeshError, match="mesh is empty"):
        lbssd.spectrum(V0, np.zeros((0, 3), np.int64), k=5)
    flat = np.zeros_like(V0)
    with pytest.raises(lbssd.MeshError, match="total surface area is 0"):
        lbssd.spectrum(flat, F0, k=5)
    assert issubclass(lbssd.MeshError, ValueError)


def test_files(tmp_path):
    with pytest.raises(lbssd.FileError) as e:
        lbssd.read_mesh(tmp_path / "missing.off")
    assert isinstance(e.value, OSError) and e.value.errno == 2
    assert "missing.off" in str(e.value) and e.value.filename.endswith("missing.off")
    # str() is the CLI's message, not OSError's "[Errno 2] None: ..." form.
    assert str(e.value) == e.value.args[0] and "None" not in str(e.value)
    p = tmp_path / "bad.off"
    p.write_text("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 5\n")
    # The CLI's message: file, line, problem.
    with pytest.raises(lbssd.MeshError, match=r"bad\.off: line 6: vertex index 5 is out of range \(the mesh has 3 vertices\)"):
        lbssd.read_mesh(p)
    m = tmp_path / "m.lbssd"
    m.write_bytes(b"not a model at all")
    with pytest.raises(lbssd.ModelError, match="m.lbssd"):
        lbssd.Model.load(m)
    with pytest.raises(lbssd.FileError):
        lbssd.Model.load(tmp_path / "nope.lbssd")


def test_eigen_and_codes_errors(sphere_spectrum):
    with pytest.raises(lbssd.EigenError, match="k"):
        lbssd.spectrum(V0, F0, k=42)
    evals, evecs = sphere_spectrum
    model = lbssd.Model(lbssd._native.random_model(bits=16, eigenpairs=60, bases=20, lambda_max=500.0))
    with pytest.raises(lbssd.CodesError, match="the model needs 60 eigenpairs, the spectrum has 40"):
        model.encode(evals, evecs)
    with pytest.raises(lbssd.ArrayError, match="evecs has 39 columns but evals has 40"):
        model.encode(evals, evecs[:, :39])
    bad = np.array(evecs)
    bad[3, 4] = np.inf
    with pytest.raises(lbssd.ArrayError, match=r"evecs\[3, 4\] is inf"):
        model.encode(evals, bad)
    with pytest.raises(lbssd.ArrayError, match="not C-contiguous|neither C- nor Fortran"):
        model.encode(evals, evecs[::2])


def test_match_errors():
    a = np.zeros((4, 4), np.uint8)
    with pytest.raises(lbssd.CodesError, match="cannot match 32-bit codes against 64-bit codes"):
        lbssd.match(a, np.zeros((4, 8), np.uint8))
    with pytest.raises(lbssd.ArrayError, match="24 bits"):
        lbssd.match(np.zeros((4, 3), np.uint8), np.zeros((4, 3), np.uint8))
    with pytest.raises(lbssd.ArrayError, match="codes_a must be a uint8 array"):
        lbssd.match(a.astype(np.int8), a)
    with pytest.raises(lbssd.CodesError, match="empty"):
        lbssd.match(a, np.zeros((0, 4), np.uint8))
    with pytest.raises(lbssd.ArrayError, match="threads must be at least 1"):
        lbssd.match(a, a, threads=0)
    with pytest.raises(lbssd.GeodesicError, match="source vertex 99 is out of range"):
        lbssd.heat_geodesics(V0, F0, [0, 99])


def test_read_only_inputs_are_fine():
    V, F = V0.copy(), F0.copy()
    V.flags.writeable = False
    F.flags.writeable = False
    evals, evecs = lbssd.spectrum(V, F, k=10, threads=1)
    evals.flags.writeable = False
    evecs.flags.writeable = False
    lbssd.wks(evals, evecs, count=8)
    assert not V.flags.writeable  # untouched
