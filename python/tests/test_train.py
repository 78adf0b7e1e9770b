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


def _collection(root):
    """A same-vertex-id collection of 5 bumpy spheres (642 vertices each; vertex ids shared),
    3 of them for training, and its manifest."""
    import json

    from conftest import write_off
    from test_correspond import bumpy

    names = [f"s{i}" for i in range(5)]
    for i, n in enumerate(names):
        V, F = bumpy(seed=10 + i)
        write_off(root / "meshes" / f"{n}.off", V, F)
    manifest = {
        "name": "spheres",
        "ground_truth": "same-vertex-id",
        "classes": ["sphere"],
        "shapes": [{"name": n, "class": "sphere", "mesh": f"meshes/{n}.off"} for n in names],
        "train": names[:3],
        "test_pairs": [["s3", "s4"]],
    }
    (root / "manifest.json").write_text(json.dumps(manifest, indent=1))
    return root / "manifest.json"


def test_train_on_a_manifest_gives_the_cli_model(tmp_path):
    import os
    import subprocess

    import pytest

    m_path = _collection(tmp_path / "c")
    m = lbssd.train(manifest=m_path, bits=16, pairs=3000, epochs=1, cache=tmp_path / "cache", threads=2)
    assert m.bits == 16
    V, F = lbssd.read_mesh(tmp_path / "c/meshes/s3.off")
    evals, evecs = lbssd.spectrum(V, F, k=m.eigenpairs, threads=2)
    assert 0.05 < np.unpackbits(m.encode(evals, evecs)).mean() < 0.95
    exe = os.environ.get("LBSSD_BIN")
    if not exe or not os.path.exists(exe):
        pytest.skip("LBSSD_BIN (the lbssd binary) not set; tests/run.sh sets it")
    out = tmp_path / "cli.lbssd"
    p = subprocess.run(
        [exe, "train", "--manifest", str(m_path), "--bits", "16", "--pairs", "3000", "--epochs", "1",
         "--quiet", "--cache", str(tmp_path / "cli-cache"), "-o", str(out)],
        capture_output=True, text=True, cwd=tmp_path,
    )
    assert p.returncode == 0, p.stderr
    # Same data, recipe and seed: the very same model file.
    assert out.read_bytes() == m.to_bytes()


def test_train_on_a_bad_manifest_names_the_problem(tmp_path):
    import json

    import pytest

    m_path = _collection(tmp_path / "c")
    doc = json.loads(m_path.read_text())
    doc["shapes"][1]["mesh"] = "meshes/missing.off"
    m_path.write_text(json.dumps(doc))
    with pytest.raises(lbssd.DatasetError, match="missing.off"):
        lbssd.train(manifest=m_path, bits=16, pairs=100, epochs=1)
    with pytest.raises(lbssd.FileError) as e:
        lbssd.train(manifest=tmp_path / "none.json", bits=16)
    assert isinstance(e.value, OSError) and "none.json" in str(e.value)
    with pytest.raises(TypeError, match="exactly one"):
        lbssd.train(data=tmp_path, manifest=m_path)
