"""DBAT's own ROMA demo (niclasborlin/dbat, ``data/script/romabundledemo``), read by the
PhotoModeler / DBAT reader and adjusted as DBAT adjusted it: a free network of 60 photos
and 90,561 image points of a Canon EOS 5D Mark II with DBAT's lens model 3.

DBAT's result (``result/report.txt`` of DBAT 0.9.2.0): sigma0 0.582769, redundancy 101,801,
camera constant 24.5425 (0.00254) mm, principal point 18.0816 (0.00195), 12.0164 (0.00189) mm,
K1 2.21523e-4 (2.54e-7), K2 -1.86985e-7 (5.85e-10). atqc leaves out the 13 points that only
photos 22/23 and 58/60 see under 1.6-1.9 degrees, which DBAT keeps: 8 fewer redundancy
(points have 3 unknowns, 2 rays 4 observations) and a sigma0 lower by 2e-4.
"""

from __future__ import annotations

import dataclasses
import re
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from qc.exchange.convert import to_solver_block
from qc.formats import read_format
from qc.formats.options import ImportOptions
from solver.adjustment.adjust import adjust
from solver.adjustment.initial import initial_values
from solver.adjustment.selfcal import ap_model_for
from solver.config import AdjustmentConfig

ROMA = Path(__file__).resolve().parents[1] / "data" / "real" / "dbat" / "roma"
OPTIONS = ImportOptions(name="roma", photo_scale=1000, crs="local")
REPORT = (ROMA / "result" / "report.txt").read_text()


def _adjusted(folder: Path, self_calibration: dict[str, Any] | None = None) -> Any:
    block = to_solver_block(read_format(folder, "photomodeler", OPTIONS)[0])
    _, xyz = initial_values(block)
    config: dict[str, Any] = {"free_network": True,
                              "weak_geometry": {"min_intersection_angle": 0.0}}
    if self_calibration:
        config["self_calibration"] = self_calibration
    return block, adjust(dataclasses.replace(block, point_xyz=xyz),
                         AdjustmentConfig.from_dict(config))


@pytest.fixture(scope="module")
def with_dbat_camera(tmp_path_factory: pytest.TempPathFactory) -> Any:
    """ROMA with DBAT's result camera held."""
    folder = Path(shutil.copytree(ROMA, tmp_path_factory.mktemp("roma") / "roma"))
    shutil.copy(ROMA / "result" / "EOS5DMarkII.xml", folder / "cameras" / "EOS5DMarkII.xml")
    return _adjusted(folder)


def _dbat_value(label: str) -> tuple[float, float]:
    """A camera value and its deviation from DBAT's report."""
    found = re.search(rf"\n\s+{label}[^\n]*:\n\s+Value:\s+(\S+)[^\n]*\n\s+Deviation:\s+(\S+)",
                      REPORT)
    assert found, label
    return float(found.group(1)), float(found.group(2))


def test_the_script_reads_with_its_camera_file_and_prior_orientations() -> None:
    block, _ = read_format(ROMA, None, OPTIONS)
    assert (len(block.photos), len(block.image_points)) == (60, 90561)
    camera = block.cameras[0]
    assert camera.distortion_model == "brown"
    assert camera.distortion["k1"] == pytest.approx(2.174e-4)
    assert camera.format == pytest.approx((36.0, 24.0))  # sensor "auto,24": 24 * 5616 / 3744
    assert all(p.omega is not None for p in block.photos)  # <prior_eo>, degrees to radians
    assert block.report is not None and block.report.sigma0 == pytest.approx(0.582769)


def test_dbat_s_sigma0_with_dbat_s_camera_held(with_dbat_camera: Any) -> None:
    _, result = with_dbat_camera
    assert result.converged
    assert result.redundancy == 101801 - 8
    assert result.sigma0 == pytest.approx(0.582769, abs=3e-4)


def test_dbat_s_orientations_up_to_the_datum(with_dbat_camera: Any) -> None:
    """DBAT fixes photo 1 and photo 19's Yc; atqc's free network is the same shape in
    another datum: after a similarity transform the centres agree within DBAT's sigmas."""
    block, result = with_dbat_camera
    rows = re.findall(r"Photo (\d+): \S+\n(?:.*\n){0,2}?.*Omega:[\s\S]*?Xc:\s+Value:\s+(\S+)"
                      r"[\s\S]*?Yc:\s+Value:\s+(\S+)[\s\S]*?Zc:\s+Value:\s+(\S+)", REPORT)
    dbat = {block_id: np.array(v, dtype=float) for block_id, *v in rows}
    assert len(dbat) == 60
    ids = [str(i + 1) for i in range(60)]
    ours = result.exterior_orientation[[block.photo_ids.index(p) for p in
                                        _photo_ids_by_number(block, ids)], :3]
    theirs = np.array([dbat[i] for i in ids])
    fitted = _similarity(ours, theirs)
    assert np.sqrt(np.mean(np.sum((fitted - theirs) ** 2, axis=1))) < 3 * 0.002


def _photo_ids_by_number(block: Any, numbers: list[str]) -> list[str]:
    """DBAT numbers photos in the order of images.txt, which is the block's order."""
    return [block.photo_ids[int(n) - 1] for n in numbers]


def _similarity(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a`` moved onto ``b`` by the least-squares similarity transform (Umeyama)."""
    ma, mb = a.mean(axis=0), b.mean(axis=0)
    u, s, vt = np.linalg.svd((b - mb).T @ (a - ma))
    d = np.diag([1.0, 1.0, np.sign(np.linalg.det(u @ vt))])
    rotation = u @ d @ vt
    scale = np.trace(np.diag(s) @ d) / np.sum((a - ma) ** 2)
    return mb + scale * (a - ma) @ rotation.T


def test_self_calibration_lands_within_three_sigma_of_dbat_s() -> None:
    free = {"K3": False, "P1": False, "P2": False, "B1": False, "B2": False}
    block, result = _adjusted(ROMA, {"model": "physical", "parameters": free})
    camera = block.cameras[0]
    values = dict(zip(result.global_names, result.global_values, strict=True))
    prefix = f"ap[{camera.name}]."
    model = ap_model_for(camera, "physical", ("dc", "dx0", "dy0", "K1", "K2"))
    estimated = model.coefficients(np.array([values[prefix + n] for n in model.names]))
    w, h = camera.format_mm
    ours = {"Camera Constant": camera.principal_distance + estimated["dc"],
            "px": w / 2 + camera.principal_point[0] + estimated["dx0"],
            "py": h / 2 - camera.principal_point[1] - estimated["dy0"],
            "K1": camera.distortion["k1"] + estimated["K1"],
            "K2": camera.distortion["k2"] + estimated["K2"]}
    for label, value in ours.items():
        dbat, sigma = _dbat_value(label)
        assert abs(value - dbat) < 3 * sigma, (label, value, dbat, sigma)
