"""``atqc import`` / ``atqc export`` with delivery formats, as a user runs them."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.acceptance.cli import atqc
from tests.unit.test_formats_bingo import FIXTURE

pytestmark = pytest.mark.acceptance

SIGMAS = ("--sigma", "image=4.5", "--sigma", "control=0.05,0.1", "--sigma", "gnss=0.1",
          "--sigma", "imu=0.003")


def test_bingo_import_detects_the_format_and_asks_for_what_is_missing(
        db_url: str, tmp_path: Path) -> None:
    r = atqc("import", str(FIXTURE), "--crs", "2180", *SIGMAS, url=db_url, check=False)
    assert r.returncode == 1 and "give --scale N" in r.stderr and "Traceback" not in r.stderr
    r = atqc("import", str(FIXTURE), "--crs", "2180", "--scale", "13000", "--name", "bx",
             *SIGMAS, url=db_url)
    assert "format: bingo (detected)" in r.stderr
    assert "archived block 'bx' version 1" in r.stdout and "8 image points" in r.stdout
    r = atqc("export", "bx", str(tmp_path / "out"), "--format", "bingo", url=db_url)
    assert "note: BINGO files hold no CRS" in r.stderr and "--crs 2180" in r.stderr
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == [
        "geoin.dat", "gps-imu.dat", "image.dat", "itera.dat"]


def test_colmap_import_and_export(db_url: str, tmp_path: Path) -> None:
    colmap = FIXTURE.parent / "colmap"
    args = ("--crs", "local", "--scale", "4000", "--sigma", "image=2", "--sigma", "gnss=0.03")
    r = atqc("import", str(colmap), *args, url=db_url, check=False)
    assert r.returncode == 1 and "give --pixel-size MM" in r.stderr
    r = atqc("import", str(colmap), *args, "--pixel-size", "0.004", "--name", "cm", url=db_url)
    assert "format: colmap (detected)" in r.stderr and "5 image points" in r.stdout
    atqc("export", "cm", str(tmp_path / "m"), "--format", "colmap", url=db_url)
    r = atqc("import", str(tmp_path / "m"), *args, "--pixel-size", "0.004", "--name", "cm2",
             url=db_url)
    assert "archived block 'cm2' version 1" in r.stdout


def test_pix4d_import_stores_the_report_and_a_broken_folder_stores_nothing(
        db_url: str, tmp_path: Path) -> None:
    import json
    import shutil

    pix4d = Path(shutil.copytree(FIXTURE.parent / "pix4d", tmp_path / "p4d"))
    args = ("--crs", "2180", "--scale", "5000", "--sigma", "image=2", "--sigma",
            "control=0.02,0.04", "--name", "farm")
    tp = pix4d / "1_initial" / "params" / "farm_tp_bingo.txt"
    good = tp.read_text()
    tp.write_text(good.replace("DSC_0102 H_", "DSC_0999 H_"))
    r = atqc("import", str(pix4d), *args, url=db_url, check=False)
    assert r.returncode == 1 and "farm_tp_bingo.txt:7: image 'DSC_0999'" in r.stderr
    assert json.loads(atqc("blocks", "--json", url=db_url).stdout) == []
    tp.write_text(good)
    r = atqc("import", str(pix4d), *args, url=db_url)
    assert "format: pix4d (detected)" in r.stderr and "13 image points" in r.stdout
    atqc("export", "farm", str(tmp_path / "out"), url=db_url)
    reported = (tmp_path / "out" / "report_photos.csv").read_text().splitlines()
    assert reported[0].startswith("photo,X0,Y0,Z0") and len(reported) == 4
    assert (tmp_path / "out" / "report_points.csv").read_text().startswith("point,X,Y,Z")
def _odm_without_file_tables(tmp_path: Path) -> Path:
    """The OpenDroneMap fixture whose ``atqc-text.toml`` keeps only the block and camera."""
    import shutil

    folder = tmp_path / "odm"
    shutil.copytree(FIXTURE.parent / "text-odm", folder)
    spec = (folder / "atqc-text.toml").read_text()
    (folder / "atqc-text.toml").write_text(spec[:spec.index("[[file]]")])
    return folder


def test_import_with_presets_needs_no_file_tables(db_url: str, tmp_path: Path) -> None:
    folder = _odm_without_file_tables(tmp_path)
    odm_sigmas = ("--sigma", "image=2.4", "--sigma", "control=0.02,0.03", "--sigma", "gnss=0.03")
    r = atqc("import", str(folder), *odm_sigmas, url=db_url, check=False)
    assert r.returncode == 1 and "missing 'file'" in r.stderr
    r = atqc("import", str(folder), "--preset", "odm-gcp", "--preset", "odm-geo=geo.txt",
             *odm_sigmas, "--name", "odm-presets", url=db_url)
    assert "archived block 'odm-presets' version 1" in r.stdout
    assert "4 image points" in r.stdout and "2 gnss" in r.stdout


@pytest.mark.parametrize(("args", "message"), [
    (("--format", "bingo", "--preset", "odm-gcp"), "the bingo format has no presets"),
    (("--preset", "pix4d"), "unknown preset 'pix4d' (one of metashape-reference, odm-gcp"),
    (("--preset", "metashape-reference"), "give --preset metashape-reference=FILE"),
    (("--preset", "odm-gcp=nothere.txt"), "nothere.txt: missing"),
    (("--gnss-model", "drift"), "--gnss-model must be one of none, shift, shift+drift"),
])
def test_preset_refusals(db_url: str, tmp_path: Path, args: tuple[str, ...],
                         message: str) -> None:
    r = atqc("import", str(_odm_without_file_tables(tmp_path)), *args, url=db_url, check=False)
    assert r.returncode == 1 and message in r.stderr and "Traceback" not in r.stderr


def test_import_help_lists_the_presets() -> None:
    r = atqc("import", "--help", env={"COLUMNS": "200"})
    assert "--preset" in r.stdout and "odm-gcp" in r.stdout and "metashape" in r.stdout


def test_metashape_import(db_url: str) -> None:
    metashape = FIXTURE.parent / "metashape"
    r = atqc("import", str(metashape), url=db_url, check=False)
    assert r.returncode == 1 and "give --scale N" in r.stderr
    r = atqc("import", str(metashape), "--scale", "4000", "--name", "ms", url=db_url)
    assert "format: metashape (detected)" in r.stderr
    assert "archived block 'ms' version 1" in r.stdout and "6 image points" in r.stdout


def test_who_what_when_come_from_the_options_where_the_delivery_says_nothing(
        db_url: str, tmp_path: Path) -> None:
    import json

    who = ("--contractor", "Geodezja Łódź sp. z o.o.", "--project", "LPIS 2026",
           "--flown", "2026-05-14")
    r = atqc("import", str(FIXTURE), "--crs", "2180", "--scale", "13000", "--name", "bw",
             *SIGMAS, "--flown", "14.05.2026", url=db_url, check=False)
    assert r.returncode == 1 and "--flown must be a date YYYY-MM-DD" in r.stderr
    atqc("import", str(FIXTURE), "--crs", "2180", "--scale", "13000", "--name", "bw",
         *SIGMAS, *who, url=db_url)
    atqc("simulate", "--strips", "2", "--photos-per-strip", "5", "--crs", "2180",
         "--contractor", "Sim Aero", "--project", "plan-7", "--flown", "2026-06-01",
         "--out", str(tmp_path / "sim"))
    r = atqc("import", str(tmp_path / "sim"), "--contractor", "Other", url=db_url,
             check=False)
    assert r.returncode == 1 and "the delivery states contractor Sim Aero" in r.stderr
    atqc("import", str(tmp_path / "sim"), url=db_url)
    rows = {b["name"]: b for b in json.loads(atqc("blocks", "--json", url=db_url).stdout)}
    assert (rows["bw"]["contractor"], rows["bw"]["project"], str(rows["bw"]["flown"])) == (
        "Geodezja Łódź sp. z o.o.", "LPIS 2026", "2026-05-14")
    sim = rows["sim-13000-0"]
    assert (sim["contractor"], sim["project"], str(sim["flown"])) == (
        "Sim Aero", "plan-7", "2026-06-01")
    assert sim["srid"] == 2180
