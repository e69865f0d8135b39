"""DBAT's Strasbourg block read by the PhotoModeler / DBAT reader of ``qc.formats``."""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from qc.errors import FormatError
from qc.exchange.model import BlockFile
from qc.exchange.reader import read_block
from qc.formats import read_format
from qc.formats.options import MissingOptionError
from tests.unit.dbat import OPTIONS, SXB, load_converter, needs_sxb, read_sxb
from tests.unit.test_formats_bingo_fuzz import corrupt, corruption

pytestmark = needs_sxb


@pytest.fixture(scope="module")
def sxb() -> BlockFile:
    return read_sxb()


def test_camera_units_and_groups(sxb: BlockFile) -> None:
    assert (sxb.meta.local, sxb.meta.image_unit, sxb.meta.image_origin,
            sxb.meta.image_y_axis) == (True, "px", "corner", "down")
    (cam,) = sxb.cameras
    assert cam.principal_distance == pytest.approx(123.9392)
    assert cam.format == pytest.approx((53.148, 77.976))
    assert cam.pixels == (8858, 12996)
    assert cam.pixel_size == pytest.approx(0.006)
    # pp (26.577, 38.811) mm from the upper-left corner, y down -> fiducial system
    assert cam.principal_point == pytest.approx((26.577 - 26.574, 38.988 - 38.811))
    assert {g.name: g.kind for g in sxb.groups} == {"image": "image", "control": "control"}
    assert sxb.report is not None
    assert (sxb.report.sigma0, sxb.report.software) == (1.1786, "DBAT 0.9.2.0")


def test_counts_match_dbat_report(sxb: BlockFile) -> None:
    assert [p.photo for p in sxb.photos] == ["1", "2", "3", "4", "5"]
    kinds = [c.kind for c in sxb.control]
    assert kinds.count("control") == 14 and kinds.count("check") == 2
    assert sorted(c.point for c in sxb.control if c.kind == "check") == ["351", "410"]
    assert len(sxb.image_points) == 1196  # 2392 image coordinates
    control_ids = {c.point for c in sxb.control}
    ties = {r.point for r in sxb.image_points} - control_ids
    assert len(ties) == 365
    n_obs = 2 * len(sxb.image_points) + 3 * kinds.count("control")
    n_unknowns = 6 * len(sxb.photos) + 3 * (len(ties) + len(control_ids))
    assert (n_obs, n_unknowns, n_obs - n_unknowns) == (2434, 1173, 1261)


def test_sigmas_and_pixel_coordinates(sxb: BlockFile) -> None:
    assert {r.sigma for r in sxb.image_points} == {3.0, 6.0}  # 0.5 px and 1.0 px of 6 um
    marks = [r for r in sxb.image_points if r.sigma == 3.0]
    assert len(marks) == 47
    first = next(r for r in marks if r.photo == "1" and r.point == "317")
    assert (first.x, first.y) == (5007.6667, 7275.6667)
    assert (first.x_mm, first.y_mm) == pytest.approx((5007.6667 * 0.006 - 26.574,
                                                      38.988 - 7275.6667 * 0.006))
    assert all(0 <= r.x <= 8858 and 0 <= r.y <= 12996 for r in sxb.image_points)
    control = {c.point: c for c in sxb.control}
    assert control["317"].x == 999604.580
    assert (control["317"].sigma_x, control["317"].sigma_z) == (0.02, 0.04)


def test_what_dbat_lacks_is_asked_for_by_option() -> None:
    from dataclasses import replace

    with pytest.raises(MissingOptionError, match="--scale"):
        read_format(SXB, "photomodeler", replace(OPTIONS, photo_scale=None))
    with pytest.raises(MissingOptionError, match="--crs"):
        read_format(SXB, "photomodeler", replace(OPTIONS, crs=None))


@pytest.mark.parametrize(("file", "old", "new", "where"), [
    ("measurements/smartpts.txt", "65257, 1, 3025.6572", "65257, 1, 3025.6572, 9",
     "measurements/smartpts.txt:2"),
    ("measurements/markpts.txt", "317, 1, 5007.6667", "317, 9, 5007.6667",
     "measurements/markpts.txt:2"),
    ("reference/sxb-control.txt", "999604.580", "x", "reference/sxb-control.txt:2"),
])
def test_broken_files_are_refused_with_file_and_line(tmp_path: Path, file: str, old: str,
                                                     new: str, where: str) -> None:
    d = Path(shutil.copytree(SXB, tmp_path / "sxb"))
    (d / file).write_text((d / file).read_text().replace(old, new, 1))
    with pytest.raises(FormatError) as exc:
        read_format(d, None, OPTIONS)
    assert f"{exc.value.file}:{exc.value.line}" == where


def test_lens_model_3_is_atqc_brown(tmp_path: Path) -> None:
    d = Path(shutil.copytree(SXB, tmp_path / "sxb"))
    script = d / "sxb.xml"
    script.write_text(script.read_text().replace("<K>0,0,0</K>", "<K>1e-5,0,0</K>"))
    camera = read_format(d, None, OPTIONS)[0].cameras[0]
    assert camera.distortion_model == "brown"
    assert camera.distortion == {"k1": 1e-5, "k2": 0.0, "k3": 0.0, "p1": 0.0, "p2": 0.0}


def test_lens_distortion_of_another_model_is_refused(tmp_path: Path) -> None:
    d = Path(shutil.copytree(SXB, tmp_path / "sxb"))
    script = d / "sxb.xml"
    text = script.read_text().replace("<K>0,0,0</K>", "<K>1e-5,0,0</K>")
    script.write_text(text.replace("<model>3</model>", "<model>-1</model>"))
    with pytest.raises(FormatError, match="backward model 3 only"):
        read_format(d, None, OPTIONS)


def test_the_script_writes_the_block_as_an_exchange_folder(
        sxb: BlockFile, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    load_converter().main([str(SXB), str(tmp_path / "out")])
    assert str(tmp_path / "out") in capsys.readouterr().out
    back = read_block(tmp_path / "out")
    assert (back.image_points, back.control, back.cameras, back.groups) == (
        sxb.image_points, sxb.control, sxb.cameras, sxb.groups)


DBAT_FILES = ("sxb.xml", "measurements/markpts.txt", "measurements/smartpts.txt",
              "reference/sxb-control.txt", "images/images.txt")
RESULT = "result/report.txt"


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(edits=st.lists(corruption(DBAT_FILES), min_size=1, max_size=2))
def test_corrupted_deliveries_are_refused_or_read(edits: list[tuple[str, str, int, int, str]]
                                                 ) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(shutil.copytree(SXB, Path(tmp) / "sxb"))
        for edit in edits:
            corrupt(folder, edit)
        try:
            block, _ = read_format(folder, "photomodeler", OPTIONS)
        except FormatError as exc:
            assert exc.message
            # the result file: its report names an image or point the corruption removed
            assert exc.file in (*DBAT_FILES, RESULT) or Path(exc.file).is_relative_to(folder)
            return
        assert {r.photo for r in block.image_points} <= {p.photo for p in block.photos}
