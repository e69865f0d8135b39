"""Lens distortion models of a camera, in the solver's image system (mm, y up, origin at the
format centre; ``xbar = x - x0``, ``ybar = y - y0`` the principal-point system).

Backward model (``"brown"``: AICON, PhotoModeler, BINGO, DBAT), a correction of the measured
coordinates about the principal point, which is the centre of the distortion::

    x_ideal = x + Bx(xbar, ybar),   y_ideal = y + By(xbar, ybar)
    Bx = xbar R + P1 (r^2 + 2 xbar^2) + 2 P2 xbar ybar + B1 xbar + B2 ybar
    By = ybar R + 2 P1 xbar ybar + P2 (r^2 + 2 ybar^2)
    R = K1 (r^2 - r0^2) + K2 (r^4 - r0^4) + K3 (r^6 - r0^6),   r^2 = xbar^2 + ybar^2

with K in mm^-2, mm^-4, mm^-6, P in mm^-1, B dimensionless and r0 the balancing radius [mm]
(0: none). Forward models (Pix4D, Metashape, COLMAP/OpenCV) map the *ideal* normalised
coordinates of their program to distorted ones (:func:`forward_distort`, formulas there).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from solver.block import FloatArray

BROWN_KEYS = ("k1", "k2", "k3", "p1", "p2", "b1", "b2", "r0")
FORWARD_KEYS: dict[str, tuple[str, ...]] = {
    "opencv": ("k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6", "s1", "s2", "s3", "s4"),
    "metashape": ("k1", "k2", "k3", "k4", "p1", "p2", "p3", "p4", "b1", "b2"),
    "pix4d": ("r1", "r2", "r3", "t1", "t2"),
}
DISTORTION_MODELS = ("brown", *FORWARD_KEYS)
_INVERSION_STEPS = 30


def check_coefficients(model: str, coefficients: Mapping[str, float]) -> None:
    """Raise ValueError for an unknown model or coefficient."""
    known = BROWN_KEYS if model == "brown" else FORWARD_KEYS.get(model)
    if known is None:
        raise ValueError(f"unknown distortion model {model!r} "
                         f"(one of {', '.join(DISTORTION_MODELS)})")
    unknown = set(coefficients) - set(known)
    if unknown:
        raise ValueError(f"{model} distortion: unknown coefficients {sorted(unknown)} "
                         f"(known: {', '.join(known)})")


def _k(coefficients: Mapping[str, float], keys: tuple[str, ...]) -> dict[str, float]:
    return {key: float(coefficients.get(key, 0.0)) for key in keys}


def brown(xbar: FloatArray, ybar: FloatArray,
          coefficients: Mapping[str, float]) -> tuple[FloatArray, FloatArray]:
    """The backward Brown correction (Bx, By) [mm] at ``xbar, ybar`` [mm, pp system]."""
    check_coefficients("brown", coefficients)
    k = _k(coefficients, BROWN_KEYS)
    r2 = xbar * xbar + ybar * ybar
    q2 = k["r0"] ** 2
    radial = k["k1"] * (r2 - q2) + k["k2"] * (r2**2 - q2**2) + k["k3"] * (r2**3 - q2**3)
    bx = xbar * radial + k["p1"] * (r2 + 2 * xbar * xbar) + 2 * k["p2"] * xbar * ybar
    bx = bx + k["b1"] * xbar + k["b2"] * ybar
    by = ybar * radial + 2 * k["p1"] * xbar * ybar + k["p2"] * (r2 + 2 * ybar * ybar)
    return bx, by


def brown_partials(xbar: FloatArray, ybar: FloatArray,
                   coefficients: Mapping[str, float]) -> FloatArray:
    """d(Bx, By)/d(xbar, ybar) of :func:`brown`, shape (k, 2, 2)."""
    k = _k(coefficients, BROWN_KEYS)
    r2 = xbar * xbar + ybar * ybar
    q2 = k["r0"] ** 2
    radial = k["k1"] * (r2 - q2) + k["k2"] * (r2**2 - q2**2) + k["k3"] * (r2**3 - q2**3)
    slope = k["k1"] + 2 * k["k2"] * r2 + 3 * k["k3"] * r2**2  # dR / d(r^2)
    out = np.empty((len(xbar), 2, 2))
    out[:, 0, 0] = radial + 2 * xbar * xbar * slope + 6 * k["p1"] * xbar + 2 * k["p2"] * ybar
    out[:, 0, 0] += k["b1"]
    out[:, 0, 1] = 2 * xbar * ybar * slope + 2 * k["p1"] * ybar + 2 * k["p2"] * xbar + k["b2"]
    out[:, 1, 0] = 2 * xbar * ybar * slope + 2 * k["p1"] * ybar + 2 * k["p2"] * xbar
    out[:, 1, 1] = radial + 2 * ybar * ybar * slope + 2 * k["p1"] * xbar + 6 * k["p2"] * ybar
    return out


def to_normalised(model: str, xbar: FloatArray, ybar: FloatArray,
                  c: float) -> tuple[FloatArray, FloatArray]:
    """The program's normalised camera coordinates of image point (xbar, ybar) [mm].

    COLMAP/OpenCV, Metashape and Pix4D: the normalised coordinates of the y-down pixel frame
    (camera x right, y down, z forward, (X/Z, Y/Z)), so ``(xbar / c, -ybar / c)``. For Pix4D
    this is what its own deliveries show (a real params folder reprojects its tie points to
    1.1 px with it, 2.8 px with the PATB frame's (X'/Z', Y'/Z') that its manual's angle
    convention suggests: the tangential terms change sign).
    """
    return xbar / c, -ybar / c


def from_normalised(model: str, xn: FloatArray, yn: FloatArray,
                    c: float) -> tuple[FloatArray, FloatArray]:
    """Inverse of :func:`to_normalised`."""
    return c * xn, -c * yn


def forward_distort(model: str, xn: FloatArray, yn: FloatArray,
                    coefficients: Mapping[str, float]) -> tuple[FloatArray, FloatArray]:
    """Distorted normalised coordinates from ideal ones (x, y), as each program defines it.

    - ``opencv`` (COLMAP's OPENCV / FULL_OPENCV / RADIAL / SIMPLE_RADIAL; OpenCV's
      ``projectPoints`` with the rational and thin-prism terms)::

          x' = x (1 + k1 r^2 + k2 r^4 + k3 r^6) / (1 + k4 r^2 + k5 r^4 + k6 r^6)
               + 2 p1 x y + p2 (r^2 + 2 x^2) + s1 r^2 + s2 r^4
          y' = y (...) / (...) + p1 (r^2 + 2 y^2) + 2 p2 x y + s3 r^2 + s4 r^4

    - ``metashape`` (Agisoft Metashape frame camera; b1, b2 here as fractions of f, i.e.
      Metashape's B1 / f, B2 / f)::

          x' = x (1 + K1 r^2 + K2 r^4 + K3 r^6 + K4 r^8)
               + (P1 (r^2 + 2 x^2) + 2 P2 x y) (1 + P3 r^2 + P4 r^4),  then x' + b1 x' + b2 y'
          y' = y (...) + (P2 (r^2 + 2 y^2) + 2 P1 x y) (1 + P3 r^2 + P4 r^4)

    - ``pix4d`` (Pix4D perspective lens)::

          x' = x (1 + R1 r^2 + R2 r^4 + R3 r^6) + 2 T1 x y + T2 (r^2 + 2 x^2)
          y' = y (1 + R1 r^2 + R2 r^4 + R3 r^6) + 2 T2 x y + T1 (r^2 + 2 y^2)
    """
    check_coefficients(model, coefficients)
    k = _k(coefficients, FORWARD_KEYS[model])
    r2 = xn * xn + yn * yn
    if model == "opencv":
        radial = ((1 + k["k1"] * r2 + k["k2"] * r2**2 + k["k3"] * r2**3)
                  / (1 + k["k4"] * r2 + k["k5"] * r2**2 + k["k6"] * r2**3))
        xd = xn * radial + 2 * k["p1"] * xn * yn + k["p2"] * (r2 + 2 * xn * xn)
        yd = yn * radial + k["p1"] * (r2 + 2 * yn * yn) + 2 * k["p2"] * xn * yn
        return xd + k["s1"] * r2 + k["s2"] * r2**2, yd + k["s3"] * r2 + k["s4"] * r2**2
    if model == "metashape":
        radial = 1 + k["k1"] * r2 + k["k2"] * r2**2 + k["k3"] * r2**3 + k["k4"] * r2**4
        tang = 1 + k["p3"] * r2 + k["p4"] * r2**2
        xd = xn * radial + (k["p1"] * (r2 + 2 * xn * xn) + 2 * k["p2"] * xn * yn) * tang
        yd = yn * radial + (k["p2"] * (r2 + 2 * yn * yn) + 2 * k["p1"] * xn * yn) * tang
        return xd + k["b1"] * xd + k["b2"] * yd, yd
    radial = 1 + k["r1"] * r2 + k["r2"] * r2**2 + k["r3"] * r2**3
    xd = xn * radial + 2 * k["t1"] * xn * yn + k["t2"] * (r2 + 2 * xn * xn)
    yd = yn * radial + 2 * k["t2"] * xn * yn + k["t1"] * (r2 + 2 * yn * yn)
    return xd, yd


def forward_undistort(model: str, xd: FloatArray, yd: FloatArray,
                      coefficients: Mapping[str, float],
                      tolerance: float = 1e-14) -> tuple[FloatArray, FloatArray]:
    """Ideal normalised coordinates whose :func:`forward_distort` is (xd, yd): Newton's
    method with a central-difference Jacobian per point; raises ValueError where it does not
    converge (beyond the range where the model is invertible)."""
    x, y = xd.copy(), yd.copy()
    for _ in range(_INVERSION_STEPS):
        fx, fy = forward_distort(model, x, y, coefficients)
        ex, ey = fx - xd, fy - yd
        if np.all(np.hypot(ex, ey) <= tolerance * (1 + np.hypot(xd, yd))):
            break
        j00, j01, j10, j11 = _forward_jacobian(model, x, y, coefficients)
        det = j00 * j11 - j01 * j10
        x = x - (j11 * ex - j01 * ey) / det
        y = y - (-j10 * ex + j00 * ey) / det
    fx, fy = forward_distort(model, x, y, coefficients)
    j00, j01, j10, j11 = _forward_jacobian(model, x, y, coefficients)
    # A solution beyond the fold of the model (the image turned over) is no inverse.
    bad = ~((np.hypot(fx - xd, fy - yd) <= 1e-10 * (1 + np.hypot(xd, yd)))
            & (j00 * j11 - j01 * j10 > 0) & (x * xd + y * yd >= 0))
    if np.any(bad):
        raise ValueError(f"{model} distortion cannot be inverted at {int(bad.sum())} image "
                         "point(s) (outside the range where the model is monotonic)")
    return x, y


def _forward_jacobian(model: str, x: FloatArray, y: FloatArray,
                      coefficients: Mapping[str, float]) -> tuple[FloatArray, ...]:
    """Central-difference d(x', y')/d(x, y) of :func:`forward_distort`."""
    h = 1e-7
    ax, ay = forward_distort(model, x + h, y, coefficients)
    bx, by = forward_distort(model, x - h, y, coefficients)
    cx, cy = forward_distort(model, x, y + h, coefficients)
    dx, dy = forward_distort(model, x, y - h, coefficients)
    return (ax - bx) / (2 * h), (cx - dx) / (2 * h), (ay - by) / (2 * h), (cy - dy) / (2 * h)


def ideal_coordinates(model: str, xy: FloatArray, coefficients: Mapping[str, float],
                      principal_point: tuple[float, float], c: float) -> FloatArray:
    """Measured image coordinates ``xy`` (k, 2) [mm] freed of the camera's known distortion."""
    xy = np.asarray(xy, dtype=np.float64)
    if not coefficients:
        return xy.copy()
    xbar, ybar = xy[:, 0] - principal_point[0], xy[:, 1] - principal_point[1]
    if model == "brown":
        bx, by = brown(xbar, ybar, coefficients)
        return xy + np.stack([bx, by], axis=1)
    xn, yn = to_normalised(model, xbar, ybar, c)
    xu, yu = forward_undistort(model, xn, yn, coefficients)
    ix, iy = from_normalised(model, xu, yu, c)
    return np.stack([ix + principal_point[0], iy + principal_point[1]], axis=1)


def measured_coordinates(model: str, xy: FloatArray, coefficients: Mapping[str, float],
                         principal_point: tuple[float, float], c: float,
                         iterations: int = 12) -> FloatArray:
    """Inverse of :func:`ideal_coordinates`: the measured coordinates of ideal ``xy``
    (k, 2) [mm] (forward models directly, the backward one by fixed-point iteration)."""
    ideal = np.asarray(xy, dtype=np.float64)
    if not coefficients:
        return ideal.copy()
    if model != "brown":
        xn, yn = to_normalised(model, ideal[:, 0] - principal_point[0],
                               ideal[:, 1] - principal_point[1], c)
        xd, yd = forward_distort(model, xn, yn, coefficients)
        mx, my = from_normalised(model, xd, yd, c)
        return np.stack([mx + principal_point[0], my + principal_point[1]], axis=1)
    measured = ideal.copy()
    for _ in range(iterations):
        measured = ideal - (ideal_coordinates(model, measured, coefficients, principal_point, c)
                            - measured)
    return measured
