"""FAISS side of `lbssd bench match`: times faiss.IndexBinaryFlat on the codes lbssd wrote.

Usage: bench_match.py QUERIES DB BITS K THREADS REPEAT OUT_DISTANCES

QUERIES and DB hold little-endian codes back to back (BITS / 8 bytes each; FAISS compares bytes,
and a Hamming distance does not depend on the bit order). Builds the index (not timed), then runs
`index.search(queries, K)` REPEAT times with THREADS OpenMP threads and prints one line
`faiss_seconds=<best> faiss_version=<v> threads=<t> faiss_level=<SIMD level>`. The SIMD level is
FAISS's own (faiss.SIMDConfig, faiss-cpu >= 1.12: FAISS_SIMD_LEVEL chooses it, else the widest
this CPU runs); older FAISS prints `default`. The distances of the last run are written to
OUT_DISTANCES as int32 (queries x K, row-major) for lbssd to compare with its own.
"""

import sys
import time

import faiss
import numpy as np


def main() -> None:
    qpath, dpath, bits, k, threads, repeat, out = sys.argv[1:8]
    bits, k, threads, repeat = int(bits), int(k), int(threads), int(repeat)
    nbytes = bits // 8
    q = np.fromfile(qpath, dtype=np.uint8).reshape(-1, nbytes)
    db = np.fromfile(dpath, dtype=np.uint8).reshape(-1, nbytes)
    faiss.omp_set_num_threads(threads)
    index = faiss.IndexBinaryFlat(bits)
    index.add(db)
    best = float("inf")
    dist = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        dist, _ = index.search(q, k)
        best = min(best, time.perf_counter() - t0)
    np.ascontiguousarray(dist, dtype=np.int32).tofile(out)
    config = getattr(faiss, "SIMDConfig", None)
    level = config.get_level_name() if config is not None else "default"
    print(
        f"faiss_seconds={best:.6f} faiss_version={faiss.__version__} "
        f"threads={faiss.omp_get_max_threads()} faiss_level={level}"
    )


if __name__ == "__main__":
    main()
