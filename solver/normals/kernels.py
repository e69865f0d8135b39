"""Compiled kernels of the linearization: image residuals, Jacobians and normal equations.

One pass over the image observations (sorted by photo) evaluates the collinearity
equations and their derivatives (the formulas of :mod:`solver.geometry`, which stays the
vectorized reference) and sums, with the weights p of the observation's x and y,

- U_ee = J_eo^T P J_eo per photo, U_ae = J_ap^T P J_eo per photo, U_aa = J_ap^T P J_ap
  per camera, straight into the data of the reduced system's pattern
  (:mod:`solver.normals.pattern`),
- b_c = -J^T P v (EO and additional parameters),
- V = J_pt^T P J_pt and b_p = -J_pt^T P v per point,
- Z = J_ap^T P J_pt per (point, camera) group (the AP part of W).

The AP term of a residual is ``ap_design @ p + ap_offset``. For a camera whose interior
orientation is non-linear (:mod:`solver.adjustment.interior`, a fresh design and offset at
each linearization) the offset makes the term exact, and the derivative by the principal
distance through the projection, the projection / c, is added here to the column
``dc_column`` (-1: none), after the residual.

Additional parameters of one camera have consecutive global indices (as
:func:`solver.adjustment.params.build_layout` assigns them), so their rows in a photo's columns are
adjacent.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from solver.block import FloatArray, IntArray
from solver.normals.pattern import PatternArrays, entry, global_offset


@njit(cache=True, inline="always")
def _collinearity(eo: FloatArray, xyz: FloatArray, rot: FloatArray, drot: FloatArray,
                  i: int, j: int, c: float, je: FloatArray, jp: FloatArray) -> tuple[float, float]:
    """Reduced image coordinates of point j in photo i; d/dEO into ``je`` (2, 6) and
    d/dpoint into ``jp`` (2, 3)."""
    d0 = xyz[j, 0] - eo[i, 0]
    d1 = xyz[j, 1] - eo[i, 1]
    d2 = xyz[j, 2] - eo[i, 2]
    u = rot[i, 0, 0] * d0 + rot[i, 1, 0] * d1 + rot[i, 2, 0] * d2
    v = rot[i, 0, 1] * d0 + rot[i, 1, 1] * d1 + rot[i, 2, 1] * d2
    w = rot[i, 0, 2] * d0 + rot[i, 1, 2] * d1 + rot[i, 2, 2] * d2
    cw = -c / w
    cu = c * u / (w * w)
    cv = c * v / (w * w)
    for m in range(3):
        jp[0, m] = cw * rot[i, m, 0] + cu * rot[i, m, 2]
        jp[1, m] = cw * rot[i, m, 1] + cv * rot[i, m, 2]
        je[0, m] = -jp[0, m]
        je[1, m] = -jp[1, m]
    for a in range(3):
        du = drot[i, a, 0, 0] * d0 + drot[i, a, 1, 0] * d1 + drot[i, a, 2, 0] * d2
        dv = drot[i, a, 0, 1] * d0 + drot[i, a, 1, 1] * d1 + drot[i, a, 2, 1] * d2
        dw = drot[i, a, 0, 2] * d0 + drot[i, a, 1, 2] * d1 + drot[i, a, 2, 2] * d2
        je[0, 3 + a] = cw * du + cu * dw
        je[1, 3 + a] = cw * dv + cv * dw
    return -c * u / w, -c * v / w


MICROMETRE = 1e-3  # mm per unit of dc


@njit(cache=True, inline="always")
def _ap_term(ap_design: FloatArray, ap_index: IntArray, glob: FloatArray, k: int,
             r: int) -> float:
    s = 0.0
    for q in range(ap_index.shape[1]):
        g = ap_index[k, q]
        if g >= 0:
            s += ap_design[k, r, q] * glob[g]
    return s


@njit(cache=True)
def image_cost(eo: FloatArray, xyz: FloatArray, glob: FloatArray, rot: FloatArray,
               drot: FloatArray, photo: IntArray, point: IntArray, xy: FloatArray,
               weight: FloatArray, pd: FloatArray, pp: FloatArray, ap_design: FloatArray,
               ap_index: IntArray, ap_offset: FloatArray) -> float:
    """Weighted sum of squared image residuals."""
    je = np.empty((2, 6))
    jp = np.empty((2, 3))
    total = 0.0
    for k in range(photo.shape[0]):
        x, y = _collinearity(eo, xyz, rot, drot, photo[k], point[k], pd[k], je, jp)
        vx = x + pp[k, 0] + _ap_term(ap_design, ap_index, glob, k, 0) + ap_offset[k, 0]
        vy = y + pp[k, 1] + _ap_term(ap_design, ap_index, glob, k, 1) + ap_offset[k, 1]
        vx -= xy[k, 0]
        vy -= xy[k, 1]
        total += weight[k, 0] * vx * vx + weight[k, 1] * vy * vy
    return total


@njit(cache=True)
def image_linearization(eo: FloatArray, xyz: FloatArray, glob: FloatArray, rot: FloatArray,
                        drot: FloatArray, photo: IntArray, point: IntArray,
                        xy: FloatArray, weight: FloatArray, pd: FloatArray, pp: FloatArray,
                        ap_design: FloatArray, ap_index: IntArray, ap_offset: FloatArray,
                        ap_free: IntArray, dc_column: IntArray, point_fixed: np.ndarray,
                        obs_group: IntArray, camera: IntArray, uaa: FloatArray,
                        pat: PatternArrays, v_out: FloatArray,
                        je_out: FloatArray, jp_out: FloatArray, u: FloatArray,
                        b_cam: FloatArray, v_point: FloatArray, b_point: FloatArray,
                        z_ap: FloatArray) -> float:
    """Residuals, Jacobians and the image part of U, b_c, V, b_p and Z (summed into the
    zero-initialized outputs); returns the image part of v^T P v (as :func:`image_cost`).
    ``ap_free``: ``ap_index`` with -1 for the APs held fixed, whose rows and columns of U,
    b_c and Z are left 0 (the hold zeroes them anyway). ``uaa`` (cameras, n_ap, n_ap),
    zero: U_aa of each ``camera``, summed in the observations' order and added to ``u`` at
    the end (the same sums as adding into ``u`` directly, which is zero there)."""
    n_eo = 6 * (pat[1].shape[0] - 1)
    indptr = pat[0]
    n_ap = ap_index.shape[1]
    uee = np.zeros((6, 6))
    uae = np.zeros((n_ap, 6))
    wj = np.empty((2, 6))
    first = np.full(uaa.shape[0], -1, np.int64)
    total = 0.0
    for k in range(photo.shape[0]):
        i, j = photo[k], point[k]
        je, jp = je_out[k], jp_out[k]
        x, y = _collinearity(eo, xyz, rot, drot, i, j, pd[k], je, jp)
        for m in range(3):
            if point_fixed[j, m]:
                jp[0, m] = 0.0
                jp[1, m] = 0.0
        vx = x + pp[k, 0] + _ap_term(ap_design, ap_index, glob, k, 0) + ap_offset[k, 0]
        vy = y + pp[k, 1] + _ap_term(ap_design, ap_index, glob, k, 1) + ap_offset[k, 1]
        vx -= xy[k, 0]
        vy -= xy[k, 1]
        skip = dc_column[k]
        if skip >= 0:  # after the residual, whose offset holds the design's dc term
            ap_design[k, 0, skip] += x / pd[k] * MICROMETRE
            ap_design[k, 1, skip] += y / pd[k] * MICROMETRE
        v_out[k, 0], v_out[k, 1] = vx, vy
        p0, p1 = weight[k, 0], weight[k, 1]
        total += p0 * vx * vx + p1 * vy * vy
        for a in range(6):
            wj[0, a] = p0 * je[0, a]
            wj[1, a] = p1 * je[1, a]
            b_cam[6 * i + a] -= wj[0, a] * vx + wj[1, a] * vy
            for c in range(a + 1):
                uee[a, c] += wj[0, a] * je[0, c] + wj[1, a] * je[1, c]
        for a in range(3):
            b_point[j, a] -= p0 * jp[0, a] * vx + p1 * jp[1, a] * vy
            for c in range(3):
                v_point[j, a, c] += p0 * jp[0, a] * jp[0, c] + p1 * jp[1, a] * jp[1, c]
        if n_ap:
            if first[camera[k]] < 0:
                first[camera[k]] = k
            _ap_normals(k, ap_design, ap_free, p0, p1, vx, vy, je, jp, obs_group[k], n_eo,
                        b_cam, uae, z_ap, uaa[camera[k]])
        if k + 1 == photo.shape[0] or photo[k + 1] != i:
            _flush_photo(pat, i, ap_index[k], uee, uae, u)
    for cam in range(uaa.shape[0]):
        if first[cam] >= 0:
            _flush_camera(ap_free[first[cam]], n_eo, indptr, uaa[cam], u)
    return total


@njit(cache=True, inline="always")
def _ap_normals(k: int, ap_design: FloatArray, ap_index: IntArray, p0: float, p1: float,
                vx: float, vy: float, je: FloatArray, jp: FloatArray, group: int, n_eo: int,
                b_cam: FloatArray, uae: FloatArray, z_ap: FloatArray, uaa: FloatArray) -> None:
    n_ap = ap_index.shape[1]
    for q in range(n_ap):
        g = ap_index[k, q]
        if g < 0:
            continue
        wx, wy = p0 * ap_design[k, 0, q], p1 * ap_design[k, 1, q]
        b_cam[n_eo + g] -= wx * vx + wy * vy
        for c in range(6):
            uae[q, c] += wx * je[0, c] + wy * je[1, c]
        for m in range(3):
            z_ap[group, q, m] += wx * jp[0, m] + wy * jp[1, m]
        # every s, held ones too: a loop without branches; the flush leaves held ones out
        for s in range(q + 1):
            uaa[q, s] += wx * ap_design[k, 0, s] + wy * ap_design[k, 1, s]


@njit(cache=True)
def _flush_camera(ap_row: IntArray, n_eo: int, indptr: IntArray, uaa: FloatArray,
                  u: FloatArray) -> None:
    """U_aa of one camera into ``u``: global column h, row g >= h of the dense global block."""
    for q in range(uaa.shape[0]):
        g = ap_row[q]
        if g < 0:
            continue
        for s in range(q + 1):
            h = ap_row[s]
            if h >= 0:
                u[indptr[n_eo + h] + g - h] += uaa[q, s]


@njit(cache=True)
def _flush_photo(pat: PatternArrays, i: int, ap_row: IntArray, uee: FloatArray,
                 uae: FloatArray, u: FloatArray) -> None:
    indptr = pat[0]
    for c in range(6):
        base = indptr[6 * i + c]
        for a in range(c, 6):
            u[base + a - c] += uee[a, c]
    uee[:] = 0.0
    if uae.shape[0] == 0 or ap_row[0] < 0:
        uae[:] = 0.0
        return
    off = global_offset(pat, ap_row[0], i)
    for c in range(6):
        base = indptr[6 * i + c] + 6 - c + off
        for q in range(uae.shape[0]):
            if ap_row[q] >= 0:
                u[base + q] += uae[q, c]
    uae[:] = 0.0


@njit(cache=True)
def add_normals(pat: PatternArrays, cols: IntArray, jac: FloatArray, weight: FloatArray,
                v: FloatArray, u: FloatArray, b: FloatArray) -> None:
    """U += J^T P J and b -= J^T P v for observations with camera-side ``cols`` (k, m)
    (-1 absent), Jacobians (k, d, m), weights and residuals (k, d)."""
    for k in range(cols.shape[0]):
        for a in range(cols.shape[1]):
            ca = cols[k, a]
            if ca < 0:
                continue
            acc = 0.0
            for r in range(jac.shape[1]):
                acc += weight[k, r] * jac[k, r, a] * v[k, r]
            b[ca] -= acc
            for c in range(cols.shape[1]):
                cc = cols[k, c]
                if cc < 0 or cc > ca:
                    continue
                acc = 0.0
                for r in range(jac.shape[1]):
                    acc += weight[k, r] * jac[k, r, a] * jac[k, r, c]
                if acc != 0.0:
                    pos = entry(pat, ca, cc)
                    if pos < 0:
                        raise ValueError("a coupling is missing from the pattern")
                    u[pos] += acc
