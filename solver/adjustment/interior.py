"""The interior orientation as a true non-linear unknown (the ``physical`` self-calibration).

For a camera with the physical model, the image observation equation is the collinearity
with the *current* camera, the principal point being the centre of the distortion::

    x + v_x + Bx(x - x0, y - y0; k) = x0 - c u / w,   y likewise,

with c = c_nom + dc, (x0, y0) = nominal + (dx0, dy0) and the backward Brown coefficients
k = certificate + estimated (:func:`solver.adjustment.distortion.brown`). Every parameter is
re-linearised at each iteration (:func:`at_state`): the distortion and its partials are
evaluated about the current principal point, d/dc is the exact ``-u / w`` (computed by the
compiled kernel from the projection, :mod:`solver.normals.kernels`), so the converged
solution is the least-squares solution of this model whatever camera the iteration starts
from. A camera with a forward model (:mod:`solver.adjustment.forward_interior`) is solved the same
way with the forward model's own coefficients. Other cameras (no self-calibration, or the
linear Ebner / Gruen sets) keep their constant design matrix.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

from solver.adjustment.distortion import brown, brown_partials, ideal_coordinates
from solver.adjustment.forward_interior import (
    ForwardInteriorCamera,
    ForwardModel,
    forward_interior_camera,
)
from solver.adjustment.selfcal import MICROMETRE, APModel
from solver.block import BoolArray, Camera, FloatArray, IntArray
from solver.errors import BlockError

if TYPE_CHECKING:
    from solver.adjustment.model import ImageTerms

COEFFICIENT_OF = {"K1": "k1", "K2": "k2", "K3": "k3", "P1": "p1", "P2": "p2",
                  "B1": "b1", "B2": "b2"}


@dataclass(frozen=True)
class InteriorCamera:
    """One camera whose interior orientation is estimated non-linearly.

    ``rows`` are its rows of :class:`solver.adjustment.model.ImageTerms`, ``xy`` their
    measured coordinates (not corrected), ``certificate`` the camera's Brown coefficients.
    """

    rows: IntArray
    xy: FloatArray
    model: APModel
    principal_distance: float
    principal_point: tuple[float, float]
    certificate: dict[str, float]

    def camera_values(self, params: FloatArray) -> tuple[float, float, float, dict[str, float]]:
        """c, x0, y0 [mm] and the total Brown coefficients for scaled parameters ``params``."""
        values = self.model.coefficients(params)
        coeffs = dict(self.certificate)
        for name, key in COEFFICIENT_OF.items():
            if name in values:
                coeffs[key] = coeffs.get(key, 0.0) + values[name]
        return (self.principal_distance + values.get("dc", 0.0),
                self.principal_point[0] + values.get("dx0", 0.0),
                self.principal_point[1] + values.get("dy0", 0.0), coeffs)

    def linearize(self, params: FloatArray) -> tuple[float, float, float, FloatArray,
                                                     FloatArray]:
        """c, x0, y0, the ideal coordinates (k, 2) of the measured ones and the Jacobian
        (k, 2, n) of ``x0 - ideal`` by the parameters; the column of dc holds only what the
        distortion contributes (none here: the projection's part is the kernel's)."""
        c, x0, y0, coeffs = self.camera_values(params)
        xbar, ybar = self.xy[:, 0] - x0, self.xy[:, 1] - y0
        jac = self.model.jacobian(xbar, ybar)
        _principal_point_columns(self.model.names, jac, brown_partials(xbar, ybar, coeffs))
        jac[:, :, _is_dc(self.model.names)] = 0.0
        bx, by = brown(xbar, ybar, coeffs)
        return c, x0, y0, self.xy + np.stack([bx, by], axis=1), jac


def is_nonlinear(model: object) -> bool:
    """Whether ``model`` (a camera's self-calibration) is solved non-linearly."""
    return isinstance(model, APModel | ForwardModel) and model.kind == "physical"


def nonlinear_camera(rows: IntArray, xy: FloatArray, model: object,
                     camera: Camera) -> InteriorCamera | ForwardInteriorCamera:
    """The non-linear interior orientation of ``camera`` over its image rows."""
    if isinstance(model, ForwardModel):
        return forward_interior_camera(rows, xy, model, camera)
    assert isinstance(model, APModel)
    if camera.distortion and camera.distortion_model != "brown":
        raise BlockError(
            f"camera {camera.name}: the physical model of a backward Brown camera was asked "
            f"for a camera with the forward {camera.distortion_model} model; a forward model "
            "is not converted silently")
    return InteriorCamera(rows, xy, model, float(camera.principal_distance),
                          (float(camera.principal_point[0]), float(camera.principal_point[1])),
                          dict(camera.distortion))


def ideal_image_coordinates(camera: Camera, xy: FloatArray) -> FloatArray:
    """Measured coordinates ``xy`` (k, 2) of ``camera`` freed of its known distortion."""
    try:
        return ideal_coordinates(camera.distortion_model, xy, camera.distortion,
                                 camera.principal_point, camera.principal_distance)
    except ValueError as exc:
        raise BlockError(f"camera {camera.name}: {exc}") from exc


def at_state(t: ImageTerms, globals_: FloatArray) -> ImageTerms:
    """``t`` linearised at the global parameters ``globals_``: the principal distance,
    principal point, AP design and offset of every non-linear camera (``t`` itself when
    there is none)."""
    if not t.interior:
        return t
    pd, pp = t.principal_distance.copy(), t.principal_point.copy()
    design, offset = t.ap_design.copy(), t.ap_offset.copy()
    for cam in t.interior:
        n = cam.model.n
        params = globals_[t.ap_index[cam.rows[0], :n]]
        c, x0, y0, ideal, jac = cam.linearize(params)
        offset[cam.rows] = cam.xy - ideal - np.einsum("kab,b->ka", jac, params)
        design[cam.rows, :, :n] = jac
        pd[cam.rows] = c
        pp[cam.rows] = (x0, y0)
    return replace(t, principal_distance=pd, principal_point=pp, ap_design=design,
                   ap_offset=offset)


def _is_dc(names: tuple[str, ...]) -> BoolArray:
    return np.array([n == "dc" for n in names], dtype=bool)


def dc_columns(names: tuple[str, ...], k: int) -> IntArray:
    """The column of dc among ``names`` for each of k rows (-1: not estimated)."""
    q = names.index("dc") if "dc" in names else -1
    return np.full(k, q, dtype=np.int64)


def _principal_point_columns(names: tuple[str, ...], jac: FloatArray,
                             partials: FloatArray) -> None:
    """d v / d(x0, y0) = unit shift + d(Bx, By)/d(xbar, ybar): the principal point moves the
    centre of the distortion too."""
    for name, axis in (("dx0", 0), ("dy0", 1)):
        if name in names:
            q = names.index(name)
            jac[:, :, q] = partials[:, :, axis] * MICROMETRE
            jac[:, axis, q] += MICROMETRE
