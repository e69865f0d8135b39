"""External reliability: the effect of an undetected MDB on the projection centres and points.

An undetected gross error of the size MDB_i in observation i shifts the unknowns by

    dx = Q_xx a_i^T p_i MDB_i

(the least-squares response to a biased observation). For every control and GNSS row
(IMU rows too) this module reports the largest displacement |dX0| of a projection centre
and |dX| of an object point.

:func:`external_reliability` evaluates it where the effect is concentrated, from the
selected inverse: for a camera-side observation of photo j, on the centres of j and of
every photo sharing a point with j, and on the points measured in j; for a control
observation of point k, on k itself and on the centres of the photos that see k. Columns of
the global parameters (shift/drift, self-calibration, boresight) are coupled to many
photos, so Q_cc[:, global] is obtained exactly by solves with the factor. In the tests the
centre maximum equals the maximum over all centres; the point maximum is that of the
observation's own photo / point (through a profile's shift an error also moves points
elsewhere, sometimes more). :func:`external_reliability_exact` gives both maxima over the
whole block by solves with the factor, at a cost of a few solves per observation.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numba import njit

from solver.normals.selinv import lookup_entry, single_threaded_blas
from solver.reliability.kernels import touched_columns
from solver.reliability.redundancy import (
    BoolArray,
    Cofactors,
    FloatArray,
    IntArray,
    LinearizedObservations,
)


@njit(cache=True)
def _q(c1: int, c2: int, gpos: IntArray, qg: FloatArray, iperm: IntArray, start: IntArray,
       sn_of: IntArray, rows_ptr: IntArray, rows_idx: IntArray, pan_ptr: IntArray,
       z: FloatArray) -> float:
    if gpos[c2] >= 0:
        return qg[c1, gpos[c2]]
    if gpos[c1] >= 0:
        return qg[c2, gpos[c1]]
    return lookup_entry(iperm[c1], iperm[c2], start, sn_of, rows_ptr, rows_idx, pan_ptr, z)


@njit(cache=True)
def _centre_max(cols: IntArray, x: FloatArray, centre: IntArray, photo: IntArray,
                sq: FloatArray) -> float:
    """Largest |dX0| over the photos whose centre columns appear in ``cols``."""
    for c in cols:
        if centre[c] >= 0:
            sq[photo[c]] = 0.0
    for t in range(cols.shape[0]):
        c = cols[t]
        if centre[c] >= 0:
            sq[photo[c]] += x[t] * x[t]
    best = 0.0
    for c in cols:
        if centre[c] >= 0:
            best = max(best, sq[photo[c]])
    return np.sqrt(best)


@njit(cache=True)
def camera_rows_effect(
    rows: IntArray, factor_f: FloatArray, cols: IntArray, jac: FloatArray, row_photo: IntArray,
    ph_ptr: IntArray, ph_points: IntArray, sup_ptr: IntArray, sup_idx: IntArray,
    wv: FloatArray, centre: IntArray, photo: IntArray, gpos: IntArray, qg: FloatArray,
    iperm: IntArray, start: IntArray, sn_of: IntArray, rows_ptr: IntArray, rows_idx: IntArray,
    pan_ptr: IntArray, z: FloatArray, out_centre: FloatArray, out_point: FloatArray,
) -> None:
    """Effects of camera-side rows (GNSS, IMU): centres near the photo, its points."""
    n_cam = iperm.shape[0]
    mark = np.full(n_cam, -1, dtype=np.int64)
    loc = np.empty(n_cam, dtype=np.int64)
    buf = np.empty(n_cam, dtype=np.int64)
    sq = np.zeros(photo.max() + 2)
    for i in rows:
        j = row_photo[i]
        m = 0
        for t in range(cols.shape[1]):
            c = cols[i, t]
            if c >= 0 and jac[i, t] != 0.0 and mark[c] != i:
                mark[c] = i
                buf[m] = c
                m += 1
        if j >= 0:
            for q in range(ph_ptr[j], ph_ptr[j + 1]):
                k = ph_points[q]
                for c in sup_idx[sup_ptr[k] : sup_ptr[k + 1]]:
                    if mark[c] != i:
                        mark[c] = i
                        buf[m] = c
                        m += 1
        near = buf[:m].copy()
        for t in range(m):
            loc[near[t]] = t
        x = np.zeros(m)
        for t in range(m):
            for u in range(cols.shape[1]):
                c = cols[i, u]
                if c >= 0 and jac[i, u] != 0.0:
                    x[t] += _q(near[t], c, gpos, qg, iperm, start, sn_of, rows_ptr, rows_idx,
                               pan_ptr, z) * jac[i, u]
        x *= factor_f[i]
        out_centre[i] = _centre_max(near, x, centre, photo, sq)
        best = 0.0
        if j >= 0:
            for q in range(ph_ptr[j], ph_ptr[j + 1]):
                k = ph_points[q]
                a, b = sup_ptr[k], sup_ptr[k + 1]
                d = np.zeros(3)
                for s in range(a, b):
                    xc = x[loc[sup_idx[s]]]
                    for e in range(3):
                        d[e] -= wv[3 * s + e] * xc
                best = max(best, float(np.sqrt(d @ d)))
        out_point[i] = best


@njit(cache=True)
def point_rows_effect(
    rows: IntArray, factor_f: FloatArray, point: IntArray, jac_point: FloatArray,
    qpp: FloatArray, sup_ptr: IntArray, sup_idx: IntArray, h: FloatArray, centre: IntArray,
    photo: IntArray, out_centre: FloatArray, out_point: FloatArray,
) -> None:
    """Effects of point-only rows (control): the point itself and the centres seeing it."""
    sq = np.zeros(photo.max() + 2)
    for i in rows:
        k = point[i]
        ap = np.ascontiguousarray(jac_point[i])
        d = (qpp[k] @ ap) * factor_f[i]
        out_point[i] = np.sqrt(d @ d)
        a, b = sup_ptr[k], sup_ptr[k + 1]
        hk = h[3 * a : 3 * b].reshape(b - a, 3)
        x = -(hk @ ap) * factor_f[i]
        out_centre[i] = _centre_max(sup_idx[a:b], x, centre, photo, sq)


def _photo_points(obs: LinearizedObservations) -> tuple[IntArray, IntArray]:
    sel = (obs.photo >= 0) & (obs.point >= 0) & obs.active
    n_photos = int(obs.camera_photo.max(initial=-1)) + 1
    pairs = np.unique(np.c_[obs.photo[sel], obs.point[sel]], axis=0)
    if pairs.size == 0:
        return np.zeros(n_photos + 1, np.int64), np.zeros(0, np.int64)
    ptr = np.r_[0, np.cumsum(np.bincount(pairs[:, 0], minlength=n_photos))]
    return ptr.astype(np.int64), pairs[:, 1].astype(np.int64)


def global_columns(obs: LinearizedObservations, cof: Cofactors) -> tuple[IntArray, FloatArray]:
    """(gpos, Q_cc[:, global]): gpos[c] the position of global column c, else -1; held
    global columns (no active row touches them) are left out."""
    estimated = touched_columns(obs.cols, obs.jac, obs.active, obs.n_camera)
    glob = np.flatnonzero((obs.camera_photo < 0) & estimated)
    gpos = np.full(obs.n_camera, -1, np.int64)
    gpos[glob] = np.arange(glob.size)
    if glob.size == 0:
        return gpos, np.zeros((obs.n_camera, 1))
    return gpos, np.ascontiguousarray(cof.camera_columns(glob))


def external_reliability(
    obs: LinearizedObservations, mdb: FloatArray, cof: Cofactors, rows: BoolArray | None = None
) -> tuple[FloatArray, FloatArray]:
    """(largest |dX0| of a projection centre, largest |dX| of an object point) [m] caused
    by an undetected MDB_i of each control, GNSS and IMU row; NaN for other rows."""
    kind = obs.kind
    want = obs.active & np.isfinite(mdb) & (kind != 0) if rows is None else rows
    f = np.where(want, mdb / obs.sigma**2, 0.0)
    out_c = np.full(obs.n_rows, np.nan)
    out_p = np.full(obs.n_rows, np.nan)
    cp = cof.coupling
    centre = np.ascontiguousarray(obs.camera_centre, dtype=np.int64)
    photo = np.ascontiguousarray(obs.camera_photo, dtype=np.int64)
    cam_rows = np.flatnonzero(want & (obs.point < 0)).astype(np.int64)
    if cam_rows.size:
        gpos, qg = global_columns(obs, cof)
        ph_ptr, ph_points = _photo_points(obs)
        st, sn, rp, ri, pp, z = cof.selected.kernel_arrays()
        with single_threaded_blas():
            camera_rows_effect(cam_rows, f, obs.cols, obs.jac, obs.photo, ph_ptr, ph_points, cp.ptr,
                               cp.columns, cp.wv, centre, photo, gpos, qg,
                               cof.selected.inverse_perm, st, sn, rp, ri, pp, z, out_c, out_p)
    pt_rows = np.flatnonzero(want & (obs.point >= 0) & (obs.cols < 0).all(axis=1))
    point_rows_effect(pt_rows.astype(np.int64), f, obs.point, obs.jac_point, cof.point_blocks,
                      cp.ptr, cp.columns, cp.h, centre, photo, out_c, out_p)
    return out_c, out_p


def external_reliability_exact(
    obs: LinearizedObservations, mdb: FloatArray, factor: Any, rows: BoolArray | None = None,
    chunk: int = 64,
) -> tuple[FloatArray, FloatArray]:
    """The same maxima over *all* centres and points, by solves with the factor of S
    (dx_c = S^-1 (b_c - W V^-1 b_p), dx_p = V^-1 (b_p - W^T dx_c)); costly: for checks and
    small blocks."""
    import scipy.sparse as sp

    from solver.reliability.redundancy import camera_matrix, point_matrix, point_normals

    kind = obs.kind
    want = obs.active & np.isfinite(mdb) & (kind != 0) if rows is None else rows
    idx = np.flatnonzero(want)
    out_c = np.full(obs.n_rows, np.nan)
    out_p = np.full(obs.n_rows, np.nan)
    ac, ap = camera_matrix(obs), point_matrix(obs)
    p = obs.weight
    w = (ac.T @ sp.diags(p) @ ap).tocsr()
    vinv = sp.block_diag(list(np.linalg.inv(point_normals(obs))), format="csr")
    centre_cols = np.flatnonzero(obs.camera_centre >= 0)
    centre_photo = obs.camera_photo[centre_cols]
    order = np.lexsort((obs.camera_centre[centre_cols], centre_photo))
    centre_cols = centre_cols[order]
    for a in range(0, idx.size, chunk):
        sel = idx[a : a + chunk]
        scale = sp.diags(p[sel] * mdb[sel])
        bc = (ac[sel].T @ scale).toarray()
        bp = (ap[sel].T @ scale).tocsr()
        xc = np.asarray(factor.solve_A(bc - w @ (vinv @ bp).toarray()))
        xp = vinv @ (bp.toarray() - w.T @ xc)
        cen = xc[centre_cols].reshape(-1, 3, sel.size)
        out_c[sel] = np.sqrt((cen**2).sum(axis=1)).max(axis=0)
        out_p[sel] = np.sqrt((xp.reshape(-1, 3, sel.size) ** 2).sum(axis=1)).max(axis=0)
    return out_c, out_p
