"""The GNSS check's motion alternatives: a camera-GNSS time offset and a lever arm tested
against the splits, and the finding of steps that alternate with the flight direction, on
simulated UAV blocks flown as one serpentine RTK profile."""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np
import pytest

from qc.runs.summary import gnss_check_summary
from solver.block import Block
from solver.reliability.gnss_check import GnssCheckResult, ProfileCheck, check_gnss_profiles
from solver.reliability.gnss_covariance import DenseOffsets
from solver.reliability.gnss_gls import MotionColumns, SnoopModel, gls_fit, w_tests
from solver.reliability.gnss_motion import CAUSES, runs, velocities
from solver.reliability.gnss_stage import gnss_check_stage
from solver.simulation.simulate import simulate
from solver.simulation.uav import UAV_PIX4D_CAMERA, uav_design

LATENCY = 0.1  # s
LEVER = (0.0, 0.0, 0.5)  # m, camera frame


def _uav(latency: float = 0.0, lever: tuple[float, float, float] = (0.0, 0.0, 0.0),
         seed: int = 1) -> Block:
    """6 strips x 20 photos flown as one profile, honest a-priori sigmas; a simulated lever
    arm is not known to the block's camera."""
    design = uav_design(strips=6, photos_per_strip=20, image_points_per_photo=60, rays=4,
                        seed=seed, camera=UAV_PIX4D_CAMERA, apriori_optimism=1.0,
                        gnss_latency=latency, lever_arm=lever)
    block = simulate(design).block
    cameras = tuple(dataclasses.replace(c, lever_arm=(0.0, 0.0, 0.0)) for c in block.cameras)
    return dataclasses.replace(block, cameras=cameras)


def _check(block: Block) -> ProfileCheck:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result: GnssCheckResult = check_gnss_profiles(block)
    (profile,) = result.profiles
    return profile


@pytest.fixture(scope="module")
def latency_block() -> Block:
    return _uav(latency=LATENCY)


def test_a_time_offset_is_accepted_instead_of_splits_and_estimated(latency_block: Block
                                                                   ) -> None:
    p = _check(latency_block)
    assert p.chosen == "latency" and "time offset accepted" in p.reason
    assert p.splits == () and p.lever_arm is None and p.alternating is None
    assert p.latency is not None
    assert abs(p.latency.value[0] - LATENCY) < 3.0 * p.latency.sigma[0]
    latency = next(t for t in p.motion_tests if t.kind == "latency")
    assert latency.accepted_w is not None and latency.accepted_w > 3.29
    assert p.correction is not None and np.abs(p.correction).max() > 0.3


@pytest.mark.parametrize("seed", [1, 2])
def test_a_block_without_time_offset_or_lever_arm_finds_neither(seed: int) -> None:
    p = _check(_uav(seed=seed))
    assert p.latency is None and p.lever_arm is None and p.correction is None
    assert "latency" not in p.chosen and "lever" not in p.chosen
    assert all(t.accepted_w is None for t in p.motion_tests)


def test_a_lever_arm_is_found_in_the_camera_frame() -> None:
    p = _check(_uav(lever=LEVER))
    assert p.chosen == "lever-arm" and p.latency is None and p.splits == ()
    assert p.lever_arm is not None
    assert np.all(np.abs(p.lever_arm.value - LEVER) < 3.0 * p.lever_arm.sigma)


def test_without_exposure_times_the_alternating_splits_are_a_finding(latency_block: Block
                                                                      ) -> None:
    block = dataclasses.replace(latency_block,
                                photo_time=np.full(len(latency_block.photo_time), np.nan))
    p = _check(block)
    assert p.alternating is not None and len(p.alternating.photos) >= 3
    assert len({a > 0 for a in p.alternating.along}) == 1  # one sign along the flight
    assert all(cause in p.alternating.text for cause in CAUSES)
    assert "time offset: not tested (no exposure times)" in p.alternating.text
    assert p.latency is None and "latency" not in p.chosen


def test_the_stage_corrects_the_gnss_centres_and_the_summary_says_why(latency_block: Block
                                                                       ) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        corrected, _, stage = gnss_check_stage(latency_block)
    assert stage.status == "applied" and stage.splits == 0
    moved = np.linalg.norm(corrected.gnss.xyz - latency_block.gnss.xyz[stage.kept_rows], axis=1)
    assert np.median(moved) == pytest.approx(LATENCY * 6.9, rel=0.2)  # |v| dt, ~6.9 m/s
    assert any("corrected by -v*dt" in n for n in stage.notes)
    (model,) = gnss_check_summary(stage, latency_block)["models"]
    assert model["model"] == "latency" and model["corrected"]
    assert abs(model["latency_s"]["value"] - LATENCY) < 3.0 * model["latency_s"]["sigma"]
    (found,) = [f for f in stage.findings if f.kind == "latency"]  # run_gnss_finding's row
    assert found.photo == -1 and abs(found.size[0] - LATENCY) < 3.0 * found.sigma[0]


def _spd(rng: np.random.Generator, n: int) -> np.ndarray:
    a = rng.normal(size=(n, n))
    return a @ a.T / n + np.eye(n) * 0.5


def test_the_motion_w_equal_whitened_least_squares_with_the_column_added() -> None:
    rng = np.random.default_rng(4)
    k = 10
    c = _spd(rng, 3 * k)
    t = np.arange(k, dtype=float) * 2.0
    motion = MotionColumns(rng.normal(size=3 * k), rng.normal(size=(3 * k, 3)))
    kept = DenseOffsets(c).kept(np.ones(k, dtype=bool))
    d = rng.normal(size=3 * k)
    whiten = np.linalg.inv(np.linalg.cholesky(c))
    for model, name in ((SnoopModel(tuple(range(k)), (4,), False), None),
                        (SnoopModel(tuple(range(k)), (), False, latency=True), "latency")):
        h = model.design(t, motion)
        fit = gls_fit(d, kept, model, t, motion)
        theta, *_ = np.linalg.lstsq(whiten @ h, whiten @ d, rcond=None)
        np.testing.assert_allclose(fit.theta, theta, rtol=1e-9, atol=1e-12)
        w, what = w_tests(fit, kept, model, t, drift_ok=False, motion=motion)
        tested = [(i, x) for i, x in enumerate(what) if x[0] in ("latency", "lever")]
        assert {x[0] for _, x in tested} == ({"latency", "lever"} - {name})
        for i, (kind, _, comp) in tested:
            col = motion.velocity if kind == "latency" else motion.lever[:, comp]
            a = whiten @ np.column_stack([h, col])
            x, *_ = np.linalg.lstsq(a, whiten @ d, rcond=None)
            assert w[i] == pytest.approx(x[-1] / np.sqrt(np.linalg.inv(a.T @ a)[-1, -1]),
                                         rel=1e-8)


def test_velocities_by_runs_of_consecutive_exposures() -> None:
    t = np.array([0.0, 2.0, 4.0, 6.0, 16.0, 18.0, 20.0, 30.0])
    x = np.zeros((8, 3))
    x[:4, 0] = [0.0, 14.0, 28.0, 42.0]
    x[4:7, 0] = [42.0, 28.0, 14.0]
    x[7, 0] = 3.0
    assert runs(x, t).tolist() == [0, 0, 0, 0, 1, 1, 1, 2]
    np.testing.assert_allclose(velocities(x, t)[:, 0], [7.0] * 4 + [-7.0] * 3 + [0.0])
    # without times a run ends where the flight turns
    assert runs(x[:7], np.full(7, np.nan)).tolist() == [0, 0, 0, 0, 1, 1, 1]
