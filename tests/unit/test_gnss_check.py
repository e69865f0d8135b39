"""The pre-adjustment GNSS profile check: its least squares against whitened least squares
with an explicit bias parameter, and what it finds in simulated blocks with known errors."""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np
import pytest

from solver.block import Block
from solver.errors import BlockError
from solver.reliability.gnss_check import GnssCheckResult, ProfileCheck, check_gnss_profiles
from solver.reliability.gnss_covariance import DenseOffsets, band_blocks
from solver.reliability.gnss_gls import SnoopModel, gls_fit, w_tests
from solver.simulation.simulate import Blunder, ProfileBreak, design_for_scale, simulate

HEIGHT_OFFSET = 0.3  # m, profile S03
DRIFT = 0.05  # m/s in Z, profile S04
JUMP = 1.0  # m in X (along the strips) from the 7th photo of profile S02 on
BLUNDER_ROW = 6  # GNSS row (photo S01-007), 8 sigma in X


def _spd(rng: np.random.Generator, n: int) -> np.ndarray:
    a = rng.normal(size=(n, n))
    return a @ a.T / n + np.eye(n) * 0.5


def test_gls_fit_and_w_tests_equal_whitened_least_squares_with_a_bias_parameter() -> None:
    rng = np.random.default_rng(1)
    k = 9
    c = _spd(rng, 3 * k)
    t = np.arange(k, dtype=float) * 3.0
    model = SnoopModel(tuple(range(k)), (5,), True)
    h = model.design(t)
    d = rng.normal(size=3 * k)
    kept = DenseOffsets(c).kept(np.ones(k, dtype=bool))
    fit = gls_fit(d, kept, model, t)
    whiten = np.linalg.inv(np.linalg.cholesky(c))
    theta, *_ = np.linalg.lstsq(whiten @ h, whiten @ d, rcond=None)
    np.testing.assert_allclose(fit.theta, theta, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(fit.cov, np.linalg.inv((whiten @ h).T @ (whiten @ h)), rtol=1e-10)
    w, what = w_tests(fit, kept, model, t, drift_ok=True)
    for value, (kind, pos, comp) in zip(w, what, strict=True):
        col = np.zeros(3 * k)
        if kind == "gross":
            col[3 * pos + comp] = 1.0  # a blunder in one component
        else:
            col[3 * pos + comp :: 3] = 1.0  # a new shift from centre pos on
        a = whiten @ np.column_stack([h, col])
        x, *_ = np.linalg.lstsq(a, whiten @ d, rcond=None)
        sigma = np.sqrt(np.linalg.inv(a.T @ a)[-1, -1])
        assert value == pytest.approx(x[-1] / sigma, rel=1e-9)
    assert {kind for kind, _, _ in what} == {"gross", "split"}  # the drift is in the model


def simulated_block() -> tuple[Block, int]:
    """4 strips of 12 photos, well controlled, the true GNSS shifts zero; then a blunder
    (S01), a shift change (S02), a height offset (S03) and a drift (S04)."""
    design = design_for_scale(13000, strips=4, photos_per_strip=12, gnss_shift_sigma=0.0,
                              photos_per_gcp=3.0, sigma_gcp_horizontal=0.03,
                              sigma_gcp_height=0.03, seed=5,
                              blunders=(Blunder("gnss", index=BLUNDER_ROW, size=8.0,
                                                component=0),),
                              profile_breaks=(ProfileBreak(1, 6, (JUMP, 0.0, 0.0)),))
    sim = simulate(design)
    block = sim.block
    profile = block.photo_profile[block.gnss.photo]
    time = block.photo_time[block.gnss.photo]
    xyz = block.gnss.xyz.copy()
    xyz[profile == 2, 2] += HEIGHT_OFFSET
    s04 = profile == 3
    xyz[s04, 2] += DRIFT * (time[s04] - time[s04].mean())
    block = dataclasses.replace(block, gnss=dataclasses.replace(block.gnss, xyz=xyz))
    return block, int(sim.truth.break_photos[0])


@pytest.fixture(scope="module")
def checked() -> tuple[Block, GnssCheckResult, int]:
    block, break_photo = simulated_block()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return block, check_gnss_profiles(block), break_photo


def _profile(result: GnssCheckResult, name: str) -> ProfileCheck:
    return next(p for p in result.profiles if p.name == name)


def within(value: float, truth: float, sigma: float) -> bool:
    return abs(value - truth) < 3.0 * sigma


def test_a_height_offset_asks_for_a_shift(checked: tuple[Block, GnssCheckResult, int]) -> None:
    _, result, _ = checked
    p = _profile(result, "S03")
    assert p.recommended == "shift"
    assert p.shift.t[2] > p.shift.critical
    assert within(p.shift.value[2], HEIGHT_OFFSET, p.shift.sigma[2])
    assert (p.gross_errors, p.splits) == ((), ())


def test_a_drift_asks_for_shift_and_drift(checked: tuple[Block, GnssCheckResult, int]) -> None:
    _, result, _ = checked
    p = _profile(result, "S04")
    assert p.recommended == "shift+drift"
    assert p.drift is not None and p.drift.significant
    assert within(p.drift.value[2], DRIFT, p.drift.sigma[2])
    assert (p.gross_errors, p.splits) == ((), ())


def test_a_blunder_of_one_centre_is_left_out(checked: tuple[Block, GnssCheckResult, int]
                                             ) -> None:
    block, result, _ = checked
    p = _profile(result, "S01")
    assert [(e.photo, e.component) for e in p.gross_errors] == [
        (int(block.gnss.photo[BLUNDER_ROW]), 0)]
    assert p.gross_errors[0].w > 3.29
    assert p.recommended == "none" and p.splits == ()


def test_a_change_of_the_shift_splits_the_profile(checked: tuple[Block, GnssCheckResult, int]
                                                  ) -> None:
    _, result, break_photo = checked
    p = _profile(result, "S02")
    assert [x.photo for x in p.splits] == [break_photo]
    assert within(p.splits[0].jump[0], JUMP, p.splits[0].sigma[0])
    assert p.gross_errors == ()
    # the method's neighbour test sees it as well: one flagged pair, across the jump
    assert [n.photos[1] for n in p.neighbours if n.flagged] == [break_photo]


def test_neighbour_test_of_the_blunder(checked: tuple[Block, GnssCheckResult, int]) -> None:
    block, result, _ = checked
    p = _profile(result, "S01")
    blunder = int(block.gnss.photo[BLUNDER_ROW])
    flagged = {x for n in p.neighbours if n.flagged for x in n.photos}
    assert blunder in flagged and flagged <= {blunder - 1, blunder, blunder + 1}


def test_the_distance_difference_and_its_sigma_by_hand() -> None:
    from solver.reliability.gnss_check import _neighbours

    g = np.array([[0.0, 0.0, 1000.0], [1200.3, 0.4, 1000.0]])
    x = np.array([[0.0, 0.0, 1000.0], [1200.0, 0.0, 1000.0]])
    c = np.diag([0.01, 0.02, 0.03, 0.04, 0.05, 0.06])
    (n,) = _neighbours(np.array([3, 4]), g, x, *band_blocks(c))
    assert n.photos == (3, 4)
    assert n.difference == pytest.approx(np.hypot(1200.3, 0.4) - 1200.0, rel=1e-12)
    assert n.sigma == pytest.approx(np.sqrt(0.01 + 0.04), rel=1e-12)  # along X only


def test_a_block_without_gnss_is_refused() -> None:
    block = simulate(design_for_scale(13000, strips=2, photos_per_strip=5, gnss=False)).block
    with pytest.raises(BlockError, match="no GNSS centres"):
        check_gnss_profiles(block)
