"""Shared fixtures: procedural meshes made with NumPy (icospheres, tori), written as OFF files
when a test needs files, and the SCAPE/TOSCA data root when it exists."""

import os
import pathlib

import numpy as np
import pytest


def icosphere(subdivisions: int, radius: float = 1.0):
    """A unit icosphere: 10·4^s + 2 vertices, outward-oriented faces."""
    t = (1 + 5**0.5) / 2
    v = [(-1, t, 0), (1, t, 0), (-1, -t, 0), (1, -t, 0), (0, -1, t), (0, 1, t),
         (0, -1, -t), (0, 1, -t), (t, 0, -1), (t, 0, 1), (-t, 0, -1), (-t, 0, 1)]
    f = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4),
         (11, 10, 2), (10, 7, 6), (7, 1, 8), (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8),
         (3, 8, 9), (4, 9, 5), (2, 4, 11), (6, 2, 10), (8, 6, 7), (9, 8, 1)]
    verts = [np.array(p, float) / np.linalg.norm(p) for p in v]
    faces = list(f)
    for _ in range(subdivisions):
        mid = {}

        def m(a, b):
            key = (min(a, b), max(a, b))
            if key not in mid:
                p = verts[a] + verts[b]
                verts.append(p / np.linalg.norm(p))
                mid[key] = len(verts) - 1
            return mid[key]

        nf = []
        for a, b, c in faces:
            ab, bc, ca = m(a, b), m(b, c), m(c, a)
            nf += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
        faces = nf
    return radius * np.array(verts), np.array(faces, dtype=np.int64)


def torus(n_major: int, n_minor: int, major: float = 1.0, minor: float = 0.35, wobble: float = 0.0):
    """A torus grid with n_major·n_minor vertices; `wobble` bends it (a near-isometric pose)."""
    i, j = np.meshgrid(np.arange(n_major), np.arange(n_minor), indexing="ij")
    u, w = 2 * np.pi * i / n_major, 2 * np.pi * j / n_minor
    r = major + minor * np.cos(w)
    V = np.stack([r * np.cos(u), r * np.sin(u), minor * np.sin(w) + wobble * np.sin(2 * u)], -1)
    V = V.reshape(-1, 3)
    idx = lambda a, b: (a % n_major) * n_minor + (b % n_minor)
    F = []
    for a in range(n_major):
        for b in range(n_minor):
            F.append((idx(a, b), idx(a + 1, b), idx(a + 1, b + 1)))
            F.append((idx(a, b), idx(a + 1, b + 1), idx(a, b + 1)))
    return V, np.array(F, dtype=np.int64)


def write_off(path, V, F):
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w") as f:
        f.write(f"OFF\n{len(V)} {len(F)} 0\n")
        for p in V:
            f.write(f"{float(p[0])!r} {float(p[1])!r} {float(p[2])!r}\n")
        for t in F:
            f.write(f"3 {t[0]} {t[1]} {t[2]}\n")


@pytest.fixture(scope="session")
def sphere():
    return icosphere(3)


@pytest.fixture(scope="session")
def sphere_spectrum(sphere):
    import lbssd

    V, F = sphere
    return lbssd.spectrum(V, F, k=40, threads=1)


@pytest.fixture(scope="session")
def data_root():
    env = os.environ.get("LBSSD_DATA")
    if env and os.path.isdir(env):
        return pathlib.Path(env)
    here = pathlib.Path(__file__).resolve().parents[2] / ".." / "shared" / "data"
    if here.is_dir():
        return here
    pytest.skip("SCAPE/TOSCA data not found ($LBSSD_DATA or ../shared/data)")
