"""The pyFM peer of `lbssd bench correspond` (pip package `pyfmaps`): its full pipeline on one
pair of meshes, as its README's quickstart runs it, with ZoomOut to the same 120 eigenfunctions
as `lbssd correspond`:

    TriMesh.load(path, area_normalize=True, center=True)   (both meshes)
    FunctionalMapping(B, A).preprocess(descr_type="WKS", subsample_step=2)   (200 eigenpairs)
    fit(K=30, w_descr=1, w_lap=0.1, w_dcomm=1, w_orient=1)   (with its orientation term)
    zoomout_refine(nit=18, step=5)   (30 -> 120)
    get_p2p(FM_zo)

Usage: python bench_correspond.py A.off B.off OUT.txt
Writes OUT.txt with one line per vertex of A (its image on B, 0-based; pyFM's p2p_21 with
mesh1 = B, mesh2 = A) and prints `seconds <wall time>` of everything after the imports: loading,
spectra, descriptors, fit, ZoomOut and the final map.
"""

import sys
import time
import warnings

import numpy as np
from pyFM.functional import FunctionalMapping
from pyFM.mesh import TriMesh


def main():
    a_path, b_path, out = sys.argv[1:4]
    warnings.simplefilter("ignore")
    t = time.perf_counter()
    mesh_b = TriMesh.load(b_path, area_normalize=True, center=True)
    mesh_a = TriMesh.load(a_path, area_normalize=True, center=True)
    model = FunctionalMapping(mesh_b, mesh_a)
    model.preprocess(descr_type="WKS", subsample_step=2, verbose=False)
    model.fit(K=30, w_descr=1e0, w_lap=1e-1, w_dcomm=1e0, w_orient=1e0, verbose=False)
    fm_zo = model.zoomout_refine(nit=18, step=5)
    p2p = model.get_p2p(fm_zo)
    seconds = time.perf_counter() - t
    np.savetxt(out, np.asarray(p2p, dtype=np.int64), fmt="%d")
    print(f"seconds {seconds:.6f}")


if __name__ == "__main__":
    main()
