"""The reading check at import: a delivery with the contractor's orientations is checked
against its own image measurements before it is archived.

Its tie points are intersected from the delivered orientations and camera and reprojected
(:func:`solver.adjustment.reprojection.reprojection_check`). A delivery read right reprojects
to about its image sigma; the check is flagged above 1.5 px or above 3 times the delivered
image sigma: the delivery is not self-consistent, or it was read wrongly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import psycopg

from qc.database.bulk import FLOAT8, INT4, INT8, copy_rows
from qc.database.connection import sql
from qc.exchange.model import ANGLE_TO_RAD, BlockFile
from solver.adjustment.reprojection import ReprojectionCheck

FLAG_PX = 1.5
"""A reprojection RMS above this many pixels is flagged."""
FLAG_SIGMA_RATIO = 3.0
"""A reprojection RMS above this multiple of the delivered image sigma is flagged."""


@dataclass(frozen=True)
class ReadingCheck:
    """The reprojection of a delivery's tie points from its orientations and camera, and the
    delivered image sigma (um, the median of the image rows'; None: none delivered)."""

    reprojection: ReprojectionCheck
    image_sigma_um: float | None

    @property
    def flagged(self) -> bool:
        r = self.reprojection
        above_px = math.isfinite(r.rms_px) and r.rms_px > FLAG_PX
        above_sigma = (self.image_sigma_um is not None and math.isfinite(r.rms_um)
                       and r.rms_um > FLAG_SIGMA_RATIO * self.image_sigma_um)
        return above_px or above_sigma

    def summary(self) -> str:
        """One line: the RMS, what it was computed over, against what sigma."""
        r = self.reprojection
        if r.n_observations == 0:
            return ("reading check: no tie point could be intersected from the delivered "
                    "orientations")
        px = f"{r.rms_px:.2f} px, " if math.isfinite(r.rms_px) else ""
        sigma = ("" if self.image_sigma_um is None
                 else f"; delivered image sigma {self.image_sigma_um:.2f} um")
        return (f"reading check: reprojection RMS {px}{r.rms_um:.2f} um over {r.n_observations} "
                f"image points of {r.n_points} tie points intersected from the delivered "
                f"orientations and camera{sigma}")

    def warning(self) -> str | None:
        """The loud warning of a flagged check, saying which limit it passed."""
        if not self.flagged:
            return None
        r = self.reprojection
        if math.isfinite(r.rms_px) and r.rms_px > FLAG_PX:
            limit = f"above {FLAG_PX} px"
        else:
            assert self.image_sigma_um is not None
            limit = (f"{r.rms_um / self.image_sigma_um:.1f}x the image sigma of "
                     f"{self.image_sigma_um:.2f} um it is archived with, above "
                     f"{FLAG_SIGMA_RATIO:g}x; or that sigma is optimistic")
        return ("THE DELIVERY DOES NOT REPROJECT: its tie points, intersected from the "
                "delivered orientations and camera, miss their image measurements by "
                f"{r.rms_um:.2f} um RMS ({limit}): the delivery is not self-consistent, "
                "or it was read wrongly (camera, lens model, angles)")


def reading_check(block: BlockFile) -> ReadingCheck | None:
    """The reading check of ``block``, when it carries the contractor's orientations."""
    if block.report is None or not block.report.photos:
        return None
    from qc.exchange.convert import to_solver_block
    from solver.adjustment.reprojection import reprojection_check

    solver_block = to_solver_block(block)
    eo = _reported_eo(block, solver_block.photo_ids)
    sigma = solver_block.image.sigma
    image_sigma = float(np.median(sigma)) * 1000.0 if len(sigma) else None
    return ReadingCheck(reprojection_check(solver_block, eo),
                        image_sigma if image_sigma and image_sigma > 0 else None)


def _reported_eo(block: BlockFile, photo_ids: tuple[str, ...]) -> np.ndarray:
    """The reported orientations (block CRS, radians) in the order of ``photo_ids``."""
    assert block.report is not None
    k = ANGLE_TO_RAD[block.meta.angle_unit]
    index = {p: i for i, p in enumerate(photo_ids)}
    eo = np.full((len(photo_ids), 6), np.nan)
    for r in block.report.photos:
        values = [r.x0, r.y0, r.z0, *(None if a is None else a * k
                                     for a in (r.omega, r.phi, r.kappa))]
        eo[index[r.photo]] = [np.nan if v is None else v for v in values]
    return eo


def store_reading_check(conn: psycopg.Connection, block_id: int, photo_ids: np.ndarray,
                        check: ReadingCheck) -> None:
    """Archive ``check`` of block ``block_id`` (``photo_ids``: archive ids of its photos in
    the block's order), inside the import's transaction."""
    r = check.reprojection
    conn.execute(sql("archive/insert_reading_check.sql"), {
        "block_id": block_id, "rms_px": _finite(r.rms_px), "rms_um": _finite(r.rms_um),
        "n_points": r.n_points, "n_observations": r.n_observations,
        "image_sigma_um": check.image_sigma_um, "flagged": check.flagged})
    checked = np.flatnonzero(r.photo_count > 0)
    copy_rows(conn, "atqc.reading_check_photo",
              ("block_id", "photo_id", "rms_px", "rms_um", "n_observations"),
              [INT8, INT8, FLOAT8, FLOAT8, INT4],
              ((block_id, int(photo_ids[i]), _finite(r.photo_rms_px[i]),
                _finite(r.photo_rms_um[i]), int(r.photo_count[i])) for i in checked))


def _finite(value: float) -> float | None:
    return float(value) if math.isfinite(value) else None
