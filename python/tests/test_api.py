"""The package's functions on procedural meshes: shapes, dtypes, conventions and invariants."""

import threading
import time

import numpy as np
import pytest

import lbssd
from conftest import icosphere, torus, write_off


def test_read_mesh_returns_the_file_in_order(tmp_path):
    V, F = icosphere(1)
    write_off(tmp_path / "s.off", V, F)
    V2, F2 = lbssd.read_mesh(tmp_path / "s.off")
    assert V2.dtype == np.float64 and V2.shape == V.shape and F2.dtype == np.int64
    np.testing.assert_array_equal(V2, V)
    np.testing.assert_array_equal(F2, F)


def test_spectrum_conventions(sphere, sphere_spectrum):
    V, F = sphere
    evals, evecs = sphere_spectrum
    assert evals.shape == (40,) and evecs.shape == (len(V), 40)
    assert evecs.flags.f_contiguous
    assert np.all(np.diff(evals) >= 0) and abs(evals[0]) < 1e-8
    _, _, L, M = lbssd.spectrum(V, F, k=40, threads=1, operators=True)
    # M-orthonormal, unit area, residuals, PSD L with L·1 = 0.
    np.testing.assert_allclose(evecs.T @ (M @ evecs), np.eye(40), atol=1e-10)
    assert abs(M.sum() - 1) < 1e-12
    assert np.abs(L @ np.ones(len(V))).max() < 1e-10
    res = np.linalg.norm(L @ evecs - (M @ evecs) * evals, axis=0)
    assert np.all(res[1:] <= 1e-8 * evals[1:] * np.linalg.norm(M @ evecs, axis=0)[1:])
    # Sign rule: the largest-magnitude entry of each column is positive; among entries within
    # 1e-9 (relative) of it, which a symmetric shape produces, the lowest vertex id decides.
    a = np.abs(evecs)
    j = (a >= a.max(axis=0) * (1 - 1e-9)).argmax(axis=0)
    assert np.all(evecs[j, np.arange(40)] > 0)
    # The sphere: l(l+1) on the unit sphere, times 4π (its area) once scaled to unit area;
    # multiplicities 2l+1.
    for l, (a, b) in {1: (1, 4), 2: (4, 9), 3: (9, 16)}.items():
        np.testing.assert_allclose(evals[a:b], l * (l + 1) * 4 * np.pi, rtol=2e-2)


def test_spectrum_is_the_same_on_one_and_two_threads(sphere):
    V, F = sphere
    a, _ = lbssd.spectrum(V, F, k=30, threads=1)
    b, _ = lbssd.spectrum(V, F, k=30, threads=2)
    np.testing.assert_allclose(a[1:], b[1:], rtol=1e-9)


def test_operators_scale(sphere):
    V, F = sphere
    L1, M1, s1 = lbssd.operators(V, F)
    L2, M2, s2 = lbssd.operators(3 * V, F, unit_area=False)
    assert s2 == 1.0
    np.testing.assert_allclose((L1 - L2).toarray(), 0, atol=1e-12)
    np.testing.assert_allclose(M2.diagonal() * s1**2 / 9, M1.diagonal(), rtol=1e-12)


def test_heat_geodesics_on_a_sphere_are_great_circles():
    V, F = icosphere(4)
    d = lbssd.heat_geodesics(V, F, [0, 5], threads=2)
    assert d.shape == (len(V), 2) and d[0, 0] == 0
    exact = np.arccos(np.clip(V @ V[0], -1, 1))
    assert np.abs(d[:, 0] - exact).mean() < 0.02 * np.pi
    single = lbssd.heat_geodesics(V, F, np.array([5], dtype=np.int32), threads=1)
    np.testing.assert_allclose(single[:, 0], d[:, 1], rtol=1e-9, atol=1e-12)


def test_encode_and_match(sphere, sphere_spectrum):
    evals, evecs = sphere_spectrum
    model = lbssd._native.random_model(bits=64, eigenpairs=40, bases=20, lambda_max=float(evals[-1]))
    model = lbssd.Model(model)
    assert (model.bits, model.eigenpairs) == (64, 40)
    codes = model.encode(evals, evecs, threads=2)
    assert codes.dtype == np.uint8 and codes.shape == (evecs.shape[0], 8)
    exact = model.encode(evals, evecs, exact=True)
    bits = np.unpackbits(codes ^ exact)
    assert bits.mean() <= 1e-3
    # Bit order: byte j, bit b is output 8j + b; the core's LE order equals a LE uint64 view.
    words = codes.view("<u8")[:, 0]
    assert words.shape == (evecs.shape[0],)
    # Matching against itself: every vertex finds a code at distance 0, the lowest such index.
    idx, dist = lbssd.match(codes, codes)
    assert idx.shape == dist.shape == (codes.shape[0],) and idx.dtype == np.int64 and dist.dtype == np.int32
    assert np.all(dist == 0)
    first = {}
    for i, w in enumerate(words):
        first.setdefault(int(w), i)
    assert all(idx[i] == first[int(w)] for i, w in enumerate(words))
    # Top-k against brute force in NumPy.
    rng = np.random.default_rng(3)
    q = rng.integers(0, 256, (50, 8), dtype=np.uint8)
    db = rng.integers(0, 256, (300, 8), dtype=np.uint8)
    idx, dist = lbssd.match(q, db, k=5, threads=1)
    brute = np.unpackbits(q[:, None, :] ^ db[None, :, :], axis=-1).sum(-1)
    order = np.lexsort((np.broadcast_to(np.arange(300), brute.shape), brute), axis=-1)[:, :5]
    np.testing.assert_array_equal(idx, order)
    np.testing.assert_array_equal(dist, np.take_along_axis(brute, order, 1))


def test_model_round_trip(tmp_path, sphere_spectrum):
    evals, evecs = sphere_spectrum
    m = lbssd.Model(lbssd._native.random_model(bits=32, eigenpairs=40, bases=20, lambda_max=float(evals[-1])))
    m.save(tmp_path / "m.lbssd")
    m2 = lbssd.Model.load(tmp_path / "m.lbssd")
    assert m2.to_bytes() == m.to_bytes()
    np.testing.assert_array_equal(m2.encode(evals, evecs), m.encode(evals, evecs))
    assert "bits=32" in repr(m2)


def test_long_calls_release_the_gil():
    V, F = torus(120, 60)
    ticks = []
    stop = threading.Event()

    def count():
        while not stop.is_set():
            ticks.append(time.perf_counter())
            time.sleep(0.001)

    t = threading.Thread(target=count)
    t.start()
    try:
        t0 = time.perf_counter()
        lbssd.spectrum(V, F, k=100, threads=1)
        t1 = time.perf_counter()
    finally:
        stop.set()
        t.join()
    during = [x for x in ticks if t0 < x < t1]
    # With the GIL held the other thread could not run at all during the call.
    assert t1 - t0 > 0.05
    assert len(during) > 0.3 * (t1 - t0) / 0.0011
