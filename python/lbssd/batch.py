"""A scan collection on a Dask cluster: spectrum → codes (→ the map from a template) for every
mesh, one FAISS binary index.

Each mesh is one Dask task running the same per-mesh job as ``lbssd collection``
(``lbssd_trainer::evaluation::collection``): read, unit-area spectrum, codes from the batched
encoder, with ``template=`` the dense map template → mesh of ``lbssd correspond TEMPLATE MESH``
(``OUT/<entry>.map``: one line per template vertex, its image on the mesh, so ``V_mesh[map]`` is
the scan in the template's vertex order), outputs ``OUT/<entry>.codes`` (and ``OUT/<entry>.spec``
with ``spec=True``) committed atomically. The template's spectrum is computed once, by the
client, before any task is sent (a bad template fails there); it is broadcast to the workers,
which each build the template's codes from it once per process. So a run is

- **resumable**: meshes whose outputs exist are skipped (checked before submitting, and again
  by the task); a collection half-done by Slurm array jobs (``lbssd collection --shard i/n``) is
  finished by this and the other way round;
- **robust**: a mesh that fails (unreadable, not a manifold the solver can handle, …) is recorded
  in ``OUT/<entry>.error`` and in the report, and the run goes on; a worker that dies mid-mesh
  (killed, out of memory) is replaced by its nanny and Dask runs that mesh again elsewhere; a
  killed writer leaves only a hidden temporary file, removed at the end of the run;
- **one index**: all codes go into ``OUT/codes.faiss`` (``faiss.IndexBinaryFlat`` up to
  ``flat_limit`` codes, ``faiss.IndexBinaryIVF`` beyond), with ``OUT/codes.meshes.tsv`` mapping
  index ids to (mesh, vertex): rows ``entry<TAB>first_id<TAB>count`` in id order.

Why Dask (``docs/python.md``): pure-Python wheels (a ``pip install`` of a few MB next to Ray's
hundreds), a scheduler that reschedules the tasks of a dead worker by itself, ``dask-jobqueue``
for Slurm/PBS clusters, and TLS with mutual certificate authentication built in
(``distributed.security.Security``).

Security: a cluster this module starts itself (``address=None``) listens on 127.0.0.1 only,
scheduler and workers, with no dashboard. Dask workers run whatever the scheduler sends them:
a multi-machine cluster must use ``tls://`` addresses with certificates for scheduler, workers
and client (``docs/python.md`` shows how); pass the client's ``Security`` as ``security=``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tempfile
import time
import uuid
from dataclasses import asdict, dataclass, field
from typing import Any, Dict, List, Optional, Tuple

import numpy as np

from . import _native

#: Codes above which the index is an IVF instead of a flat index (about a million, where a
#: flat search of one query costs milliseconds).
FLAT_LIMIT = 1_000_000

INDEX_NAME = "codes.faiss"
MESHES_NAME = "codes.meshes.tsv"
FAILURES_NAME = "failures.tsv"
REPORT_NAME = "collection.json"


@dataclass
class Report:
    """What :func:`run` did."""

    #: Meshes in the collection (or in this shard).
    meshes: int = 0
    #: Processed in this run.
    done: List[str] = field(default_factory=list)
    #: Done before (outputs existed).
    skipped: List[str] = field(default_factory=list)
    #: ``(entry, message)`` of every mesh that failed.
    failed: List[Tuple[str, str]] = field(default_factory=list)
    #: Sum of the processed meshes' vertices.
    vertices: int = 0
    #: Sum over processed meshes of their spectrum / template map / whole-job seconds (worker
    #: time).
    spectrum_seconds: float = 0.0
    map_seconds: float = 0.0
    mesh_seconds: float = 0.0
    #: The template mesh, its vertices and the client's seconds preparing it (spectrum, codes).
    template: Optional[str] = None
    template_vertices: int = 0
    template_seconds: float = 0.0
    #: Wall time of the processing (submission to last result), seconds.
    wall_seconds: float = 0.0
    #: The scheduler's address.
    scheduler: str = ""
    #: Worker addresses at the start.
    workers: List[str] = field(default_factory=list)
    #: Hidden temporary files of killed writers removed at the end.
    stale_temporaries: int = 0
    #: The index file and its kind (``flat`` or ``ivf``), if one was written.
    index: Optional[str] = None
    index_kind: Optional[str] = None
    index_codes: int = 0

    @property
    def meshes_per_minute(self) -> float:
        """Processed meshes per minute of wall time."""
        return 60.0 * len(self.done) / self.wall_seconds if self.wall_seconds > 0 else 0.0


_MODELS: Dict[str, Any] = {}


def _model(path: str):
    """The worker's copy of a model, loaded once per process."""
    m = _MODELS.get(path)
    if m is None:
        m = _MODELS[path] = _native.Model.load(path)
    return m


_TEMPLATES: Dict[Tuple[str, str, bool, str], Any] = {}


def _template(path: str, model: str, orientation: bool, token: str, spectrum):
    """The worker's copy of the run's template (identified by ``token``), built once per process
    from the spectrum the client computed; only the latest run's template is kept."""
    key = (path, model, orientation, token)
    t = _TEMPLATES.get(key)
    if t is None:
        _TEMPLATES.clear()
        # Copies: Dask hands deserialised arrays over in place, possibly misaligned.
        evals, evecs = (np.array(a, dtype=np.float64, order="K", copy=True) for a in spectrum)
        t = _TEMPLATES[key] = _native.Template.with_spectrum(
            path, _model(model), evals, evecs, orientation
        )
    return t


def _process(root: str, entry: str, out: str, model: str, spec: bool, k, threads: int,
             template=None):
    """One mesh, on a worker: ``(entry, status, vertices, spectrum_s, map_s, seconds, message)``.
    ``template``: ``None`` or ``(path, orientation, token, (evals, evecs))``."""
    t = None
    if template is not None:
        path, orientation, token, spectrum = template
        t = _template(path, model, orientation, token, spectrum)
    status, vertices, spectrum_s, map_s, seconds, message = _native.process_mesh(
        os.path.join(root, entry), out, entry, _model(model), spec, k, threads, t
    )
    return entry, status, vertices, spectrum_s, map_s, seconds, message


def _replace_atomic(path: str, write) -> None:
    """``write(tmp)`` fills a hidden temporary file next to ``path``, which is synced and then
    renamed over ``path``; on any error the temporary file is removed and ``path`` untouched."""
    d = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(prefix="." + os.path.basename(path) + ".", suffix=".tmp", dir=d)
    os.close(fd)
    try:
        write(tmp)
        with open(tmp, "rb") as f:
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def _write_atomic(path: str, text: str) -> None:
    def write(tmp):
        with open(tmp, "w", encoding="utf-8") as f:
            f.write(text)

    _replace_atomic(path, write)


def local_cluster(workers: int = 2, threads: int = 1, **kwargs):
    """A ``distributed.LocalCluster`` of ``workers`` processes with ``threads`` threads each,
    scheduler and workers on **127.0.0.1 only**, no dashboard."""
    from distributed import LocalCluster

    opts = dict(
        n_workers=workers,
        threads_per_worker=threads,
        processes=True,
        host="127.0.0.1",
        dashboard_address=None,
    )
    opts.update(kwargs)
    return LocalCluster(**opts)


def entries(source: str, shard: Optional[str] = None) -> Tuple[str, List[str]]:
    """``(root, entries)`` of a folder or manifest (``docs/python.md``), restricted to ``shard``
    (``"i/n"``: the entries at positions ``j`` with ``j % n == i``). Raises
    :class:`lbssd.DatasetError` for a bad manifest line, :class:`lbssd.FileError`."""
    root, names = _native.collection_entries(os.fspath(source))
    if shard is not None:
        i, n = _native.parse_shard(shard)
        names = [e for j, e in enumerate(names) if j % n == i]
    return os.fspath(root), names


def _complete(out: str, entry: str, spec: bool, template: bool) -> bool:
    codes, spec_path, _, map_path = _native.collection_outputs(out, entry)
    return (
        os.path.isfile(codes)
        and (not spec or os.path.isfile(spec_path))
        and (not template or os.path.isfile(map_path))
    )


def run(
    source,
    model,
    out,
    *,
    address=None,
    workers: int = 2,
    security=None,
    shard: Optional[str] = None,
    spec: bool = False,
    k: Optional[int] = None,
    threads: int = 1,
    template=None,
    orientation: bool = True,
    index: bool = True,
    flat_limit: int = FLAT_LIMIT,
    on_result=None,
) -> Report:
    """Process the collection ``source`` (a folder or a manifest) with the model file ``model``
    into the folder ``out``.

    ``address``: a Dask scheduler address (``tcp://…``, ``tls://…``), a
    ``distributed.Client``, or ``None`` to start a :func:`local_cluster` of ``workers``
    processes for this run. Model and meshes are read by the workers: on several machines they
    must see the same paths (a shared file system). ``threads``: cores of each mesh's
    eigensolver and encoder (give each worker that many threads' worth of cores).
    ``on_result(entry, status)`` is called in the client as results arrive.

    ``template``: a mesh file; every mesh also gets ``out/<entry>.map``, the map template → mesh
    of ``lbssd correspond TEMPLATE MESH`` (byte for byte what ``lbssd collection --template``
    writes). Its spectrum (``max(k, s, 120)`` eigenpairs, like every mesh's then) is computed
    here, in the client, with ``threads`` threads; a template that cannot be read, solved or
    (with ``orientation``) is not consistently oriented raises before any work is sent.
    ``orientation=False``: maps without the orientation cue (meshes whose faces are not
    consistently oriented; with the cue such a mesh is a recorded failure).

    Returns a :class:`Report`; writes ``out/collection.json`` (the report),
    ``out/failures.tsv`` (``entry<TAB>message``, empty when none failed) and, with ``index``,
    the FAISS index of all the collection's codes (:func:`build_index`).
    """
    from distributed import Client, as_completed

    source, model, out = os.fspath(source), os.path.abspath(os.fspath(model)), os.path.abspath(os.fspath(out))
    model_obj = _native.Model.load(model)  # a bad model fails here, before any work is sent
    root, names = entries(source, shard)
    root = os.path.abspath(root)
    report = Report(meshes=len(names))
    tmpl = None
    if template is not None:
        template = os.path.abspath(os.fspath(template))
        t0 = time.perf_counter()
        tmpl = _native.Template.load(template, model_obj, orientation, k, threads)
        report.template_seconds = time.perf_counter() - t0
        report.template, report.template_vertices = template, tmpl.vertices
    os.makedirs(out, exist_ok=True)
    todo = []
    for e in names:
        if _complete(out, e, spec, tmpl is not None):
            report.skipped.append(e)
        else:
            todo.append(e)

    own_cluster = None
    if address is None:
        own_cluster = local_cluster(workers)
        client = Client(own_cluster)
    elif isinstance(address, Client):
        client = address
    else:
        client = Client(address, security=security)
    try:
        report.scheduler = client.scheduler.address
        report.workers = sorted(client.scheduler_info()["workers"])
        t0 = time.perf_counter()
        tspec = None
        if tmpl is not None and todo:
            # Sent once to every worker (not once per task); a worker that joins later fetches
            # it from another one.
            spectrum = client.scatter(list(tmpl.spectrum()), broadcast=True, hash=False)
            tspec = (template, orientation, uuid.uuid4().hex, spectrum)
        futures = [
            client.submit(
                _process, root, e, out, model, spec, k, threads, tspec,
                key=f"lbssd-mesh-{e}", pure=False,
            )
            for e in todo
        ]
        for fut in as_completed(futures):
            try:
                entry, status, vertices, spectrum_s, map_s, seconds, message = fut.result()
            except Exception as exc:  # the task itself failed (a worker died too often, …)
                entry = str(fut.key)[len("lbssd-mesh-"):]
                status, message = "failed", f"{entry}: {type(exc).__name__}: {exc}"
                vertices = spectrum_s = map_s = seconds = 0
            if status == "done":
                report.done.append(entry)
                report.vertices += vertices
                report.spectrum_seconds += spectrum_s
                report.map_seconds += map_s
                report.mesh_seconds += seconds
            elif status == "skipped":
                report.skipped.append(entry)
            else:
                report.failed.append((entry, message))
            if on_result is not None:
                on_result(entry, status)
        report.wall_seconds = time.perf_counter() - t0
    finally:
        if address is None or not isinstance(address, Client):
            client.close()
        if own_cluster is not None:
            own_cluster.close()
    # Every writer of this run has finished or died: what is left over is stale.
    report.stale_temporaries = _native.remove_stale_temporaries(out)
    report.failed.sort()
    _write_atomic(
        os.path.join(out, FAILURES_NAME),
        "".join(f"{e}\t{m.replace(chr(10), ' ')}\n" for e, m in report.failed),
    )
    if index:
        path, kind, n = build_index(source, out, shard=shard, flat_limit=flat_limit)
        report.index, report.index_kind, report.index_codes = path, kind, n
    _write_atomic(os.path.join(out, REPORT_NAME), json.dumps(asdict(report), indent=1) + "\n")
    return report


def build_index(
    source,
    out,
    *,
    shard: Optional[str] = None,
    flat_limit: int = FLAT_LIMIT,
    nprobe: int = 16,
) -> Tuple[Optional[str], Optional[str], int]:
    """All codes of the collection's processed meshes in one FAISS binary index,
    ``out/codes.faiss``, and ``out/codes.meshes.tsv`` (``entry<TAB>first_id<TAB>count``, id
    order; meshes without codes are left out). Up to ``flat_limit`` codes:
    ``IndexBinaryFlat`` (exact); beyond: ``IndexBinaryIVF`` with ``4·sqrt(n)`` lists trained on
    a sample spread over the meshes (``nprobe`` lists searched). Both files are written
    atomically. Returns ``(index path, "flat"|"ivf", codes)``, or ``(None, None, 0)`` when no
    mesh has codes.
    """
    import faiss

    _, names = entries(source, shard)
    out = os.fspath(out)
    present = []
    for e in names:
        codes_path = _native.collection_outputs(out, e)[0]
        if os.path.isfile(codes_path):
            present.append((e, codes_path))
    if not present:
        return None, None, 0
    counts = []
    bits = None
    for e, p in present:
        c = _native.read_codes(p)
        if bits is None:
            bits = 8 * c.shape[1]
        elif 8 * c.shape[1] != bits:
            from ._errors import CodesError

            raise CodesError(f"{p}: {8 * c.shape[1]}-bit codes, the others are {bits}-bit")
        counts.append(c.shape[0])
    total = int(sum(counts))
    if total <= flat_limit:
        kind = "flat"
        idx = faiss.IndexBinaryFlat(bits)
    else:
        kind = "ivf"
        nlist = max(1, int(4 * math.sqrt(total)))
        quantizer = faiss.IndexBinaryFlat(bits)
        idx = faiss.IndexBinaryIVF(quantizer, bits, nlist)
        want = min(total, 64 * nlist)
        rng = np.random.default_rng(0)
        sample = []
        per_mesh = max(1, want // len(present))
        for (e, p), n in zip(present, counts):
            c = _native.read_codes(p)
            take = rng.choice(n, size=min(n, per_mesh), replace=False)
            sample.append(c[np.sort(take)])
        idx.train(np.ascontiguousarray(np.concatenate(sample)))
        idx.nprobe = nprobe
    rows = []
    first = 0
    for (e, p), n in zip(present, counts):
        idx.add(_native.read_codes(p))
        rows.append(f"{e}\t{first}\t{n}\n")
        first += n
    path = os.path.join(out, INDEX_NAME)
    _replace_atomic(path, lambda tmp: faiss.write_index_binary(idx, tmp))
    _write_atomic(os.path.join(out, MESHES_NAME), "".join(rows))
    return path, kind, total


def lookup(out, ids) -> List[Tuple[str, int]]:
    """``(entry, vertex)`` of index ids (as ``index.search`` returns them) from
    ``out/codes.meshes.tsv``; ``-1`` (no result) gives ``("", -1)``."""
    starts, names = [], []
    with open(os.path.join(os.fspath(out), MESHES_NAME), encoding="utf-8") as f:
        for line in f:
            e, first, _n = line.rstrip("\n").split("\t")
            names.append(e)
            starts.append(int(first))
    starts_a = np.asarray(starts)
    result = []
    for i in np.asarray(ids).ravel():
        if i < 0:
            result.append(("", -1))
            continue
        j = int(np.searchsorted(starts_a, i, side="right") - 1)
        result.append((names[j], int(i - starts_a[j])))
    return result


def main(argv=None) -> int:
    """``python -m lbssd.batch`` / ``lbssd-batch``: see ``--help``."""
    p = argparse.ArgumentParser(
        prog="lbssd-batch",
        description="Spectrum and codes of every mesh of a collection on a Dask cluster, "
        "then one FAISS binary index of all codes.",
    )
    p.add_argument("source", help="a folder of meshes or a manifest (one mesh path per line)")
    p.add_argument("--model", required=True, help="the .lbssd model file")
    p.add_argument("-o", "--output", required=True, help="output folder")
    p.add_argument("--address", help="Dask scheduler address (default: a local cluster on 127.0.0.1)")
    p.add_argument("--workers", type=int, default=2, help="workers of the local cluster (default 2)")
    p.add_argument("--shard", help="only shard i/n of the collection (0-based)")
    p.add_argument("--spec", action="store_true", help="also write each mesh's .spec")
    p.add_argument("-k", type=int, help="eigenpairs per mesh (default: the model's)")
    p.add_argument("--threads", type=int, default=1, help="threads per mesh (default 1)")
    p.add_argument("--template", help="also map this mesh onto every mesh (OUT/<entry>.map)")
    p.add_argument("--no-orientation", action="store_true",
                   help="with --template: maps without the orientation cue")
    p.add_argument("--no-index", action="store_true", help="do not build the FAISS index")
    p.add_argument("--index-only", action="store_true", help="only (re)build the index from existing codes")
    p.add_argument("--flat-limit", type=int, default=FLAT_LIMIT, help="codes above which the index is IVF")
    a = p.parse_args(argv)
    from ._errors import LbssdError

    try:
        if a.index_only:
            path, kind, n = build_index(a.source, a.output, shard=a.shard, flat_limit=a.flat_limit)
            print(f"index: {path} ({kind}, {n} codes)")
            return 0
        r = run(
            a.source,
            a.model,
            a.output,
            address=a.address,
            workers=a.workers,
            shard=a.shard,
            spec=a.spec,
            k=a.k,
            threads=a.threads,
            template=a.template,
            orientation=not a.no_orientation,
            index=not a.no_index,
            flat_limit=a.flat_limit,
            on_result=lambda e, s: print(f"{s} {e}", flush=True),
        )
    except LbssdError as e:
        print(f"lbssd-batch: error: {e}", file=sys.stderr)
        return 1
    for e, m in r.failed:
        print(f"lbssd-batch: error: {m}", file=sys.stderr)
    print(
        f"collection: {len(r.done)} done, {len(r.skipped)} skipped (done before), "
        f"{len(r.failed)} failed; {r.meshes_per_minute:.1f} meshes/min on {len(r.workers)} workers"
    )
    if r.index:
        print(f"index: {r.index} ({r.index_kind}, {r.index_codes} codes)")
    return 1 if r.failed else 0


if __name__ == "__main__":
    sys.exit(main())
