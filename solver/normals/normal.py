"""Normal equations with the object points eliminated (Schur complement, 3x3 blocks).

With camera-side unknowns c (EO + global parameters, :mod:`solver.adjustment.params`) and points p,
the normal equations of the Gauss-Markov model (weights P, Jacobian A, residuals v)

    [ U    W ] [dc]   [b_c]          U = A_c^T P A_c,  W = A_c^T P A_p,  V = A_p^T P A_p,
    [ W^T  V ] [dp] = [b_p],         b = -A^T P v,

are reduced to the camera system ``S dc = b_c - W V^-1 b_p`` with
``S = U - W V^-1 W^T``; V is block diagonal (3x3 per point). Then
``dp = V^-1 (b_p - W^T dc)``. Levenberg-Marquardt damping lambda multiplies the diagonals
of U and V by (1 + lambda).

Because every image observation touches one photo's EO, one point and its camera's
additional parameters (AP), W is per image observation ``W_e = J_eo^T P J_pt`` (6, 3) and
``W_a = J_ap^T P J_pt`` (n_ap, 3); the AP part of W summed per (point, camera) is ``Z``
(n_groups, n_ap, 3). The image part is computed by compiled kernels
(:mod:`solver.normals.kernels`) over the observations sorted by photo, summed straight
into the fixed pattern of S (:mod:`solver.normals.pattern`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from solver.adjustment.model import (
    ControlTerms,
    GnssTerms,
    ImageTerms,
    ImuTerms,
    State,
    control_residuals,
    gnss_jacobian,
    gnss_residuals,
    imu_jacobian,
    imu_residuals,
)
from solver.adjustment.params import ParameterLayout
from solver.block import FloatArray, IntArray
from solver.normals.kernels import add_normals, image_cost, image_linearization
from solver.normals.pattern import CameraPattern
from solver.normals.point_structure import SchurStructure, camera_couplings, schur_structure
from solver.normals.rotation_kernels import rotations
from solver.normals.work_arrays import WorkArrays

__all__ = ["Linearization", "Observations", "ReducedSystemBuilder", "SchurStructure",
           "schur_structure"]


@dataclass(frozen=True)
class Observations:
    """All observations used in the adjustment, prepared for the model functions."""

    image: ImageTerms
    gnss: GnssTerms
    imu: ImuTerms
    control: ControlTerms


class ReducedSystemBuilder:
    """Builds the reduced camera system of one adjustment; the pattern is fixed at setup,
    the large arrays of a linearization or reduction are reused (``work``) once nothing
    refers to them."""

    def __init__(self, layout: ParameterLayout, obs: Observations) -> None:
        self.layout = layout
        self.obs = obs
        self.structure = schur_structure(obs.image, layout.n_points)
        self.colmap = np.where(layout.camera_fixed, -1, np.arange(layout.n_camera_side))
        self.n_ap = obs.image.ap_index.shape[1]
        self.ap_free = _free(layout, obs.image.ap_index)
        """The image rows' AP indices (``ap_index``) with -1 for the APs held fixed."""
        self.camera_ap = _camera_ap(layout)
        self.camera_ap_free = _free(layout, self.camera_ap)
        """``camera_ap`` with -1 for the APs held fixed."""
        pairs, global_photo = camera_couplings(self.structure, obs, layout, self.camera_ap)
        self.pattern = CameraPattern(layout.n_photos, layout.n_global, pairs, global_photo)
        fixed = layout.camera_fixed
        self.held = self.pattern.held_entries(fixed)
        self.fixed_diagonal = self.pattern.diagonal[fixed]
        self._kept = self._kept_pattern()
        self.work = WorkArrays()

    def _kept_pattern(self) -> tuple[IntArray, np.ndarray, np.ndarray] | None:
        """(positions, indices, indptr) of the pattern without the held couplings."""
        if not len(self.held):
            return None
        pat = self.pattern
        keep = np.ones(pat.nnz, dtype=bool)
        keep[self.held] = False
        per_column = np.add.reduceat(keep.astype(np.int32), pat.indptr[:-1].astype(np.int64))
        indptr = np.zeros(pat.n + 1, dtype=np.int32)
        np.cumsum(per_column, out=indptr[1:])
        positions = np.flatnonzero(keep)
        return positions, pat.indices[positions], indptr

    def matrix(self, data: FloatArray) -> sp.csc_matrix:
        """S (or U) from the pattern's ``data`` as the lower triangle in CSC. The couplings of
        held parameters (zero) are left out, so that the factor has no fill for them: with
        Gruen's 44 APs and the drifts held, a factorization of the 3,400-photo system costs a
        third less and its selected inversion a quarter less."""
        if self._kept is None:
            return self.pattern.matrix(data)
        positions, indices, indptr = self._kept
        n = self.pattern.n
        return sp.csc_matrix((data[positions], indices, indptr), shape=(n, n))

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

    def cost(self, s: State) -> float:
        """Weighted sum of squared residuals v^T P v."""
        o, img = self.obs, self.obs.image.at(s.globals_)
        rot, drot = _rotations(s)
        total = image_cost(s.eo, s.xyz, s.globals_, rot, drot, img.photo, img.point, img.xy,
                           img.weight, img.principal_distance, img.principal_point,
                           img.ap_design, img.ap_index, img.ap_offset)
        return total + _other_cost(o, gnss_residuals(s, o.gnss), imu_residuals(s, o.imu),
                                   control_residuals(s, o.control))

    def linearize(self, s: State) -> Linearization:
        """Jacobians, U, V, Z and right-hand sides at state ``s``."""
        return _linearize(self, s)


def _free(layout: ParameterLayout, ap: IntArray) -> IntArray:
    """Global AP indices ``ap`` (-1 padding) with -1 also for the APs held fixed."""
    held = layout.camera_fixed[6 * layout.n_photos + np.maximum(ap, 0)]
    return np.where((ap >= 0) & ~held, ap, -1)


def _camera_ap(layout: ParameterLayout) -> IntArray:
    ap = np.ascontiguousarray(layout.ap_index, dtype=np.int64)
    for row in ap:
        used = row[row >= 0]
        if len(used) and (np.any(row[: len(used)] < 0) or np.any(np.diff(used) != 1)):
            raise ValueError("additional parameters of a camera must have consecutive indices")
    return ap.reshape(len(ap), -1)


def _rotations(s: State) -> tuple[FloatArray, FloatArray]:
    r, dr = rotations(np.ascontiguousarray(s.eo[:, 3:]))
    return r, dr


@dataclass
class Linearization:
    """Everything of one linearization that does not depend on the damping.

    Per image observation: residuals ``v_image`` (k, 2), Jacobians ``j_eo`` (k, 2, 6),
    ``j_point`` (k, 2, 3) (fixed point components zeroed), ``j_ap`` (k, 2, n_ap);
    GNSS ``v_gnss`` (g, 3), ``j_gnss`` (g, 3, 15); IMU ``v_imu`` (i, 3), ``j_imu``
    (i, 3, 9); control ``v_control``. ``u_data``: U on the reduced pattern (rows and
    columns of fixed parameters zeroed, their diagonal 1); ``u_diagonal`` (0 for fixed
    parameters); ``b_camera``; ``v_point`` (m, 3, 3) and ``b_point`` (m, 3); ``z_ap``
    (n_groups, n_ap, 3); ``cost`` = v^T P v. ``weight`` is the image weights (k, 2) used.
    """

    v_image: FloatArray
    j_eo: FloatArray
    j_point: FloatArray
    j_ap: FloatArray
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
    weight: FloatArray

    @property
    def w_eo(self) -> FloatArray:
        """W_e = J_eo^T P J_pt per image observation (k, 6, 3), computed on demand."""
        return np.matmul((self.j_eo * self.weight[:, :, None]).transpose(0, 2, 1), self.j_point)

    @property
    def w_ap(self) -> FloatArray:
        """W_a = J_ap^T P J_pt per image observation (k, n_ap, 3), computed on demand."""
        return np.matmul((self.j_ap * self.weight[:, :, None]).transpose(0, 2, 1), self.j_point)


def _linearize(bld: ReducedSystemBuilder, s: State) -> Linearization:
    lay, o, pat = bld.layout, bld.obs, bld.pattern
    img, k = o.image.at(s.globals_), len(o.image.photo)
    work = bld.work
    u = work.take("u", (pat.nnz,), zero=True)
    b_cam = work.take("b_camera", (lay.n_camera_side,), zero=True)
    v_img, j_eo = work.take("v_image", (k, 2)), work.take("j_eo", (k, 2, 6))
    j_pt = work.take("j_point", (k, 2, 3))
    v_pt = work.take("v_point", (lay.n_points, 3, 3), zero=True)
    b_pt = work.take("b_point", (lay.n_points, 3), zero=True)
    z_ap = work.take("z_ap", (len(bld.structure.group_point), bld.n_ap, 3), zero=True)
    n_cameras = int(img.camera.max()) + 1 if k and bld.n_ap else 0
    uaa = work.take("u_aa", (n_cameras, bld.n_ap, bld.n_ap), zero=True)
    rot, drot = _rotations(s)
    cost = image_linearization(s.eo, s.xyz, s.globals_, rot, drot, img.photo, img.point, img.xy,
                        img.weight, img.principal_distance, img.principal_point,
                        img.ap_design, img.ap_index, img.ap_offset, bld.ap_free, img.dc_column,
                        lay.point_fixed, bld.structure.obs_group, img.camera, uaa,
                        pat.arrays, v_img, j_eo, j_pt, u, b_cam, v_pt, b_pt, z_ap)
    v_g, j_g = gnss_jacobian(s, o.gnss)
    add_normals(pat.arrays, o.gnss.columns, j_g, o.gnss.weight, v_g, u, b_cam)
    v_i, j_i = imu_jacobian(s, o.imu)
    add_normals(pat.arrays, o.imu.columns, j_i, o.imu.weight, v_i, u, b_cam)
    fixed = lay.camera_fixed
    b_cam[fixed] = 0.0
    pat.hold(u, bld.held, bld.fixed_diagonal)
    u_diag = u[pat.diagonal]
    u_diag[fixed] = 0.0
    v_c = _control_normals(lay, o.control, s, v_pt, b_pt)
    cost += _other_cost(o, v_g, v_i, v_c)
    return Linearization(v_img, j_eo, j_pt, img.ap_design, v_g, j_g, v_i, j_i, v_c, u, u_diag,
                         b_cam, v_pt, b_pt, z_ap, float(cost), img.weight)


def _other_cost(o: Observations, v_g: FloatArray, v_i: FloatArray, v_c: FloatArray) -> float:
    total = float(np.sum(o.gnss.weight * v_g**2))
    total += float(np.sum(o.imu.weight * v_i**2))
    return total + float(np.sum(o.control.weight * v_c**2))


def _control_normals(lay: ParameterLayout, ctl: ControlTerms, s: State, v_pt: FloatArray,
                     b_pt: FloatArray) -> FloatArray:
    v_c = control_residuals(s, ctl)
    np.add.at(v_pt, (ctl.point, ctl.component, ctl.component), ctl.weight)
    np.add.at(b_pt, (ctl.point, ctl.component), -ctl.weight * v_c)
    held = lay.point_fixed | ~lay.point_active[:, None]
    idx = np.nonzero(held)
    v_pt[idx[0], idx[1], idx[1]] += 1.0
    return v_c
