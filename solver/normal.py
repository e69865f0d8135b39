"""Normal equations with the object points eliminated (Schur complement, 3x3 blocks).

With camera-side unknowns c (EO + global parameters, :mod:`solver.params`) and points p,
the normal equations of the Gauss-Markov model (weights P, Jacobian A, residuals v)

    [ U    W ] [dc]   [b_c]          U = A_c^T P A_c,  W = A_c^T P A_p,  V = A_p^T P A_p,
    [ W^T  V ] [dp] = [b_p],         b = -A^T P v,

are reduced to the camera system ``S dc = b_c - W V^-1 b_p`` with
``S = U - W V^-1 W^T``; V is block diagonal (3x3 per point). Then
``dp = V^-1 (b_p - W^T dc)``. Levenberg-Marquardt damping lambda multiplies the diagonals
of U and V by (1 + lambda).

Because every image observation touches one photo's EO, one point and its camera's
additional parameters (AP), W is stored per image observation as ``W_e`` (k, 6, 3) and
``W_a`` (k, n_ap, 3); the AP part of W summed per (point, camera) is ``Z`` (n_groups, n_ap, 3).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from solver.block import FloatArray, IntArray
from solver.model import (
    ControlTerms,
    GnssTerms,
    ImageTerms,
    ImuTerms,
    State,
    control_residuals,
    gnss_jacobian,
    gnss_residuals,
    image_jacobian,
    image_residuals,
    imu_jacobian,
    imu_residuals,
)
from solver.params import ParameterLayout
from solver.sparse_pattern import BlockFamily, SymmetricPattern


@dataclass(frozen=True)
class Observations:
    """All observations used in the adjustment, prepared for the model functions."""

    image: ImageTerms
    gnss: GnssTerms
    imu: ImuTerms
    control: ControlTerms


def _sum_by(index: IntArray, values: FloatArray, n: int) -> FloatArray:
    """out[i] = sum of values[k] over k with index[k] == i (vectorized scatter-add)."""
    shape = values.shape[1:]
    size = int(np.prod(shape)) if shape else 1
    flat = (index[:, None] * size + np.arange(size)).ravel()
    out = np.bincount(flat, weights=values.reshape(len(index), size).ravel(), minlength=n * size)
    return out.reshape((n, *shape))


def _sum_sorted(index: IntArray, values: FloatArray, n: int) -> FloatArray:
    """Like :func:`_sum_by` for ``index`` sorted ascending (contiguous segments)."""
    out = np.zeros((n, *values.shape[1:]))
    if len(index) == 0:
        return out
    starts = np.flatnonzero(np.r_[True, index[1:] != index[:-1]])
    out[index[starts]] = np.add.reduceat(values, starts, axis=0)
    return out


def _segment_pairs(order: IntArray, key_sorted: IntArray) -> tuple[IntArray, IntArray]:
    """All ordered pairs (a, b) of rows sharing a key, given rows ``order`` sorted by key."""
    if len(order) == 0:
        return order, order
    starts = np.flatnonzero(np.r_[True, key_sorted[1:] != key_sorted[:-1]])
    lengths = np.diff(np.r_[starts, len(order)])
    seg_len = np.repeat(lengths, lengths)
    seg_start = np.repeat(starts, lengths)
    a_pos = np.repeat(np.arange(len(order)), seg_len)
    offsets = np.arange(len(a_pos)) - np.repeat(np.cumsum(seg_len) - seg_len, seg_len)
    b_pos = np.repeat(seg_start, seg_len) + offsets
    return order[a_pos], order[b_pos]


@dataclass(frozen=True)
class SchurStructure:
    """Fixed index structure of the Schur complement.

    ``pair_a``/``pair_b``: image-observation pairs on one point with photo(a) >= photo(b)
    (a == b included); ``group_point``/``group_camera``: the (point, camera) groups and
    ``obs_group`` the group of every image observation; ``kg_obs``/``kg_group``: every
    observation paired with every group of its point; ``gg_a``/``gg_b``: group pairs on one
    point with camera(a) >= camera(b).
    """

    pair_a: IntArray
    pair_b: IntArray
    group_point: IntArray
    group_camera: IntArray
    obs_group: IntArray
    kg_obs: IntArray
    kg_group: IntArray
    gg_a: IntArray
    gg_b: IntArray


def schur_structure(image: ImageTerms) -> SchurStructure:
    """The pair structure of the image observations (computed once per adjustment)."""
    order = np.argsort(image.point, kind="stable")
    a, b = _segment_pairs(order, image.point[order])
    keep = image.photo[a] >= image.photo[b]
    key = image.point * (int(image.camera.max(initial=0)) + 1) + image.camera
    uniq, obs_group = np.unique(key, return_inverse=True)
    n_cam = int(image.camera.max(initial=0)) + 1
    group_point, group_camera = uniq // n_cam, uniq % n_cam
    g_order = np.argsort(group_point, kind="stable")
    ga, gb = _segment_pairs(g_order, group_point[g_order])
    g_keep = group_camera[ga] >= group_camera[gb]
    # Observation k with every group of its point: pair obs (sorted by point) with groups.
    kg_obs, kg_group = _obs_group_pairs(image.point, group_point)
    return SchurStructure(a[keep], b[keep], group_point, group_camera, obs_group.ravel(),
                          kg_obs, kg_group, ga[g_keep], gb[g_keep])


def _obs_group_pairs(point: IntArray, group_point: IntArray) -> tuple[IntArray, IntArray]:
    n = len(point)
    rows = np.r_[np.arange(n), n + np.arange(len(group_point))]
    keys = np.r_[point, group_point]
    order = np.argsort(keys, kind="stable")
    a, b = _segment_pairs(order, keys[order])
    sel = (a < n) & (b >= n)
    return rows[a[sel]], rows[b[sel]] - n


class ReducedSystemBuilder:
    """Builds the reduced camera system of one adjustment; the pattern is fixed at setup.

    Block families of the pattern, in order: EO-EO per photo (image), AP-EO per photo
    (image), AP-AP per camera (image), GNSS per observation, IMU per observation,
    Schur EO-EO pairs, Schur AP-EO, Schur AP-AP.
    """

    def __init__(self, layout: ParameterLayout, obs: Observations) -> None:
        self.layout = layout
        self.obs = obs
        self.structure = schur_structure(obs.image)
        self.colmap = np.where(layout.camera_fixed, -1, np.arange(layout.n_camera_side))
        self.n_ap = obs.image.ap_index.shape[1]
        self.pattern = SymmetricPattern(layout.n_camera_side, self._families())

    def columns(self, columns: IntArray) -> IntArray:
        """Camera-side columns with the fixed ones (and -1) mapped to -1."""
        c = np.asarray(columns, dtype=np.int64)
        return np.where(c >= 0, self.colmap[np.maximum(c, 0)], -1)

    def ap_columns(self, camera: IntArray) -> IntArray:
        """Free camera-side columns (k, n_ap) of the additional parameters of ``camera``."""
        cam_ap = self.layout.camera_side(self.layout.ap_index)
        return self.columns(cam_ap[camera]) if self.n_ap else np.zeros((len(camera), 0), np.int64)

    _cols = columns
    _ap_cols = ap_columns

    def _families(self) -> list[BlockFamily]:
        lay, img, st, o = self.layout, self.obs.image, self.structure, self.obs
        photos = np.arange(lay.n_photos)
        eo = self._cols(lay.eo_columns(photos))
        photo_cam = self._photo_camera()
        cams = np.arange(len(lay.ap_index))
        ap_cam = self._ap_cols(cams)
        kg_cam, kg_photo = st.group_camera[st.kg_group], img.photo[st.kg_obs]
        pa, pb = img.photo[st.pair_a], img.photo[st.pair_b]
        gnss, imu = self._cols(o.gnss.columns), self._cols(o.imu.columns)
        ga, gb = st.group_camera[st.gg_a], st.group_camera[st.gg_b]
        return [
            BlockFamily(eo, eo, photos, photos),
            BlockFamily(ap_cam[photo_cam], eo, photo_cam, photos),
            BlockFamily(ap_cam, ap_cam, cams, cams),
            BlockFamily(gnss, gnss, np.arange(len(gnss)), np.arange(len(gnss))),
            BlockFamily(imu, imu, np.arange(len(imu)), np.arange(len(imu))),
            BlockFamily(eo[pa], eo[pb], pa, pb),
            BlockFamily(ap_cam[kg_cam], eo[kg_photo], kg_cam, kg_photo),
            BlockFamily(ap_cam[ga], ap_cam[gb], ga, gb),
        ]

    def _photo_camera(self) -> IntArray:
        cam = np.zeros(self.layout.n_photos, dtype=np.int64)
        cam[self.obs.image.photo] = self.obs.image.camera
        return cam

    def cost(self, s: State) -> float:
        """Weighted sum of squared residuals v^T P v."""
        o = self.obs
        total = float(np.sum(o.image.weight * image_residuals(s, o.image) ** 2))
        total += float(np.sum(o.gnss.weight * gnss_residuals(s, o.gnss) ** 2))
        total += float(np.sum(o.imu.weight * imu_residuals(s, o.imu) ** 2))
        total += float(np.sum(o.control.weight * control_residuals(s, o.control) ** 2))
        return total

    def linearize(self, s: State) -> Linearization:
        """Jacobians, U, V, W and right-hand sides at state ``s``."""
        return _linearize(self, s)


@dataclass
class Linearization:
    """Everything of one linearization that does not depend on the damping.

    Per image observation: residuals ``v_image`` (k, 2), Jacobians ``j_eo`` (k, 2, 6),
    ``j_point`` (k, 2, 3) (fixed point components zeroed), ``j_ap`` (k, 2, n_ap) and the
    W blocks ``w_eo`` (k, 6, 3), ``w_ap`` (k, n_ap, 3); GNSS ``v_gnss`` (g, 3),
    ``j_gnss`` (g, 3, 15); IMU ``v_imu`` (i, 3), ``j_imu`` (i, 3, 9); control ``v_control``.
    ``u_data``: U on the reduced pattern; ``u_diagonal``; ``b_camera``; ``v_point`` (m, 3, 3)
    and ``b_point`` (m, 3); ``z_ap`` (n_groups, n_ap, 3); ``cost`` = v^T P v.
    """

    v_image: FloatArray
    j_eo: FloatArray
    j_point: FloatArray
    j_ap: FloatArray
    w_eo: FloatArray
    w_ap: FloatArray
    v_gnss: FloatArray
    j_gnss: FloatArray
    v_imu: FloatArray
    j_imu: FloatArray
    v_control: FloatArray
    u_data: FloatArray
    u_diagonal: FloatArray
    b_camera: FloatArray
    v_point: FloatArray
    b_point: FloatArray
    z_ap: FloatArray
    cost: float


def _weighted_normal(jac: FloatArray, w: FloatArray,
                     v: FloatArray) -> tuple[FloatArray, FloatArray]:
    wj = jac * w[:, :, None]
    return np.matmul(wj.transpose(0, 2, 1), jac), -np.einsum("kri,kr->ki", wj, v)


def _linearize(bld: ReducedSystemBuilder, s: State) -> Linearization:
    lay, o, pat = bld.layout, bld.obs, bld.pattern
    img = o.image
    v_img, j_eo, j_pt = image_jacobian(s, img)
    j_pt = j_pt * ~lay.point_fixed[img.point][:, None, :]
    j_ap = img.ap_design
    wimg = img.weight[:, :, None]
    w_eo = np.matmul((j_eo * wimg).transpose(0, 2, 1), j_pt)
    w_ap = np.matmul((j_ap * wimg).transpose(0, 2, 1), j_pt)
    n_ee, b_e = _weighted_normal(j_eo, img.weight, v_img)
    n_c = lay.n_camera_side
    b_cam = np.zeros(n_c)
    b_cam[: 6 * lay.n_photos] = _sum_sorted(img.photo, b_e, lay.n_photos).ravel()
    u = pat.accumulate(0, _sum_sorted(img.photo, n_ee, lay.n_photos))
    if bld.n_ap:
        u += _ap_normals(bld, img, j_eo, j_ap, v_img, b_cam)
    v_g, j_g = gnss_jacobian(s, o.gnss)
    n_g, b_g = _weighted_normal(j_g, o.gnss.weight, v_g)
    u += pat.accumulate(3, n_g)
    _scatter(b_cam, bld._cols(o.gnss.columns), b_g)
    v_i, j_i = imu_jacobian(s, o.imu)
    n_i, b_i = _weighted_normal(j_i, o.imu.weight, v_i)
    u += pat.accumulate(4, n_i)
    _scatter(b_cam, bld._cols(o.imu.columns), b_i)
    fixed = bld.colmap < 0
    b_cam[fixed] = 0.0
    u_diag = u[pat.diagonal].copy()
    u[pat.diagonal[fixed]] += 1.0
    v_pt, b_pt, v_c = _point_normals(lay, o, s, j_pt, v_img)
    z_ap = _sum_by(bld.structure.obs_group, w_ap, len(bld.structure.group_point))
    return Linearization(v_img, j_eo, j_pt, j_ap, w_eo, w_ap, v_g, j_g, v_i, j_i, v_c, u,
                         u_diag, b_cam, v_pt, b_pt, z_ap, bld.cost(s))


def _scatter(b: FloatArray, cols: IntArray, values: FloatArray) -> None:
    """b[cols] += values, summing repeated columns; -1 columns are skipped."""
    ok = cols >= 0
    b += np.bincount(cols[ok], weights=values[ok], minlength=len(b))


def _ap_normals(bld: ReducedSystemBuilder, img: ImageTerms, j_eo: FloatArray, j_ap: FloatArray,
                v_img: FloatArray, b_cam: FloatArray) -> FloatArray:
    lay, pat = bld.layout, bld.pattern
    wj_ap = j_ap * img.weight[:, :, None]
    n_ae = np.matmul(wj_ap.transpose(0, 2, 1), j_eo)
    u = pat.accumulate(1, _sum_sorted(img.photo, n_ae, lay.n_photos))
    n_cam = len(lay.ap_index)
    n_aa = np.zeros((n_cam, bld.n_ap, bld.n_ap))
    b_a = -np.einsum("kri,kr->ki", wj_ap, v_img)
    for c in range(n_cam):
        sel = slice(None) if n_cam == 1 else img.camera == c
        flat_w = wj_ap[sel].reshape(-1, bld.n_ap)
        n_aa[c] = flat_w.T @ j_ap[sel].reshape(-1, bld.n_ap)
    _scatter(b_cam, bld._ap_cols(img.camera), b_a)
    return u + pat.accumulate(2, n_aa)


def _point_normals(lay: ParameterLayout, o: Observations, s: State, j_pt: FloatArray,
                   v_img: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    img, ctl = o.image, o.control
    n_pp, b_p = _weighted_normal(j_pt, img.weight, v_img)
    v_pt = _sum_by(img.point, n_pp, lay.n_points)
    b_pt = _sum_by(img.point, b_p, lay.n_points)
    v_c = control_residuals(s, ctl)
    np.add.at(v_pt, (ctl.point, ctl.component, ctl.component), ctl.weight)
    np.add.at(b_pt, (ctl.point, ctl.component), -ctl.weight * v_c)
    held = lay.point_fixed | ~lay.point_active[:, None]
    idx = np.nonzero(held)
    v_pt[idx[0], idx[1], idx[1]] += 1.0
    return v_pt, b_pt, v_c
