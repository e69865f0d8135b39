"""Self-calibration and drift chosen by significance (the method's rules 1 and 3)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from solver.adjustment.adjust import Readjustment
from solver.adjustment.apmodel import camera_model
from solver.adjustment.selfcal import ap_model_for
from solver.block import Block
from solver.config import AdjustmentConfig, SelfCalibrationConfig
from solver.reliability.linearized import camera_factor, linearized_observations
from solver.reliability.quality import QualityControlResult, quality_control
from solver.reliability.result import analyze
from solver.reliability.selection import (
    SelectionSettings,
    parameter_statistics,
    profile_models_by_length,
)
from solver.simulation.simulate import BlockDesign, design_for_scale, simulate
from tests.unit.dense_reference import DenseProblem

GRUEN = AdjustmentConfig(self_calibration=SelfCalibrationConfig("gruen44"))
TRUE_AP = {"a10": 9.0, "a20": -8.0, "a30": 7.0}
"""Three Gruen parameters [um of largest image displacement] the camera really has."""


def with_systematic_errors(block: Block, values: dict[str, float]) -> Block:
    """``block`` whose image coordinates carry the AP correction of ``values``."""
    cam = block.cameras[0]
    model = ap_model_for(cam, "gruen44", values)
    p = np.array([values[n] for n in model.names])
    xy = block.image.xy - np.asarray(cam.principal_point)
    dx, dy = model.correction(xy[:, 0], xy[:, 1], p)
    return replace(block, image=replace(block.image, xy=block.image.xy + np.c_[dx, dy]))


def kept_aps(qc: QualityControlResult) -> set[str]:
    assert qc.selection is not None
    return {d.name.split(".", 1)[1] for d in qc.selection.final
            if d.kept and d.name.startswith("ap[")}


@pytest.fixture(scope="module")
def design() -> BlockDesign:
    return design_for_scale(13000, strips=5, photos_per_strip=12, seed=22, photos_per_gcp=8)


def test_three_systematic_errors_are_kept_and_the_rest_removed(design: BlockDesign) -> None:
    block = with_systematic_errors(simulate(design).block, TRUE_AP)
    qc = quality_control(block, GRUEN, multiple=True, selection=SelectionSettings())
    assert kept_aps(qc) == set(TRUE_AP)
    names, values = qc.adjustment.global_names, qc.adjustment.global_values
    tests = qc.parameters
    assert tests is not None
    for ap, truth in TRUE_AP.items():
        j = names.index(f"ap[{block.cameras[0].name}].{ap}")
        assert abs(values[j] - truth) < 4 * tests.sigma[j], (ap, values[j], tests.sigma[j])
    removed = [d for d in qc.selection.final if not d.kept] if qc.selection else []
    assert len(removed) == 44 - 3 and all(d.reason for d in removed)
    held = np.isnan(tests.sigma[[names.index(d.name) for d in removed]])
    assert held.all()
    assert qc.reliability.precision.sigma0 == pytest.approx(1.0, abs=0.05)


@pytest.mark.parametrize("seed", [23, 24])
def test_a_block_without_systematic_errors_keeps_no_more_than_alpha_predicts(
        design: BlockDesign, seed: int) -> None:
    qc = quality_control(simulate(replace(design, seed=seed)).block, GRUEN, multiple=True,
                         selection=SelectionSettings())
    # 44 tests at 0.1 %: 0.04 expected by chance; 2 or more has a probability of 0.1 %
    assert len(kept_aps(qc)) <= 1
    assert qc.reliability.precision.sigma0 == pytest.approx(1.0, abs=0.05)


def test_without_selection_every_parameter_stays(design: BlockDesign) -> None:
    block = with_systematic_errors(simulate(design).block, TRUE_AP)
    qc = quality_control(block, GRUEN, multiple=True, snooping=False, threshold=np.inf)
    assert qc.selection is None
    tests = qc.parameters
    assert tests is not None and int(np.isfinite(tests.sigma).sum()) > 30


def _dense_cofactors(block: Block, cfg: AdjustmentConfig
                     ) -> tuple[np.ndarray, np.ndarray, list[str], float, int]:
    """x, Q = N^-1 (dense, at the solution), the global names, sigma0 and the first global
    column of the dense reference."""
    models = [camera_model(cfg.self_calibration, c) for c in block.cameras]
    dense = DenseProblem(block, models, ["shift"] * len(block.profiles))
    x = dense.initial()
    for _ in range(12):
        a, v, w = (np.array(t) for t in dense.rows(x))
        n = a.T @ (a * w[:, None])
        x = x + np.linalg.solve(n, -a.T @ (w * v))
    a, v, w = (np.array(t) for t in dense.rows(x))
    q = np.linalg.inv(a.T @ (a * w[:, None]))
    s0 = float(np.sqrt(np.sum(w * v**2) / (len(v) - dense.n)))
    return x, q, dense.names, s0, dense.n_global_start


def test_t_values_and_correlations_equal_the_dense_reference() -> None:
    block = simulate(BlockDesign(strips=3, photos_per_strip=5, seed=9, tie_points_per_photo=15,
                                 photos_per_gcp=3)).block
    cfg = replace(GRUEN, tolerance=1e-10, self_calibration=SelfCalibrationConfig(
        "gruen44", tuple((f"a{k}", k in (1, 2, 9, 10, 20, 30)) for k in range(1, 45))))
    res = Readjustment(block, cfg).adjust()
    obs = linearized_observations(res.normal, block)
    rel, cof = analyze(obs, camera_factor(res.normal))
    n_eo = 6 * block.n_photos
    cols = np.arange(len(res.global_names))
    t, rho, rho_eo = parameter_statistics(cof, n_eo, cols, res.global_values,
                                          rel.precision.sigma0)
    x, q, names, s0, g0 = _dense_cofactors(block, cfg)
    assert s0 == pytest.approx(rel.precision.sigma0, rel=1e-8)
    at = [g0 + names.index(n) for n in res.global_names]
    d = np.sqrt(np.diag(q))
    np.testing.assert_allclose(t, x[at] / (s0 * d[at]), rtol=1e-6)
    np.testing.assert_allclose(rho, q[np.ix_(at, at)] / np.outer(d[at], d[at]), atol=1e-7)
    centres = np.array([6 * i + k for i in range(block.n_photos) for k in range(3)])
    expected = np.abs(q[np.ix_(centres, at)] / np.outer(d[centres], d[at]))
    np.testing.assert_allclose(rho_eo[centres], expected, atol=1e-7)
    # only the whole columns of some: the same t, and the correlations that involve them
    some = np.arange(len(cols)) % 3 == 0
    t2, rho2, eo2 = parameter_statistics(cof, n_eo, cols, res.global_values,
                                         rel.precision.sigma0, needed=some)
    pair = some[:, None] | some[None, :]
    np.testing.assert_allclose(t2, t, rtol=1e-9)
    np.testing.assert_allclose(rho2[pair], rho[pair], atol=1e-10)
    assert not rho2[~pair].any() and not eo2[:, ~some].any()
    np.testing.assert_allclose(eo2[:, some], rho_eo[:, some], atol=1e-10)


def test_drift_only_on_profiles_long_enough() -> None:
    sim = simulate(BlockDesign(strips=3, photos_per_strip=12, seed=4, exposure_interval=15.0))
    block = sim.block
    short = SelectionSettings(drift_min_photos=10, drift_min_duration=100.0)
    cfg, lines = profile_models_by_length(block, AdjustmentConfig(), short)
    assert dict(cfg.gnss.profile_models) == {p.name: "shift+drift" for p in block.profiles}
    assert len(lines) == len(block.profiles) and all("shift+drift" in s for s in lines)
    strict = SelectionSettings(drift_min_photos=13, drift_min_duration=100.0)
    cfg, _ = profile_models_by_length(block, AdjustmentConfig(), strict)
    assert set(dict(cfg.gnss.profile_models).values()) == {"shift"}
    named = replace(AdjustmentConfig(), gnss=replace(AdjustmentConfig().gnss,
                                                     profile_model="shift"))
    assert profile_models_by_length(block, named, short)[0] is named


def test_an_insignificant_drift_is_removed_and_a_real_one_kept() -> None:
    design = BlockDesign(strips=4, photos_per_strip=12, seed=5, exposure_interval=15.0,
                         gnss_model="shift+drift", gnss_drift_sigma=0.0, photos_per_gcp=6)
    block = simulate(design).block
    qc = quality_control(block, AdjustmentConfig(), multiple=True, selection=SelectionSettings(
        drift_min_photos=10, drift_min_duration=100.0))
    assert qc.selection is not None
    drifts = [d for d in qc.selection.final if d.name.startswith("gnss_drift[")]
    assert len(drifts) == 3 * len(block.profiles)
    assert sum(d.kept for d in drifts) <= 1
    sim = simulate(replace(design, gnss_drift_sigma=0.03))
    qc = quality_control(sim.block, AdjustmentConfig(), multiple=True,
                         selection=SelectionSettings(drift_min_photos=10,
                                                     drift_min_duration=100.0))
    assert qc.selection is not None
    kept = {d.name for d in qc.selection.final if d.name.startswith("gnss_drift[") and d.kept}
    # a drift of 0.01 m/s moves the centres by 1.6 m over the profile: about 6 sigma
    large = {f"gnss_drift[{p.name}].{'XYZ'[k]}" for i, p in enumerate(sim.block.profiles)
             for k in range(3) if abs(sim.truth.gnss_drift[i, k]) > 0.01}
    assert large and large <= kept
