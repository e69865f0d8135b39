"""Real deliveries, as their own programs wrote them, archived and adjusted by a worker:
DBAT's ROMA demo (tests/data/real/dbat/roma, DBAT 0.9.2.0's script and result) with DBAT's
result camera held reproduces DBAT's sigma0, and its import prints the reading check."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from tests.acceptance.cli import atqc

pytestmark = pytest.mark.acceptance

ROMA = Path(__file__).resolve().parents[1] / "data" / "real" / "dbat" / "roma"
HELD_CAMERA_RUN = """version = 1
[adjustment]
free_network = true            # DBAT's ROMA has no control: DBAT fixes a datum of its own
[adjustment.weak_geometry]
min_intersection_angle = 0.0   # DBAT keeps every point of two rays
[gnss_check]
enabled = false
[vce]
enabled = false
[snooping]
enabled = false
[selection]
enabled = false                # the delivered camera held
"""


def test_roma_with_dbat_s_camera_held_reproduces_dbat_s_sigma0(db_url: str,
                                                              tmp_path: Path) -> None:
    roma = Path(shutil.copytree(ROMA, tmp_path / "roma"))
    shutil.copy(roma / "result" / "EOS5DMarkII.xml", roma / "cameras" / "EOS5DMarkII.xml")
    r = atqc("import", str(roma), "--scale", "1000", "--crs", "local", "--contractor",
             "DBAT demo", url=db_url)
    assert "60 photos" in r.stdout and "90561 image points" in r.stdout
    assert "reading check: reprojection RMS" in r.stdout
    (tmp_path / "qc.toml").write_text(HELD_CAMERA_RUN)
    run = atqc("run", "roma", "--config", str(tmp_path / "qc.toml"), url=db_url)
    run_id = run.stdout.split()[-1]
    atqc("worker", "--drain", url=db_url, timeout=900)
    status = json.loads(atqc("status", run_id, "--json", url=db_url).stdout)
    assert status["status"] == "succeeded"
    summary = status["summary"]
    # DBAT: 0.582769; atqc leaves out 13 two-ray points under 2 degrees that DBAT keeps
    assert summary["sigma0"] == pytest.approx(0.582769, abs=3e-4)
    blocks = json.loads(atqc("blocks", "--json", url=db_url).stdout)
    (roma_row,) = [b for b in blocks if b["name"] == "roma"]
    assert roma_row["reading_flagged"] is False
