"""The converter of DBAT's Strasbourg block into the exchange format."""

from __future__ import annotations

import csv
import tomllib
from pathlib import Path

import pytest

from tests.unit.dbat import SXB, load_converter, needs_sxb

pytestmark = needs_sxb


def _csv(path: Path) -> list[dict[str, str]]:
    with path.open(encoding="utf-8", newline="") as f:
        return list(csv.DictReader(f))


@pytest.fixture(scope="module")
def converted(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return load_converter().convert(SXB, tmp_path_factory.mktemp("sxb"))  # type: ignore[no-any-return]


def test_block_toml_declares_units_camera_and_groups(converted: Path) -> None:
    meta = tomllib.loads((converted / "block.toml").read_text(encoding="utf-8"))
    assert meta["format"] == "atqc-block" and meta["version"] == 1
    assert meta["crs"] == {"local": True}
    assert meta["image"] == {"unit": "px", "origin": "corner", "y_axis": "down"}
    (cam,) = meta["camera"]
    assert cam["principal_distance"] == pytest.approx(123.9392)
    assert cam["format"] == pytest.approx([53.148, 77.976])
    assert cam["pixels"] == [8858, 12996]
    assert cam["pixel_size"] == pytest.approx(0.006)
    # pp (26.577, 38.811) mm from the upper-left corner, y down -> fiducial system
    assert cam["principal_point"] == pytest.approx([26.577 - 26.574, 38.988 - 38.811])
    kinds = {g["name"]: g["kind"] for g in meta["group"]}
    assert kinds == {"image": "image", "control": "control"}


def test_counts_match_dbat_report(converted: Path) -> None:
    photos = _csv(converted / "photos.csv")
    control = _csv(converted / "control.csv")
    image = _csv(converted / "image_points.csv")
    assert [p["photo"] for p in photos] == ["1", "2", "3", "4", "5"]
    kinds = [c["kind"] for c in control]
    assert kinds.count("control") == 14 and kinds.count("check") == 2
    assert sorted(c["point"] for c in control if c["kind"] == "check") == ["351", "410"]
    assert len(image) == 1196  # 2392 image coordinates
    assert len({(r["photo"], r["point"]) for r in image}) == 1196
    control_ids = {c["point"] for c in control}
    ties = {r["point"] for r in image} - control_ids
    assert len(ties) == 365
    n_obs = 2 * len(image) + 3 * kinds.count("control")
    n_unknowns = 6 * len(photos) + 3 * (len(ties) + len(control_ids))
    assert (n_obs, n_unknowns, n_obs - n_unknowns) == (2434, 1173, 1261)


def test_sigmas_and_pixel_coordinates(converted: Path) -> None:
    image = _csv(converted / "image_points.csv")
    sigmas = {r["sigma"] for r in image}
    assert {float(s) for s in sigmas} == {3.0, 6.0}
    marks = [r for r in image if float(r["sigma"]) == 3.0]
    assert len(marks) == 47
    first = next(r for r in marks if r["photo"] == "1" and r["point"] == "317")
    assert (float(first["x"]), float(first["y"])) == (5007.6667, 7275.6667)
    assert all(0 <= float(r["x"]) <= 8858 and 0 <= float(r["y"]) <= 12996 for r in image)
    control = {c["point"]: c for c in _csv(converted / "control.csv")}
    assert float(control["317"]["X"]) == 999604.580
    assert (control["317"]["sigma_x"], control["317"]["sigma_z"]) == ("0.02", "0.04")


def test_main_writes_the_folder(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    load_converter().main([str(SXB), str(tmp_path / "out")])
    assert (tmp_path / "out" / "block.toml").exists()
    assert str(tmp_path / "out") in capsys.readouterr().out
