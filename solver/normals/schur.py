"""Schur complement of the point blocks and back-substitution (compiled kernels,
:mod:`solver.normals.schur_kernels`; no loop in Python over photos or points)."""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from solver.block import FloatArray, IntArray
from solver.normals.normal import Linearization, ReducedSystemBuilder
from solver.normals.schur_kernels import back_substitute_points, eliminate_points

MIN_OBS_PER_THREAD = 20_000


@dataclass(frozen=True)
class Reduction:
    """The reduced camera system of one linearization at one damping.

    ``y_point`` (m, 3, 3) = (V + lambda diag V)^-1, ``s_data`` the lower triangle of
    S = U - W V^-1 W^T on the builder's pattern, ``rhs`` = b_c - W V^-1 b_p.
    """

    damping: float
    y_point: FloatArray
    s_data: FloatArray
    rhs: FloatArray


def reduce(bld: ReducedSystemBuilder, lin: Linearization, damping: float,
           ranges: int | None = None) -> Reduction:
    """Eliminate the points: S and the reduced right-hand side at ``damping``, in
    ``ranges`` parallel point ranges (default: one per thread on large blocks)."""
    st, img, pat = bld.structure, bld.obs.image, bld.pattern
    s_data = bld.work.take("s_data", lin.u_data.shape)
    rhs = bld.work.take("rhs", lin.b_camera.shape)
    np.copyto(s_data, lin.u_data)
    np.copyto(rhs, lin.b_camera)
    y = bld.work.take("y_point", lin.v_point.shape)
    bounds = _point_ranges(st.point_ptr, ranges)
    n_extra = len(bounds) - 2
    s_extra = bld.work.take("s_extra", (n_extra, len(s_data)), zero=True)
    rhs_extra = bld.work.take("rhs_extra", (n_extra, len(rhs)), zero=True)
    eliminate_points(pat.arrays, st.by_point, st.point_ptr, st.group_ptr, st.group_camera,
                     bld.camera_ap, bld.camera_ap_free, img.photo, lin.j_eo, lin.j_point,
                     lin.weight, lin.v_point, lin.b_point, lin.z_ap, float(damping), s_data,
                     rhs, y,
                     st.max_rays, bounds, s_extra, rhs_extra)
    pat.hold(s_data, bld.held, bld.fixed_diagonal)
    rhs[bld.layout.camera_fixed] = 0.0
    if damping:
        s_data[pat.diagonal] += damping * lin.u_diagonal
    return Reduction(damping, y, s_data, rhs)


def _point_ranges(point_ptr: IntArray, ranges: int | None) -> IntArray:
    """Point ranges with about equal numbers of image observations, by default one per
    thread (one for small blocks, where a thread costs more than it saves)."""
    n_obs = int(point_ptr[-1])
    n = ranges or max(1, min(numba.get_num_threads(), n_obs // MIN_OBS_PER_THREAD))
    targets = np.linspace(0, n_obs, n + 1)
    bounds = np.searchsorted(point_ptr, targets, side="left").astype(np.int64)
    bounds[0], bounds[-1] = 0, len(point_ptr) - 1
    return bounds


def back_substitute(bld: ReducedSystemBuilder, lin: Linearization, red: Reduction,
                    dc: FloatArray) -> FloatArray:
    """Point corrections dp = V^-1 (b_p - W^T dc), shape (m, 3)."""
    lay, img, st = bld.layout, bld.obs.image, bld.structure
    dc = np.where(bld.colmap >= 0, dc, 0.0)
    dp = np.empty((lay.n_points, 3))
    acc = bld.work.take("point_sum", (lay.n_points, 3))
    back_substitute_points(img.photo, img.point, lin.j_eo, lin.j_point, lin.weight,
                           st.group_point, st.group_camera, bld.camera_ap_free, lin.z_ap,
                           6 * lay.n_photos, lin.b_point, red.y_point, dc, acc, dp)
    return dp
