"""Pix4D deliveries: the fixture params folder (rebuilt in the layout of a real Pix4Dmapper
delivery, phisan-chula/UAV_Research at 3dd0e0b, which has no licence and is not committed:
``docs/formats.md``, Pix4D) reads to the expected rows; the camera is Pix4D's own lens model,
converted exactly (points reprojected through Pix4D's pixel equations and through atqc's
camera agree); the GCPs are labelled by the measured/estimated file, a GCP written ``0 0 0``
is a tie point, ``GCP_<label>`` in the tie points is the GCP; the GNSS accuracies are
``X_acc, Y_acc, Z_acc`` and the reported sigmas the ``*_uncertainty`` columns; broken and
truncated files are refused with ``file:line``; what the folder lacks is asked for by option;
export -> import round-trips."""

from __future__ import annotations

import math
import shutil
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from qc.errors import FormatError
from qc.exchange.convert import to_solver_block
from qc.exchange.model import BlockFile
from qc.exchange.reader import read_block
from qc.exchange.writer import write_block
from qc.formats import read_format
from qc.formats.options import ImportOptions, MissingOptionError, parse_sigmas
from solver.adjustment.distortion import measured_coordinates
from solver.geometry import rotation_matrix

FIXTURE = Path(__file__).resolve().parents[1] / "fixtures" / "formats" / "pix4d"
PARAMS = "1_initial/params/farm"
OPTIONS = ImportOptions(name="farm", photo_scale=5000, crs="2180",
                        sigmas=parse_sigmas(["image=2.0", "control=0.02,0.04"]))
ESTIMATED = {"gcp3": (500055.476, 300120.131, 202.142), "gcp1": (500030.215, 300060.543, 201.341),
             "gcp2": (500062.3, 300075.41, 201.87)}


def read(folder: Path, options: ImportOptions = OPTIONS) -> BlockFile:
    block, fmt = read_format(folder, None, options)
    assert fmt == "pix4d"
    return block


@pytest.fixture
def delivery(tmp_path: Path) -> Path:
    return Path(shutil.copytree(FIXTURE, tmp_path / "pix4d"))


def edit(delivery: Path, suffix: str, old: str, new: str) -> None:
    path = delivery / f"{PARAMS}{suffix}"
    text = path.read_text()
    assert old in text
    path.write_text(text.replace(old, new))


def test_fixture_reads_to_the_expected_rows() -> None:
    b = read(FIXTURE)
    assert (b.meta.angle_unit, b.meta.image_unit, b.meta.image_origin, b.meta.image_y_axis) == (
        "deg", "mm", "centre", "up")
    (cam,) = b.cameras
    assert (cam.principal_distance, cam.pixels, cam.format) == (24.12, (6000, 4000),
                                                                (23.4, 15.6))
    assert cam.pixel_size == pytest.approx(0.0039, rel=1e-15)
    assert cam.principal_point == pytest.approx((11.8 - 11.7, 7.8 - 7.75), abs=1e-12)
    assert (cam.distortion_model, cam.distortion) == (
        "pix4d", {"r1": -0.051, "r2": 0.012, "r3": -0.0015, "t1": 0.0004, "t2": -0.0003})
    assert [(p.photo, p.x0, p.kappa, p.gnss_profile) for p in b.photos] == [
        ("DSC_0101.JPG", 500012.1, 90.25, "gnss"), ("DSC_0102.JPG", 500042.0, 89.75, "gnss"),
        ("DSC_0103 b.JPG", 500072.05, 90.1, "gnss")]
    assert len(b.image_points) == 13
    r = b.image_points[0]
    assert (r.photo, r.point, r.x, r.y, r.x_mm, r.y_mm) == (
        "DSC_0101.JPG", "1", -5.77103, 4.63905, -5.77103, 4.63905)
    assert {r.photo for r in b.image_points if r.point == "3"} == {"DSC_0102.JPG",
                                                                   "DSC_0103 b.JPG"}
    assert b.control == (
        ("gcp3", "control", 500055.48, 300120.12, 202.15, "full", None, None, None, "control"),
        ("gcp1", "control", 500030.21, 300060.55, 201.33, "full", None, None, None, "control"))
    g = b.gnss[0]
    assert (g.photo, g.z, g.sigma_x, g.sigma_y, g.sigma_z) == (
        "DSC_0101.JPG", 318.32, 0.02, 0.022, 0.05)
    assert {g.name: (g.sigma, g.sigma_horizontal, g.sigma_vertical) for g in b.groups} == {
        "image": (2.0, None, None), "control": (None, 0.02, 0.04), "gnss": (0.02, None, None)}
    assert b.report is not None and b.report.software == "Pix4D"
    assert b.report.photos[2] == ("DSC_0103 b.JPG", 500072.05, 300091.9, 318.45, 0.12, 0.05,
                                  90.1, 0.012, 0.013, 0.022, 0.0022, 0.0023, 0.0012)
    assert b.report.points == tuple((p, *xyz, None, None, None) for p, xyz in ESTIMATED.items())
    assert "offset 500000.000 300000.000 200.000" in (b.meta.description or "")


def test_export_then_import_gives_the_same_rows(tmp_path: Path) -> None:
    b = read(FIXTURE)
    write_block(b, tmp_path / "out")
    again = read_block(tmp_path / "out")
    assert again.image_points == b.image_points and again.cameras == b.cameras
    assert again.photos == b.photos and again.report == b.report and again.gnss == b.gnss
    assert again.control == b.control


def test_the_gcp_labels_come_from_the_measured_estimated_file(delivery: Path) -> None:
    # the measured file has no labels: its lines are the table's GCPs, in order
    assert "gcp" not in (delivery / f"{PARAMS}_measured_gcps_position.txt").read_text()
    edit(delivery, "_measured_estimated_gcps_position.txt", "gcp3, ", "north 7, ")
    edit(delivery, "_estimated_gcps_position.txt", "gcp3, ", "north 7, ")
    edit(delivery, "_tp_bingo.txt", "GCP_gcp3 ", "GCP_north7 ")  # ids hold no space
    with pytest.raises(FormatError, match="GCP 'north 7' is measured in no image"):
        read(delivery)
    edit(delivery, "_measured_estimated_gcps_position.txt", "north 7, ", "N7, ")
    edit(delivery, "_estimated_gcps_position.txt", "north 7, ", "N7, ")
    edit(delivery, "_tp_bingo.txt", "GCP_north7 ", "GCP_N7 ")
    b = read(delivery)
    assert [(c.point, c.x) for c in b.control] == [("N7", 500055.48), ("gcp1", 500030.21)]
    assert {r.photo for r in b.image_points if r.point == "N7"} == {"DSC_0101.JPG",
                                                                    "DSC_0102.JPG"}


def test_the_measured_lines_must_follow_the_labels_order(delivery: Path) -> None:
    path = delivery / f"{PARAMS}_measured_gcps_position.txt"
    first, second, third = path.read_text().splitlines()
    path.write_text("\n".join([second, first, third]) + "\n")
    with pytest.raises(FormatError, match=r"farm_measured_gcps_position.txt:1: X Y Z differ "
                       r"from the measured ones of GCP 'gcp3' \(.*"
                       r"farm_measured_estimated_gcps_position.txt:2\)"):
        read(delivery)


def test_without_the_measured_estimated_file_the_gcps_have_no_labels(delivery: Path) -> None:
    (delivery / f"{PARAMS}_measured_estimated_gcps_position.txt").unlink()
    with pytest.raises(FormatError, match=r"measured_gcps_position.txt: the GCPs have no "
                       "labels"):
        read(delivery)
    (delivery / f"{PARAMS}_measured_gcps_position.txt").unlink()
    (delivery / f"{PARAMS}_estimated_gcps_position.txt").unlink()
    b = read(delivery)
    # no GCP is known: the tie points' GCP_<label> ids stay as they are
    assert b.control == () and {r.point for r in b.image_points} >= {"GCP_gcp1", "GCP_gcp3"}


def test_a_gcp_measured_0_0_0_is_not_control_but_a_tie_point() -> None:
    b = read(FIXTURE)
    assert "gcp2" not in {c.point for c in b.control}
    assert [r.photo for r in b.image_points if r.point == "gcp2"] == ["DSC_0102.JPG",
                                                                      "DSC_0103 b.JPG"]
    solver = to_solver_block(b)
    kinds = dict(zip(solver.point_ids, solver.point_kind, strict=True))
    assert (kinds["gcp2"], kinds["gcp1"], kinds["1"]) == ("tie", "control", "tie")
    assert "GCP(s) without measured coordinates (0 0 0 in *_measured_gcps_position.txt), " \
        "not control points: gcp2, of which tie points (measured in images): gcp2" in (
            b.meta.description or "")
    assert b.report is not None and b.report.points[2][:4] == ("gcp2", *ESTIMATED["gcp2"])


def test_gcp_label_in_the_tie_points_is_the_gcp(delivery: Path) -> None:
    b = read(FIXTURE)
    names = {r.point for r in b.image_points}
    assert names == {"1", "2", "3", "gcp1", "gcp2", "gcp3"}  # no 'GCP_gcp1'
    # an id 'GCP_x' naming no GCP stays a tie point of that name; a bare label is the GCP
    edit(delivery, "_tp_bingo.txt", "\n2 0.78195 4.22955\n", "\nGCP_x 0.78195 4.22955\n")
    edit(delivery, "_tp_bingo.txt", "GCP_gcp2 2.10933", "gcp2 2.10933")
    b = read(delivery)
    assert ("DSC_0102.JPG", "GCP_x") in {(r.photo, r.point) for r in b.image_points}
    assert [r.photo for r in b.image_points if r.point == "gcp2"] == ["DSC_0102.JPG",
                                                                      "DSC_0103 b.JPG"]
    # the GCP by both names in one image
    edit(delivery, "_tp_bingo.txt", "GCP_x 0.78195", "gcp1 0.78195")
    with pytest.raises(FormatError, match=r"farm_tp_bingo.txt:11: point 'gcp1' measured twice "
                       "in image 'DSC_0102'"):
        read(delivery)


def test_gnss_sigmas_are_x_y_z_acc_and_reported_sigmas_the_uncertainties(delivery: Path
                                                                         ) -> None:
    edit(delivery, "_calibrated_external_camera_parameters_error.txt",
         "318.480000, 0.020000, 0.022000, 0.050000, -0.310000, 0.880000, 89.750000, 0.010000, "
         "0.011000, 0.020000, 0.002000, 0.002100, 0.001000",
         "318.480000, 0.030000, 0.031000, 0.070000, -0.310000, 0.880000, 89.750000, 0.014000, "
         "0.015000, 0.025000, 0.002500, 0.002600, 0.001500")
    b = read(delivery)
    assert [(g.sigma_x, g.sigma_y, g.sigma_z) for g in b.gnss] == [
        (0.02, 0.022, 0.05), (0.03, 0.031, 0.07), (0.02, 0.022, 0.05)]
    assert {g.name: g.sigma for g in b.groups}["gnss"] == 0.02  # the median X_acc
    assert b.report is not None
    assert b.report.photos[1][7:] == (0.014, 0.015, 0.025, 0.0025, 0.0026, 0.0015)
    assert b.report.photos[1][1:7] == (500042.0, 300092.0, 318.5, -0.31, 0.88, 89.75)


def test_the_invented_error_columns_are_not_read(delivery: Path) -> None:
    edit(delivery, "_calibrated_external_camera_parameters_error.txt",
         "X_acc, Y_acc, Z_acc", "accuracy_XY, accuracy_XY2, accuracy_Z")
    with pytest.raises(FormatError, match=r"error.txt:1: missing column\(s\): x_acc, y_acc, "
                       "z_acc"):
        read(delivery)


def pix4d_pixels(cam_px: dict[str, float], k: dict[str, float], xyz: np.ndarray,
                 centre: np.ndarray, opk_deg: np.ndarray) -> np.ndarray:
    """Pixel coordinates as Pix4D computes them: X' = R^T (X - T) with R of the PATB
    omega-phi-kappa (x right, y up, z backward), turned into its pixel frame (x right, y
    down, z forward), (x, y) = (X/Z, Y/Z) there, the radial and tangential terms, then
    x_px = cx + f x_d, y_px = cy + f y_d (origin at the top-left corner, y down). The lens
    acts in the pixel frame: a real Pix4Dmapper delivery reprojects so (1.1 px, against
    2.8 px with the lens in the PATB frame; docs/camera-models.md)."""
    r = rotation_matrix(np.radians(opk_deg)).reshape(3, 3)
    patb = (xyz - centre) @ r
    x, y = patb[:, 0] / -patb[:, 2], -patb[:, 1] / -patb[:, 2]
    r2 = x * x + y * y
    radial = 1 + k["r1"] * r2 + k["r2"] * r2**2 + k["r3"] * r2**3
    xd = x * radial + 2 * k["t1"] * x * y + k["t2"] * (r2 + 2 * x * x)
    yd = y * radial + 2 * k["t2"] * x * y + k["t1"] * (r2 + 2 * y * y)
    return np.stack([cam_px["cx"] + cam_px["f"] * xd, cam_px["cy"] + cam_px["f"] * yd], axis=1)


def test_the_camera_reprojects_as_pix4d_does() -> None:
    b = read(FIXTURE)
    camera = to_solver_block(b).cameras[0]
    ps = 0.0039
    f_px, cx, cy = 24.12 / ps, 11.8 / ps, 7.75 / ps
    rng = np.random.default_rng(3)
    centre = np.array([500042.0, 300092.0, 318.5])
    opk = np.array([0.4, -1.1, 37.0])
    xyz = centre + np.column_stack([rng.uniform(-60, 60, 50), rng.uniform(-40, 40, 50),
                                    rng.uniform(-125, -110, 50)])
    expected = pix4d_pixels({"f": f_px, "cx": cx, "cy": cy}, camera.distortion, xyz, centre,
                            opk)
    # atqc: collinearity in the fiducial system (mm, y up), then the forward distortion
    uvw = (xyz - centre) @ rotation_matrix(np.radians(opk)).reshape(3, 3)
    c, (x0, y0) = camera.principal_distance, camera.principal_point
    ideal = np.stack([x0 - c * uvw[:, 0] / uvw[:, 2], y0 - c * uvw[:, 1] / uvw[:, 2]], axis=1)
    measured = measured_coordinates("pix4d", ideal, camera.distortion, camera.principal_point,
                                    c)
    w, h = camera.format_mm
    got = np.stack([(measured[:, 0] + w / 2) / ps, (h / 2 - measured[:, 1]) / ps], axis=1)
    assert np.abs(expected - np.array([cx, cy])).max() > 500  # points spread over the image
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-7)
    # a real lens's distortion: far from the identity at the corners
    plain = np.stack([cx - f_px * uvw[:, 0] / uvw[:, 2], cy + f_px * uvw[:, 1] / uvw[:, 2]],
                     axis=1)
    assert np.abs(plain - expected).max() > 20


def test_what_the_folder_lacks_is_asked_for_by_option(delivery: Path) -> None:
    with pytest.raises(MissingOptionError, match="--crs"):
        read(delivery, ImportOptions(photo_scale=5000, sigmas=OPTIONS.sigmas))
    with pytest.raises(MissingOptionError, match="--scale"):
        read(delivery, ImportOptions(crs="2180", sigmas=OPTIONS.sigmas))
    with pytest.raises(MissingOptionError, match="--sigma image="):
        read(delivery, ImportOptions(photo_scale=5000, crs="2180"))
    with pytest.raises(MissingOptionError, match="--sigma control=H,V"):  # no GCP accuracies
        read(delivery, replace(OPTIONS, sigmas=parse_sigmas(["image=2"])))
    (delivery / f"{PARAMS}_calibrated_camera_parameters.txt").unlink()
    with pytest.raises(MissingOptionError, match="--pixel-size"):
        read(delivery)
    b = read(delivery, replace(OPTIONS, pixel_size=0.0039))
    assert b.cameras[0].pixels == (6000, 4000)


def test_sigmas_come_from_the_option_over_the_delivered_accuracies(delivery: Path) -> None:
    b = read(delivery, replace(OPTIONS, sigmas=parse_sigmas(["image=2", "gnss=0.05",
                                                             "control=0.1,0.2"])))
    groups = {g.name: g for g in b.groups}
    assert (groups["gnss"].sigma, groups["control"].sigma_vertical) == (0.05, 0.2)
    assert b.gnss[0].sigma_x == 0.02  # the rows keep their own


MEASURED = "_measured_gcps_position.txt"
BOTH = "_measured_estimated_gcps_position.txt"
ERRORS = "_calibrated_external_camera_parameters_error.txt"
CAM = "_pix4d_calibrated_internal_camera_parameters.cam"
EXTERNAL = "_calibrated_external_camera_parameters.txt"
CORRUPTIONS = [
    ("_tp_bingo.txt", lambda t: t.replace("DSC_0102 H_", "DSC_0999 H_"),
     "farm_tp_bingo.txt:7", "image 'DSC_0999' is not in the calibrated external"),
    ("_tp_bingo.txt", lambda t: t.replace("2 0.78195 4.22955", "2 0.78195 4.22955 2"),
     "farm_tp_bingo.txt:9", "4 fields, expected 'id x y'"),
    ("_tp_bingo.txt", lambda t: t.replace("-1.27702\n-99\n", "-1.27702\n"),
     "farm_tp_bingo.txt:15", "do not end with -99"),
    ("_tp_bingo.txt", lambda t: t.replace("1 -10.49100", "1 -1O.49100"),
     "farm_tp_bingo.txt:8", "x: '-1O.49100' is not a number"),
    ("_tp_bingo.txt", lambda t: t.replace("3 10.14000", "1 10.14000"),
     "farm_tp_bingo.txt:10", "point '1' measured twice in image 'DSC_0102'"),
    ("_tp_bingo.txt", lambda t: t.replace("DSC_0102 H_23.40000_15.60000", "DSC_0102 pix4d"),
     "farm_tp_bingo.txt:7", "expected an image line 'NAME H_<width>_<height>'"),
    ("_tp_bingo.txt", lambda t: t.replace("DSC_0102 H_23.40000_", "DSC_0102 H_23.50000_"),
     "farm_tp_bingo.txt:7", "sensor 23.5 x 15.6 mm, the camera's is 23.40000 x 15.60000"),
    (EXTERNAL, lambda t: t.replace("318.500000 -0.310000 0.880000 89.750000",
                                   "318.500000 -0.310000 0.880000"),
     "farm_calibrated_external_camera_parameters.txt:3",
     "6 fields, expected 'imageName X Y Z Omega Phi Kappa'"),
    (EXTERNAL, lambda t: t.replace("DSC_0102.JPG", "DSC_0101.JPG"),
     "farm_calibrated_external_camera_parameters.txt:3", "second orientation"),
    (ERRORS, lambda t: t.replace("DSC_0102.JPG, 0,", "DSC_0104.JPG, 0,"),
     "farm_calibrated_external_camera_parameters_error.txt:3", "image 'DSC_0104.JPG' is not"),
    (ERRORS, lambda t: t.replace("0.001000, 1.000000\n", "0.001000\n"),
     "farm_calibrated_external_camera_parameters_error.txt:3", "21 fields, the header has 22"),
    (ERRORS, lambda t: t.replace("90.250000, 0.011000,", "90.250000, -0.011000,"),
     "farm_calibrated_external_camera_parameters_error.txt:2",
     "'x_uncertainty' must be > 0"),
    (ERRORS, lambda t: t.replace("318.480000, 0.020000,", "318.480000, 0.000000,"),
     "farm_calibrated_external_camera_parameters_error.txt:3", "'x_acc' must be > 0"),
    (CAM, lambda t: t.replace("K3", "P3"),
     "farm_pix4d_calibrated_internal_camera_parameters.cam:10",
     "key 'P3' is not of Pix4D's perspective lens model"),
    (CAM, lambda t: t.replace("T2 -0.00029999999999999997\n", ""),
     "farm_pix4d_calibrated_internal_camera_parameters.cam:1", "no 'T2' line"),
    (CAM, lambda t: t + "Pix4D camera calibration file 1\n",
     "farm_pix4d_calibrated_internal_camera_parameters.cam:16", "a second camera"),
    (CAM, lambda t: t.replace("x15.59999999999999964473mm", "x15.9mm"),
     "farm_calibrated_camera_parameters.txt:9", "not square"),
    (BOTH, lambda t: t.replace("gcp1, ", "gcp9, "),
     "farm_measured_gcps_position.txt:2", "GCP 'gcp9' is measured in no image"),
    (BOTH, lambda t: t.replace("gcp1, ", "gcp3, "),
     "farm_measured_estimated_gcps_position.txt:3", "GCP 'gcp3' given twice"),
    (BOTH, lambda t: t.replace("GCP measured Y, ", "GCP measured North, "),
     "farm_measured_estimated_gcps_position.txt:1", "missing column(s): gcp measured y"),
    (BOTH, lambda t: t.replace("gcp1, 500030.21000000002095475793", "gcp1, 500030.21x"),
     "farm_measured_estimated_gcps_position.txt:3", "GCP measured X: '500030.21x' is not"),
    (MEASURED, lambda t: "gcp3  " + t, "farm_measured_gcps_position.txt:1",
     "4 fields, expected 'X  Y  Z'"),
    (MEASURED, lambda t: t + "1.0  2.0  3.0\n", "farm_measured_gcps_position.txt:4",
     "4 lines, but 1_initial/params/farm_measured_estimated_gcps_position.txt names 3 GCPs"),
    (MEASURED, lambda t: t.rsplit("\n", 2)[0] + "\n", "farm_measured_estimated_gcps_position.txt:4",
     "GCP 'gcp2' has no line in 1_initial/params/farm_measured_gcps_position.txt (2 lines;"),
    (MEASURED, lambda t: t.replace("202.15000000000000568434", "202.25"),
     "farm_measured_gcps_position.txt:1", "X Y Z differ from the measured ones of GCP 'gcp3'"),
    ("_estimated_gcps_position.txt", lambda t: t.replace("gcp2, ", "gcp7, "),
     "farm_estimated_gcps_position.txt:3", "GCP 'gcp7' is measured in no image"),
    ("_calibrated_images_position.txt", lambda t: t.replace("500042.000000", "500042.050000"),
     "farm_calibrated_images_position.txt:2", "differs by 0.050 m"),
    ("_offset.xyz", lambda t: t + "\n1 2 3\n", "farm_offset.xyz:2", "expected one line"),
]


@pytest.mark.parametrize(("suffix", "corrupt", "where", "message"), CORRUPTIONS)
def test_corrupt_files_are_refused_with_file_and_line(delivery: Path, suffix: str, corrupt,  # type: ignore[no-untyped-def]
                                                     where: str, message: str) -> None:
    path = delivery / f"{PARAMS}{suffix}"
    text = path.read_text()
    changed = corrupt(text)
    assert changed != text
    path.write_text(changed)
    with pytest.raises(FormatError) as exc:
        read(delivery)
    assert where in str(exc.value) and message in str(exc.value), str(exc.value)


def test_missing_files_are_named(delivery: Path) -> None:
    (delivery / f"{PARAMS}_tp_bingo.txt").unlink()
    with pytest.raises(FormatError, match=r"tp_pix4d.txt.*missing: the tie points"):
        read(delivery)


def test_pixel_tie_points_are_read_before_the_bingo_ones(delivery: Path) -> None:
    """``_tp_pix4d.txt`` (not in the real delivery; its layout from [P4]): pixels from the
    upper-left corner, y down; a GCP named as in ``_tp_bingo.txt``."""
    bingo = read(FIXTURE).image_points
    lines = []
    for photo in ("DSC_0101", "DSC_0102", "DSC_0103 b"):
        lines.append(photo)
        for r in bingo:
            if r.photo.rsplit(".", 1)[0] == photo:
                name = f"GCP_{r.point}" if r.point.startswith("gcp") else r.point
                lines.append(f"{name} {(r.x_mm + 11.7) / 0.0039!r} {(7.8 - r.y_mm) / 0.0039!r} 1")
        lines.append("-99")
    (delivery / f"{PARAMS}_tp_pix4d.txt").write_text("\n".join(lines) + "\n")
    b = read(delivery)
    assert (b.meta.image_unit, b.meta.image_origin, b.meta.image_y_axis) == ("px", "corner",
                                                                            "down")
    assert [(r.photo, r.point) for r in b.image_points] == [(r.photo, r.point) for r in bingo]
    r = b.image_points[3]
    assert (r.point, r.x) == ("gcp3", pytest.approx((8.91024 + 11.7) / 0.0039))
    for got, want in zip(b.image_points, bingo, strict=True):
        assert math.isclose(got.x_mm, want.x_mm, abs_tol=1e-9)
        assert math.isclose(got.y_mm, want.y_mm, abs_tol=1e-9)
