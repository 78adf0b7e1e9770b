#!/usr/bin/env python3
"""Time scipy's eigsh on the L and M that `lbssd spectrum --npz` exported, and compare eigenvalues.

Usage: bench_spectrum.py OUT.npz [k] [sigma]
Prints one line: `scipy_seconds=<s> max_rel_diff=<d> lambda0_ours=<x> lambda0_scipy=<y>`.
The relative difference is taken over pairs 1..k-1 (λ0 ≈ 0, so its relative difference is
meaningless; its absolute values are printed instead).
"""
import sys
import time

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as sla


def main():
    path = sys.argv[1]
    k = int(sys.argv[2]) if len(sys.argv) > 2 else 300
    sigma = float(sys.argv[3]) if len(sys.argv) > 3 else -0.01
    z = np.load(path)
    n = int(z["L_shape"][0])
    L = sp.csc_matrix((z["L_data"], z["L_indices"], z["L_indptr"]), shape=(n, n))
    M = sp.diags(z["M_diag"]).tocsc()
    t = time.perf_counter()
    w = sla.eigsh(L, k, M, sigma=sigma, return_eigenvectors=True)[0]
    dt = time.perf_counter() - t
    w = np.sort(w)
    ours = np.asarray(z["eigenvalues"])[:k]
    rel = np.max(np.abs(w[1:] - ours[1:]) / np.abs(w[1:]))
    print(
        "scipy_seconds=%.3f max_rel_diff=%.3e lambda0_ours=%.2e lambda0_scipy=%.2e"
        % (dt, rel, ours[0], w[0])
    )


if __name__ == "__main__":
    main()
