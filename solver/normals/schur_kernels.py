"""Compiled kernels of the point elimination (Schur complement) and back-substitution.

Per point j with the image observations a, b, ... (in photo order) and the (point, camera)
groups g, h, ...::

    Y = (V_j + lambda diag V_j)^-1,      W_a = J_eo,a^T P_a J_pt,a   (6 x 3)
    S[photo a, photo b] -= W_a Y W_b^T                   (photo a >= photo b)
    S[AP of g, photo b] -= Z_g Y W_b^T,   S[AP of g, AP of h] -= Z_g Y Z_h^T
    rhs[photo a] -= W_a Y b_p,            rhs[AP of g] -= Z_g Y b_p

W is recomputed from the Jacobians (cheaper than storing it), the products go straight
into the pattern's data (:mod:`solver.normals.pattern`).
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from solver.block import FloatArray, IntArray
from solver.normals.pattern import PatternArrays, global_offset, neighbour_offset


@njit(cache=True, inline="always")
def _inverse3(v: FloatArray, damping: float, y: FloatArray) -> None:
    """y = (v + damping diag v)^-1 of a symmetric 3x3 block by the adjugate."""
    a = v[0, 0] * (1.0 + damping)
    d = v[1, 1] * (1.0 + damping)
    f = v[2, 2] * (1.0 + damping)
    b, c, e = v[0, 1], v[0, 2], v[1, 2]
    c00, c01, c02 = d * f - e * e, c * e - b * f, b * e - c * d
    c11, c12, c22 = a * f - c * c, b * c - a * e, a * d - b * b
    det = a * c00 + b * c01 + c * c02
    y[0, 0], y[0, 1], y[0, 2] = c00 / det, c01 / det, c02 / det
    y[1, 0], y[1, 1], y[1, 2] = c01 / det, c11 / det, c12 / det
    y[2, 0], y[2, 1], y[2, 2] = c02 / det, c12 / det, c22 / det


@njit(cache=True, inline="always")
def _w_block(je: FloatArray, jp: FloatArray, p0: float, p1: float, w: FloatArray) -> None:
    for a in range(6):
        for m in range(3):
            w[a, m] = p0 * je[0, a] * jp[0, m] + p1 * je[1, a] * jp[1, m]


@njit(cache=True, parallel=True)
def eliminate_points(pat: PatternArrays, by_point: IntArray, point_ptr: IntArray,
                     group_ptr: IntArray, group_camera: IntArray, camera_ap: IntArray,
                     camera_free: IntArray, photo: IntArray, j_eo: FloatArray,
                     j_pt: FloatArray, weight: FloatArray, v_point: FloatArray,
                     b_point: FloatArray, z_ap: FloatArray, damping: float, s: FloatArray,
                     rhs: FloatArray, y_out: FloatArray, max_rays: int, bounds: IntArray,
                     s_extra: FloatArray, rhs_extra: FloatArray) -> None:
    """Subtract W Y W^T from ``s`` (holding U) and W Y b_p from ``rhs`` (holding b_c);
    ``y_out`` receives Y per point. ``camera_ap`` (n_cameras, n_ap): global indices of
    each camera's additional parameters (-1 padding); ``camera_free`` the same with -1 for
    the APs held fixed, whose entries are left alone (the hold sets them).

    The points are split into ``len(bounds) - 1`` ranges eliminated in parallel: the first
    sums into ``s`` and ``rhs``, range c > 0 into the zeroed ``s_extra[c - 1]`` and
    ``rhs_extra[c - 1]``, added afterwards (two ranges' points share photos)."""
    for c in prange(bounds.shape[0] - 1):
        if c == 0:
            _eliminate_range(pat, by_point, point_ptr, group_ptr, group_camera, camera_ap,
                             camera_free, photo, j_eo, j_pt, weight, v_point, b_point, z_ap,
                             damping, s, rhs, y_out, max_rays, bounds[0], bounds[1])
        else:
            _eliminate_range(pat, by_point, point_ptr, group_ptr, group_camera, camera_ap,
                             camera_free, photo, j_eo, j_pt, weight, v_point, b_point, z_ap,
                             damping,
                             s_extra[c - 1], rhs_extra[c - 1], y_out, max_rays, bounds[c],
                             bounds[c + 1])
    for c in range(s_extra.shape[0]):
        s += s_extra[c]
        rhs += rhs_extra[c]


@njit(cache=True)
def _eliminate_range(pat: PatternArrays, by_point: IntArray, point_ptr: IntArray,
                     group_ptr: IntArray, group_camera: IntArray, camera_ap: IntArray,
                     camera_free: IntArray, photo: IntArray, j_eo: FloatArray,
                     j_pt: FloatArray, weight: FloatArray, v_point: FloatArray,
                     b_point: FloatArray, z_ap: FloatArray, damping: float, s: FloatArray,
                     rhs: FloatArray, y_out: FloatArray, max_rays: int, j0: int,
                     j1: int) -> None:
    n_eo = 6 * (pat[1].shape[0] - 1)
    n_ap = camera_ap.shape[1]
    w = np.empty((max_rays, 6, 3))
    t = np.empty((max_rays, 6, 3))
    zy = np.empty((max_rays, n_ap, 3))  # a point has at most one group per ray
    yb = np.empty(3)
    for j in range(j0, j1):
        y = y_out[j]
        _inverse3(v_point[j], damping, y)
        for a in range(3):
            yb[a] = y[a, 0] * b_point[j, 0] + y[a, 1] * b_point[j, 1] + y[a, 2] * b_point[j, 2]
        lo, hi = point_ptr[j], point_ptr[j + 1]
        for q in range(hi - lo):
            k = by_point[lo + q]
            _w_block(j_eo[k], j_pt[k], weight[k, 0], weight[k, 1], w[q])
            for a in range(6):
                for m in range(3):
                    t[q, a, m] = w[q, a, 0] * y[0, m] + w[q, a, 1] * y[1, m] + w[q, a, 2] * y[2, m]
                rhs[6 * photo[k] + a] -= (w[q, a, 0] * yb[0] + w[q, a, 1] * yb[1]
                                          + w[q, a, 2] * yb[2])
        _photo_pairs(pat, by_point, lo, hi, photo, w, t, s)
        if n_ap:
            _ap_blocks(pat, n_eo, by_point, lo, hi, group_ptr[j], group_ptr[j + 1],
                       group_camera, camera_ap, camera_free, photo, z_ap, y, yb, w, zy, s,
                       rhs)


@njit(cache=True, inline="always")
def _photo_pairs(pat: PatternArrays, by_point: IntArray, lo: int, hi: int, photo: IntArray,
                 w: FloatArray, t: FloatArray, s: FloatArray) -> None:
    indptr = pat[0]
    for qa in range(hi - lo):
        pa = photo[by_point[lo + qa]]
        for qb in range(qa + 1):
            pb = photo[by_point[lo + qb]]
            if qa == qb:
                for c in range(6):
                    base = indptr[6 * pa + c] - c
                    for r in range(c, 6):
                        s[base + r] -= (t[qa, r, 0] * w[qb, c, 0] + t[qa, r, 1] * w[qb, c, 1]
                                        + t[qa, r, 2] * w[qb, c, 2])
                continue
            off = neighbour_offset(pat, pa, pb)
            if off < 0:
                raise ValueError("a photo pair is missing from the pattern")
            for c in range(6):
                base = indptr[6 * pb + c] + 6 - c + off
                for r in range(6):
                    s[base + r] -= (t[qa, r, 0] * w[qb, c, 0] + t[qa, r, 1] * w[qb, c, 1]
                                    + t[qa, r, 2] * w[qb, c, 2])


@njit(cache=True, inline="always")
def _ap_blocks(pat: PatternArrays, n_eo: int, by_point: IntArray, lo: int, hi: int,
               g_lo: int, g_hi: int, group_camera: IntArray, camera_ap: IntArray,
               camera_free: IntArray, photo: IntArray, z_ap: FloatArray, y: FloatArray,
               yb: FloatArray, w: FloatArray, zy: FloatArray, s: FloatArray,
               rhs: FloatArray) -> None:
    indptr = pat[0]
    n_ap = camera_ap.shape[1]
    for gq in range(g_hi - g_lo):
        g = g_lo + gq
        z = z_ap[g]
        ap = camera_free[group_camera[g]]
        n_free = 0
        for q in range(n_ap):
            if ap[q] < 0:
                continue
            n_free += 1
            for m in range(3):
                zy[gq, q, m] = z[q, 0] * y[0, m] + z[q, 1] * y[1, m] + z[q, 2] * y[2, m]
            rhs[n_eo + ap[q]] -= z[q, 0] * yb[0] + z[q, 1] * yb[1] + z[q, 2] * yb[2]
        if n_free == 0:
            continue
        for qb in range(hi - lo):
            pb = photo[by_point[lo + qb]]
            off = global_offset(pat, camera_ap[group_camera[g], 0], pb)
            if off < 0:
                raise ValueError("an additional parameter coupling is missing from the pattern")
            for c in range(6):
                base = indptr[6 * pb + c] + 6 - c + off
                for q in range(n_ap):
                    if ap[q] >= 0:
                        s[base + q] -= (zy[gq, q, 0] * w[qb, c, 0] + zy[gq, q, 1] * w[qb, c, 1]
                                        + zy[gq, q, 2] * w[qb, c, 2])
        for hq in range(gq + 1):
            h = g_lo + hq
            ah = camera_free[group_camera[h]]
            zh = z_ap[h]
            for c in range(n_ap):
                if ah[c] < 0:
                    continue
                base = indptr[n_eo + ah[c]] - ah[c]
                for q in range(n_ap):
                    if ap[q] >= ah[c]:
                        s[base + ap[q]] -= (zy[gq, q, 0] * zh[c, 0] + zy[gq, q, 1] * zh[c, 1]
                                            + zy[gq, q, 2] * zh[c, 2])


@njit(cache=True)
def back_substitute_points(photo: IntArray, point: IntArray, j_eo: FloatArray,
                           j_pt: FloatArray, weight: FloatArray, group_point: IntArray,
                           group_camera: IntArray, camera_ap: IntArray, z_ap: FloatArray,
                           n_eo: int, b_point: FloatArray, y_point: FloatArray,
                           dc: FloatArray, acc: FloatArray, dp: FloatArray) -> None:
    """dp = Y (b_p - W^T dc) per point (``acc``: work array like ``b_point``;
    ``camera_ap`` may leave out the held APs, whose dc is 0)."""
    acc[:] = b_point
    for k in range(photo.shape[0]):
        i, j = photo[k], point[k]
        for r in range(2):
            e = 0.0
            for a in range(6):
                e += j_eo[k, r, a] * dc[6 * i + a]
            e *= weight[k, r]
            for m in range(3):
                acc[j, m] -= j_pt[k, r, m] * e
    for g in range(group_point.shape[0]):
        ap = camera_ap[group_camera[g]]
        j = group_point[g]
        for q in range(ap.shape[0]):
            if ap[q] >= 0:
                d = dc[n_eo + ap[q]]
                for m in range(3):
                    acc[j, m] -= z_ap[g, q, m] * d
    for j in range(acc.shape[0]):
        for m in range(3):
            dp[j, m] = (y_point[j, m, 0] * acc[j, 0] + y_point[j, m, 1] * acc[j, 1]
                        + y_point[j, m, 2] * acc[j, 2])
