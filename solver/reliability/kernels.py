"""Numba kernels of the reliability computation: a_i Q_xx a_i^T from the selected inverse.

Rows are scalar observations with camera-side Jacobian entries ``jac[i, :]`` at columns
``cols[i, :]`` (-1 = padding; zero entries are skipped, so a pattern without them serves)
and, when ``point[i] >= 0``, a point Jacobian ``jac_point[i]``.
For a point k with camera support S (the columns of all rows on k), V_k = sum p a_p^T a_p,
W_k = sum p a_c^T a_p, and with Q_cc = S^-1 (the reduced camera system):

    Q_pc = -V^-1 W^T Q_cc,     Q_pp = V^-1 + V^-1 W^T Q_cc W V^-1,
    a Q_xx a^T = a_p V^-1 a_p^T + b Q_cc[S, S] b^T,   b = a_c - a_p V^-1 W^T,

the second form being a sum of two non-negative terms (no cancellation).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
from numba import njit, prange

from solver.normals.selinv import lookup_entry

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]


@njit(cache=True)
def _gather(
    support: IntArray,
    iperm: IntArray,
    start: IntArray,
    sn_of: IntArray,
    rows_ptr: IntArray,
    rows_idx: IntArray,
    pan_ptr: IntArray,
    z: FloatArray,
    strict: bool,
) -> FloatArray:
    """Q_cc[support, support]; outside the pattern: error when ``strict``, else NaN.

    The support is visited in the factor's order, so the rows wanted in a column increase:
    each is found next to the previous one (the unknowns of one photo are adjacent) or by
    a binary search over the rest of the column.
    """
    ns = support.shape[0]
    q = np.empty((ns, ns), dtype=np.float64)
    pidx = np.empty(ns, dtype=np.int64)
    for a in range(ns):
        pidx[a] = iperm[support[a]]
    order = np.argsort(pidx)
    for a in range(ns):
        oa = order[a]
        c = pidx[oa]
        t = sn_of[c]
        ft, nst = start[t], start[t + 1] - start[t]
        lo, hi = rows_ptr[t] + nst, rows_ptr[t + 1]
        base = pan_ptr[t] - rows_ptr[t] * nst + (c - ft)
        pos = lo
        for b in range(a, ns):
            ob = order[b]
            r = pidx[ob]
            if r < ft + nst:
                v = z[pan_ptr[t] + (r - ft) * nst + (c - ft)]
            else:
                if pos < hi and rows_idx[pos] != r:
                    if pos + 1 < hi and rows_idx[pos + 1] == r:
                        pos += 1
                    else:
                        pos = pos + np.searchsorted(rows_idx[pos:hi], r)
                if pos < hi and rows_idx[pos] == r:
                    v = z[base + pos * nst]
                else:
                    if strict:
                        raise ValueError("covariance entry outside the factor's pattern")
                    v = np.nan
                    pos = lo
            q[oa, ob] = v
            q[ob, oa] = v
    return q


@njit(cache=True)
def point_supports(
    point_ptr: IntArray, point_rows: IntArray, cols: IntArray, jac: FloatArray, n_camera: int
) -> tuple[IntArray, IntArray]:
    """Sorted camera-side support S_k of every point (CSR: ptr, columns)."""
    n_points = point_ptr.shape[0] - 1
    mark = np.full(n_camera, -1, dtype=np.int64)
    buf = np.empty(n_camera, dtype=np.int64)
    ptr = np.zeros(n_points + 1, dtype=np.int64)
    chunks = []
    for k in range(n_points):
        ns = 0
        for i in point_rows[point_ptr[k] : point_ptr[k + 1]]:
            for t in range(cols.shape[1]):
                c = cols[i, t]
                if c >= 0 and jac[i, t] != 0.0 and mark[c] != k:
                    mark[c] = k
                    buf[ns] = c
                    ns += 1
        chunks.append(np.sort(buf[:ns]))
        ptr[k + 1] = ptr[k] + ns
    idx = np.empty(ptr[-1], dtype=np.int64)
    for k in range(n_points):
        idx[ptr[k] : ptr[k + 1]] = chunks[k]
    return ptr, idx


@njit(cache=True, parallel=True)
def point_pass(
    point_ptr: IntArray,
    point_rows: IntArray,
    cols: IntArray,
    jac: FloatArray,
    jac_point: FloatArray,
    weight: FloatArray,
    sup_ptr: IntArray,
    sup_idx: IntArray,
    iperm: IntArray,
    start: IntArray,
    sn_of: IntArray,
    rows_ptr: IntArray,
    rows_idx: IntArray,
    pan_ptr: IntArray,
    z: FloatArray,
    aqa: FloatArray,
    qpp: FloatArray,
    wv_out: FloatArray,
    h_out: FloatArray,
    bounds: IntArray,
) -> None:
    """a Q a^T of every row on a point (into ``aqa``), Q_pp per point (``qpp``), and per
    point on its support S: W V^-1 (``wv_out``) and H = Q_cc[S, S] W V^-1 = -Q_cp
    (``h_out``), both (|S|, 3) flattened at ``3 sup_ptr[k]``. The point ranges
    ``bounds[c]:bounds[c + 1]`` run in parallel (every output is the point's own)."""
    for c in prange(bounds.shape[0] - 1):
        loc = np.empty(iperm.shape[0], dtype=np.int64)
        for k in range(bounds[c], bounds[c + 1]):
            _point(k, point_ptr, point_rows, cols, jac, jac_point, weight, sup_ptr, sup_idx,
                   iperm, start, sn_of, rows_ptr, rows_idx, pan_ptr, z, aqa, qpp, wv_out,
                   h_out, loc)


@njit(cache=True)
def _point(
    k: int,
    point_ptr: IntArray,
    point_rows: IntArray,
    cols: IntArray,
    jac: FloatArray,
    jac_point: FloatArray,
    weight: FloatArray,
    sup_ptr: IntArray,
    sup_idx: IntArray,
    iperm: IntArray,
    start: IntArray,
    sn_of: IntArray,
    rows_ptr: IntArray,
    rows_idx: IntArray,
    pan_ptr: IntArray,
    z: FloatArray,
    aqa: FloatArray,
    qpp: FloatArray,
    wv_out: FloatArray,
    h_out: FloatArray,
    loc: IntArray,
) -> None:
    """Point k of :func:`point_pass`; ``loc`` a scratch array of n_camera entries."""
    rows = point_rows[point_ptr[k] : point_ptr[k + 1]]
    nr = rows.shape[0]
    if nr == 0:
        return
    width = cols.shape[1]
    support = sup_idx[sup_ptr[k] : sup_ptr[k + 1]]
    ns = support.shape[0]
    for a in range(ns):
        loc[support[a]] = a
    v = np.zeros((3, 3))
    w = np.zeros((ns, 3))
    for i in rows:  # loops, not array expressions: no temporary arrays per row
        ap = jac_point[i]
        for d in range(3):
            for e in range(3):
                v[d, e] += weight[i] * (ap[d] * ap[e])
        for t in range(width):
            c = cols[i, t]
            if c >= 0 and jac[i, t] != 0.0:
                x = weight[i] * jac[i, t]
                la = loc[c]
                for m in range(3):
                    w[la, m] += x * ap[m]
    for d in range(3):
        if v[d, d] == 0.0:
            v[d, d] = 1.0  # a fixed component: no unknown, no covariance
    vinv = _inverse3(v)
    qss = _gather(support, iperm, start, sn_of, rows_ptr, rows_idx, pan_ptr, z, True)
    wv = w @ vinv
    h = qss @ wv
    qpp[k] = vinv + wv.T @ h
    wv_out[3 * sup_ptr[k] : 3 * sup_ptr[k + 1]] = wv.ravel()
    h_out[3 * sup_ptr[k] : 3 * sup_ptr[k + 1]] = h.ravel()
    # b = a_c - a_p V^-1 W^T, and Q_ss b = Q_ss a_c - H a_p^T: a_c has only the row's own
    # columns (its photo's EO, its camera's APs), so Q_ss a_c is a few rows of Q_ss
    b = np.empty(ns)
    qb = np.empty(ns)
    for i in rows:
        ap = jac_point[i]
        for a in range(ns):
            b[a] = -(wv[a, 0] * ap[0] + wv[a, 1] * ap[1] + wv[a, 2] * ap[2])
            qb[a] = -(h[a, 0] * ap[0] + h[a, 1] * ap[1] + h[a, 2] * ap[2])
        for t in range(width):
            c = cols[i, t]
            if c >= 0 and jac[i, t] != 0.0:
                la, x = loc[c], jac[i, t]
                b[la] += x
                for a in range(ns):
                    qb[a] += x * qss[la, a]
        total = 0.0
        for d in range(3):
            for e in range(3):
                total += ap[d] * vinv[d, e] * ap[e]
        acc = 0.0
        for a in range(ns):
            acc += b[a] * qb[a]
        aqa[i] = total + acc


@njit(cache=True)
def _inverse3(v: FloatArray) -> FloatArray:
    """Inverse of a symmetric positive-definite 3x3 matrix by the adjugate."""
    co = np.empty((3, 3))
    co[0, 0] = v[1, 1] * v[2, 2] - v[1, 2] * v[1, 2]
    co[0, 1] = co[1, 0] = v[0, 2] * v[1, 2] - v[0, 1] * v[2, 2]
    co[0, 2] = co[2, 0] = v[0, 1] * v[1, 2] - v[0, 2] * v[1, 1]
    co[1, 1] = v[0, 0] * v[2, 2] - v[0, 2] * v[0, 2]
    co[1, 2] = co[2, 1] = v[0, 1] * v[0, 2] - v[0, 0] * v[1, 2]
    co[2, 2] = v[0, 0] * v[1, 1] - v[0, 1] * v[0, 1]
    det = v[0, 0] * co[0, 0] + v[0, 1] * co[0, 1] + v[0, 2] * co[0, 2]
    return co / det


@njit(cache=True)
def camera_pass(
    rows: IntArray,
    cols: IntArray,
    jac: FloatArray,
    active: BoolArray,
    iperm: IntArray,
    start: IntArray,
    sn_of: IntArray,
    rows_ptr: IntArray,
    rows_idx: IntArray,
    pan_ptr: IntArray,
    z: FloatArray,
    aqa: FloatArray,
) -> None:
    """a Q_cc a^T for rows without a point (GNSS, IMU, ...); NaN for an inactive row whose
    columns are no longer coupled in the factor."""
    width = cols.shape[1]
    for i in rows:
        m = 0
        for t in range(width):
            if cols[i, t] >= 0 and jac[i, t] != 0.0:
                m += 1
        support = np.empty(m, dtype=np.int64)
        a = np.empty(m)
        m = 0
        for t in range(width):
            if cols[i, t] >= 0 and jac[i, t] != 0.0:
                support[m] = cols[i, t]
                a[m] = jac[i, t]
                m += 1
        q = _gather(support, iperm, start, sn_of, rows_ptr, rows_idx, pan_ptr, z, active[i])
        aqa[i] = a @ (q @ a)


@njit(cache=True)
def touched_columns(cols: IntArray, jac: FloatArray, active: BoolArray,
                    n_camera: int) -> BoolArray:
    """The camera-side columns with a non-zero entry in at least one active row."""
    out = np.zeros(n_camera, dtype=np.bool_)
    for i in range(cols.shape[0]):
        if active[i]:
            for t in range(cols.shape[1]):
                if cols[i, t] >= 0 and jac[i, t] != 0.0:
                    out[cols[i, t]] = True
    return out


@njit(cache=True)
def camera_diagonal(
    iperm: IntArray,
    start: IntArray,
    sn_of: IntArray,
    rows_ptr: IntArray,
    rows_idx: IntArray,
    pan_ptr: IntArray,
    z: FloatArray,
) -> FloatArray:
    """diag(Q_cc) in the original order."""
    out = np.empty(iperm.shape[0])
    for c in range(iperm.shape[0]):
        out[c] = lookup_entry(iperm[c], iperm[c], start, sn_of, rows_ptr, rows_idx, pan_ptr, z)
    return out
