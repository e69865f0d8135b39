"""`atqc simulate`, `atqc simulate --predict` and `atqc adjust` as a user runs them."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

from tests.acceptance.cli import atqc

pytestmark = pytest.mark.acceptance


def gnss(summary: dict) -> dict:
    return next(g for g in summary["groups"] if g["kind"] == "gnss")


def test_predicted_gnss_redundancy_falls_with_the_photo_scale() -> None:
    design = ("--strips", "4", "--photos-per-strip", "12")
    large = json.loads(atqc("simulate", "--predict", "--json", "--scale", "13000", *design).stdout)
    small = json.loads(atqc("simulate", "--predict", "--json", "--scale", "26000", *design).stdout)
    assert large["predicted"] and small["predicted"]
    for c in ("x", "y"):
        assert gnss(small)["global_redundancy"][c] < 0.7 * gnss(large)["global_redundancy"][c]
        assert gnss(small)["mean_mdb"][c] > gnss(large)["mean_mdb"][c]
    assert gnss(small)["reliability_class"]["x"] == "insufficient"


def test_simulate_then_adjust_without_a_database(tmp_path: Path) -> None:
    out = tmp_path / "block"
    r = atqc("simulate", "--out", str(out), "--scale", "19000", "--strips", "5",
             "--photos-per-strip", "16", "--imu", "--check-points", "2", "--seed", "3")
    assert "80 photos" in r.stdout
    assert (out / "block.toml").exists() and (out / "truth" / "photos.csv").exists()
    obs_file = tmp_path / "obs.csv"
    s = json.loads(atqc("adjust", str(out), "--json", "--observations", str(obs_file)).stdout)
    assert s["redundancy"] == s["n_observations"] - s["n_unknowns"]
    assert abs(s["sigma0"] - 1) < 0.15 and s["check_points"]["n"] == 2
    assert gnss(s)["sigma_verified"] == pytest.approx(0.107, rel=0.25)
    with obs_file.open() as f:
        rows = list(csv.DictReader(f))
    assert len(rows) > 1000 and {"redundancy", "w_test", "mdb", "rejected_round"} <= set(rows[0])
    table = atqc("adjust", str(out)).stdout
    assert "Observation groups" in table and "gnss" in table
    # the default run self-calibrates with Gruen's 44 and says what it kept and why
    sel = s["parameter_selection"]
    assert len(sel["kept"]) + len(sel["removed"]) == 44
    assert all(d["reason"] for d in sel["decisions"]) and len(sel["profiles"]) == 5
    assert "Parameters chosen by significance" in table and "not significant" in table
    plain = tmp_path / "plain.toml"
    plain.write_text("[selection]\nenabled = false\n")
    s = json.loads(atqc("adjust", str(out), "--json", "--config", str(plain)).stdout)
    assert s["parameter_selection"] is None and not any(
        t["name"].startswith("ap[") for t in s["parameters"]["tests"])


def test_simulate_uav_writes_one_rtk_profile_with_a_pix4d_camera(tmp_path: Path) -> None:
    import tomllib

    out = tmp_path / "uav"
    done = atqc("simulate", "--uav", "--strips", "3", "--photos-per-strip", "10",
                "--latency", "0.1", "--lever-arm", "0.1,0,0.2", "--out", str(out))
    assert "30 photos" in done.stdout and "30 GNSS" in done.stdout
    meta = tomllib.loads((out / "block.toml").read_text())
    assert [p["name"] for p in meta["gnss_profile"]] == ["P01"]
    (camera,) = meta["camera"]
    assert camera["distortion_model"] == "pix4d" and camera["lever_arm"] == [0.1, 0.0, 0.2]
    assert (out / "truth").is_dir()
    bad = atqc("simulate", "--uav", "--lever-arm", "1,2", "--out", str(tmp_path / "x"),
               check=False)
    assert bad.returncode != 0 and "--lever-arm takes X,Y,Z" in bad.stderr
