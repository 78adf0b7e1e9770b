"""Training on the SCAPE protocol (needs the data; skipped without it)."""

import numpy as np

import lbssd


def test_train_on_scape_gives_a_working_model(data_root, tmp_path):
    m = lbssd.train(data=data_root, dataset="scape", bits=16, pairs=4000, epochs=1, cache=tmp_path / "cache", threads=2)
    assert (m.bits, m.eigenpairs) == (16, 300)
    V, F = lbssd.read_mesh(data_root / "scape/Meshes/mesh018.off")
    evals, evecs = lbssd.spectrum(V, F, k=300, threads=2)
    codes = m.encode(evals, evecs)
    assert codes.shape == (12500, 2)
    # Not degenerate: bits vary between vertices.
    assert 0.05 < np.unpackbits(codes).mean() < 0.95


def test_train_rejects_an_unknown_dataset(tmp_path):
    import pytest

    with pytest.raises(lbssd.DatasetError, match="must be scape, tosca or scape-humans"):
        lbssd.train(data=tmp_path, dataset="faust")
