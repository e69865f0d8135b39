"""Metashape deliveries (cameras XML + COLMAP tie points): the fixture's rows, the camera and
pose conversions checked against Metashape's own formulas by reprojection, a simulated UAV
block that adjusts to the truth and like its exchange form, refusals with ``file:line``, and
random corruptions."""

from __future__ import annotations

import dataclasses
import math
import shutil
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from pyproj import CRS, Transformer

from qc.errors import FormatError
from qc.exchange.convert import from_solver_block, to_solver_block
from qc.exchange.model import BlockFile
from qc.formats import read_format
from qc.formats.options import ImportOptions, MissingOptionError, OptionError
from qc.runs.process import with_initial_values
from solver.adjustment.adjust import adjust
from solver.adjustment.distortion import measured_coordinates
from solver.geometry import project, rotation_matrix
from solver.simulation.simulate import SimulatedBlock, simulate
from solver.simulation.uav import UAV_CAMERA, uav_design
from tests.unit.metashape_writer import write_metashape
from tests.unit.test_formats_bingo_fuzz import corrupt, corruption
from tests.unit.test_formats_same_result import _same

FILES = ("cameras.xml", "images.txt", "cameras.txt", "points3D.txt")
FIXTURE = Path(__file__).resolve().parents[1] / "fixtures" / "formats" / "metashape"
OPTIONS = ImportOptions(name="ms-fixture", photo_scale=4000)
PS, W, H = 0.0024, 5472, 3648
CAL = {"f": 3666.0, "cx": -12.5, "cy": 20.25, "b1": 1.833, "b2": -0.3666, "k1": -0.012,
       "k2": 0.015, "k3": -0.004, "p1": 0.0002, "p2": -0.0001}


def read(folder: Path, options: ImportOptions = OPTIONS) -> BlockFile:
    block, fmt = read_format(folder, None, options)
    assert fmt == "metashape"
    return block


def metashape_pixel(x: float, y: float, cal: dict[str, float] = CAL,
                    size: tuple[int, int] = (W, H)) -> tuple[float, float]:
    """Metashape's frame camera as its manual writes it: normalised (x, y) -> pixels."""
    k = {n: cal.get(n, 0.0) for n in ("k1", "k2", "k3", "k4", "p1", "p2", "p3", "p4")}
    r2 = x * x + y * y
    radial = 1 + k["k1"] * r2 + k["k2"] * r2**2 + k["k3"] * r2**3 + k["k4"] * r2**4
    tangential = 1 + k["p3"] * r2 + k["p4"] * r2**2
    xd = x * radial + (k["p1"] * (r2 + 2 * x * x) + 2 * k["p2"] * x * y) * tangential
    yd = y * radial + (k["p2"] * (r2 + 2 * y * y) + 2 * k["p1"] * x * y) * tangential
    f = cal["f"]
    return (size[0] * 0.5 + cal["cx"] + xd * f + xd * cal["b1"] + yd * cal["b2"],
            size[1] * 0.5 + cal["cy"] + yd * f)


def test_fixture_reads_to_the_expected_rows() -> None:
    b = read(FIXTURE)
    (cam,) = b.cameras
    assert (cam.name, cam.pixels, cam.pixel_size, cam.distortion_model, cam.lever_arm) == (
        "FC6310 (8.8mm)", (W, H), PS, "metashape", (0.01, -0.02, 0.15))
    assert cam.principal_distance == pytest.approx(3666 * PS)
    assert cam.principal_point == pytest.approx((-12.5 * PS, -20.25 * PS))
    assert cam.distortion == pytest.approx({"k1": -0.012, "k2": 0.015, "k3": -0.004,
                                            "p1": 0.0002, "p2": -0.0001, "b1": 0.0005,
                                            "b2": -0.0001})
    assert (b.meta.local, b.meta.image_unit, b.meta.image_origin, b.meta.image_y_axis) == (
        True, "px", "corner", "down")
    assert [p.photo for p in b.photos] == ["DJI_0001", "DJI_0002"]  # DJI_0003: no points
    # internal pose R = diag(1, -1, -1), t = (10, 20, 30); chunk: scale 10, translation
    assert b.photos[0][5:11] == pytest.approx((544290.5, 5321130.25, 500.5, 0, 0, 0))
    assert b.report is not None and b.report.software == "Agisoft Metashape 2.1.1"
    assert [r.photo for r in b.report.photos] == ["DJI_0001", "DJI_0002"]
    assert [(c.point, c.kind, c.x, c.sigma_x) for c in b.control] == [
        ("GCP 1", "control", 544210.0, 0.02), ("CHK 2", "check", 544230.0, None)]
    assert [(g.photo, g.z, g.sigma_z) for g in b.gnss] == [("DJI_0001", 230.5, 0.05),
                                                           ("DJI_0002", 230.75, None)]
    groups = {g.kind: g for g in b.groups}
    assert groups["image"].sigma == pytest.approx(2.4)  # accuracy_tiepoints 1 px
    assert groups["gnss"].sigma == 10.0 and groups["control"].sigma_vertical == 0.005
    rows = {(r.photo, r.point): r for r in b.image_points}
    assert len(rows) == 6  # 3 marker projections, 3 tie points (the -1 keypoint is none)
    mark = rows["DJI_0001", "GCP 1"]
    assert (mark.x, mark.y, mark.sigma) == (2736.5, 1824.25, pytest.approx(1.2))
    assert (mark.x_mm, mark.y_mm) == pytest.approx((0.5 * PS, -0.25 * PS))
    centre = rows["DJI_0001", "101"]  # at the principal point: no distortion
    assert (centre.x, centre.y) == pytest.approx((2723.5, 1844.25), abs=1e-9)
    far = rows["DJI_0001", "102"]  # the undistorted COLMAP point, distorted by Metashape
    assert (far.x, far.y) == pytest.approx(metashape_pixel(1000 / 3666, -1000 / 3666),
                                           abs=1e-8)


def test_the_camera_reprojects_like_metashape() -> None:
    cam = read(FIXTURE).cameras[0]
    rng = np.random.default_rng(1)
    xy = rng.uniform(-0.6, 0.6, size=(50, 2)) * [1.0, 0.67]
    ideal = np.column_stack([cam.principal_point[0] + cam.principal_distance * xy[:, 0],
                             cam.principal_point[1] - cam.principal_distance * xy[:, 1]])
    mm = measured_coordinates("metashape", ideal, cam.distortion, cam.principal_point,
                              cam.principal_distance)
    expected = np.array([metashape_pixel(x, y) for x, y in xy])
    px = np.column_stack([mm[:, 0] / PS + W / 2, H / 2 - mm[:, 1] / PS])
    np.testing.assert_allclose(px, expected, atol=1e-8)


def test_a_geocentric_chunk_reprojects_like_metashape(tmp_path: Path) -> None:
    """A chunk in UTM 33N: Metashape's world is geocentric; points near the photo project to
    the same pixels through Metashape's geocentric pose and atqc's UTM EO."""
    _, block = uav_block(strips=1, photos_per_strip=2)
    to_ecef = Transformer.from_crs(32633, 4978, always_xy=True)
    shift = np.array([544000.0, 5320000.0, 0.0])

    def ecef(p: np.ndarray) -> np.ndarray:
        return np.asarray(to_ecef.transform(*(p + shift)), dtype=float)

    world = {}
    for p in block.photos:
        c = np.array(p[5:8], dtype=float)
        r = rotation_matrix(np.array(p[8:11], dtype=float))
        axes = np.column_stack([ecef(c + r[:, k]) - ecef(c - r[:, k]) for k in range(3)])
        u, _, vt = np.linalg.svd(axes)
        world[p.photo] = (ecef(c), u @ vt @ np.diag([1.0, -1.0, -1.0]))
    utm = CRS.from_epsg(32633).to_wkt("WKT1_GDAL")  # as Metashape writes it
    moved = dataclasses.replace(block, gnss=tuple(g._replace(x=g.x + shift[0], y=g.y + shift[1])
                                                  for g in block.gnss), control=())
    write_metashape(moved, tmp_path / "utm", wkt=utm, world=world)
    b = read(tmp_path / "utm", uav_options(block, crs="32633"))
    assert (b.meta.local, b.meta.horizontal_epsg) == (False, 32633)
    cam = b.cameras[0]
    for p, q in zip(b.photos, block.photos, strict=True):
        centre, rot = world[p.photo]
        # near the nadir: the UTM scale factor (0.9996) shortens horizontal distances and
        # not heights, which turns rays off the nadir (0.6 px at 20 m off, 95 m below)
        offsets = np.array([[2, -1.5, -95], [-1.5, 2, -98], [0, 0, -99]])
        ground = np.array(q[5:8], dtype=float) + offsets
        cam_xyz = (np.array([ecef(g) for g in ground]) - centre) @ rot
        expected = [metashape_pixel(x / z, y / z, sensor_terms(cam), cam.pixels)  # type: ignore[arg-type]
                    for x, y, z in cam_xyz]
        eo = np.array(p[5:11], dtype=float)
        mm = project(np.tile(eo[:3], (3, 1)), np.tile(rotation_matrix(eo[3:]), (3, 1, 1)),
                     ground + shift, cam.principal_distance, cam.principal_point)
        mm = measured_coordinates("metashape", mm, cam.distortion, cam.principal_point,
                                  cam.principal_distance)
        px = np.column_stack([mm[:, 0] / cam.pixel_size + cam.pixels[0] / 2,  # type: ignore[index]
                              cam.pixels[1] / 2 - mm[:, 1] / cam.pixel_size])  # type: ignore[index]
        np.testing.assert_allclose(px, expected, atol=0.1)


def sensor_terms(cam: object) -> dict[str, float]:
    c = cam.principal_distance / cam.pixel_size  # type: ignore[attr-defined]
    d = dict(cam.distortion)  # type: ignore[attr-defined]
    return {"f": c, "cx": cam.principal_point[0] / cam.pixel_size,  # type: ignore[attr-defined]
            "cy": -cam.principal_point[1] / cam.pixel_size,  # type: ignore[attr-defined]
            "b1": d.pop("b1", 0.0) * c, "b2": d.pop("b2", 0.0) * c, **d}


UAV_DISTORTION = {"k1": -0.05, "k2": 0.02, "k3": -0.003, "p1": 2e-4, "p2": -1e-4,
                  "b1": 0.5 / 7743, "b2": -0.2 / 7743}
"""About 60 pixels of distortion at the format corner of a 35 mm lens on a full frame."""


def uav_block(**design: int) -> tuple[SimulatedBlock, BlockFile]:
    """A simulated UAV block (RTK centres at 3 cm) with a Metashape-calibrated camera: the
    image points are the simulated ideal ones, distorted by Metashape's model."""
    sim = simulate(uav_design(camera=dataclasses.replace(UAV_CAMERA, distortion={}), seed=5,
                              **design))
    b = from_solver_block(sim.block, sim.photo_strip)
    cam = dataclasses.replace(b.cameras[0], pixels=(7952, 5304),
                              format=(7952 * 0.00452, 5304 * 0.00452),
                              distortion_model="metashape", distortion=UAV_DISTORTION)
    xy = np.array([(r.x_mm, r.y_mm) for r in b.image_points])
    m = measured_coordinates("metashape", xy, UAV_DISTORTION, cam.principal_point,
                             cam.principal_distance)
    rows = tuple(r._replace(x=float(u), y=float(v), x_mm=float(u), y_mm=float(v))
                 for r, (u, v) in zip(b.image_points, m, strict=True))
    return sim, dataclasses.replace(b, cameras=(cam,), image_points=rows)


def uav_options(block: BlockFile, crs: str | None = None) -> ImportOptions:
    g = {x.kind: x for x in block.groups}
    sigmas = {"image": (g["image"].sigma,), "gnss": (g["gnss"].sigma,),
              "control": (g["control"].sigma_horizontal, g["control"].sigma_vertical)}
    return ImportOptions(name="uav-ms", photo_scale=block.meta.photo_scale, crs=crs,
                         gnss_model="none", sigmas=sigmas)  # type: ignore[arg-type]


def test_simulated_uav_block_adjusts_to_the_truth_and_like_the_exchange_form(
        tmp_path: Path) -> None:
    sim, block = uav_block(strips=3, photos_per_strip=8)
    write_metashape(block, tmp_path / "ms")
    b = read(tmp_path / "ms", uav_options(block))
    assert b.counts() == block.counts()
    reported = {p.photo: p for p in b.report.photos}  # type: ignore[union-attr]
    for p in block.photos:  # the poses went through the chunk transform and back
        np.testing.assert_allclose(reported[p.photo][1:7], p[5:11], atol=1e-9)
    exchange = adjust(to_solver_block(block))
    solver_block = with_initial_values(to_solver_block(b))
    given = to_solver_block(block)
    order = [given.point_ids.index(p) for p in solver_block.point_ids]
    result = adjust(dataclasses.replace(solver_block, point_xyz=given.point_xyz[order]))
    _same(exchange, result)
    truth = sim.truth.photo_eo[[list(sim.block.photo_ids).index(p) for p in result.photo_ids]]
    np.testing.assert_allclose(result.exterior_orientation[:, :3], truth[:, :3], atol=0.05)
    np.testing.assert_allclose(result.exterior_orientation[:, 3:], truth[:, 3:], atol=1e-3)


def _edited(tmp_path: Path, file: str, old: str, new: str) -> Path:
    folder = tmp_path / "edited"
    shutil.copytree(FIXTURE, folder)
    text = (folder / file).read_text()
    assert old in text
    (folder / file).write_text(text.replace(old, new, 1))
    return folder


@pytest.mark.parametrize(("file", "old", "new", "where", "message"), [
    ("cameras.xml", 'location camera_id="1" pinned="true" x="3000.0"',
     'location camera_id="7" pinned="true" x="3000.0"', "cameras.xml:59", "unknown camera_id"),
    ("cameras.xml", 'camera id="1" sensor_id="0"', 'camera id="1" sensor_id="4"',
     "cameras.xml:35", "unknown sensor_id '4'"),
    ("cameras.xml", 'type="frame">', 'type="fisheye">', "cameras.xml:5", "fisheye"),
    ("cameras.xml", "<k3>-0.004</k3>", "<k5>-0.004</k5>", "cameras.xml:23",
     "cannot represent"),
    ("cameras.xml", "<cx>-12.5</cx>", "<cx>-12.5<cx>", "cameras.xml:", "not valid XML"),
    ("cameras.xml", "</chunk>", "", "cameras.xml:", "not valid XML"),
    ("cameras.xml", 'value="0.0024"/>\n        <property name="pixel_height" value="0.0024"',
     'value="0.0024"/>\n        <property name="pixel_height" value="0.0025"',
     "cameras.xml:8", "square pixels"),
    ("cameras.xml", "<f>3666.0</f>", "<f>nan</f>", "cameras.xml:16", "not a finite number"),
    ("cameras.xml", '<marker marker_id="1">', '<marker marker_id="9">', "cameras.xml:58",
     "unknown marker_id"),
    ("images.txt", "DJI_0002.JPG", "DJI_0009.JPG", "images.txt:6", "no camera label"),
    ("images.txt", "2000.0 1500.0 101", "2000.0 1500.0 777", "images.txt:6",
     "POINT3D_ID 777 is not in points3D.txt"),
    ("cameras.txt", "1 PINHOLE 5472", "1 PINHOLE 5400", "images.txt:4", "5400 x 3648"),
    ("cameras.txt", "1 PINHOLE", "1 FISHEYE", "cameras.txt:3", "cannot be represented"),
])
def test_refusals_name_the_file_and_line(tmp_path: Path, file: str, old: str, new: str,
                                         where: str, message: str) -> None:
    with pytest.raises(FormatError, match=message) as err:
        read(_edited(tmp_path, file, old, new))
    assert str(err.value).startswith(where), str(err.value)


def test_a_dtd_is_refused(tmp_path: Path) -> None:
    folder = _edited(tmp_path, "cameras.xml", '<document version="2.0.0">',
                     '<!DOCTYPE d [<!ENTITY a "aaaa">]>\n<document version="2.0.0">')
    with pytest.raises(FormatError, match=r"cameras\.xml:2: a document type declaration"):
        read(folder)


def test_missing_tie_points_and_options(tmp_path: Path) -> None:
    folder = tmp_path / "xml-only"
    folder.mkdir()
    shutil.copy(FIXTURE / "cameras.xml", folder)
    with pytest.raises(FormatError, match="holds no tie point projections"):
        read(folder)
    with pytest.raises(MissingOptionError, match="--scale"):
        read(FIXTURE, ImportOptions())
    with pytest.raises(OptionError, match="differs from the chunk's CRS"):
        read(FIXTURE, dataclasses.replace(OPTIONS, crs="2180"))
    no_ps = _edited(tmp_path, "cameras.xml", '<property name="pixel_width" value="0.0024"/>', "")
    with pytest.raises(MissingOptionError, match="--pixel-size"):
        read(no_ps)
    assert read(no_ps, dataclasses.replace(OPTIONS, pixel_size=PS)).cameras[0].pixel_size == PS


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(corruption(FILES))
def test_random_corruptions_are_refused_or_read(change: tuple[str, str, int, int, str]
                                                ) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp) / "d"
        shutil.copytree(FIXTURE, folder)
        corrupt(folder, change)
        try:
            b = read(folder)
        except FormatError as exc:
            assert Path(exc.file).name in {*FILES, "d"}
            return
        except (MissingOptionError, OptionError):
            return
        assert all(math.isfinite(r.x_mm) and math.isfinite(r.y_mm) for r in b.image_points)


def test_shared_accuracy_attributes_are_read(tmp_path: Path) -> None:
    """Metashape writes one ``sxyz`` (or ``sxy`` and ``sz``) when the axes' accuracies are
    equal, as a real camera reference quoted by open-forest-observatory/geograypher shows."""
    d = Path(shutil.copytree(FIXTURE, tmp_path / "ms"))
    xml = d / "cameras.xml"
    text = xml.read_text()
    text = text.replace('z="230.75" enabled="true"/>',
                        'z="230.75" sxyz="0.062" enabled="true"/>', 1)
    text = text.replace('z="131.0" enabled="false"/>', 'z="131.0" sxy="0.01" sz="0.03" '
                        'enabled="false"/>', 1)
    xml.write_text(text)
    b = read(d)
    (g,) = [g for g in b.gnss if g.x == 544240.5]
    assert (g.sigma_x, g.sigma_y, g.sigma_z) == (0.062, 0.062, 0.062)
    (c,) = [c for c in b.control if c.z == 131.0]
    assert (c.sigma_x, c.sigma_y, c.sigma_z) == (0.01, 0.01, 0.03)
