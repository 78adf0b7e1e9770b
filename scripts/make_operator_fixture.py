#!/usr/bin/env python3
"""Regenerate the libigl operator fixtures used by trainer/tests/operators.rs.

Writes, into trainer/tests/fixtures/:
  operator_grid.off, operator_torus.off          two small jittered meshes (deterministic seeds)
  operator_grid_libigl.txt, operator_torus_libigl.txt
      the cotangent stiffness and barycentric mass libigl computes for them.

Usage (creates its own venv; needs network access to PyPI the first time):
    python3 scripts/make_operator_fixture.py

The reference is libigl's Python bindings: L = -igl.cotmatrix(V, F) (libigl's matrix is negative
semi-definite, lbssd's is positive semi-definite, hence the minus) and
M = igl.massmatrix(V, F, igl.MASSMATRIX_TYPE_BARYCENTRIC). Both are exact formulas (no intrinsic
Delaunay flips), so lbssd must agree to rounding. The meshes are deliberately irregular: jitter
creates obtuse angles, i.e. negative cotangent weights, and the grid has a boundary.
"""
import os
import subprocess
import sys

VENV = "/tmp/lbssd-fixture-venv"
PACKAGES = ["libigl==2.6.3", "numpy", "scipy"]

if sys.prefix != VENV:
    if not os.path.exists(os.path.join(VENV, "bin", "python")):
        subprocess.check_call([sys.executable, "-m", "venv", VENV])
        subprocess.check_call([os.path.join(VENV, "bin", "pip"), "install", "-q", *PACKAGES])
    os.execv(os.path.join(VENV, "bin", "python"), [os.path.join(VENV, "bin", "python"), *sys.argv])

import importlib.metadata as md  # noqa: E402

import igl  # noqa: E402
import numpy as np  # noqa: E402
import scipy.sparse as sp  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
OUT = os.path.join(ROOT, "trainer", "tests", "fixtures")


def grid(nx, ny, seed):
    """(nx+1)(ny+1) vertices on [0, nx] x [0, ny], jittered in x, y by up to 0.35 and bumped in z."""
    rng = np.random.default_rng(seed)
    v = []
    for j in range(ny + 1):
        for i in range(nx + 1):
            v.append([float(i), float(j), 0.0])
    v = np.array(v)
    v[:, :2] += rng.uniform(-0.35, 0.35, size=(len(v), 2))
    v[:, 2] = 0.3 * np.sin(v[:, 0]) * np.cos(0.7 * v[:, 1]) + rng.uniform(-0.1, 0.1, len(v))
    f = []
    for j in range(ny):
        for i in range(nx):
            a, b = j * (nx + 1) + i, j * (nx + 1) + i + 1
            c, d = b + nx + 1, a + nx + 1
            # Alternate the diagonal so both orientations of split occur.
            if (i + j) % 2 == 0:
                f += [[a, b, c], [a, c, d]]
            else:
                f += [[a, b, d], [b, c, d]]
    return v, np.array(f, dtype=np.int64)


def torus(nu, nv, seed):
    """nu*nv vertices on a torus (R = 2, r = 0.7), angles and radii jittered."""
    rng = np.random.default_rng(seed)
    v = []
    for u in range(nu):
        for w in range(nv):
            phi = 2 * np.pi * (u + rng.uniform(-0.3, 0.3)) / nu
            th = 2 * np.pi * (w + rng.uniform(-0.3, 0.3)) / nv
            r = 0.7 * (1 + rng.uniform(-0.1, 0.1))
            rho = 2.0 + r * np.cos(th)
            v.append([rho * np.cos(phi), rho * np.sin(phi), r * np.sin(th)])
    f = []
    for u in range(nu):
        for w in range(nv):
            a = u * nv + w
            b = ((u + 1) % nu) * nv + w
            c = ((u + 1) % nu) * nv + (w + 1) % nv
            d = u * nv + (w + 1) % nv
            f += [[a, b, c], [a, c, d]]
    return np.array(v), np.array(f, dtype=np.int64)


def write(name, v, f, header):
    with open(os.path.join(OUT, name + ".off"), "w") as out:
        out.write("OFF\n")
        out.write(f"# {header}\n")
        out.write(f"{len(v)} {len(f)} 0\n")
        for p in v:
            out.write(" ".join(repr(float(x)) for x in p) + "\n")
        for t in f:
            out.write("3 " + " ".join(str(int(i)) for i in t) + "\n")
    L = -sp.csr_matrix(igl.cotmatrix(v, f))
    M = sp.csr_matrix(igl.massmatrix(v, f, igl.MASSMATRIX_TYPE_BARYCENTRIC))
    L = sp.triu(L).tocoo()
    with open(os.path.join(OUT, name + "_libigl.txt"), "w") as out:
        out.write(f"# Operators of {name}.off computed by libigl {md.version('libigl')} (Python bindings),\n")
        out.write(f"# numpy {md.version('numpy')}, scipy {md.version('scipy')}, Python {sys.version.split()[0]}.\n")
        out.write("# Produced by: python3 scripts/make_operator_fixture.py\n")
        out.write("# L = -igl.cotmatrix(V, F) (PSD sign), M = igl.massmatrix(V, F, MASSMATRIX_TYPE_BARYCENTRIC).\n")
        out.write("# Mesh in its own units (no unit-area scaling).\n")
        out.write("# Lines: 'L i j value' for every nonzero with i <= j (L is symmetric); 'M i value' for the mass diagonal.\n")
        for i, j, x in sorted(zip(L.row, L.col, L.data)):
            if x != 0.0:
                out.write(f"L {int(i)} {int(j)} {float(x)!r}\n")
        for i, x in enumerate(M.diagonal()):
            out.write(f"M {int(i)} {float(x)!r}\n")


os.makedirs(OUT, exist_ok=True)
v, f = grid(8, 6, seed=20261212)
write("operator_grid", v, f, "jittered 8x6 grid with boundary, seed 20261212, scripts/make_operator_fixture.py")
v, f = torus(10, 6, seed=7)
write("operator_torus", v, f, "jittered 10x6 torus, seed 7, scripts/make_operator_fixture.py")
print("wrote fixtures to", OUT)
