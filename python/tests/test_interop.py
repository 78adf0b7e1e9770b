"""Interoperation: FAISS binary indexes, SciPy's eigsh on our L and M, pyFM's HKS/WKS,
robust-laplacian's cotangent Laplacian."""

import numpy as np
import pytest

import lbssd
from conftest import icosphere, torus


def test_faiss_index_binary_flat_gives_the_same_distances(sphere_spectrum):
    faiss = pytest.importorskip("faiss")
    evals, evecs = sphere_spectrum
    rng = np.random.default_rng(1)
    for bits in (32, 64):
        model = lbssd.Model(lbssd._native.random_model(bits=bits, eigenpairs=40, bases=20, lambda_max=float(evals[-1]), seed=bits))
        a = model.encode(evals, evecs)
        b = model.encode(evals, evecs[:, :40] * rng.choice([-1.0, 1.0], 40))  # signs do not matter
        np.testing.assert_array_equal(a, b)
        q = rng.integers(0, 256, (200, bits // 8), dtype=np.uint8)
        db = np.concatenate([a, q[:50]])
        index = faiss.IndexBinaryFlat(bits)
        index.add(db)
        for k in (1, 10):
            D, I = index.search(q, k)
            idx, dist = lbssd.match(q, db, k=k, threads=1)
            if k == 1:
                idx, dist = idx[:, None], dist[:, None]
            np.testing.assert_array_equal(dist, D)
            # Same codes at those distances (FAISS may order equal distances differently).
            brute = np.unpackbits(q[:, None, :] ^ db[None, :, :], axis=-1).sum(-1)
            np.testing.assert_array_equal(np.take_along_axis(brute, idx, 1), D)
            np.testing.assert_array_equal(np.take_along_axis(brute, I, 1), D)


def test_spectrum_agrees_with_scipy_eigsh_on_our_operators():
    sla = pytest.importorskip("scipy.sparse.linalg")
    V, F = torus(60, 24, wobble=0.2)
    evals, evecs, L, M = lbssd.spectrum(V, F, k=60, threads=1, operators=True)
    ref = sla.eigsh(L, k=60, M=M, sigma=-0.01, which="LM")[0]
    ref.sort()
    np.testing.assert_allclose(evals[1:], ref[1:], rtol=1e-8)
    assert abs(evals[0] - ref[0]) < 1e-9


def test_hks_and_wks_follow_pyfm():
    sig = pytest.importorskip("pyFM.signatures")
    V, F = icosphere(3)
    evals, evecs = lbssd.spectrum(V, F, k=50, threads=1)
    ours = lbssd.hks(evals, evecs, count=20)
    theirs = sig.auto_HKS(evals, evecs, 20, scaled=True)
    np.testing.assert_allclose(ours, theirs, rtol=2e-5, atol=1e-7)
    ours = lbssd.wks(evals, evecs, count=30)
    theirs = sig.auto_WKS(evals, evecs, 30, scaled=True)
    np.testing.assert_allclose(ours, theirs, rtol=2e-5, atol=1e-7)


def test_cotangent_laplacian_equals_robust_laplacians_on_a_delaunay_mesh():
    rl = pytest.importorskip("robust_laplacian")
    V, F = icosphere(2)
    L, M, scale = lbssd.operators(V, F, unit_area=False)
    L2, M2 = rl.mesh_laplacian(V, F, mollify_factor=0.0)
    np.testing.assert_allclose(L.toarray(), L2.toarray(), atol=1e-12)
    np.testing.assert_allclose(M.diagonal(), M2.diagonal(), rtol=1e-12)
