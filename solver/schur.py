"""Schur complement of the point blocks and back-substitution (vectorized, no point loops)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from solver.block import FloatArray
from solver.normal import Linearization, ReducedSystemBuilder, _scatter, _sum_by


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


def _inverse3(v: FloatArray) -> FloatArray:
    """Inverse of symmetric 3x3 blocks by the adjugate (vectorized)."""
    a, b, c = v[:, 0, 0], v[:, 0, 1], v[:, 0, 2]
    d, e, f = v[:, 1, 1], v[:, 1, 2], v[:, 2, 2]
    co = np.empty_like(v)
    co[:, 0, 0] = d * f - e * e
    co[:, 0, 1] = co[:, 1, 0] = c * e - b * f
    co[:, 0, 2] = co[:, 2, 0] = b * e - c * d
    co[:, 1, 1] = a * f - c * c
    co[:, 1, 2] = co[:, 2, 1] = b * c - a * e
    co[:, 2, 2] = a * d - b * b
    det = a * co[:, 0, 0] + b * co[:, 0, 1] + c * co[:, 0, 2]
    return co / det[:, None, None]


def damped_points(lin: Linearization, damping: float) -> FloatArray:
    """V + lambda diag(V) per point."""
    v = lin.v_point
    if damping == 0.0:
        return v
    v = v.copy()
    idx = np.arange(3)
    v[:, idx, idx] *= 1.0 + damping
    return v


def reduce(bld: ReducedSystemBuilder, lin: Linearization, damping: float) -> Reduction:
    """Eliminate the points: S and the reduced right-hand side at ``damping``."""
    st, img, pat = bld.structure, bld.obs.image, bld.pattern
    y = _inverse3(damped_points(lin, damping))
    t_eo = np.matmul(lin.w_eo, y[img.point])
    schur = pat.accumulate(5, np.matmul(t_eo[st.pair_a], lin.w_eo[st.pair_b].transpose(0, 2, 1)))
    yb = np.einsum("pij,pj->pi", y, lin.b_point)
    rhs = lin.b_camera.copy()
    e_cols = bld._cols(bld.layout.eo_columns(img.photo))
    _scatter(rhs, e_cols, -np.einsum("kij,kj->ki", lin.w_eo, yb[img.point]))
    if bld.n_ap:
        schur += _ap_schur(bld, lin, y, t_eo, yb, rhs)
    s_data = lin.u_data - schur
    if damping:
        s_data[pat.diagonal] += damping * lin.u_diagonal
    return Reduction(damping, y, s_data, rhs)


def _ap_schur(bld: ReducedSystemBuilder, lin: Linearization, y: FloatArray, t_eo: FloatArray,
              yb: FloatArray, rhs: FloatArray) -> FloatArray:
    st, pat = bld.structure, bld.pattern
    z = lin.z_ap
    ae = np.matmul(z[st.kg_group], t_eo[st.kg_obs].transpose(0, 2, 1))
    zy = np.matmul(z, y[st.group_point])
    aa = np.matmul(zy[st.gg_a], z[st.gg_b].transpose(0, 2, 1))
    _scatter(rhs, bld._ap_cols(st.group_camera), -np.einsum("gij,gj->gi", z, yb[st.group_point]))
    return pat.accumulate(6, ae) + pat.accumulate(7, aa)


def back_substitute(bld: ReducedSystemBuilder, lin: Linearization, red: Reduction,
                    dc: FloatArray) -> FloatArray:
    """Point corrections dp = V^-1 (b_p - W^T dc), shape (m, 3)."""
    lay, img, st = bld.layout, bld.obs.image, bld.structure
    dc = np.where(bld.colmap >= 0, dc, 0.0)
    eo = dc[: 6 * lay.n_photos].reshape(-1, 6)
    wt_dc = np.einsum("kij,ki->kj", lin.w_eo, eo[img.photo])
    acc = lin.b_point - _sum_by(img.point, wt_dc, lay.n_points)
    if bld.n_ap:
        ap_cols = lay.camera_side(lay.ap_index)[st.group_camera]
        dap = np.where(ap_cols >= 0, dc[np.maximum(ap_cols, 0)], 0.0)
        acc -= _sum_by(st.group_point, np.einsum("gij,gi->gj", lin.z_ap, dap), lay.n_points)
    return np.einsum("pij,pj->pi", red.y_point, acc)
