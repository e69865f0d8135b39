"""COLMAP text models: exact camera models only, poses converted to omega-phi-kappa and
checked by reprojection, refusals with ``file:line``, export -> import, same adjustment."""

from __future__ import annotations

import math
import shutil
import tempfile
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from qc.errors import FormatError
from qc.exchange.convert import from_solver_block, to_solver_block
from qc.exchange.model import BlockFile
from qc.exchange.reader import read_block
from qc.exchange.writer import write_block
from qc.formats import read_format
from qc.formats.colmap_write import write_colmap
from qc.formats.options import ImportOptions, MissingOptionError, parse_sigmas
from solver.adjustment.adjust import adjust
from solver.geometry import project, rotation_matrix
from solver.simulation.simulate import CAMERAS, design_for_scale, simulate
from tests.unit.test_formats_bingo_fuzz import corrupt, corruption
from tests.unit.test_formats_same_result import _same

FIXTURE = Path(__file__).resolve().parents[1] / "fixtures" / "formats" / "colmap"
OPTIONS = ImportOptions(name="colmap-fixture", photo_scale=4000, crs="local", pixel_size=0.004,
                        sigmas=parse_sigmas(["image=2", "gnss=0.03"]))


def read(folder: Path, options: ImportOptions = OPTIONS) -> BlockFile:
    block, fmt = read_format(folder, None, options)
    assert fmt == "colmap"
    return block


def test_fixture_reads_to_the_expected_rows() -> None:
    b = read(FIXTURE)
    c1, c2 = b.cameras
    assert (c1.principal_distance, c1.principal_point, c1.format, c1.pixels) == (
        pytest.approx(32.0), (0.0, 0.0), (24.0, 16.0), (6000, 4000))
    assert c2.principal_point == pytest.approx((2990.5 * 0.004 - 12.0, 8.0 - 2010.25 * 0.004))
    assert [p.photo for p in b.photos] == ["DSC_0001.JPG", "DSC_0002.JPG"]
    # identity pose: camera looking along +z of the model, centre at -t
    x0, y0, z0, omega, phi, kappa = b.photos[0][5:11]  # type: ignore[misc]
    assert (x0, y0, z0, abs(omega), phi, kappa) == pytest.approx((100.0, 200.0, -500.0,
                                                                  math.pi, 0.0, 0.0))
    assert [(r.photo, r.point, r.x, r.y) for r in b.image_points][:2] == [
        ("DSC_0001.JPG", "7", 3000.0, 2000.0), ("DSC_0001.JPG", "8", 4100.0, 1900.0)]
    assert len(b.image_points) == 5  # the -1 keypoint is not a measurement
    assert b.image_points[0][4:6] == pytest.approx((0.0, 0.0))
    assert b.points[2] == ("9", 150.0, 240.0, 1.0)
    assert [(g.photo, g.sigma_x) for g in b.gnss] == [("DSC_0001.JPG", 0.03),
                                                      ("DSC_0002.JPG", None)]
    assert {p.gnss_profile for p in b.photos} == {"gnss"}


def test_converted_poses_reproject_like_colmap() -> None:
    b = read(FIXTURE)
    for p in b.photos[:1]:
        cam = b.cameras[0]
        xyz = np.array([[100.0, 200.0, 0.0], [155.0, 195.0, 0.0]])
        mm = project(np.array([p[5:8]] * 2), np.array([rotation_matrix(np.array(p[8:11]))] * 2),
                     xyz, cam.principal_distance, cam.principal_point)
        px = (mm[:, 0] + 12.0) / 0.004, (8.0 - mm[:, 1]) / 0.004
        # COLMAP: u = f X/Z + cx, v = f Y/Z + cy with X_cam = X - C (identity rotation)
        c = np.array(p[5:8])
        colmap = [(8000 * (q - c)[0] / (q - c)[2] + 3000, 8000 * (q - c)[1] / (q - c)[2] + 2000)
                  for q in xyz]
        np.testing.assert_allclose(np.transpose(px), colmap, atol=1e-9)


@pytest.mark.parametrize(("file", "old", "new", "where", "message"), [
    ("cameras.txt", "2 PINHOLE 6000 4000 7000.0 7000.0", "2 PINHOLE 6000 4000 7000.0 7001.0",
     "cameras.txt:4", "one principal distance"),
    ("cameras.txt", "SIMPLE_PINHOLE", "OPENCV_FISHEYE", "cameras.txt:3", "cannot be represented"),
    ("images.txt", "4100.0 1900.0 8", "4100.0 1900.0 99", "images.txt:4", "99 is not in"),
    ("images.txt", "3000.0 3000.0 9", "3000.0 3000.0", "images.txt:7", "triples"),
    ("images.txt", "500.0 2 DSC_0002", "500.0 5 DSC_0002", "images.txt:6", "unknown camera"),
    ("points3D.txt", "9 150.0 240.0 1.0", "9 150.0 240.0", "points3D.txt:5", "fields"),
    ("gnss.csv", "DSC_0002.JPG,150.01", "DSC_0009.JPG,150.01", "gnss.csv:3", "unknown photo"),
])
def test_broken_files_are_refused_with_file_and_line(tmp_path: Path, file: str, old: str,
                                                     new: str, where: str, message: str
                                                     ) -> None:
    d = Path(shutil.copytree(FIXTURE, tmp_path / "c"))
    assert old in (d / file).read_text()
    (d / file).write_text((d / file).read_text().replace(old, new, 1))
    with pytest.raises(FormatError) as exc:
        read(d)
    assert f"{exc.value.file}:{exc.value.line}" == where
    assert message in exc.value.message


def test_the_pixel_size_is_asked_for() -> None:
    with pytest.raises(MissingOptionError, match="--pixel-size"):
        read(FIXTURE, replace(OPTIONS, pixel_size=None))


@pytest.mark.parametrize(("line", "expected"), [
    ("1 SIMPLE_RADIAL 6000 4000 8000.0 3000.0 2000.0 -0.1", {"k1": -0.1}),
    ("1 RADIAL 6000 4000 8000.0 3000.0 2000.0 -0.1 0.02", {"k1": -0.1, "k2": 0.02}),
    ("1 OPENCV 6000 4000 8000.0 8000.0 3000.0 2000.0 -0.1 0.02 1e-4 -2e-4",
     {"k1": -0.1, "k2": 0.02, "p1": 1e-4, "p2": -2e-4}),
    ("1 FULL_OPENCV 6000 4000 8000.0 8000.0 3000.0 2000.0 -0.1 0.02 1e-4 -2e-4 0.003 0.01 "
     "-0.002 0.0", {"k1": -0.1, "k2": 0.02, "p1": 1e-4, "p2": -2e-4, "k3": 0.003, "k4": 0.01,
                    "k5": -0.002}),
])
def test_distorted_cameras_are_read_as_the_opencv_model(tmp_path: Path, line: str,
                                                        expected: dict[str, float]) -> None:
    d = Path(shutil.copytree(FIXTURE, tmp_path / "c"))
    text = (d / "cameras.txt").read_text()
    (d / "cameras.txt").write_text(text.replace(
        "1 SIMPLE_PINHOLE 6000 4000 8000.0 3000.0 2000.0", line, 1))
    cam = read(d).cameras[0]
    assert (cam.distortion_model, cam.distortion) == ("opencv", expected)
    assert cam.principal_distance == pytest.approx(32.0)
    out = tmp_path / "out"
    write_colmap(read(d), out)
    assert read(out).cameras[0].distortion == expected


def test_other_distortion_models_are_not_exported(tmp_path: Path) -> None:
    from qc.formats.bingo_write import ExportError

    block = read(FIXTURE)
    brown = replace(block.cameras[0], distortion_model="brown", distortion={"k1": 1e-5})
    with pytest.raises(ExportError, match="not converted silently"):
        write_colmap(replace(block, cameras=(brown, *block.cameras[1:])), tmp_path / "m")


@pytest.fixture(scope="module")
def uav() -> BlockFile:
    sim = simulate(design_for_scale(13000, strips=3, photos_per_strip=7, seed=5,
                                    camera=CAMERAS["digital-100"], check_points=2))
    return from_solver_block(sim.block, sim.photo_strip)


def _options(block: BlockFile) -> ImportOptions:
    g = {x.kind: x for x in block.groups}
    return ImportOptions(name=block.meta.name, photo_scale=block.meta.photo_scale, crs="local",
                         pixel_size=block.cameras[0].pixel_size,
                         sigmas={"image": (g["image"].sigma,), "gnss": (g["gnss"].sigma,),  # type: ignore[dict-item]
                                 "control": (g["control"].sigma_horizontal,
                                             g["control"].sigma_vertical)})


def test_export_then_import_round_trips(uav: BlockFile, tmp_path: Path) -> None:
    write_colmap(uav, tmp_path / "m")
    back = read(tmp_path / "m", _options(uav))
    assert [p.photo for p in back.photos] == [p.photo for p in uav.photos]
    np.testing.assert_allclose([p[5:11] for p in back.photos], [p[5:11] for p in uav.photos],
                               rtol=0, atol=1e-9)
    np.testing.assert_allclose([r[4:6] for r in back.image_points],
                               [r[4:6] for r in uav.image_points], rtol=0, atol=1e-12)
    assert [r[:2] for r in back.image_points] == [r[:2] for r in uav.image_points]
    assert back.control == uav.control and back.gnss == uav.gnss
    assert back.cameras[0].principal_distance == pytest.approx(uav.cameras[0].principal_distance,
                                                                rel=1e-15)


def test_colmap_form_adjusts_like_the_exchange_form(uav: BlockFile, tmp_path: Path) -> None:
    write_block(uav, tmp_path / "x")
    exchange = adjust(to_solver_block(read_block(tmp_path / "x")))
    write_colmap(uav, tmp_path / "m")
    _same(exchange, adjust(to_solver_block(read(tmp_path / "m", _options(uav)))))


def _quaternion_matrix(w: float, x: float, y: float, z: float) -> np.ndarray:
    """COLMAP's rotation of a unit quaternion (Eigen's convention)."""
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def test_exported_poses_reproject_like_the_photogrammetric_model(uav: BlockFile,
                                                                 tmp_path: Path) -> None:
    write_colmap(uav, tmp_path / "m")
    cam = uav.cameras[0]
    ps = cam.pixel_size or 0.0
    _, _, width, height, f, cx, cy = (tmp_path / "m" / "cameras.txt").read_text().splitlines(
        )[1].split()
    w, h = int(width) * ps, int(height) * ps
    xyz = {p.point: np.array(p[1:4], dtype=float) for p in uav.points}
    lines = [t for t in (tmp_path / "m" / "images.txt").read_text().splitlines()
             if not t.startswith("#")]
    for head, photo in zip(lines[::2], uav.photos, strict=True):
        q, t = [float(v) for v in head.split()[1:5]], np.array(head.split()[5:8], dtype=float)
        pts = np.array([xyz[r.point] for r in uav.image_points if r.photo == photo.photo])
        cam_xyz = pts @ _quaternion_matrix(*q).T + t
        colmap = np.c_[float(f) * cam_xyz[:, 0] / cam_xyz[:, 2] + float(cx),
                       float(f) * cam_xyz[:, 1] / cam_xyz[:, 2] + float(cy)]
        eo = np.array(photo[5:11], dtype=float)
        mm = project(np.tile(eo[:3], (len(pts), 1)),
                     np.tile(rotation_matrix(eo[3:]), (len(pts), 1, 1)), pts,
                     cam.principal_distance, cam.principal_point)
        assert np.all(cam_xyz[:, 2] > 0)  # in front of the COLMAP camera
        np.testing.assert_allclose(colmap, np.c_[(mm[:, 0] + w / 2) / ps,
                                                 (h / 2 - mm[:, 1]) / ps], atol=1e-6)


COLMAP_FILES = ("cameras.txt", "images.txt", "points3D.txt", "gnss.csv")


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(edits=st.lists(corruption(COLMAP_FILES), min_size=1, max_size=3))
def test_corrupted_models_are_refused_or_read(edits: list[tuple[str, str, int, int, str]]
                                             ) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(shutil.copytree(FIXTURE, Path(tmp) / "d"))
        for edit in edits:
            corrupt(folder, edit)
        try:
            block = read(folder)
        except FormatError as exc:
            assert Path(exc.file).name in COLMAP_FILES and exc.message
            return
        assert {r.photo for r in block.image_points} <= {p.photo for p in block.photos}
        assert all(np.isfinite(p[5:11]).all() for p in block.photos)


def test_a_point_observed_twice_in_one_image_keeps_its_first_observation(
        tmp_path: Path) -> None:
    """Real COLMAP tracks hold the same 3D point twice in one image (two keypoints merged,
    a fraction of a pixel apart: 23 times in 16 of 40 images of a public reconstruction)."""
    import shutil

    d = Path(shutil.copytree(FIXTURE, tmp_path / "c"))
    images = d / "images.txt"
    images.write_text(images.read_text().replace("3000.0 2000.0 7 100.5 200.25 -1",
                                                 "3000.0 2000.0 7 3000.6 2000.1 7 100.5 200.25 -1"))
    block = read(d)
    ours = [(r.photo, r.point, r.x) for r in block.image_points
            if r.photo == "DSC_0001.JPG"]
    assert ours.count(("DSC_0001.JPG", "7", 3000.0)) == 1
    assert not any(p == "7" and x == 3000.6 for _, p, x in ours)
    assert "1 repeated observation(s) of a point in one image left out" in (
        block.meta.description or "")
    assert "images.txt:5 (point 7)" in (block.meta.description or "")
