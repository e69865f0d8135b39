"""The local Cartesian frame the adjustment runs in.

Block CRS (projected or geographic, with heights) -> geographic 3D -> geocentric (ECEF) ->
East-North-Up tangent plane at the block centre. The local frame is a rigid motion of ECEF,
so distances, angles and the earth's curvature are true in it; the map projection's scale
(e.g. 0.9993 on the central meridian of EPSG:2180) and meridian convergence stay out of the
adjustment. A local engineering frame (``Frame(local=True)``) is used as-is (identity).

Heights: they are used as ellipsoidal heights of the block's datum, also when the block
declares a vertical CRS (orthometric heights). PROJ has no geoid grids offline and would
treat them so anyway; doing it explicitly keeps the frame deterministic. For the local frame
this is harmless: a constant geoid undulation N moves every point by N along the normal, a
similarity with scale 1 + N / R (5 ppm for N = 30 m) to which a bundle is invariant, and the
undulation's slope over a block (~1e-5 rad) tilts the vertical far less than IMU noise.
Results transformed back carry the input heights exactly.

Attitudes: a rotation R (image -> object) given in the block CRS refers to the map frame at
the photo (grid east, grid north, ellipsoid normal). ``attitude_to_local`` turns it into the
local frame with the rotation part of the Jacobian d(local)/d(block) at the photo (polar
decomposition), which holds the meridian convergence and the tilt of the photo's vertical
against the tangent plane at the centre.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from pyproj import CRS, Transformer

from solver.block import Block, Frame

FloatArray = npt.NDArray[np.float64]

_STEP_M = 10.0  # finite-difference step of the Jacobian; PROJ is exact to ~1e-9 m
_STEP_DEG = 1e-4  # the same for a geographic CRS (about 10 m)


@dataclass(frozen=True, eq=False)
class LocalFrame:
    """Block CRS <-> local East-North-Up frame; arrays of points are (n, 3) [m].

    ``origin_ecef`` is the tangent point (the block centre) and ``rotation`` the ECEF -> ENU
    matrix; both are None for the identity (a local engineering frame).
    """

    origin_ecef: FloatArray | None = None
    rotation: FloatArray | None = None
    _to_geodetic: Transformer | None = None
    _to_ecef: Transformer | None = None
    _steps: tuple[float, float, float] = (_STEP_M, _STEP_M, _STEP_M)

    @classmethod
    def identity(cls) -> LocalFrame:
        """The frame of a local engineering CRS: coordinates are used unchanged."""
        return cls()

    @classmethod
    def from_block_frame(cls, frame: Frame, centre_xyz: FloatArray) -> LocalFrame:
        """Tangent frame at ``centre_xyz`` (3,), given in the block CRS ``frame``."""
        if frame.local:
            return cls.identity()
        if frame.horizontal_epsg is None:
            raise ValueError("the block frame has neither an EPSG code nor local=True")
        crs = CRS.from_epsg(frame.horizontal_epsg).to_3d()
        if crs.geodetic_crs is None or crs.ellipsoid is None:
            raise ValueError(f"EPSG:{frame.horizontal_epsg} has no geodetic datum")
        geodetic = crs.geodetic_crs.to_3d()
        ell = crs.ellipsoid
        to_geodetic = Transformer.from_crs(crs, geodetic, always_xy=True)
        to_ecef = Transformer.from_pipeline(
            "+proj=pipeline +step +proj=unitconvert +xy_in=deg +xy_out=rad "
            f"+step +proj=cart +a={ell.semi_major_metre!r} +rf={ell.inverse_flattening!r}"
        )
        centre = np.asarray(centre_xyz, dtype=np.float64).reshape(3)
        lon, lat, h = to_geodetic.transform(centre[0], centre[1], centre[2])
        origin = np.array(to_ecef.transform(lon, lat, h))
        step = _STEP_DEG if crs.is_geographic else _STEP_M
        return cls(origin, enu_rotation(np.radians(lon), np.radians(lat)), to_geodetic, to_ecef,
                   (step, step, _STEP_M))

    @classmethod
    def for_block(cls, block: Block) -> LocalFrame:
        """Tangent frame at the centre of the block's known coordinates (:func:`block_centre`)."""
        return cls.from_block_frame(block.frame, block_centre(block))

    @property
    def is_identity(self) -> bool:
        return self.origin_ecef is None

    def to_ecef(self, xyz: FloatArray) -> FloatArray:
        """Geocentric coordinates of block-CRS points ``xyz`` (n, 3)."""
        if self._to_geodetic is None or self._to_ecef is None:
            raise ValueError("a local engineering frame has no geocentric coordinates")
        p = _points(xyz)
        lon, lat, h = self._to_geodetic.transform(p[:, 0], p[:, 1], p[:, 2])
        return np.column_stack(self._to_ecef.transform(lon, lat, h))

    def from_ecef(self, ecef: FloatArray) -> FloatArray:
        """Block-CRS coordinates of geocentric points ``ecef`` (n, 3)."""
        if self._to_geodetic is None or self._to_ecef is None:
            raise ValueError("a local engineering frame has no geocentric coordinates")
        p = _points(ecef)
        lon, lat, h = self._to_ecef.transform(p[:, 0], p[:, 1], p[:, 2], direction="INVERSE")
        return np.column_stack(self._to_geodetic.transform(lon, lat, h, direction="INVERSE"))

    def to_local(self, xyz: FloatArray) -> FloatArray:
        """Local ENU coordinates of block-CRS points ``xyz`` (n, 3)."""
        if self.origin_ecef is None or self.rotation is None:
            return _points(xyz).copy()
        return (self.to_ecef(xyz) - self.origin_ecef) @ self.rotation.T

    def from_local(self, local: FloatArray) -> FloatArray:
        """Block-CRS coordinates of local points ``local`` (n, 3)."""
        if self.origin_ecef is None or self.rotation is None:
            return _points(local).copy()
        return self.from_ecef(_points(local) @ self.rotation + self.origin_ecef)

    def jacobian(self, xyz: FloatArray) -> FloatArray:
        """d(local)/d(block CRS) at points ``xyz`` (n, 3): (n, 3, 3), central differences.

        Propagates covariances of coordinates: ``S_local = J S_block J^T`` (a geographic
        CRS gives per-degree columns).
        """
        p = _points(xyz)
        if self.is_identity:
            return np.broadcast_to(np.eye(3), (p.shape[0], 3, 3)).copy()
        jac = np.empty((p.shape[0], 3, 3))
        for axis in range(3):
            step = np.zeros(3)
            step[axis] = self._steps[axis]
            diff = self.to_local(p + step) - self.to_local(p - step)
            jac[:, :, axis] = diff / (2 * self._steps[axis])
        return jac

    def attitude_rotation(self, xyz: FloatArray) -> FloatArray:
        """Rotation (n, 3, 3) from the map frame at ``xyz`` (grid E, grid N, up) to the local
        frame: the orthogonal polar factor of :meth:`jacobian` (scale removed)."""
        u, _, vt = np.linalg.svd(self.jacobian(xyz))
        return u @ vt

    def attitude_to_local(self, rotation: FloatArray, xyz: FloatArray) -> FloatArray:
        """Image -> local rotations of photos with image -> map rotations ``rotation``
        (n, 3, 3) and projection centres ``xyz`` (n, 3) in the block CRS."""
        if self.is_identity:
            return np.array(rotation, dtype=np.float64)
        return self.attitude_rotation(xyz) @ np.asarray(rotation, dtype=np.float64)

    def attitude_from_local(self, rotation: FloatArray, xyz: FloatArray) -> FloatArray:
        """Inverse of :meth:`attitude_to_local`; ``xyz`` still in the block CRS."""
        if self.is_identity:
            return np.array(rotation, dtype=np.float64)
        m = self.attitude_rotation(xyz)
        return np.swapaxes(m, 1, 2) @ np.asarray(rotation, dtype=np.float64)


def block_centre(block: Block) -> FloatArray:
    """Centre of a block: middle of the bounding box of every known horizontal position
    (control, GNSS, approximate EO and points), at the mean known ground height (control and
    approximate points; the mean of all known heights when there are none)."""
    ground = np.vstack([block.control.xyz.reshape(-1, 3), block.point_xyz.reshape(-1, 3)])
    air = np.vstack([block.gnss.xyz.reshape(-1, 3), block.photo_eo[:, :3].reshape(-1, 3)])
    everything = np.vstack([ground, air])
    xy = everything[np.isfinite(everything[:, :2]).all(axis=1), :2]
    if xy.size == 0:
        raise ValueError(f"block {block.name!r} has no known coordinates to centre a frame on")
    heights = ground[:, 2][np.isfinite(ground[:, 2])]
    if heights.size == 0:
        heights = everything[:, 2][np.isfinite(everything[:, 2])]
    z = float(heights.mean()) if heights.size else 0.0
    return np.array([*(0.5 * (xy.min(axis=0) + xy.max(axis=0))), z])


def enu_rotation(lon: float, lat: float) -> FloatArray:
    """ECEF -> East-North-Up rotation at geodetic longitude, latitude [rad]; row 3 is the
    ellipsoid normal."""
    sl, cl = np.sin(lon), np.cos(lon)
    sp, cp = np.sin(lat), np.cos(lat)
    return np.array([
        [-sl, cl, 0.0],
        [-sp * cl, -sp * sl, cp],
        [cp * cl, cp * sl, sp],
    ])


def _points(xyz: FloatArray) -> FloatArray:
    p = np.asarray(xyz, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3:
        raise ValueError(f"expected points of shape (n, 3), got {p.shape}")
    return p
