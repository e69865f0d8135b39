"""Archive a block: one transaction, measurements bulk-loaded with binary COPY.

A block is refused when its source (by hash) or its name is already archived, unless a new
version is asked for. The import ends by sealing the block: archived rows are immutable and
no row can be added to a sealed block (database triggers).
"""

from __future__ import annotations

import time
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np
import psycopg
import shapely
from psycopg.types.json import Jsonb

from qc.archive.reading import ReadingCheck, reading_check, store_reading_check
from qc.database.bulk import (
    FLOAT8,
    GEOM,
    INT8,
    attach_partition,
    copy_rows,
    new_partition,
    points_ewkb,
)
from qc.database.connection import sql
from qc.errors import AlreadyArchivedError, DuplicateBlockError, FormatError
from qc.exchange.metadata import TOML
from qc.exchange.model import BlockFile, CameraSpec


@dataclass(frozen=True)
class ArchivedBlock:
    """What an import stored."""

    block_id: int
    name: str
    version: int
    counts: dict[str, int]
    seconds: float
    reading: ReadingCheck | None = None
    """The reading check archived with it (a delivery with the contractor's orientations)."""


def archive_block(conn: psycopg.Connection, block: BlockFile,
                  new_version: bool = False) -> ArchivedBlock:
    """Store ``block`` in the archive inside the connection's current transaction."""
    start = time.perf_counter()
    _check_srid(conn, block)
    reading = reading_check(block)
    version = _version(conn, block, new_version)
    block_id = _insert_block(conn, block, version)
    ids = _Ids(conn, block_id, block)
    _copy_photos(conn, block, ids)
    _copy_points(conn, block, ids)
    _copy_measurements(conn, block, ids)
    _insert_report(conn, block, ids)
    if reading is not None:
        store_reading_check(conn, block_id, np.array([ids.photo[p.photo] for p in block.photos],
                                                     dtype=np.int64), reading)
    conn.execute(sql("archive/seal.sql"), {"block_id": block_id})
    return ArchivedBlock(block_id, block.meta.name, version, block.counts(),
                         time.perf_counter() - start, reading)


def _check_srid(conn: psycopg.Connection, block: BlockFile) -> None:
    row = conn.execute(sql("archive/srid_known.sql"), {"srid": block.meta.srid}).fetchone()
    if not (row and row[0]):
        raise FormatError(TOML, None, f"[crs] EPSG:{block.meta.srid} is not in PostGIS's "
                          "spatial_ref_sys: the archive's spatial queries could not use it")


def _version(conn: psycopg.Connection, block: BlockFile, new_version: bool) -> int:
    conn.execute(sql("archive/lock_blocks.sql"))
    same = conn.execute(sql("archive/same_source.sql"),
                        {"source_hash": block.source_hash}).fetchone()
    latest = conn.execute(sql("archive/latest_version.sql"), {"name": block.meta.name}).fetchone()
    last = latest[0] if latest else None
    if same and not new_version:
        raise AlreadyArchivedError(same[0], same[1])
    if last is not None and not new_version:
        raise DuplicateBlockError(f"a block named {block.meta.name!r} is already archived "
                                  f"(version {last}); use --new-version for a correction")
    return 1 if last is None else int(last) + 1


def _contractor_id(conn: psycopg.Connection, name: str | None) -> int | None:
    if name is None:
        return None
    conn.execute(sql("archive/insert_contractor.sql"), {"name": name})
    row = conn.execute(sql("archive/contractor_id.sql"), {"name": name}).fetchone()
    assert row is not None
    return int(row[0])


def _project_id(conn: psycopg.Connection, name: str | None,
                contractor_id: int | None) -> int | None:
    if name is None:
        return None
    key = {"name": name, "contractor_id": contractor_id}
    row = conn.execute(sql("archive/project_id.sql"), key).fetchone()
    if row is None:
        row = conn.execute(sql("archive/insert_project.sql"), key).fetchone()
    assert row is not None
    return int(row[0])


def footprint(block: BlockFile) -> bytes | None:
    """EWKB of the convex hull of the block's known ground positions (centres, points)."""
    xy = [(p.x0, p.y0) for p in block.photos if p.x0 is not None and p.y0 is not None]
    xy += [(g.x, g.y) for g in block.gnss]
    xy += [(c.x, c.y) for c in block.control if c.x is not None and c.y is not None]
    xy += [(p.x, p.y) for p in block.points if p.x is not None and p.y is not None]
    if len(xy) < 3:
        return None
    hull = shapely.convex_hull(shapely.multipoints(np.array(xy, dtype=float)))
    if not isinstance(hull, shapely.Polygon):
        return None
    return bytes(shapely.to_wkb(shapely.set_srid(hull, block.meta.srid), include_srid=True))


def _insert_block(conn: psycopg.Connection, block: BlockFile, version: int) -> int:
    m = block.meta
    contractor_id = _contractor_id(conn, m.contractor)
    row = conn.execute(sql("archive/insert_block.sql"), {
        "name": m.name, "version": version,
        "project_id": _project_id(conn, m.project, contractor_id),
        "contractor_id": contractor_id, "description": m.description, "flown": m.flown,
        "photo_scale": m.photo_scale, "horizontal_epsg": m.horizontal_epsg,
        "vertical_epsg": m.vertical_epsg, "height_type": m.height_type, "local_frame": m.local,
        "srid": m.srid, "angle_unit": m.angle_unit, "image_unit": m.image_unit,
        "image_origin": m.image_origin, "image_y_axis": m.image_y_axis,
        "footprint": footprint(block), "files": Jsonb(m.files),
        "source_hash": block.source_hash,
    }).fetchone()
    assert row is not None
    return int(row[0])


def _insert_returning(conn: psycopg.Connection, name: str,
                      rows: Iterable[dict[str, Any]]) -> list[int]:
    query = sql(f"archive/insert_{name}.sql")
    return [int(conn.execute(query, r).fetchone()[0]) for r in rows]  # type: ignore[index]


def _reserve(conn: psycopg.Connection, table: str, n: int) -> list[int]:
    cur = conn.execute(sql("archive/reserve_ids.sql"), {"table": f"atqc.{table}", "n": n})
    return [int(r[0]) for r in cur.fetchall()]


def _camera_row(block_id: int, c: CameraSpec) -> dict[str, Any]:
    pixels = c.pixels or (None, None)
    return {"block_id": block_id, "name": c.name, "principal_distance": c.principal_distance,
            "principal_point_x": c.principal_point[0], "principal_point_y": c.principal_point[1],
            "format_width": c.format[0], "format_height": c.format[1],
            "pixel_size": c.pixel_size, "pixels_x": pixels[0], "pixels_y": pixels[1],
            "distortion_model": c.distortion_model, "distortion": Jsonb(c.distortion),
            "lever_arm_x": c.lever_arm[0], "lever_arm_y": c.lever_arm[1],
            "lever_arm_z": c.lever_arm[2]}


class _Ids:
    """Database ids of the block's named things, by name."""

    def __init__(self, conn: psycopg.Connection, block_id: int, block: BlockFile) -> None:
        self.block = block_id
        self.camera = dict(zip([c.name for c in block.cameras], _insert_returning(
            conn, "camera", [_camera_row(block_id, c) for c in block.cameras]), strict=True))
        strips = sorted({p.strip for p in block.photos if p.strip is not None})
        self.strip = dict(zip(strips, _insert_returning(
            conn, "strip", [{"block_id": block_id, "name": s} for s in strips]), strict=True))
        self.profile = dict(zip([p.name for p in block.profiles], _insert_returning(
            conn, "gnss_profile", [{"block_id": block_id, "name": p.name, "model": p.model}
                                   for p in block.profiles]), strict=True))
        self.group = dict(zip([g.name for g in block.groups], _insert_returning(
            conn, "observation_group",
            [{"block_id": block_id, "name": g.name, "kind": g.kind, "sigma": g.sigma,
              "sigma_horizontal": g.sigma_horizontal, "sigma_vertical": g.sigma_vertical}
             for g in block.groups]), strict=True))
        self.photo = dict(zip([p.photo for p in block.photos],
                              _reserve(conn, "photo", len(block.photos)), strict=True))
        names = _point_names(block)
        self.point = dict(zip(names, _reserve(conn, "object_point", len(names)), strict=True))


def _point_names(block: BlockFile) -> list[str]:
    names = dict.fromkeys(r.point for r in block.control)
    names.update(dict.fromkeys(r.point for r in block.points))
    names.update(dict.fromkeys(r.point for r in block.image_points))
    return list(names)


def _copy_photos(conn: psycopg.Connection, block: BlockFile, ids: _Ids) -> None:
    gnss = {g.photo: (g.x, g.y, g.z) for g in block.gnss}
    centres = points_ewkb([(p.x0, p.y0, p.z0) if p.x0 is not None else
                           gnss.get(p.photo, (None, None, None)) for p in block.photos],
                          block.meta.srid)

    rows = (
        (ids.photo[p.photo], ids.block, p.photo, ids.camera[p.camera],
         ids.strip.get(p.strip) if p.strip else None,
         ids.profile.get(p.gnss_profile) if p.gnss_profile else None,
         p.time, p.x0, p.y0, p.z0, p.omega, p.phi, p.kappa, c)
        for p, c in zip(block.photos, centres, strict=True))
    copy_rows(conn, "atqc.photo", ("id", "block_id", "name", "camera_id", "strip_id",
                              "gnss_profile_id", "exposure_time", "x0", "y0", "z0",
                              "omega_delivered", "phi_delivered", "kappa_delivered", "centre"),
              [INT8, INT8, "text", INT8, INT8, INT8] + [FLOAT8] * 7 + [GEOM], rows)


def _copy_points(conn: psycopg.Connection, block: BlockFile, ids: _Ids) -> None:
    kind = {c.point: c.kind for c in block.control}
    approx = {p.point: (p.x, p.y, p.z) for p in block.points}
    control = {c.point: (c.x, c.y, c.z) for c in block.control}
    names = list(ids.point)
    geo_xyz = [approx.get(n) or control.get(n) or (None, None, None) for n in names]
    geoms = points_ewkb(geo_xyz, block.meta.srid)
    rows = ((ids.point[n], ids.block, n, kind.get(n, "tie"),
             *(approx.get(n) or (None, None, None)), g)
            for n, g in zip(names, geoms, strict=True))
    partition = new_partition(conn, "object_point", ids.block)
    copy_rows(conn, f"atqc.{partition}",
              ("id", "block_id", "name", "kind", "x", "y", "z", "geom"),
              [INT8, INT8, "text", "text", FLOAT8, FLOAT8, FLOAT8, GEOM], rows)
    attach_partition(conn, "object_point", ids.block)


def _copy_measurements(conn: psycopg.Connection, block: BlockFile, ids: _Ids) -> None:
    b, photo, point, group = ids.block, ids.photo, ids.point, ids.group
    partition = new_partition(conn, "image_measurement", b)
    copy_rows(conn, f"atqc.{partition}",
              ("block_id", "photo_id", "point_id", "group_id", "x_delivered", "y_delivered",
               "x_mm", "y_mm", "sigma"), [INT8] * 4 + [FLOAT8] * 5,
              ((b, photo[r.photo], point[r.point], group[r.group], r.x, r.y, r.x_mm, r.y_mm,
                r.sigma) for r in block.image_points))
    attach_partition(conn, "image_measurement", b)
    copy_rows(conn, "atqc.control_measurement",
              ("block_id", "point_id", "group_id", "use", "x", "y", "z", "sigma_x", "sigma_y",
               "sigma_z"), [INT8, INT8, INT8, "text"] + [FLOAT8] * 6,
              ((b, point[r.point], group[r.group], r.use, r.x, r.y, r.z, r.sigma_x, r.sigma_y,
                r.sigma_z) for r in block.control))
    gnss_geom = points_ewkb([(r.x, r.y, r.z) for r in block.gnss], block.meta.srid)
    copy_rows(conn, "atqc.gnss_measurement",
              ("block_id", "photo_id", "group_id", "x", "y", "z", "sigma_x", "sigma_y",
               "sigma_z", "geom"), [INT8] * 3 + [FLOAT8] * 6 + [GEOM],
              ((b, photo[r.photo], group[r.group], r.x, r.y, r.z, r.sigma_x, r.sigma_y,
                r.sigma_z, g) for r, g in zip(block.gnss, gnss_geom, strict=True)))
    copy_rows(conn, "atqc.imu_measurement",
              ("block_id", "photo_id", "group_id", "omega_delivered", "phi_delivered",
               "kappa_delivered", "sigma_omega", "sigma_phi", "sigma_kappa"),
              [INT8] * 3 + [FLOAT8] * 6,
              ((b, photo[r.photo], group[r.group], r.omega, r.phi, r.kappa, r.sigma_omega,
                r.sigma_phi, r.sigma_kappa) for r in block.imu))


def _insert_report(conn: psycopg.Connection, block: BlockFile, ids: _Ids) -> None:
    report = block.report
    if report is None:
        return
    conn.execute(sql("archive/insert_contractor_report.sql"),
                 {"block_id": ids.block, "sigma0": report.sigma0, "software": report.software})
    for g in report.groups:
        conn.execute(sql("archive/insert_contractor_group_result.sql"), {
            "block_id": ids.block, "group_id": ids.group[g.group],
            "sigma_apriori": g.sigma_apriori, "sigma_verified": g.sigma_verified,
            **dict(zip(("rms_x", "rms_y", "rms_z"), g.rms, strict=True)),
            **dict(zip(("redundancy_x", "redundancy_y", "redundancy_z"), g.redundancy,
                       strict=True))})
    _copy_reported(conn, block, ids)


def _copy_reported(conn: psycopg.Connection, block: BlockFile, ids: _Ids) -> None:
    """The report's orientations and points, in the order delivered (ids follow it)."""
    assert block.report is not None
    b = ids.block
    copy_rows(conn, "atqc.reported_photo",
              ("block_id", "photo_id", "x0", "y0", "z0", "omega_delivered", "phi_delivered",
               "kappa_delivered", "sigma_x0", "sigma_y0", "sigma_z0", "sigma_omega",
               "sigma_phi", "sigma_kappa"), [INT8, INT8] + [FLOAT8] * 12,
              ((b, ids.photo[r.photo], *r[1:]) for r in block.report.photos))
    copy_rows(conn, "atqc.reported_point",
              ("block_id", "point_id", "x", "y", "z", "sigma_x", "sigma_y", "sigma_z"),
              [INT8, INT8] + [FLOAT8] * 6,
              ((b, ids.point[r.point], *r[1:]) for r in block.report.points))
