"""Rotations and the collinearity equations.

Convention (photogrammetric, as in BINGO and PAT-B): R = R_omega R_phi R_kappa rotates
image-space vectors into object space, with

    R_omega = [[1, 0, 0], [0, cos w, -sin w], [0, sin w, cos w]]
    R_phi   = [[cos p, 0, sin p], [0, 1, 0], [-sin p, 0, cos p]]
    R_kappa = [[cos k, -sin k, 0], [sin k, cos k, 0], [0, 0, 1]]

Collinearity, with (u, v, w) = R^T (X - X0):

    x = x0 - c u / w,   y = y0 - c v / w

(x, y) in mm in the fiducial system, c the principal distance, (x0, y0) the principal point.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]


def rotation_matrix(opk: FloatArray) -> FloatArray:
    """R = R_omega R_phi R_kappa for angles ``opk`` of shape (3,) or (n, 3) [rad]."""
    a = np.atleast_2d(np.asarray(opk, dtype=np.float64))
    so, co = np.sin(a[:, 0]), np.cos(a[:, 0])
    sp, cp = np.sin(a[:, 1]), np.cos(a[:, 1])
    sk, ck = np.sin(a[:, 2]), np.cos(a[:, 2])
    r = np.empty((a.shape[0], 3, 3))
    r[:, 0, 0] = cp * ck
    r[:, 0, 1] = -cp * sk
    r[:, 0, 2] = sp
    r[:, 1, 0] = co * sk + so * sp * ck
    r[:, 1, 1] = co * ck - so * sp * sk
    r[:, 1, 2] = -so * cp
    r[:, 2, 0] = so * sk - co * sp * ck
    r[:, 2, 1] = so * ck + co * sp * sk
    r[:, 2, 2] = co * cp
    return r[0] if np.ndim(opk) == 1 else r


def angles_from_matrix(r: FloatArray) -> FloatArray:
    """Inverse of :func:`rotation_matrix` for (3, 3) or (n, 3, 3) matrices (|phi| < 90 deg)."""
    m = np.asarray(r, dtype=np.float64)
    single = m.ndim == 2
    m = m.reshape(-1, 3, 3)
    omega = np.arctan2(-m[:, 1, 2], m[:, 2, 2])
    phi = np.arcsin(np.clip(m[:, 0, 2], -1.0, 1.0))
    kappa = np.arctan2(-m[:, 0, 1], m[:, 0, 0])
    out = np.stack([omega, phi, kappa], axis=1)
    return out[0] if single else out


def project(
    centre: FloatArray,
    rotation: FloatArray,
    xyz: FloatArray,
    principal_distance: float | FloatArray,
    principal_point: FloatArray | tuple[float, float] = (0.0, 0.0),
) -> FloatArray:
    """Image coordinates [mm] of object points ``xyz`` (k, 3) in photos with projection
    centres ``centre`` (k, 3) and rotations ``rotation`` (k, 3, 3), row by row."""
    d = np.asarray(xyz) - np.asarray(centre)
    uvw = np.einsum("kji,kj->ki", rotation, d)
    c = np.asarray(principal_distance, dtype=np.float64)
    pp = np.asarray(principal_point, dtype=np.float64)
    c_col = c[..., None] if c.ndim else c
    return pp - c_col * uvw[:, :2] / uvw[:, 2:3]


def rotation_derivatives(opk: FloatArray) -> FloatArray:
    """dR/d omega, dR/d phi, dR/d kappa for angles (n, 3): array (n, 3, 3, 3), axis 1 the angle."""
    a = np.atleast_2d(np.asarray(opk, dtype=np.float64))
    n = a.shape[0]
    so, co = np.sin(a[:, 0]), np.cos(a[:, 0])
    sp, cp = np.sin(a[:, 1]), np.cos(a[:, 1])
    sk, ck = np.sin(a[:, 2]), np.cos(a[:, 2])
    zero, one = np.zeros(n), np.ones(n)
    rw = _stack3([one, zero, zero], [zero, co, -so], [zero, so, co])
    rp = _stack3([cp, zero, sp], [zero, one, zero], [-sp, zero, cp])
    rk = _stack3([ck, -sk, zero], [sk, ck, zero], [zero, zero, one])
    drw = _stack3([zero, zero, zero], [zero, -so, -co], [zero, co, -so])
    drp = _stack3([-sp, zero, cp], [zero, zero, zero], [-cp, zero, -sp])
    drk = _stack3([-sk, -ck, zero], [ck, -sk, zero], [zero, zero, zero])
    out = np.empty((n, 3, 3, 3))
    out[:, 0] = drw @ rp @ rk
    out[:, 1] = rw @ drp @ rk
    out[:, 2] = rw @ rp @ drk
    return out


def _stack3(r0: list[FloatArray], r1: list[FloatArray], r2: list[FloatArray]) -> FloatArray:
    return np.stack([np.stack(r0, -1), np.stack(r1, -1), np.stack(r2, -1)], axis=1)


def collinearity_jacobian(
    centre: FloatArray,
    opk: FloatArray,
    xyz: FloatArray,
    principal_distance: float | FloatArray,
    *,
    rotation: FloatArray | None = None,
    derivatives: FloatArray | None = None,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Projection and its partial derivatives, row by row.

    Returns ``(xy_reduced, d_eo, d_point)``: ``xy_reduced`` (k, 2) = -c (u, v) / w (the image
    coordinates relative to the principal point), ``d_eo`` (k, 2, 6) the derivatives with respect
    to X0, Y0, Z0, omega, phi, kappa and ``d_point`` (k, 2, 3) with respect to X, Y, Z.
    ``rotation`` (k, 3, 3) and ``derivatives`` (k, 3, 3, 3), when given, replace the ones
    computed from ``opk`` (e.g. computed once per photo and gathered per row).
    """
    opk = np.atleast_2d(opk)
    r = rotation_matrix(opk).reshape(-1, 3, 3) if rotation is None else rotation
    dr = rotation_derivatives(opk) if derivatives is None else derivatives
    d = np.asarray(xyz) - np.asarray(centre)
    uvw = np.einsum("kji,kj->ki", r, d)
    c = np.broadcast_to(np.asarray(principal_distance, dtype=np.float64), (len(d),))
    w = uvw[:, 2]
    xy = -c[:, None] * uvw[:, :2] / w[:, None]
    d_uvw = np.zeros((len(d), 2, 3))
    d_uvw[:, 0, 0] = -c / w
    d_uvw[:, 1, 1] = -c / w
    d_uvw[:, 0, 2] = c * uvw[:, 0] / w**2
    d_uvw[:, 1, 2] = c * uvw[:, 1] / w**2
    d_point = np.einsum("kab,kcb->kac", d_uvw, r)  # d_uvw @ R^T
    d_eo = np.empty((len(d), 2, 6))
    d_eo[:, :, :3] = -d_point
    duvw_dang = np.einsum("kacb,kc->kab", dr, d)  # (dR/da)^T d, (k, 3 angles, 3)
    d_eo[:, :, 3:] = np.einsum("kab,kcb->kac", d_uvw, duvw_dang)
    return xy, d_eo, d_point
