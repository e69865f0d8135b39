"""The reading check of a delivery: its tie points intersected from the delivered orientations
and camera, and reprojected into the photos.

A delivery whose orientations were adjusted with the camera it carries reprojects its own image
measurements to about their sigma. A much larger RMS says that the delivery is not
self-consistent, or that it was read wrongly: a misread principal point, lens model or angle
convention shows at once, before any adjustment. The intersection is a least-squares one over
all rays of a point (unweighted), in the block's local Cartesian frame; the residuals are those
of the ideal (distortion-free) coordinates, which differ from the measured ones' by the
distortion's gradient (a few per cent at the edges of the strongest lenses).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from solver.adjustment.initial import MIN_INTERSECTION_ANGLE
from solver.adjustment.interior import ideal_image_coordinates
from solver.adjustment.resection import sum_by
from solver.block import Block, FloatArray, IntArray
from solver.frames import LocalFrame
from solver.geometry import project, rotation_matrix


@dataclass(frozen=True)
class ReprojectionCheck:
    """The delivered orientations and camera against the block's image measurements.

    ``rms_px`` / ``rms_um``: sqrt(mean(v^2)) over the x and y residuals of every checked
    image measurement (px: NaN when a camera has no pixel size); ``photo_rms_px`` /
    ``photo_rms_um`` the same per photo (NaN: none of its measurements checked);
    ``photo_count`` the measurements checked per photo; ``n_points`` the tie points
    intersected (two or more rays of oriented photos under enough angle).
    """

    rms_px: float
    rms_um: float
    photo_rms_px: FloatArray
    photo_rms_um: FloatArray
    photo_count: IntArray
    n_points: int
    n_observations: int


def reprojection_check(block: Block, eo: FloatArray) -> ReprojectionCheck:
    """Intersect the tie points of ``block`` from the orientations ``eo`` (n_photos, 6; block
    CRS and radians, NaN: not delivered) and its cameras, and reproject them."""
    frame = LocalFrame.for_block(block)
    centres, rotations, oriented = _local_orientations(frame, eo)
    im = block.image
    tie = np.array([k == "tie" for k in block.point_kind], dtype=bool)
    rows = np.flatnonzero(oriented[im.photo] & tie[im.point])
    ideal = _ideal(block, rows)
    c, pp = _interior(block, im.photo[rows])
    xyz, good = _intersection(block, rows, ideal, c, pp, centres, rotations)
    rows, ideal, c, pp = rows[good[im.point[rows]]], *(
        a[good[im.point[rows]]] for a in (ideal, c, pp))
    photo = im.photo[rows]
    predicted = project(centres[photo], rotations[photo], xyz[im.point[rows]], c, pp)
    v_um = 1000.0 * (ideal - predicted)
    pixel_um = 1000.0 * np.array([_pixel_size(block, k) for k in block.photo_camera])[photo]
    return _summary(block.n_photos, photo, v_um, v_um / pixel_um[:, None], int(good.sum()))


def _local_orientations(frame: LocalFrame, eo: FloatArray
                        ) -> tuple[FloatArray, FloatArray, np.ndarray]:
    oriented = np.all(np.isfinite(eo), axis=1)
    centres = np.full((len(eo), 3), np.nan)
    rotations = np.tile(np.eye(3), (len(eo), 1, 1))
    if oriented.any():
        known = eo[oriented]
        centres[oriented] = frame.to_local(known[:, :3])
        rotations[oriented] = frame.attitude_to_local(rotation_matrix(known[:, 3:]),
                                                      known[:, :3])
    return centres, rotations, oriented


def _ideal(block: Block, rows: IntArray) -> FloatArray:
    """The measured coordinates of image ``rows`` freed of their camera's distortion."""
    out = np.empty((len(rows), 2))
    camera = block.photo_camera[block.image.photo[rows]]
    for k, cam in enumerate(block.cameras):
        mine = camera == k
        if mine.any():
            out[mine] = ideal_image_coordinates(cam, block.image.xy[rows[mine]])
    return out


def _interior(block: Block, photo: IntArray) -> tuple[FloatArray, FloatArray]:
    cams = block.photo_camera[photo]
    c = np.array([cam.principal_distance for cam in block.cameras])[cams]
    pp = np.array([cam.principal_point for cam in block.cameras], dtype=np.float64)[cams]
    return c, pp


def _intersection(block: Block, rows: IntArray, ideal: FloatArray, c: FloatArray,
                  pp: FloatArray, centres: FloatArray, rotations: FloatArray
                  ) -> tuple[FloatArray, np.ndarray]:
    """Least-squares intersection of every point's rays; the points with two or more rays
    under enough angle (the initial values' rule)."""
    point, photo = block.image.point[rows], block.image.photo[rows]
    d = np.einsum("kij,kj->ki", rotations[photo], np.column_stack([ideal - pp, -c]))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    proj = np.eye(3) - d[:, :, None] * d[:, None, :]
    a = sum_by(point, proj, block.n_points)
    b = sum_by(point, np.einsum("kij,kj->ki", proj, centres[photo]), block.n_points)
    count = np.bincount(point, minlength=block.n_points)
    good = count >= 2
    candidates = np.flatnonzero(good)
    eig = np.linalg.eigvalsh(a[candidates])[:, 0]
    good[candidates] = eig > 0.5 * np.sin(MIN_INTERSECTION_ANGLE) ** 2
    xyz = np.full((block.n_points, 3), np.nan)
    xyz[good] = np.linalg.solve(a[good], b[good][..., None])[..., 0]
    return xyz, good


def _pixel_size(block: Block, camera: int) -> float:
    size = block.cameras[camera].pixel_size_mm
    return float(size) if size else np.nan


def _summary(n_photos: int, photo: IntArray, v_um: FloatArray, v_px: FloatArray,
             n_points: int) -> ReprojectionCheck:
    count = np.bincount(photo, minlength=n_photos)

    def rms(v: FloatArray) -> tuple[float, FloatArray]:
        sq = np.bincount(photo, (v**2).sum(axis=1), minlength=n_photos)
        with np.errstate(invalid="ignore", divide="ignore"):
            per_photo = np.sqrt(sq / (2 * count))
            overall = float(np.sqrt(sq.sum() / (2 * count.sum())))
        return overall, per_photo

    rms_um, photo_um = rms(v_um)
    rms_px, photo_px = rms(v_px)
    return ReprojectionCheck(rms_px, rms_um, photo_px, photo_um, count.astype(np.int64),
                             n_points, len(photo))
