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
