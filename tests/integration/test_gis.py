"""The GIS layers on an archive holding a block in EPSG:2180, one in EPSG:2177 and one in a local
frame, each adjusted by a worker run: what GDAL (``ogrinfo``) and QGIS see."""

from __future__ import annotations

import csv
import json
import os
import re
import shutil
import subprocess
import uuid
import xml.etree.ElementTree as ET
import zipfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import psycopg
import pytest
from psycopg.conninfo import conninfo_to_dict
from psycopg.rows import dict_row
from pyproj import Transformer
from sqlalchemy.engine import make_url

from qc.archive.store import archive_block
from qc.database.connection import connect, conninfo, url_with
from qc.exchange.reader import read_block
from qc.gis.layers import LAYERS
from qc.runs import queue
from qc.runs.config import RunConfig
from solver.geometry import project, rotation_matrix
from solver.simulation.simulate import design_for_scale
from tests.integration.test_views_runs import EPSG_CENTRE, run_workers

pytestmark = pytest.mark.integration

OGRINFO = shutil.which("ogrinfo")
COORDINATES = {"photos.csv": ("X0", "Y0"), "points.csv": ("X", "Y"),
               "control.csv": ("X", "Y"), "gnss.csv": ("X", "Y")}


def rows(url: str, query: str, *args: Any) -> list[dict[str, Any]]:
    with psycopg.connect(conninfo(url)) as c, c.cursor(row_factory=dict_row) as cur:
        return list(cur.execute(query, args).fetchall())


def move_to_crs(folder: Path, epsg: int) -> None:
    """Re-express a block delivered in EPSG:2180 in EPSG:``epsg`` (horizontal coordinates)."""
    to = Transformer.from_crs(2180, epsg, always_xy=True)
    for name, (cx, cy) in COORDINATES.items():
        path = folder / name
        with path.open(newline="") as f:
            table = list(csv.DictReader(f))
        for row in table:
            if row[cx] and row[cy]:
                x, y = to.transform(float(row[cx]), float(row[cy]))
                row[cx], row[cy] = repr(x), repr(y)
        with path.open("w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=list(table[0]))
            writer.writeheader()
            writer.writerows(table)
    toml = folder / "block.toml"
    toml.write_text(toml.read_text().replace("horizontal = 2180", f"horizontal = {epsg}"))


def archive(url: str, folder: Path, name: str, seed: int, epsg: int | None) -> int:
    from qc.cli.actions import simulate_block

    centre = EPSG_CENTRE if epsg else None
    simulate_block(design_for_scale(13000, strips=2, photos_per_strip=6, seed=seed,
                                    check_points=2, epsg_centre=centre), folder, name)
    if epsg and epsg != 2180:
        move_to_crs(folder, epsg)
    with connect(url) as conn:
        return archive_block(conn, read_block(folder)).block_id


@pytest.fixture(scope="module")
def gis_archive(tmp_path_factory: pytest.TempPathFactory, server_url: str,
                template_url: str) -> Iterator[tuple[str, dict[str, int]]]:
    """The three blocks, each with a succeeded run."""
    name = f"atqc_test_gis_{uuid.uuid4().hex[:8]}"
    with psycopg.connect(conninfo(server_url), autocommit=True) as admin:
        admin.execute(f"CREATE DATABASE {name} TEMPLATE {make_url(template_url).database}")
    url = url_with(server_url, database=name)
    tmp = tmp_path_factory.mktemp("gis")
    blocks = {"puwg92": archive(url, tmp / "puwg92", "puwg92", 11, 2180),
              "cs2000": archive(url, tmp / "cs2000", "cs2000", 12, 2177),
              "local": archive(url, tmp / "local", "local", 13, None)}
    with connect(url) as conn:
        for block_id in blocks.values():
            queue.enqueue(conn, block_id, RunConfig().to_json())
    run_workers(url)
    yield url, blocks
    with psycopg.connect(conninfo(server_url), autocommit=True) as admin:
        admin.execute(f"DROP DATABASE IF EXISTS {name} WITH (FORCE)")


def gdal_source(url: str) -> str:
    """``PG:`` data source of the database at ``url`` for GDAL."""
    params = conninfo_to_dict(conninfo(url))
    return "PG:" + " ".join(f"{k}='{v}'" for k, v in params.items())


OGR_TYPES = {"PointZ": "3D Point", "LineStringZ": "3D Line String", "Polygon": "Polygon"}


def ogrinfo(url: str, view: str, *options: str) -> str:
    done = subprocess.run([str(OGRINFO), "-ro", "-so", *options, gdal_source(url),
                           f"atqc_gis.{view}"], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    return done.stdout


def feature_count(report: str) -> int:
    found = re.search(r"^Feature Count: (\d+)$", report, re.MULTILINE)
    assert found is not None, report
    return int(found.group(1))


def srs_of(report: str, column: str) -> str:
    """The SRS GDAL reports for one geometry column: ``EPSG:n`` (from the WKT's last ID) or
    ``(unknown)``."""
    block = report.split(f"SRS WKT ({column}):\n", 1)[1]
    if block.startswith("(unknown)"):
        return "(unknown)"
    wkt = block.split("\nData axis", 1)[0]
    code = re.findall(r'ID\["EPSG",(\d+)\]\]$', wkt.strip())
    return f"EPSG:{code[-1]}" if code else wkt


@pytest.mark.skipif(OGRINFO is None, reason="GDAL's ogrinfo is not installed (Debian gdal-bin)")
@pytest.mark.parametrize("layer", LAYERS, ids=[layer.view for layer in LAYERS])
def test_ogrinfo_sees_one_declared_crs_per_geometry_column(
        gis_archive: tuple[str, dict[str, int]], layer: Any) -> None:
    url, blocks = gis_archive
    report = ogrinfo(url, layer.view)
    kind = OGR_TYPES[layer.geometry_type]
    assert f"Geometry (geom): {kind}" in report
    assert f"Geometry (geom_local): {kind}" in report
    assert srs_of(report, "geom") == "EPSG:2180"
    assert srs_of(report, "geom_local") == "(unknown)"
    (n,) = rows(url, f"SELECT count(*) AS n, count(*) FILTER (WHERE block_id = %s) AS local "
                     f"FROM atqc_gis.{layer.view}", blocks["local"])
    assert feature_count(report) == n["n"] > 0
    georeferenced = feature_count(ogrinfo(url, layer.view, "-where", "geom IS NOT NULL"))
    local = feature_count(ogrinfo(url, layer.view, "-where", "geom_local IS NOT NULL"))
    assert (georeferenced, local) == (n["n"] - n["local"], n["local"])
    assert n["local"] > 0


def test_display_geometry_is_the_native_one_transformed(
        gis_archive: tuple[str, dict[str, int]]) -> None:
    url, blocks = gis_archive
    centres = rows(url, "SELECT ST_X(m.geom) AS x, ST_Y(m.geom) AS y, ST_Z(m.geom) AS z, "
                        "ST_X(c.geom) AS dx, ST_Y(c.geom) AS dy, ST_Z(c.geom) AS dz "
                        "FROM atqc_gis.gis_gnss_centre c "
                        "JOIN atqc.gnss_measurement m ON m.id = c.measurement_id "
                        "WHERE c.block_id = %s", blocks["cs2000"])
    to = Transformer.from_crs(2177, 2180, always_xy=True)
    native = np.array([[r["x"], r["y"], r["z"]] for r in centres])
    display = np.array([[r["dx"], r["dy"], r["dz"]] for r in centres])
    x, y = to.transform(native[:, 0], native[:, 1])
    np.testing.assert_allclose(display, np.column_stack([x, y, native[:, 2]]), atol=1e-3)
    assert np.abs(native[:, 0] - display[:, 0]).min() > 1e6


def _footprints(url: str, block_id: int, column: str) -> list[dict[str, Any]]:
    return rows(url, f"SELECT f.x0, f.y0, f.z0, f.omega, f.phi, f.kappa, f.terrain_height, "
                     f"c.principal_distance, c.principal_point_x, c.principal_point_y, "
                     f"c.format_width, c.format_height, "
                     f"(SELECT array_agg(ARRAY[ST_X(d.geom), ST_Y(d.geom)] ORDER BY d.path) "
                     f"   FROM ST_DumpPoints(atqc.in_srid(f.{column}, b.srid)) d) AS ring "
                     f"FROM atqc_gis.gis_photo_footprint f JOIN atqc.photo p ON p.id = f.photo_id "
                     f"JOIN atqc.camera c ON c.id = p.camera_id "
                     f"JOIN atqc.block b ON b.id = f.block_id WHERE f.block_id = %s",
                block_id)


@pytest.mark.parametrize(("block", "column"), [("puwg92", "geom"), ("local", "geom_local")])
def test_footprint_corners_image_the_photo_corners_at_terrain_height(
        gis_archive: tuple[str, dict[str, int]], block: str, column: str) -> None:
    """Projected back with the collinearity equations (``solver.geometry.project``), the
    footprint's corners at the mean adjusted object point height are the format's corners."""
    url, blocks = gis_archive
    footprints = _footprints(url, blocks[block], column)
    (terrain,) = rows(url, "SELECT avg(rp.z) AS h FROM atqc.run_point rp JOIN atqc.accepted_run "
                           "a ON a.run_id = rp.run_id WHERE a.block_id = %s", blocks[block])
    assert len(footprints) == 12
    for f in footprints:
        assert f["terrain_height"] == pytest.approx(terrain["h"], abs=1e-9)
        ring = np.array(f["ring"])[:4]
        ground = np.column_stack([ring, np.full(4, f["terrain_height"])])
        eo = np.array([f["x0"], f["y0"], f["z0"]])
        r = rotation_matrix(np.array([f["omega"], f["phi"], f["kappa"]])).reshape(1, 3, 3)
        xy = project(np.tile(eo, (4, 1)), np.repeat(r, 4, axis=0), ground,
                     f["principal_distance"], (f["principal_point_x"], f["principal_point_y"]))
        w, h = f["format_width"] / 2, f["format_height"] / 2
        np.testing.assert_allclose(xy, [[-w, -h], [w, -h], [w, h], [-w, h]], atol=1e-6)


def test_check_points_carry_adjusted_minus_check_coordinates(
        gis_archive: tuple[str, dict[str, int]]) -> None:
    url, _ = gis_archive
    checks = rows(url, "SELECT g.dx, g.dy, g.dz, g.d_horizontal, rp.x - m.x AS ex, "
                       "rp.y - m.y AS ey, rp.z - m.z AS ez FROM atqc_gis.gis_check_point g "
                       "JOIN atqc.run_point rp "
                       "ON rp.run_id = g.run_id AND rp.point_id = g.point_id "
                       "JOIN atqc.control_measurement m ON m.point_id = g.point_id")
    assert len(checks) == 6
    for c in checks:
        assert (c["dx"], c["dy"], c["dz"]) == pytest.approx((c["ex"], c["ey"], c["ez"]),
                                                            abs=1e-6)
        assert c["d_horizontal"] == pytest.approx(np.hypot(c["dx"], c["dy"]))


def _layer_srid(conn: psycopg.Connection, view: str, column: str) -> int:
    row = conn.execute("SELECT srid FROM geometry_columns WHERE f_table_schema = 'atqc_gis' "
                       "AND f_table_name = %s AND f_geometry_column = %s",
                       (view, column)).fetchone()
    assert row is not None
    return int(row[0])


def test_a_new_display_crs_retypes_every_layer(gis_archive: tuple[str, dict[str, int]]) -> None:
    url, blocks = gis_archive
    with psycopg.connect(conninfo(url)) as conn:
        conn.execute("UPDATE atqc.qc_setting SET value = 2177 WHERE name = 'display_srid'")
        assert {_layer_srid(conn, layer.view, "geom") for layer in LAYERS} == {2177}
        same = conn.execute("SELECT bool_and(ST_Equals(c.geom, m.geom)) FROM "
                            "atqc_gis.gis_gnss_centre c JOIN atqc.gnss_measurement m "
                            "ON m.id = c.measurement_id WHERE c.block_id = %s",
                            (blocks["cs2000"],)).fetchone()
        assert same == (True,)
        assert conn.execute("SELECT has_table_privilege('atqc_reader', 'atqc_gis.gis_block', "
                            "'SELECT')").fetchone() == (True,)
        conn.rollback()
        with pytest.raises(psycopg.errors.InvalidParameterValue, match="display_srid 999"):
            conn.execute("UPDATE atqc.qc_setting SET value = 999 WHERE name = 'display_srid'")
        conn.rollback()
        assert _layer_srid(conn, "gis_block", "geom") == 2180


def test_readers_plan_cursors_for_every_row(gis_archive: tuple[str, dict[str, int]]) -> None:
    """GDAL and QGIS read through cursors: as atqc_reader those are planned for all rows."""
    url, _ = gis_archive
    params = {**conninfo_to_dict(conninfo(url)), "user": "atqc_reader"}
    params.pop("password", None)
    with psycopg.connect(**params) as reader:
        assert reader.execute("SHOW cursor_tuple_fraction").fetchone() == ("1",)
        assert reader.execute("SELECT count(*) FROM atqc_gis.gis_observation").fetchone() != (0,)


QGIS_PYTHON = "/usr/bin/python3"
QGIS_LOAD = """
import json, sys
from qgis.core import QgsApplication, QgsProject
app = QgsApplication([], False)
app.initQgis()
project = QgsProject.instance()
read = project.read(sys.argv[1])
layers = [{"title": layer.name(), "valid": layer.isValid(), "crs": layer.crs().authid(),
           "features": layer.featureCount() if layer.isValid() else -1,
           "renderer": layer.renderer().type() if layer.isValid() else None,
           "table": layer.dataProvider().uri().table() if layer.isValid() else None}
          for layer in project.mapLayers().values()]
print(json.dumps({"read": read, "crs": project.crs().authid(), "layers": layers}))
app.exitQgis()
"""


def qgis_available() -> bool:
    if not Path(QGIS_PYTHON).exists():
        return False
    done = subprocess.run([QGIS_PYTHON, "-c", "import qgis.core"], capture_output=True,
                          timeout=120)
    return done.returncode == 0


def write_project(url: str, target: Path, *args: str) -> dict[str, Any]:
    from tests.acceptance.cli import ATQC

    env = {**os.environ, "ATQC_DATABASE_URL": url}
    done = subprocess.run([ATQC, "gis", "project", *args, "--out", str(target), "--json"],
                          env=env, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    written: dict[str, Any] = json.loads(done.stdout)
    return written


def project_layers(path: Path) -> list[ET.Element]:
    with zipfile.ZipFile(path) as qgz:
        (name,) = qgz.namelist()
        root = ET.fromstring(qgz.read(name))
    return root.findall("projectlayers/maplayer")


@pytest.mark.parametrize(("block", "crs", "column", "srid"),
                         [("cs2000", "EPSG:2177", "geom", "2180"),
                          ("local", "local frame", "geom_local", "0")])
def test_a_block_project_holds_every_layer_of_the_block(
        gis_archive: tuple[str, dict[str, int]], tmp_path: Path, block: str, crs: str,
        column: str, srid: str) -> None:
    url, blocks = gis_archive
    written = write_project(url, tmp_path / "block.qgz", block)
    assert written["crs"] == crs and written["layers"] == len(LAYERS)
    layers = project_layers(tmp_path / "block.qgz")
    assert [m.findtext("layername") for m in layers] == [x.title for x in reversed(LAYERS)]
    for m in layers:
        source = m.findtext("datasource") or ""
        assert f"srid={srid} " in source and f"({column})" in source
        assert source.endswith(f'sql="block_id" = {blocks[block]}')
        assert source.startswith(f"service='{written['service']}' ")
        assert "password" not in source and "user=" not in source and "host=" not in source
    service = Path(written["service_file"]).read_text()
    assert f"[{written['service']}]" in service and "user=atqc_gis" in service
    assert "password" not in service


def test_the_archive_project_has_one_display_group_and_one_per_local_block(
        gis_archive: tuple[str, dict[str, int]], tmp_path: Path) -> None:
    url, _ = gis_archive
    written = write_project(url, tmp_path / "all.qgz", "--all")
    assert written["crs"] == "EPSG:2180"
    assert written["groups"] == ["archive (EPSG:2180)", "local@1 (local frame)"]
    assert written["layers"] == 2 * len(LAYERS)


@pytest.mark.skipif(not qgis_available(),
                    reason="QGIS's Python bindings are not installed (Debian python3-qgis)")
@pytest.mark.parametrize("args", [("cs2000",), ("local",), ("--all",)], ids=str)
def test_qgis_opens_every_layer_of_the_project(gis_archive: tuple[str, dict[str, int]],
                                               tmp_path: Path, args: tuple[str, ...]) -> None:
    url, _ = gis_archive
    path = tmp_path / "p.qgz"
    written = write_project(url, path, *args)
    env = {**os.environ, "QT_QPA_PLATFORM": "offscreen", "XDG_RUNTIME_DIR": str(tmp_path),
           "PGSERVICEFILE": written["service_file"]}
    done = subprocess.run([QGIS_PYTHON, "-c", QGIS_LOAD, str(path)], capture_output=True,
                          text=True, timeout=300, env=env)
    assert done.returncode == 0, done.stderr
    loaded = json.loads(done.stdout.strip().splitlines()[-1])
    assert loaded["read"]
    expected = {layer.view: layer for layer in LAYERS}
    footprints = []
    for layer in loaded["layers"]:
        assert layer["valid"], layer
        view = expected[layer["table"]]
        assert layer["renderer"] == ("RuleRenderer" if view.class_field else "singleSymbol")
        if layer["table"] == "gis_photo_footprint":
            footprints.append((layer["crs"], layer["features"]))
    assert len(loaded["layers"]) == len(LAYERS) * (2 if args == ("--all",) else 1)
    want = {"cs2000": [("EPSG:2180", 12)], "local": [("", 12)],
            "--all": [("", 12), ("EPSG:2180", 36)]}[args[0]]
    assert sorted(footprints) == want
    assert loaded["crs"] == {"cs2000": "EPSG:2177", "local": "", "--all": "EPSG:2180"}[args[0]]


@pytest.mark.parametrize(("block", "column"), [("cs2000", "geom"), ("local", "geom_local")])
def test_the_points_measured_in_a_photo_lie_in_its_footprint(
        gis_archive: tuple[str, dict[str, int]], block: str, column: str) -> None:
    """The footprint covers what the photo sees: every adjusted object point measured in it
    (the simulated terrain is within a few metres of its mean height)."""
    url, blocks = gis_archive
    point = ("atqc.display_geometry(rp.geom, 2180)" if column == "geom"
             else "atqc.local_geometry(rp.geom)")
    (inside,) = rows(url, f"SELECT count(*) AS n, "
                          f"count(*) FILTER (WHERE ST_Covers(f.{column}, {point})) AS inside "
                          f"FROM atqc_gis.gis_photo_footprint f "
                          f"JOIN atqc.image_measurement m ON m.photo_id = f.photo_id "
                          f"JOIN atqc.run_point rp ON rp.run_id = f.run_id "
                          f"AND rp.point_id = m.point_id WHERE f.block_id = %s", blocks[block])
    assert inside["n"] > 300
    assert inside["inside"] == inside["n"]


@pytest.mark.skipif(OGRINFO is None, reason="GDAL's ogrinfo is not installed (Debian gdal-bin)")
def test_the_gis_schema_lists_the_layers_each_with_one_declared_crs(
        gis_archive: tuple[str, dict[str, int]]) -> None:
    """What GDAL lists in schema atqc_gis, connected as the role atqc_gis, with no layer named:
    every gis_ layer and nothing else, each geometry column with its declared CRS, every
    feature (blocks in EPSG:2180, EPSG:2177 and a local frame)."""
    url, _ = gis_archive
    source = gdal_source(url_with(url, user="atqc_gis")) + " schemas=atqc_gis"
    done = subprocess.run([str(OGRINFO), "-ro", "-so", "-al", source], capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    reports = re.split(r"^Layer name: ", done.stdout, flags=re.MULTILINE)[1:]
    assert sorted(r.split("\n", 1)[0] for r in reports) == sorted(la.view for la in LAYERS)
    for report in reports:
        view = report.split("\n", 1)[0]
        assert (srs_of(report, "geom"), srs_of(report, "geom_local")) == (
            "EPSG:2180", "(unknown)"), view
        (n,) = rows(url, f"SELECT count(*) AS n FROM atqc_gis.{view}")
        assert feature_count(report) == n["n"] > 0, view


def test_the_gis_role_reads_the_layers_only(gis_archive: tuple[str, dict[str, int]]) -> None:
    url, _ = gis_archive
    with psycopg.connect(conninfo(url_with(url, user="atqc_gis"))) as gis:
        assert gis.execute("SELECT count(*) FROM atqc_gis.gis_observation").fetchone() != (0,)
        assert gis.execute("SHOW cursor_tuple_fraction").fetchone() == ("1",)
        with pytest.raises(psycopg.errors.InsufficientPrivilege):
            gis.execute("SELECT count(*) FROM atqc.gnss_measurement")
