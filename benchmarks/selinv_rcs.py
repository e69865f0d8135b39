"""Selected inversion of a synthetic reduced camera system: time and accuracy.

A block of ``strips x photos`` photos, 6 EO unknowns each, coupled to the photos within
two positions along the strip and in the neighbouring strips (60 % / 30 % overlap), plus
12 self-calibration parameters coupled to every photo and a 3-parameter GNSS shift per
strip. Prints the factorization and selected-inversion times and checks a few columns
against solves with the factor.

    .venv/bin/python benchmarks/selinv_rcs.py [--strips 34] [--photos 100]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import scipy.sparse as sp

from solver.normals.factor import cholesky
from solver.normals.selinv import selected_inversion


def reduced_camera_system(strips: int, photos: int, seed: int = 0) -> sp.csc_matrix:
    """A diagonally dominant SPD matrix with the block pattern of an aerial block's RCS."""
    rng = np.random.default_rng(seed)
    n_photo = strips * photos
    n_ap, n_shift = 12, 3 * strips
    n = 6 * n_photo + n_ap + n_shift
    rows, cols, vals = [], [], []

    def add_block(i0: np.ndarray, j0: np.ndarray, bi: int, bj: int, scale: float) -> None:
        ii = (i0[:, None] + np.arange(bi)[None, :])[:, :, None]
        jj = (j0[:, None] + np.arange(bj)[None, :])[:, None, :]
        ii, jj = np.broadcast_arrays(ii, jj)
        v = rng.normal(scale=scale, size=ii.shape)
        rows.extend([ii.ravel(), jj.ravel()])
        cols.extend([jj.ravel(), ii.ravel()])
        vals.extend([v.ravel(), v.ravel()])

    s, p = np.divmod(np.arange(n_photo), photos)
    for ds, dp in [(0, 1), (0, 2), (1, -2), (1, -1), (1, 0), (1, 1), (1, 2)]:
        ok = (s + ds < strips) & (p + dp >= 0) & (p + dp < photos)
        a = np.flatnonzero(ok)
        b = (s[a] + ds) * photos + p[a] + dp
        add_block(6 * a, 6 * b, 6, 6, 0.1)
    photo0 = 6 * np.arange(n_photo)
    add_block(photo0, photo0, 6, 6, 0.1)
    add_block(photo0, np.full(n_photo, 6 * n_photo), 6, n_ap, 0.05)
    add_block(photo0, 6 * n_photo + n_ap + 3 * s, 6, 3, 0.05)
    off = sp.csc_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n)
    )
    dominance = np.asarray(abs(off).sum(axis=1)).ravel() + 1.0
    return (off + sp.diags(dominance)).tocsc()


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--strips", type=int, default=34)
    ap.add_argument("--photos", type=int, default=100)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    a = reduced_camera_system(args.strips, args.photos)
    print(f"n = {a.shape[0]}, nnz(A) = {a.nnz}")
    selected_inversion(cholesky(reduced_camera_system(2, 3)))  # numba compile / cache load
    t0 = time.perf_counter()
    factor = cholesky(a)
    t_fact = time.perf_counter() - t0
    best = np.inf
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        q = selected_inversion(factor)
        best = min(best, time.perf_counter() - t0)
    lnz = factor.L().nnz
    print(f"nnz(L) = {lnz}, supernodes = {q.n_supernodes}, panel entries = {q.values.size}")
    print(f"factorization {t_fact:.3f} s, selected inversion {best:.3f} s (best of {args.repeat})")
    rng = np.random.default_rng(1)
    cols = rng.choice(a.shape[0], 5, replace=False)
    e = np.zeros((a.shape[0], cols.size))
    e[cols, np.arange(cols.size)] = 1.0
    x = factor.solve_A(e)
    err = 0.0
    for k, c in enumerate(cols):
        pattern = q.to_sparse()[:, c].indices
        err = max(err, float(np.abs(q.entries(pattern, c) - x[pattern, k]).max()))
    print(f"max |selinv - solve| on 5 columns: {err:.2e} (max |Q| {np.abs(x).max():.2e})")


if __name__ == "__main__":
    main()
