"""numpy peer of `lbssd bench encode`: the LBSSD encoder written the way a numpy user would.

Usage: bench_encode.py VERTICES EIGENPAIRS BASES HIDDEN1 HIDDEN2 BITS REPEAT

On random data of the given sizes: G = (Phi**2) @ B (dense spline matrix, s x m), row L2
normalisation, z-score, then tanh(H @ W.T + b) per hidden layer and the sign of the last layer,
packed into bytes. Prints `numpy_seconds=<best of REPEAT> numpy_version=<v>`. BLAS threads follow
the usual environment variables (OPENBLAS_NUM_THREADS, OMP_NUM_THREADS), which lbssd sets.
"""

import sys
import time

import numpy as np


def main() -> None:
    n, s, m, h1, h2, r, repeat = (int(v) for v in sys.argv[1:8])
    rng = np.random.default_rng(8)
    phi = (rng.standard_normal((n, s)) * 0.02).astype(np.float64)
    lam = np.linspace(4.6, 3650.0, s)
    spacing = lam[-1] / (m - 3)
    u = (lam[:, None] - (-3 * spacing)) / spacing - np.arange(m)[None, :]
    # Uniform cubic B-spline on [0, 4).
    b = np.where(
        (u >= 0) & (u < 1), u**3 / 6,
        np.where((u >= 1) & (u < 2), (-3 * u**3 + 12 * u**2 - 12 * u + 4) / 6,
                 np.where((u >= 2) & (u < 3), (3 * u**3 - 24 * u**2 + 60 * u - 44) / 6,
                          np.where((u >= 3) & (u < 4), (4 - u) ** 3 / 6, 0.0))))
    b = b.astype(np.float32)
    mean = np.full(m, 0.08, np.float32)
    inv_std = np.full(m, 14.0, np.float32)
    sizes = [m, h1, h2, r]
    layers = [
        (rng.standard_normal((o, i)).astype(np.float32) / np.sqrt(i), np.zeros(o, np.float32))
        for i, o in zip(sizes[:-1], sizes[1:])
    ]
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        p2 = phi.astype(np.float32) ** 2
        g = p2 @ b
        g /= np.linalg.norm(g, axis=1, keepdims=True)
        h = (g - mean) * inv_std
        for w, bias in layers[:-1]:
            h = np.tanh(h @ w.T + bias)
        w, bias = layers[-1]
        bits = np.packbits((h @ w.T + bias) > 0, axis=1, bitorder="little")
        best = min(best, time.perf_counter() - t0)
    assert bits.shape == (n, r // 8)
    print(f"numpy_seconds={best:.6f} numpy_version={np.__version__}")


if __name__ == "__main__":
    main()
