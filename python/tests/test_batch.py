"""lbssd.batch on real Dask clusters of 2 worker processes on 127.0.0.1: a generated collection,
failures recorded without stopping, resuming, a worker killed mid-mesh, the FAISS index, the
template maps (a re-indexed copy of the template maps back to the identity), and the CLI's
`--shard i/n` (and `--template`) doing the same work, byte for byte."""

import os
import pathlib
import signal
import subprocess
import threading
import time

import numpy as np
import pytest

pytest.importorskip("distributed")
faiss = pytest.importorskip("faiss")

import lbssd
import lbssd.batch as batch
from conftest import torus, write_off

K = 40  # eigenpairs of the test model: small, so a mesh takes a fraction of a second
K_MAP = 120  # eigenpairs of every mesh with a template (the refinement's k_end)


@pytest.fixture(scope="module")
def model_file(tmp_path_factory):
    p = tmp_path_factory.mktemp("model") / "m.lbssd"
    lbssd.Model(lbssd._native.random_model(bits=32, eigenpairs=K, bases=20, lambda_max=1500.0)).save(p)
    return p


def collection(root: pathlib.Path, n: int = 6, broken: bool = True):
    meshes = {}
    for i in range(n):
        V, F = torus(30 + 4 * i, 12, wobble=0.05 * i)
        name = f"scan{i:02d}.off" if i % 2 == 0 else f"sub/scan{i:02d}.off"
        write_off(root / name, V, F)
        meshes[name] = (V, F)
    if broken:
        (root / "broken.off").write_text("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n")
    return meshes


def bumpy_torus(n_major: int = 40, n_minor: int = 14, seed: int = 3):
    """A torus with smooth random bumps along the tube's normal: no symmetry left, so a map onto
    a re-indexed copy has one right answer."""
    V, F = torus(n_major, n_minor)
    rng = np.random.default_rng(seed)
    ring = V.copy()
    ring[:, 2] = 0
    ring /= np.linalg.norm(ring, axis=1, keepdims=True)  # the tube's centre line (major = 1)
    normal = V - ring
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    centres = V[rng.choice(len(V), 5, replace=False)]
    heights = rng.uniform(0.08, 0.16, 5)
    bump = sum(h * np.exp(-25 * np.sum((V - c) ** 2, axis=1)) for c, h in zip(centres, heights))
    return V + bump[:, None] * normal, F


def reindexed(V, F, seed: int = 5):
    """The same shape, vertices in another order: vertex i of the copy is vertex perm[i]."""
    perm = np.random.default_rng(seed).permutation(len(V))
    inv = np.empty_like(perm)
    inv[perm] = np.arange(len(perm))
    return V[perm], inv[F], perm


def read_map(path):
    return np.loadtxt(path, dtype=np.int64, ndmin=1)


def no_temporaries(out):
    return [p for p in pathlib.Path(out).rglob(".*") if p.name.endswith(".tmp")]


def test_a_local_cluster_processes_resumes_records_failures_and_indexes(tmp_path, model_file):
    src, out = tmp_path / "scans", tmp_path / "out"
    meshes = collection(src)
    # The template, and a re-indexed copy of it among the scans.
    template = tmp_path / "template.off"
    Vt, Ft = bumpy_torus()
    write_off(template, Vt, Ft)
    Vc, Fc, perm = reindexed(Vt, Ft)
    write_off(src / "copy.off", Vc, Fc)
    meshes["copy.off"] = (Vc, Fc)
    r = batch.run(src, model_file, out, workers=2, template=template)
    # The cluster lbssd started: 2 worker processes, everything on the loopback address.
    assert r.scheduler.startswith("tcp://127.0.0.1:")
    assert len(r.workers) == 2 and all(w.startswith("tcp://127.0.0.1:") for w in r.workers)
    assert sorted(r.done) == sorted(meshes) and r.skipped == []
    assert [e for e, _ in r.failed] == ["broken.off"]
    assert "broken.off: line 6: vertex index 7 is out of range" in r.failed[0][1]
    assert (out / "broken.off.error").read_text().strip() == r.failed[0][1]
    assert (out / "failures.tsv").read_text().startswith("broken.off\t")
    # The codes are what the package computes for the same mesh (same solver, same encoder),
    # and the maps what lbssd.correspond computes from the template.
    model = lbssd.Model.load(model_file)
    assert r.template == str(template) and r.template_vertices == len(Vt)
    for name, (V, F) in meshes.items():
        evals, evecs = lbssd.spectrum(V, F, k=K_MAP, threads=1)
        np.testing.assert_array_equal(lbssd._native.read_codes(str(out / (name + ".codes"))), model.encode(evals, evecs))
        m = read_map(out / (name + ".map"))
        assert m.shape == (len(Vt),) and 0 <= m.min() and m.max() < len(V)
    np.testing.assert_array_equal(
        read_map(out / "sub/scan01.off.map"),
        lbssd.correspond(Vt, Ft, *meshes["sub/scan01.off"], model, threads=1),
    )
    # The re-indexed copy maps back to the identity: perm[map[t]] == t. Tolerance (as for
    # lbssd.correspond's own test): at least 90% exact, mean error under 1% of the diagonal.
    back = perm[read_map(out / "copy.off.map")]
    diag = np.linalg.norm(Vt.max(0) - Vt.min(0))
    err = np.linalg.norm(Vt[back] - Vt, axis=1) / diag
    assert np.mean(back == np.arange(len(Vt))) > 0.9, np.mean(back == np.arange(len(Vt)))
    assert err.mean() < 0.01, err.mean()
    # One flat index over all codes, ids mapped back to (mesh, vertex).
    assert r.index_kind == "flat" and r.index_codes == sum(len(v) for v, _ in meshes.values())
    index = faiss.read_index_binary(str(out / "codes.faiss"))
    assert index.ntotal == r.index_codes
    probe = lbssd._native.read_codes(str(out / "sub/scan03.off.codes"))[[7]]
    D, I = index.search(probe, 1)
    assert D[0, 0] == 0
    mesh, vertex = batch.lookup(out, I[0])[0]
    hit = lbssd._native.read_codes(str(out / (mesh + ".codes")))[vertex]
    np.testing.assert_array_equal(hit, probe[0])
    assert no_temporaries(out) == []
    # Resumed: the done meshes are skipped, the broken one is tried (and fails) again.
    r2 = batch.run(src, model_file, out, workers=2, index=False, template=template)
    assert r2.done == [] and sorted(r2.skipped) == sorted(meshes) and len(r2.failed) == 1


def test_a_bad_template_fails_before_any_work_and_a_flipped_mesh_is_recorded(tmp_path, model_file):
    src, out = tmp_path / "scans", tmp_path / "out"
    Vt, Ft = bumpy_torus()
    flipped = Ft.copy()
    flipped[0] = flipped[0, ::-1]
    write_off(tmp_path / "flipped.off", Vt, flipped)
    write_off(src / "good.off", Vt, Ft)
    write_off(src / "flipped.off", Vt, flipped)
    with pytest.raises(lbssd.MeshError, match=r"template .*flipped.off: faces are not consistently oriented.*orientation=False"):
        batch.run(src, model_file, out, workers=2, template=tmp_path / "flipped.off")
    with pytest.raises(lbssd.FileError) as e:
        batch.run(src, model_file, out, workers=2, template=tmp_path / "missing.off")
    assert e.value.args[0].startswith("template: ") and "missing.off" in e.value.args[0]
    assert e.value.filename.endswith("missing.off")
    assert not out.exists()  # nothing was started
    write_off(tmp_path / "t.off", Vt, Ft)
    r = batch.run(src, model_file, out, workers=2, template=tmp_path / "t.off", index=False)
    assert r.done == ["good.off"] and [e for e, _ in r.failed] == ["flipped.off"]
    assert "flipped.off: faces are not consistently oriented" in r.failed[0][1]
    assert not (out / "flipped.off.map").exists() and not (out / "flipped.off.codes").exists()
    r = batch.run(src, model_file, out, workers=2, template=tmp_path / "t.off", orientation=False, index=False)
    assert r.done == ["flipped.off"] and r.failed == [] and (out / "flipped.off.map").is_file()


def test_a_worker_killed_mid_mesh_is_replaced_and_the_mesh_redone(tmp_path, model_file):
    from distributed import Client

    src, out = tmp_path / "scans", tmp_path / "out"
    collection(src, n=3, broken=False)
    V, F = torus(260, 100)  # 26,000 vertices: a few seconds of work
    write_off(src / "a_big.off", V, F)
    # With a template: the killed task's replacement worker needs the template's spectrum,
    # broadcast before the run, from the surviving worker.
    template = tmp_path / "template.off"
    Vt, Ft = bumpy_torus()
    write_off(template, Vt, Ft)
    big_codes = out / "a_big.off.codes"
    killed = {}
    with batch.local_cluster(2) as cluster, Client(cluster) as client:
        pids = client.run(os.getpid)

        def killer():
            deadline = time.time() + 60
            while time.time() < deadline and not killed:
                for worker, keys in client.processing().items():
                    if "lbssd-mesh-a_big.off" in keys:
                        time.sleep(0.5)  # let it get into the eigensolver
                        killed["before"] = big_codes.exists()
                        killed["worker"] = worker
                        os.kill(pids[worker], signal.SIGKILL)
                        return
                time.sleep(0.02)

        t = threading.Thread(target=killer)
        t.start()
        r = batch.run(src, model_file, out, address=client, threads=1, template=template)
        t.join()
        assert killed.get("worker"), "the big mesh was never seen running"
        assert killed["before"] is False  # it was killed before its output existed ...
        assert "a_big.off" in r.done and r.failed == []  # ... and was redone elsewhere
        assert len(r.done) == 4
        # The nanny replaced the killed worker.
        deadline = time.time() + 30
        while len(client.scheduler_info()["workers"]) < 2 and time.time() < deadline:
            time.sleep(0.1)
        assert len(client.scheduler_info()["workers"]) == 2
    # Nothing half-written: every output is complete (checksummed), no temporary is left.
    assert lbssd._native.read_codes(str(big_codes)).shape == (len(V), 4)
    for p in out.rglob("*.codes"):
        lbssd._native.read_codes(str(p))
    for p in out.rglob("*.map"):
        m = read_map(p)
        assert m.shape == (len(Vt),) and m.min() >= 0
    assert len(list(out.rglob("*.map"))) == 4
    assert no_temporaries(out) == []


def test_an_ivf_index_past_the_flat_limit(tmp_path, model_file):
    src, out = tmp_path / "scans", tmp_path / "out"
    meshes = collection(src, n=4, broken=False)
    with batch.local_cluster(2) as cluster:
        r = batch.run(src, model_file, out, address=cluster.scheduler_address, flat_limit=100)
    assert r.index_kind == "ivf" and r.index_codes == sum(len(v) for v, _ in meshes.values())
    index = faiss.read_index_binary(str(out / "codes.faiss"))
    assert index.ntotal == r.index_codes
    D, _ = index.search(lbssd._native.read_codes(str(out / "scan00.off.codes"))[:5], 1)
    assert (D[:, 0] == 0).all()


def test_cli_shards_do_the_same_work_for_a_slurm_array(tmp_path, model_file):
    exe = os.environ.get("LBSSD_BIN")
    if not exe or not os.path.exists(exe):
        pytest.skip("LBSSD_BIN (the lbssd binary) not set; tests/run.sh sets it")
    src, out = tmp_path / "scans", tmp_path / "out"
    meshes = collection(src, n=5, broken=False)
    (src / "list.txt").write_text("# manifest\n" + "\n".join(sorted(meshes)) + "\n")
    for i in range(2):
        p = subprocess.run(
            [exe, "collection", str(src / "list.txt"), "--model", str(model_file), "-o", str(out), "--shard", f"{i}/2"],
            capture_output=True, text=True,
        )
        assert p.returncode == 0, p.stderr
        assert f"shard {i}/2: {3 - i}" in p.stdout
    # Python finds all of them done and only builds the index.
    r = batch.run(src / "list.txt", model_file, out, workers=2)
    assert r.done == [] and sorted(r.skipped) == sorted(meshes)
    model = lbssd.Model.load(model_file)
    V, F = meshes["sub/scan01.off"]
    evals, evecs = lbssd.spectrum(V, F, k=K, threads=1)
    np.testing.assert_array_equal(lbssd._native.read_codes(str(out / "sub/scan01.off.codes")), model.encode(evals, evecs))
    bad = subprocess.run([exe, "collection", str(src), "--model", str(model_file), "-o", str(out), "--shard", "2/2"], capture_output=True, text=True)
    assert bad.returncode == 2 and "expected i/n with 0 <= i < n" in bad.stderr
    # With a template: Python adds the maps to the CLI's codes (every mesh redone), the CLI's
    # shards write the same map files into another folder, byte for byte.
    template = tmp_path / "template.off"
    Vt, Ft = bumpy_torus()
    write_off(template, Vt, Ft)
    r = batch.run(src / "list.txt", model_file, out, workers=2, template=template, index=False)
    assert sorted(r.done) == sorted(meshes)
    out_cli = tmp_path / "out-cli"
    for i in range(2):
        p = subprocess.run(
            [exe, "collection", str(src / "list.txt"), "--model", str(model_file), "-o", str(out_cli),
             "--shard", f"{i}/2", "--template", str(template)],
            capture_output=True, text=True,
        )
        assert p.returncode == 0, p.stderr
        assert f"template: {template} ({len(Vt)} vertices, {K_MAP} eigenpairs)" in p.stdout
    for name in meshes:
        for ext in (".map", ".codes"):
            assert (out / (name + ext)).read_bytes() == (out_cli / (name + ext)).read_bytes(), name + ext
