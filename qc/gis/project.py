"""``atqc gis``: QGIS projects of one block or of the archive, and the display CRS setting."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import psycopg
from psycopg.conninfo import conninfo_to_dict

from qc.archive.load import find_block
from qc.database.connection import connect, conninfo, sql
from qc.errors import AtqcError, DatabaseError
from qc.gis.layers import LAYERS
from qc.gis.qgis import LayerGroup, LayerSource, project_xml, write_qgz

GIS_ROLE = "atqc_gis"
"""The login role QGIS connects as: it reads the GIS layers and nothing else."""
SECRETS = ("password", "passfile", "sslpassword", "sslkey", "sslcert", "sslcrl",
           "sslcrldir")
"""Connection parameters never written: passwords, passphrases, key and certificate paths
(QGIS asks, or takes them from ~/.pgpass, the user's service file or its authentication
database)."""


@dataclass(frozen=True)
class ProjectWritten:
    """What ``atqc gis project`` wrote: the file, its CRS (0: a local frame) and layers, the
    PostgreSQL service file beside it and the service's name."""

    path: Path
    crs_srid: int
    groups: tuple[str, ...]
    layers: int
    service_file: Path | None = None
    service: str = ""


@dataclass(frozen=True)
class GisBlock:
    block_id: int
    name: str
    version: int
    srid: int


def display_srid(conn: psycopg.Connection) -> int:
    """The archive-wide CRS (EPSG code) of the display geometry of the GIS layers."""
    row = conn.execute(sql("gis/display_srid.sql")).fetchone()
    if row is None:
        raise DatabaseError("atqc.qc_setting has no display_srid: run atqc db upgrade")
    return int(row[0])


def set_display_srid(conn: psycopg.Connection, epsg: int) -> int:
    """Make EPSG:``epsg`` the display CRS; the GIS layers are re-created with it."""
    conn.execute(sql("gis/set_display_srid.sql"), {"epsg": epsg})
    return display_srid(conn)


def thresholds(conn: psycopg.Connection) -> dict[str, float]:
    """The thresholds the styles use (reliability classes, w-test)."""
    row = conn.execute(sql("gis/thresholds.sql")).fetchone()
    assert row is not None
    return dict(zip(("redundancy_good", "redundancy_insufficient", "w_critical"),
                    map(float, row), strict=True))


def _blocks(conn: psycopg.Connection, block_id: int | None) -> list[GisBlock]:
    rows = conn.execute(sql("gis/blocks.sql"), {"id": block_id}).fetchall()
    return [GisBlock(int(r[0]), str(r[1]), int(r[2]), int(r[3])) for r in rows]


def _group(name: str, column: str, srid: int, sql: str, key: str) -> LayerGroup:
    return LayerGroup(name, tuple(LayerSource(layer, column, srid, sql, f"{layer.view}_{key}")
                                  for layer in LAYERS))


def _block_group(block: GisBlock, display: int) -> LayerGroup:
    local = block.srid == 0
    return _group(f"{block.name}@{block.version}" + (" (local frame)" if local else ""),
                  "geom_local" if local else "geom", 0 if local else display,
                  f'"block_id" = {block.block_id}', f"b{block.block_id}")


def layer_groups(blocks: list[GisBlock], display: int,
                 whole_archive: bool) -> list[LayerGroup]:
    """One group for the whole archive in the display CRS (``whole_archive``) and one per
    block in a local frame; for a single block, its group."""
    if not whole_archive:
        return [_block_group(b, display) for b in blocks]
    archive = _group(f"archive (EPSG:{display})", "geom", display, "", "archive")
    return [archive, *(_block_group(b, display) for b in blocks if b.srid == 0)]


def check_target(out: Path) -> None:
    """Refuse a project file name QGIS would not open, or in a folder that does not exist."""
    if out.suffix != ".qgz":
        raise AtqcError(f"{out}: a QGIS project file must end in .qgz")
    if not out.parent.is_dir():
        raise AtqcError(f"{out.parent}: no such folder")


def write_project(ref: str | None, out: Path, url: str) -> ProjectWritten:
    """Write the QGIS project of block ``ref`` (None: the whole archive) to ``out`` (.qgz).

    A block's project is in the block's CRS (QGIS reprojects the display geometry on the
    fly); the archive's in the display CRS, with a group per block in a local frame."""
    check_target(out)
    with connect(url) as conn:
        blocks = _blocks(conn, find_block(conn, ref) if ref else None)
        display = display_srid(conn)
        styles = thresholds(conn)
    groups = layer_groups(blocks, display, ref is None)
    crs = display if ref is None else blocks[0].srid
    title = f"atqc: {ref}" if ref else "atqc: archive"
    service, service_file = write_service(out, url)
    write_qgz(out, project_xml(title, crs, groups, {"service": service}, styles))
    return ProjectWritten(out, crs, tuple(g.name for g in groups),
                          sum(len(g.layers) for g in groups), service_file, service)


def service_entry(url: str) -> dict[str, str]:
    """The connection of ``url`` as the GIS role, without any secret."""
    connection = {k: str(v) for k, v in conninfo_to_dict(conninfo(url)).items()
                  if k not in SECRETS}
    return {**connection, "user": GIS_ROLE}


def write_service(out: Path, url: str) -> tuple[str, Path]:
    """Write ``pg_service.conf`` beside the project ``out`` with one service, ``atqc-<db>``:
    the project names only the service (QGIS finds it with ``PGSERVICEFILE`` set to that
    file, or in ``~/.pg_service.conf`` once the entry is copied there)."""
    entry = service_entry(url)
    name = f"atqc-{entry.get('dbname', 'atqc')}"
    lines = [f"# written by atqc gis project for {out.name}: QGIS asks for any secret",
             f"[{name}]", *(f"{k}={v}" for k, v in entry.items()), ""]
    path = out.parent / "pg_service.conf"
    path.write_text("\n".join(lines))
    return name, path
