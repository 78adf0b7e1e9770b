#!/usr/bin/env python3
"""Compare lbssd's heat-method geodesics with an exact method and with potpourri3d's heat method.

Usage: validate_geodesics.py MESH.off OURS.npy SOURCE [SOURCE ...]
OURS.npy is what `lbssd geodesics MESH -s SOURCE ... -o OURS.npy` wrote (#V × #sources).
Exact distances: pygeodesic (exact MMP algorithm). Reference heat method: potpourri3d.
Errors are reported relative to the largest exact distance from each source (a lower bound
of the geodesic diameter), as max and mean over all vertices.
"""
import sys

import numpy as np
import potpourri3d as pp3d
import pygeodesic.geodesic as geodesic


def read_off(path):
    with open(path) as f:
        tokens = f.read().split()
    assert tokens[0] == "OFF"
    nv, nf = int(tokens[1]), int(tokens[2])
    pos = 4
    v = np.array(tokens[pos : pos + 3 * nv], dtype=float).reshape(nv, 3)
    pos += 3 * nv
    f = np.array(tokens[pos : pos + 4 * nf], dtype=np.int64).reshape(nf, 4)[:, 1:]
    return v, f


def main():
    mesh, ours_path, *srcs = sys.argv[1:]
    sources = [int(s) for s in srcs]
    v, f = read_off(mesh)
    ours = np.load(ours_path)
    exact_solver = geodesic.PyGeodesicAlgorithmExact(v, f.astype(np.int32))
    heat_solver = pp3d.MeshHeatMethodDistanceSolver(v, f)
    for j, s in enumerate(sources):
        exact, _ = exact_solver.geodesicDistances(np.array([s], dtype=np.int32), None)
        pp = heat_solver.compute_distance(s)
        scale = np.max(exact)
        e_ours = np.abs(ours[:, j] - exact) / scale
        e_pp = np.abs(pp - exact) / scale
        e_vs = np.abs(ours[:, j] - pp) / scale
        print(
            "source %d: max exact %.4f | lbssd vs exact: max %.2e mean %.2e | "
            "potpourri3d vs exact: max %.2e mean %.2e | lbssd vs potpourri3d: max %.2e"
            % (s, scale, e_ours.max(), e_ours.mean(), e_pp.max(), e_pp.mean(), e_vs.max())
        )


if __name__ == "__main__":
    main()
