"""Forward distortion models against independent implementations of each program's convention
(OpenCV's ``projectPoints``, the formulas of the Metashape and Pix4D manuals written out),
and a simulated block with a known forward camera."""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np
import pytest

from solver.adjustment.adjust import adjust
from solver.adjustment.distortion import ideal_coordinates, measured_coordinates
from solver.block import Camera
from solver.config import AdjustmentConfig, SelfCalibrationConfig
from solver.simulation.simulate import CAMERAS, BlockDesign, simulate

PIXEL = 0.0046  # mm
W, H = 6000, 4000  # px
F = 5200.0  # px
C = F * PIXEL
CX, CY = 3012.5, 1991.25  # px from the upper-left corner (OpenCV)
PP = ((CX - W / 2) * PIXEL, -(CY - H / 2) * PIXEL)  # mm, format centre, y up
RNG = np.random.default_rng(7)


def _camera_points(n: int = 200) -> np.ndarray:
    """Points in front of an OpenCV camera (x right, y down, z forward) filling the format."""
    z = RNG.uniform(20.0, 80.0, n)
    x = RNG.uniform(-0.55, 0.55, n) * z
    y = RNG.uniform(-0.37, 0.37, n) * z
    return np.column_stack([x, y, z])


def _ideal_mm(xyz: np.ndarray) -> np.ndarray:
    """atqc's ideal image coordinates [mm, format centre, y up] of OpenCV camera points."""
    return np.column_stack([PP[0] + C * xyz[:, 0] / xyz[:, 2], PP[1] - C * xyz[:, 1] / xyz[:, 2]])


def _pixels_to_mm(uv: np.ndarray) -> np.ndarray:
    return np.column_stack([(uv[:, 0] - W / 2) * PIXEL, -(uv[:, 1] - H / 2) * PIXEL])


OPENCV = {"k1": -0.11, "k2": 0.045, "p1": 3e-4, "p2": -2e-4, "k3": -0.008, "k4": 0.02,
          "k5": -0.004, "k6": 0.001, "s1": 2e-4, "s2": -1e-4, "s3": 1e-4, "s4": 5e-5}


@pytest.mark.parametrize("keys", [("k1", "k2", "p1", "p2"), tuple(OPENCV)])
def test_opencv_model_reprojects_as_project_points(keys: tuple[str, ...]) -> None:
    cv2 = pytest.importorskip("cv2")
    coeffs = {k: OPENCV[k] for k in keys}
    order = ("k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6", "s1", "s2", "s3", "s4")
    dist = np.array([coeffs.get(k, 0.0) for k in order[:max(4, len(keys))]])
    k = np.array([[F, 0.0, CX], [0.0, F, CY], [0.0, 0.0, 1.0]])
    xyz = _camera_points()
    uv, _ = cv2.projectPoints(xyz, np.zeros(3), np.zeros(3), k, dist)
    expected = _pixels_to_mm(uv.reshape(-1, 2))
    got = measured_coordinates("opencv", _ideal_mm(xyz), coeffs, PP, C)
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-9)  # mm
    back = ideal_coordinates("opencv", got, coeffs, PP, C)
    np.testing.assert_allclose(back, _ideal_mm(xyz), rtol=0, atol=1e-10)


def test_metashape_model_as_its_manual_writes_it() -> None:
    m = {"k1": -0.09, "k2": 0.03, "k3": -0.004, "k4": 0.0007, "p1": 2e-4, "p2": -3e-4,
         "p3": 0.05, "p4": -0.01}
    b1, b2 = 0.8, -0.3  # px, Metashape's affinity and skew
    xyz = _camera_points()
    x, y = xyz[:, 0] / xyz[:, 2], xyz[:, 1] / xyz[:, 2]
    r2 = x * x + y * y
    radial = 1 + m["k1"] * r2 + m["k2"] * r2**2 + m["k3"] * r2**3 + m["k4"] * r2**4
    tang = 1 + m["p3"] * r2 + m["p4"] * r2**2
    xd = x * radial + (m["p1"] * (r2 + 2 * x * x) + 2 * m["p2"] * x * y) * tang
    yd = y * radial + (m["p2"] * (r2 + 2 * y * y) + 2 * m["p1"] * x * y) * tang
    cx, cy = CX - W / 2, CY - H / 2  # Metashape: offsets from the image centre [px]
    u = W * 0.5 + cx + xd * F + xd * b1 + yd * b2
    v = H * 0.5 + cy + yd * F
    expected = _pixels_to_mm(np.column_stack([u, v]))
    coeffs = {**m, "b1": b1 / F, "b2": b2 / F}
    got = measured_coordinates("metashape", _ideal_mm(xyz), coeffs, PP, C)
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-9)
    np.testing.assert_allclose(ideal_coordinates("metashape", got, coeffs, PP, C),
                               _ideal_mm(xyz), rtol=0, atol=1e-10)


def test_pix4d_model_as_its_manual_writes_it() -> None:
    p = {"r1": -0.1, "r2": 0.04, "r3": -0.006, "t1": 3e-4, "t2": -1e-4}
    xyz = _camera_points()
    # Pix4D distorts the normalised coordinates of its y-down pixel frame (x right, y down,
    # z forward: (X/Z, Y/Z)), as its real deliveries reproject; image c + f x_hd, and y up
    # in atqc's fiducial system.
    xh, yh = xyz[:, 0] / xyz[:, 2], xyz[:, 1] / xyz[:, 2]
    r2 = xh * xh + yh * yh
    radial = 1 + p["r1"] * r2 + p["r2"] * r2**2 + p["r3"] * r2**3
    xhd = radial * xh + 2 * p["t1"] * xh * yh + p["t2"] * (r2 + 2 * xh * xh)
    yhd = radial * yh + 2 * p["t2"] * xh * yh + p["t1"] * (r2 + 2 * yh * yh)
    expected = np.column_stack([PP[0] + C * xhd, PP[1] - C * yhd])
    got = measured_coordinates("pix4d", _ideal_mm(xyz), p, PP, C)
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-9)
    np.testing.assert_allclose(ideal_coordinates("pix4d", got, p, PP, C), _ideal_mm(xyz),
                               rtol=0, atol=1e-10)


def test_backward_model_inverts() -> None:
    k = {"k1": -2e-6, "k2": 1e-10, "p1": 1e-6, "b1": 1e-4, "r0": 10.0}
    ideal = _ideal_mm(_camera_points())
    measured = measured_coordinates("brown", ideal, k, PP, C)
    np.testing.assert_allclose(ideal_coordinates("brown", measured, k, PP, C), ideal,
                               rtol=0, atol=1e-12)


def test_uninvertible_forward_model_is_refused() -> None:
    with pytest.raises(ValueError, match="cannot be inverted"):
        ideal_coordinates("opencv", np.array([[20.0, 10.0]]), {"k1": -0.9}, (0.0, 0.0), 10.0)


@pytest.mark.parametrize("model", ["opencv", "metashape", "pix4d"])
def test_block_with_a_known_forward_camera_recovers_the_truth(model: str) -> None:
    coeffs = {"opencv": {"k1": -0.12, "k2": 0.05, "p1": 2e-4, "p2": -1e-4, "k4": 0.02},
              "metashape": {"k1": -0.12, "k2": 0.05, "p1": 2e-4, "p3": 0.1, "b1": 1e-4},
              "pix4d": {"r1": -0.12, "r2": 0.05, "t1": 2e-4, "t2": -1e-4}}[model]
    truth: Camera = dataclasses.replace(CAMERAS["digital-100"], principal_point=(0.05, -0.02),
                                        distortion_model=model, distortion=coeffs)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sim = simulate(BlockDesign(camera=truth, photo_scale=8000, strips=3,
                                   photos_per_strip=8, seed=3, tie_points_per_photo=40,
                                   imu=True))
        r = adjust(sim.block, AdjustmentConfig(tolerance=1e-8))
        ebner = adjust(sim.block, AdjustmentConfig(
            self_calibration=SelfCalibrationConfig("ebner12"), tolerance=1e-8))
        wrong = dataclasses.replace(sim.block, cameras=(dataclasses.replace(
            sim.block.cameras[0], distortion={}),))
        without = adjust(wrong, AdjustmentConfig(tolerance=1e-8))
    assert r.converged and ebner.converged
    assert abs(r.sigma0 - 1.0) < 0.08
    assert ebner.sigma0 == pytest.approx(r.sigma0, rel=0.02)
    assert without.sigma0 > 10 * r.sigma0
    ok = r.point_adjusted
    err = np.abs(r.point_xyz[ok] - sim.truth.point_xyz[ok])
    assert np.sqrt(np.mean(err**2)) < 0.5
