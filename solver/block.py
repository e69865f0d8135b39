"""A block of aerial-triangulation observations as plain arrays: the solver's input.

Units and conventions (fixed; converters outside the solver produce them):

- object coordinates in metres, in the block CRS (``Frame``); heights of one type;
- image coordinates in millimetres in the fiducial (camera) system: origin at the
  format centre, x to the right, y up; the principal point (x0, y0) is a camera
  parameter, so ``x - x0`` is the principal-point system of the collinearity equations;
- angles in radians: omega, phi, kappa with R = R_omega R_phi R_kappa (image -> object);
- sigmas in the unit of their observation (mm, m, rad);
- time in seconds (any origin, the same for the whole block).

Indices refer to positions in ``photo_ids`` / ``point_ids`` / ``cameras`` / ``profiles``;
-1 means "none". NaN in an approximate value means "not given".
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]

PointKind = Literal["tie", "control", "check"]
ProfileModel = Literal["none", "shift", "shift+drift"]
ControlUse = Literal["full", "horizontal", "vertical"]

POINT_KINDS: tuple[PointKind, ...] = ("tie", "control", "check")
PROFILE_MODELS: tuple[ProfileModel, ...] = ("none", "shift", "shift+drift")


@dataclass(frozen=True)
class Frame:
    """The block's coordinate reference system.

    ``horizontal_epsg`` (projected or geographic 2D/3D) plus ``vertical_epsg`` for
    orthometric heights; ``local=True`` for a local engineering (Cartesian) frame,
    used as-is by the solver.
    """

    horizontal_epsg: int | None = None
    vertical_epsg: int | None = None
    local: bool = False


@dataclass(frozen=True)
class Camera:
    """Interior orientation as delivered (calibration certificate).

    ``distortion`` holds the known distortion coefficients of ``distortion_model``
    (:mod:`solver.adjustment.distortion`): ``"brown"``, a backward correction about the
    principal point (keys among k1, k2, k3, p1, p2, b1, b2, r0; mm-based units), or a
    forward model on normalised coordinates (``"opencv"``, ``"metashape"``, ``"pix4d"``).
    ``lever_arm`` is the GNSS antenna offset in the camera frame [m].
    """

    name: str
    principal_distance: float
    principal_point: tuple[float, float] = (0.0, 0.0)
    format_mm: tuple[float, float] = (230.0, 230.0)
    pixel_size_mm: float | None = None
    distortion: dict[str, float] = field(default_factory=dict)
    lever_arm: tuple[float, float, float] = (0.0, 0.0, 0.0)
    distortion_model: str = "brown"


@dataclass(frozen=True)
class GnssProfile:
    """A GNSS profile (usually one flight line or a set of them) and its error model."""

    name: str
    model: ProfileModel = "shift"


@dataclass(frozen=True)
class ImageObservations:
    """Image coordinates: one row per measured point in a photo."""

    photo: IntArray
    point: IntArray
    xy: FloatArray  # (k, 2) mm, fiducial system
    sigma: FloatArray  # (k, 2) mm
    group: IntArray  # (k,) index into Block.groups


@dataclass(frozen=True)
class ControlObservations:
    """Ground coordinates of control and check points.

    ``use`` says which components are observations: "full", "horizontal" or
    "vertical". A sigma of 0 means the component is fixed (a hard constraint).
    Rows of check points (``Block.point_kind == "check"``) are not used in the
    adjustment; they are compared with the adjusted points afterwards.
    """

    point: IntArray
    xyz: FloatArray  # (c, 3) m
    sigma: FloatArray  # (c, 3) m
    use: tuple[ControlUse, ...]
    group: IntArray


@dataclass(frozen=True)
class GnssObservations:
    """GNSS-measured antenna positions (projection centre + lever arm)."""

    photo: IntArray
    xyz: FloatArray  # (g, 3) m
    sigma: FloatArray  # (g, 3) m
    group: IntArray


@dataclass(frozen=True)
class ImuObservations:
    """IMU-derived attitudes omega, phi, kappa of the photos."""

    photo: IntArray
    opk: FloatArray  # (i, 3) rad
    sigma: FloatArray  # (i, 3) rad
    group: IntArray


@dataclass(frozen=True)
class ObservationGroup:
    """A group of observations sharing one a-priori sigma (variance component)."""

    name: str
    kind: Literal["image", "control", "gnss", "imu"]


def _empty_int() -> IntArray:
    return np.zeros(0, dtype=np.int64)


def _empty_float(cols: int) -> FloatArray:
    return np.zeros((0, cols), dtype=np.float64)


@dataclass(frozen=True)
class Block:
    """Everything the solver needs to adjust one block."""

    name: str
    frame: Frame
    cameras: tuple[Camera, ...]
    profiles: tuple[GnssProfile, ...]
    groups: tuple[ObservationGroup, ...]
    photo_ids: tuple[str, ...]
    photo_camera: IntArray
    photo_profile: IntArray  # -1: photo in no GNSS profile
    photo_time: FloatArray  # s; NaN if unknown
    photo_eo: FloatArray  # (n, 6) approximate X0, Y0, Z0, omega, phi, kappa; NaN if unknown
    point_ids: tuple[str, ...]
    point_kind: tuple[PointKind, ...]
    point_xyz: FloatArray  # (m, 3) approximate coordinates; NaN if unknown
    image: ImageObservations
    control: ControlObservations
    gnss: GnssObservations
    imu: ImuObservations
    photo_scale: float | None = None

    @property
    def n_photos(self) -> int:
        return len(self.photo_ids)

    @property
    def n_points(self) -> int:
        return len(self.point_ids)


def empty_gnss() -> GnssObservations:
    return GnssObservations(_empty_int(), _empty_float(3), _empty_float(3), _empty_int())


def empty_imu() -> ImuObservations:
    return ImuObservations(_empty_int(), _empty_float(3), _empty_float(3), _empty_int())


def empty_control() -> ControlObservations:
    return ControlObservations(_empty_int(), _empty_float(3), _empty_float(3), (), _empty_int())
