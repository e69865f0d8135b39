"""The reading check at import, as a user sees it: a delivery with the contractor's
orientations prints the reprojection RMS of its tie points; the same delivery with its
camera's principal point misread by 20 px is flagged loudly; `atqc blocks --json` shows both."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import pytest

from qc.exchange.model import ContractorReportSpec, ReportedPhotoRow
from qc.exchange.reader import read_block
from qc.exchange.writer import write_block
from solver.simulation.simulate import CAMERAS, design_for_scale
from tests.acceptance.cli import atqc

pytestmark = pytest.mark.acceptance


def _delivery_with_orientations(tmp: Path) -> Path:
    """A simulated delivery whose report holds the true orientations."""
    from qc.cli.actions import simulate_block

    sim = simulate_block(design_for_scale(13000, strips=3, photos_per_strip=8, seed=7,
                                          camera=CAMERAS["digital-100"],
                                          epsg_centre=(600_000.0, 400_000.0)), tmp / "sim")
    block = read_block(tmp / "sim")
    photos = tuple(ReportedPhotoRow(p, *map(float, eo))
                   for p, eo in zip(sim.block.photo_ids, sim.truth.photo_eo, strict=True))
    write_block(dataclasses.replace(block, report=ContractorReportSpec(
        software="simulated AT", photos=photos)), tmp / "good")
    return tmp / "good"


def _misread(good: Path, out: Path, shift_px: float) -> Path:
    block = read_block(good)
    cam = block.cameras[0]
    assert cam.pixel_size is not None
    x0, y0 = cam.principal_point
    moved = dataclasses.replace(cam, principal_point=(x0 + shift_px * cam.pixel_size, y0))
    write_block(dataclasses.replace(block, cameras=(moved,),
                                    meta=dataclasses.replace(block.meta, name="misread")), out)
    return out


def test_the_reading_check_is_printed_stored_and_flags_a_misread_camera(
        db_url: str, tmp_path: Path) -> None:
    good = _delivery_with_orientations(tmp_path)
    r = atqc("import", str(good), url=db_url)
    assert "reading check: reprojection RMS" in r.stdout and "warning" not in r.stderr
    r = atqc("import", str(_misread(good, tmp_path / "misread", 20.0)), url=db_url)
    assert "THE DELIVERY DOES NOT REPROJECT" in r.stderr
    rows = {b["name"]: b for b in json.loads(atqc("blocks", "--json", url=db_url).stdout)}
    ok, bad = rows["sim-13000-7"], rows["misread"]
    assert ok["reading_rms_px"] < 1.5 and ok["reading_flagged"] is False
    assert bad["reading_rms_px"] > 1.5 and bad["reading_flagged"] is True


def test_the_block_report_shows_the_reading_check(db_url: str, tmp_path: Path) -> None:
    good = _delivery_with_orientations(tmp_path)
    atqc("import", str(_misread(good, tmp_path / "misread", 20.0)), url=db_url)
    atqc("run", "misread", url=db_url)
    atqc("worker", "--drain", url=db_url, timeout=600)
    for lang, words in (("en", "THE DELIVERY DOES NOT REPROJECT"),
                        ("pl", "DOSTAWA NIE REPROJEKTUJE SIĘ")):
        atqc("report", "block", "misread", "--lang", lang, "--out", str(tmp_path / lang),
             url=db_url, timeout=600)
        (html,) = (tmp_path / lang).glob("*.html")
        assert words in html.read_text()
