"""Contractors' text files through the configurable reader: presets (OpenDroneMap, Metashape
reference), units, axis order, image conventions; refusals with ``file:line``."""

from __future__ import annotations

import shutil
import tempfile
from dataclasses import replace
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from qc.errors import FormatError
from qc.exchange.model import BlockFile
from qc.formats import read_format
from qc.formats.options import ImportOptions, MissingOptionError, OptionError, parse_sigmas
from tests.unit.test_formats_bingo_fuzz import corrupt, corruption

FIXTURES = Path(__file__).resolve().parents[1] / "fixtures" / "formats"
ODM, GENERIC = FIXTURES / "text-odm", FIXTURES / "text-generic"
ODM_OPTIONS = ImportOptions(sigmas=parse_sigmas(["image=2.4", "control=0.02,0.03", "gnss=0.03"]))
GENERIC_OPTIONS = ImportOptions(sigmas=parse_sigmas(
    ["control=0.05,0.1", "imu=0.003"]), photo_scale=20000)


def read(folder: Path, options: ImportOptions) -> BlockFile:
    block, fmt = read_format(folder, None, options)
    assert fmt == "text"
    return block


def test_odm_gcp_list_and_geo_txt() -> None:
    b = read(ODM, ODM_OPTIONS)
    assert (b.meta.name, b.meta.photo_scale, b.meta.horizontal_epsg) == ("odm-fixture", 8000,
                                                                         32633)
    assert (b.meta.image_unit, b.meta.image_origin, b.meta.image_y_axis) == (
        "px", "corner", "down")
    assert [p.photo for p in b.photos] == ["IMG_0525.JPG", "IMG_0524.JPG"]
    assert [(c.point, c.x, c.z) for c in b.control] == [("gcp1", 544256.7, 5.0),
                                                         ("gcp-1", 544157.7, 5.8)]
    r = b.image_points[0]
    assert (r.photo, r.point, r.x, r.y) == ("IMG_0525.JPG", "gcp1", 3044.0, 2622.0)
    assert (r.x_mm, r.y_mm) == pytest.approx((3044 * 0.0024 - 6.6, 3667 * 0.0024 / 2
                                              - 2622 * 0.0024))
    assert b.image_points[2].point == "gcp-1"
    assert [(g.photo, g.z, g.sigma_x, g.sigma_z) for g in b.gnss] == [
        ("IMG_0524.JPG", 120.5, 0.02, 0.03), ("IMG_0525.JPG", 120.7, None, None)]


def test_odm_needs_the_sigmas_it_does_not_give() -> None:
    with pytest.raises(MissingOptionError, match="--sigma image=S"):
        read(ODM, replace(ODM_OPTIONS, sigmas={}))


def test_generic_columns_units_and_axis_order() -> None:
    b = read(GENERIC, GENERIC_OPTIONS)
    assert b.meta.horizontal_epsg == 2180 and b.meta.angle_unit == "gon"
    assert [(p.photo, p.camera, p.strip) for p in b.photos] == [("A1", "UCE", "1"),
                                                                 ("A2", "UCE", "1")]
    r = b.image_points[1]
    assert (r.photo, r.point, r.x, r.y, r.sigma) == ("A1", "12", -20.0005, 30.00025, 3.0)
    assert (r.x_mm, r.y_mm) == (-20.0005, 30.00025)
    assert [(c.point, c.y, c.sigma_z) for c in b.control] == [("11", 300200.5, 0.05),
                                                               ("12", 300300.0, None)]
    g = b.gnss[1]
    assert (g.x, g.y, g.z, g.sigma_x, g.sigma_z) == (500600.0, 300000.5, 1201.0, 0.03, 0.05)
    assert {x.kind: (x.sigma, x.sigma_horizontal) for x in b.groups} == {
        "image": (3.0, None), "control": (None, 0.05), "gnss": (0.03, None),
        "imu": (0.003, None)}
    assert [(a.photo, a.kappa) for a in b.imu] == [("A1", 100.0), ("A2", 100.3)]


@pytest.mark.parametrize(("file", "old", "new", "where"), [
    ("marks.txt", "12;A2;-51000.0", "12;A9;-51000.0", "marks.txt:5"),
    ("marks.txt", "11;A1;1500.0;-2500.0;3.0", "11;A1;1500.0;-2500.0", "marks.txt:2"),
    ("reference.csv", "12,500150.0", "12,east", "reference.csv:4"),
    ("gnss.txt", "A2 ", "A3 ", "gnss.txt:2"),
    ("photos.csv", "A2,UCE", "A2,RC30", "photos.csv:3"),
    ("imu.txt", "A1 0.1", "A1 0.1 0.1", "imu.txt:1"),
])
def test_broken_files_are_refused_with_file_and_line(tmp_path: Path, file: str, old: str,
                                                     new: str, where: str) -> None:
    d = Path(shutil.copytree(GENERIC, tmp_path / "t"))
    (d / file).write_text((d / file).read_text().replace(old, new, 1))
    with pytest.raises(FormatError) as exc:
        read(d, GENERIC_OPTIONS)
    assert f"{exc.value.file}:{exc.value.line}" == where


@pytest.mark.parametrize(("text", "message"), [
    ("[[file]]\npath = 'x'\nholds = 'nothing'\n", "'holds' must be one of"),
    ("[[file]]\npath = 'x'\nholds = 'image'\ncolumns = 'photo,x,y'\n", "need"),
    ("[[file]]\npath = 'x'\npreset = 'pix4d'\n", "unknown preset"),
    ("[[file]]\npath = 'x'\nholds = 'gnss'\ncolumns = 'photo,x,y,z'\ncolour = 1\n",
     "unknown key"),
])
def test_a_wrong_description_is_refused(tmp_path: Path, text: str, message: str) -> None:
    d = Path(shutil.copytree(GENERIC, tmp_path / "t"))
    spec = d / "atqc-text.toml"
    spec.write_text(spec.read_text().split("[[file]]")[0] + text)
    with pytest.raises(FormatError, match=message):
        read(d, GENERIC_OPTIONS)


def test_the_crs_must_agree(tmp_path: Path) -> None:
    with pytest.raises(OptionError, match="differs"):
        read(ODM, ImportOptions(crs="2180"))
    d = Path(shutil.copytree(ODM, tmp_path / "t"))
    (d / "geo.txt").write_text((d / "geo.txt").read_text().replace("WGS84 UTM 33N",
                                                                   "+proj=utm +zone=33"))
    with pytest.raises(FormatError, match=r"geo\.txt:1: projection"):
        read(d, ODM_OPTIONS)


TEXT_FILES = ("atqc-text.toml", "photos.csv", "marks.txt", "reference.csv", "gnss.txt",
              "imu.txt")


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(edits=st.lists(corruption(TEXT_FILES), min_size=1, max_size=3))
def test_corrupted_text_deliveries_are_refused_or_read(
        edits: list[tuple[str, str, int, int, str]]) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(shutil.copytree(GENERIC, Path(tmp) / "d"))
        for edit in edits:
            corrupt(folder, edit)
        try:
            block = read(folder, GENERIC_OPTIONS)
        except FormatError as exc:  # names a delivered file, or the missing one it looked for
            assert Path(exc.file).name in TEXT_FILES or Path(exc.file).parent == folder
            assert exc.message
            return
        except (MissingOptionError, OptionError) as exc:
            assert "--" in str(exc)
            return
        assert block.image_points and {r.photo for r in block.image_points} <= {
            p.photo for p in block.photos}


def test_presets_describe_files_without_file_tables(tmp_path: Path) -> None:
    d = Path(shutil.copytree(ODM, tmp_path / "odm"))
    spec = d / "atqc-text.toml"
    full = spec.read_text()
    spec.write_text(full[:full.index("[[file]]")])
    presets = (("odm-gcp", "gcp_list.txt"), ("odm-geo", "geo.txt"))
    a, b = read(d, replace(ODM_OPTIONS, presets=presets)), read(ODM, ODM_OPTIONS)
    assert (a.photos, a.image_points, a.control, a.gnss) == (b.photos, b.image_points,
                                                             b.control, b.gnss)
    with pytest.raises(FormatError, match="missing 'file'"):
        read(d, ODM_OPTIONS)
    spec.write_text(full)
    with pytest.raises(FormatError, match=r"geo\.txt is described in atqc-text\.toml too"):
        read(d, replace(ODM_OPTIONS, presets=presets[1:]))


REAL_ODM = Path(__file__).resolve().parents[1] / "data" / "real" / "odm" / "bellus"
BELLUS_SPEC = """[block]
name = "bellus"
photo_scale = 6000
[[camera]]
name = "camera"          # the dataset's images are not copied: a camera of the test's own
principal_distance = 5.0
format = [6.4, 4.8]
pixel_size = 0.0016
pixels = [4000, 3000]
"""


def test_odm_s_own_dataset_gcp_list_reads(tmp_path: Path) -> None:
    """OpenDroneMap's odm_data_bellus ``gcp_list.txt`` (CC0; tests/data/real/odm): the
    ``WGS84 UTM 17N`` header, no GCP names, a trailing space."""
    d = Path(shutil.copytree(REAL_ODM, tmp_path / "bellus"))
    (d / "atqc-text.toml").write_text(BELLUS_SPEC)
    b = read(d, replace(ODM_OPTIONS, presets=(("odm-gcp", "gcp_list.txt"),)))
    assert (b.meta.horizontal_epsg, b.meta.height_type) == (32617, "ellipsoidal")
    assert [c.point for c in b.control] == ["gcp-1", "gcp-2", "gcp-3", "gcp-4"]
    assert b.control[0].x == pytest.approx(441024.15704911412)
    assert sorted(p.photo for p in b.photos) == sorted(
        {"IMG_1356_RGB.jpg", "IMG_1346_RGB.jpg", *(r.photo for r in b.image_points)})
    assert (b.image_points[0].x, b.image_points[0].y) == (2648.0, 2147.0)
