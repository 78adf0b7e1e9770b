"""The measurements of scripts/bench_python.sh (see there); prints Markdown tables."""

import argparse
import json
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

import lbssd
import lbssd.batch as batch

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "python", "tests"))
from conftest import torus, write_off  # noqa: E402

SCIPY = r"""
import sys, time, numpy as np, scipy.sparse as sp, scipy.sparse.linalg as sla
z = np.load(sys.argv[1])
n = int(z["n"])
L = sp.csc_array((z["data"], z["indices"], z["indptr"]), shape=(n, n))
M = sp.diags_array(z["mass"]).tocsc()
t = time.perf_counter()
w = sla.eigsh(L, k=int(sys.argv[2]), M=M, sigma=-0.01, which="LM")[0]
print(time.perf_counter() - t)
np.save(sys.argv[3], np.sort(w))
"""


def load():
    return os.getloadavg()[0]


def med(xs):
    return statistics.median(xs)


def bench_spectrum(exe, mesh, k, threads, repeats, tmp):
    V, F = lbssd.read_mesh(mesh)
    parts, _ = lbssd._native.operators(V, F, True)
    data, indices, indptr, mass = parts
    npz = os.path.join(tmp, "ops.npz")
    np.savez(npz, data=data, indices=indices, indptr=indptr, mass=mass, n=len(V))
    script = os.path.join(tmp, "eigsh.py")
    with open(script, "w") as f:
        f.write(SCIPY)
    rows = []
    for t in threads:
        cli_wall, cli_eig, py_wall, sc = [], [], [], []
        loads = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            p = subprocess.run([exe, "spectrum", mesh, "-k", str(k), "--threads", str(t), "-o", os.path.join(tmp, "x.spec")],
                               capture_output=True, text=True, check=True)
            cli_wall.append(time.perf_counter() - t0)
            ops = float(re.search(r"operators: ([0-9.]+) s", p.stdout).group(1))
            eig = float(re.search(r"eigenpairs: \d+ in ([0-9.]+) s", p.stdout).group(1))
            cli_eig.append(ops + eig)
            t0 = time.perf_counter()
            evals, _ = lbssd.spectrum(V, F, k=k, threads=t)
            py_wall.append(time.perf_counter() - t0)
            env = dict(os.environ, OPENBLAS_NUM_THREADS=str(t), OMP_NUM_THREADS=str(t))
            out = subprocess.run([sys.executable, script, npz, str(k), os.path.join(tmp, "w.npy")],
                                 capture_output=True, text=True, check=True, env=env)
            sc.append(float(out.stdout.strip()))
            loads.append(load())
        ref = np.load(os.path.join(tmp, "w.npy"))
        diff = float(np.max(np.abs(evals[1:] - ref[1:]) / np.abs(ref[1:])))
        rows.append((t, med(py_wall), min(py_wall), max(py_wall), med(cli_wall), med(cli_eig), med(sc), diff, max(loads)))
    print(f"\n### Spectrum, {os.path.basename(mesh)} ({len(V):,} vertices), k = {k}\n")
    print("| threads | lbssd.spectrum (s), median [range] | `lbssd spectrum` wall (s) | its operators + eigenpairs (s) | Python / CLI wall | scipy eigsh (s) | Python / scipy | max rel. λ diff | load |")
    print("|---|---|---|---|---|---|---|---|---|")
    for t, pw, lo, hi, cw, ce, s, d, l in rows:
        print(f"| {t} | {pw:.2f} [{lo:.2f}–{hi:.2f}] | {cw:.2f} | {ce:.2f} | **{pw / cw:.2f}** | {s:.2f} | **{pw / s:.2f}** | {d:.1e} | {l:.1f} |")


def bench_match(repeats):
    import faiss

    faiss.omp_set_num_threads(1)
    rng = np.random.default_rng(7)
    print("\n### Matching, one thread (uniform random codes; lbssd.match vs faiss.IndexBinaryFlat)\n")
    print("| n × n | bits | k | lbssd.match (s), best | FAISS (s), best | FAISS / lbssd | same distances | load |")
    print("|---|---|---|---|---|---|---|---|")
    for n in (10_000, 50_000):
        for bits in (32, 64):
            a = rng.integers(0, 256, (n, bits // 8), dtype=np.uint8)
            b = rng.integers(0, 256, (n, bits // 8), dtype=np.uint8)
            index = faiss.IndexBinaryFlat(bits)
            index.add(b)
            for k in (1, 10):
                ours, theirs = [], []
                for _ in range(repeats):
                    t0 = time.perf_counter()
                    _, d = lbssd.match(a, b, k=k, threads=1)
                    ours.append(time.perf_counter() - t0)
                    t0 = time.perf_counter()
                    D, _ = index.search(a, k)
                    theirs.append(time.perf_counter() - t0)
                same = np.array_equal(d.reshape(D.shape), D)
                print(f"| {n // 1000}k × {n // 1000}k | {bits} | {k} | {min(ours):.4f} | {min(theirs):.4f} | **{min(theirs) / min(ours):.1f}×** | {'yes' if same else 'NO'} | {load():.1f} |")


def bench_collection(meshes, repeats, tmp):
    """Both modes of the per-mesh job, spectrum + codes and spectrum + codes + the template
    map, on 1 and 2 workers; worker CPU seconds per mesh as the load-independent figure."""
    from distributed import Client

    src = os.path.join(tmp, "coll")
    for i in range(meshes):
        V, F = torus(125, 100, wobble=0.02 * i)  # 12,500 vertices
        write_off(os.path.join(src, f"scan{i:03d}.off"), V, F)
    template = os.path.join(tmp, "template.off")
    write_off(template, *torus(125, 100, wobble=0.05))
    model = os.path.join(tmp, "m.lbssd")
    lbssd.Model(lbssd._native.random_model(bits=64, eigenpairs=300, bases=150, lambda_max=3650.0)).save(model)
    modes = (("codes", None), ("codes + template map", template))
    runs = {(m, w): [] for m, _ in modes for w in (1, 2)}
    for r in range(repeats):
        for mode, tmpl in modes:
            for w in (1, 2):
                out = os.path.join(tmp, f"out-{w}-{r}-{len(mode)}")
                load0 = load()
                with batch.local_cluster(w) as cluster, Client(cluster) as client:
                    # CPU seconds of the worker processes (all their threads) over the run: the
                    # per-mesh cost whatever else the machine is doing.
                    cpu0 = sum(client.run(time.process_time).values())
                    rep = batch.run(src, model, out, address=client, index=True, template=tmpl)
                    cpu = sum(client.run(time.process_time).values()) - cpu0
                assert len(rep.done) == meshes and not rep.failed, rep.failed
                runs[(mode, w)].append((rep.meshes_per_minute, rep.mesh_seconds / meshes, rep.spectrum_seconds / meshes, rep.map_seconds / meshes, rep.wall_seconds, load0, load(), cpu / meshes, rep.template_seconds))
                shutil.rmtree(out)
    print(f"\n### Collection throughput: {meshes} meshes of 12,500 vertices, spectrum (300 pairs, 1 thread per mesh) + 64-bit codes (+ the map from a 12,500-vertex template), FAISS index\n")
    print("| job | workers | meshes/min, median [range] | worker wall s/mesh | of it spectrum | of it map | worker CPU s/mesh | template (client) s | wall (s) | load before → after |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for mode, _ in modes:
        for w in (1, 2):
            xs = runs[(mode, w)]
            mpm = [x[0] for x in xs]
            print(f"| {mode} | {w} | {med(mpm):.1f} [{min(mpm):.1f}–{max(mpm):.1f}] | {med([x[1] for x in xs]):.2f} | {med([x[2] for x in xs]):.2f} | {med([x[3] for x in xs]):.2f} | {med([x[7] for x in xs]):.2f} | {med([x[8] for x in xs]):.1f} | {med([x[4] for x in xs]):.1f} | {min(x[5] for x in xs):.1f} → {max(x[6] for x in xs):.1f} |")
    for mode, _ in modes:
        s = med([x[0] for x in runs[(mode, 2)]]) / med([x[0] for x in runs[(mode, 1)]])
        print(f"\nScaling 1 → 2 workers ({mode}): **{s:.2f}×**")
    return runs


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--lbssd", required=True)
    ap.add_argument("--only", choices=["spectrum", "match", "collection"])
    a = ap.parse_args()
    repeats = int(os.environ.get("BENCH_REPEATS", "3"))
    data = os.environ.get("LBSSD_DATA", os.path.join(os.path.dirname(__file__), "..", "..", "shared", "data"))
    with tempfile.TemporaryDirectory() as tmp:
        mesh = os.path.join(data, "scape", "Meshes", "mesh018.off")
        if not os.path.exists(mesh):
            mesh = os.path.join(tmp, "torus.off")
            write_off(mesh, *torus(125, 100, wobble=0.1))
        print(f"bench_python: {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, load {load():.1f}, lbssd {lbssd.__version__}")
        if a.only in (None, "spectrum"):
            bench_spectrum(a.lbssd, mesh, 300, (1, 2), repeats, tmp)
        if a.only in (None, "match"):
            bench_match(repeats)
        if a.only in (None, "collection"):
            bench_collection(int(os.environ.get("BENCH_MESHES", "8")), max(1, repeats - 1), tmp)


if __name__ == "__main__":
    main()
