"""lbssd.correspond: the dense map on a shape and a re-indexed copy of itself (the answer is the
permutation), the mirrored copy, and its bad-input errors."""

import numpy as np
import pytest

import lbssd
from lbssd import _native
from conftest import icosphere


def bumpy(seed: int = 3):
    """An icosphere (642 vertices) with smooth random bumps: no symmetry, simple eigenvalues."""
    V, F = icosphere(3)
    rng = np.random.default_rng(seed)
    centres = rng.normal(size=(6, 3))
    centres /= np.linalg.norm(centres, axis=1, keepdims=True)
    heights = rng.uniform(0.15, 0.35, size=6)
    r = 1 + sum(h * np.exp(-8 * np.sum((V - c) ** 2, axis=1)) for c, h in zip(centres, heights))
    return V * r[:, None], F


def shuffled(V, F, seed: int = 5):
    """The same shape with its vertices in another order: vertex `i` of the result is vertex
    `perm[i]` of (V, F)."""
    perm = np.random.default_rng(seed).permutation(len(V))
    inv = np.empty_like(perm)
    inv[perm] = np.arange(len(perm))
    return V[perm], inv[F], perm


@pytest.fixture(scope="module")
def model():
    return lbssd.Model(_native.random_model(bits=64, eigenpairs=60, bases=40, lambda_max=800.0))


def test_a_reindexed_copy_maps_onto_itself(model):
    V, F = bumpy()
    Vb, Fb, perm = shuffled(V, F)
    # Vertex i of A is vertex inv[i] of B: the true map.
    truth = np.argsort(perm)
    m, initial, mirrored = lbssd.correspond(
        V, F, Vb, Fb, model, k_start=10, k_end=60, step=5, threads=1, return_info=True
    )
    assert m.dtype == np.int64 and m.shape == (len(V),)
    assert 0 <= m.min() and m.max() < len(Vb)
    # Euclidean error of each image, as a share of the bounding-box diagonal.
    diag = np.linalg.norm(V.max(0) - V.min(0))
    err = np.linalg.norm(Vb[m] - Vb[truth], axis=1) / diag
    err0 = np.linalg.norm(Vb[initial] - Vb[truth], axis=1) / diag
    assert np.mean(m == truth) > 0.9, np.mean(m == truth)
    assert err.mean() < 0.01 and err.mean() <= err0.mean()
    assert not mirrored
    # raw=... is the initial map.
    raw = lbssd.correspond(V, F, Vb, Fb, model, refine=False, orientation=False, threads=1)
    np.testing.assert_array_equal(raw, lbssd.correspond(V, F, Vb, Fb, model, refine=False,
                                                        orientation=False, threads=2))


def test_precomputed_spectra_give_the_same_map(model):
    V, F = bumpy()
    Vb, Fb, _ = shuffled(V, F)
    sa, sb = lbssd.spectrum(V, F, k=60, threads=1), lbssd.spectrum(Vb, Fb, k=60, threads=1)
    a = lbssd.correspond(V, F, Vb, Fb, model, k_start=10, k_end=60, threads=1)
    b = lbssd.correspond(V, F, Vb, Fb, model, spectrum_a=sa, spectrum_b=sb, k_start=10, k_end=60,
                         threads=1)
    np.testing.assert_array_equal(a, b)


def test_a_mirrored_copy_is_reported_mirrored_without_the_cue(model):
    V, F = bumpy()
    # Reflect x and reverse each face, so the copy is again outward-oriented.
    Vm, Fm = V * np.array([-1.0, 1.0, 1.0]), F[:, ::-1].copy()
    m, _, mirrored = lbssd.correspond(V, F, Vm, Fm, model, orientation=False, k_start=10,
                                      k_end=60, threads=1, return_info=True)
    # Intrinsically the mirror image is the identity map (same vertex ids) — which turns the
    # faces over: reported as mirrored.
    assert np.mean(m == np.arange(len(V))) > 0.9
    assert mirrored


def test_bad_inputs_raise_clear_errors(model):
    V, F = bumpy()
    flipped = F.copy()
    flipped[0] = flipped[0, ::-1]
    with pytest.raises(lbssd.MeshError, match=r"mesh B: .*orientation=False"):
        lbssd.correspond(V, F, V, flipped, model, k_start=10, k_end=60, threads=1)
    with pytest.raises(ValueError, match="k_start"):
        lbssd.correspond(V, F, V, F, model, k_start=30, k_end=20, threads=1)
    with pytest.raises(lbssd.ArrayError, match="spectrum_a"):
        s = lbssd.spectrum(V, F, k=20, threads=1)
        lbssd.correspond(V, F, V, F, model, spectrum_a=s, k_start=10, k_end=60, threads=1)
    with pytest.raises(lbssd.MeshError):
        lbssd.correspond(V, F + len(V), V, F, model, threads=1)
