"""The vector neighbour test of the GNSS profiles and its classification, against a dense
calculation by hand; the GNSS check as a QC-run stage on a simulated block."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from solver.reliability.gnss_covariance import DenseOffsets, band_blocks
from solver.reliability.gnss_neighbours import VectorNeighbour, classify, vector_neighbours


def _spd(rng: np.random.Generator, n: int) -> np.ndarray:
    a = rng.normal(size=(n, n))
    return 0.01 * (a @ a.T / n + np.eye(n) * 0.5)


def test_vector_difference_and_covariance_by_hand() -> None:
    rng = np.random.default_rng(3)
    k = 5
    c = _spd(rng, 3 * k)
    d = rng.normal(scale=0.05, size=(k, 3))
    tests = vector_neighbours(np.arange(10, 10 + k), d, *band_blocks(c), critical=3.0)
    assert [t.photos for t in tests] == [(10 + j, 11 + j) for j in range(k - 1)]
    for j, t in enumerate(tests):
        # D = d_j+1 - d_j = B d with B = [-I, I] on the two centres: Cov D = B C B^T
        b = np.zeros((3, 3 * k))
        b[:, 3 * j:3 * j + 3] = -np.eye(3)
        b[:, 3 * j + 3:3 * j + 6] = np.eye(3)
        np.testing.assert_allclose(t.difference, b @ d.ravel(), rtol=1e-12)
        np.testing.assert_allclose(t.cov, b @ c @ b.T, rtol=1e-12)
        np.testing.assert_allclose(t.w, (b @ d.ravel()) / np.sqrt(np.diag(b @ c @ b.T)))
        chi2 = (b @ d.ravel()) @ np.linalg.inv(b @ c @ b.T) @ (b @ d.ravel())
        assert t.chi2 == pytest.approx(chi2, rel=1e-10)
    # the chi-square bound has the false-alarm rate of max |w| > 3 over three independent w
    alpha = 1.0 - (1.0 - 2.0 * stats.norm.sf(3.0)) ** 3
    assert stats.chi2.sf(tests[0].chi2_critical, 3) == pytest.approx(alpha, rel=1e-9)


def _profile(offsets: np.ndarray, sigma: float = 0.05) -> tuple[VectorNeighbour, ...]:
    k = len(offsets)
    return vector_neighbours(np.arange(k), offsets, *band_blocks(np.eye(3 * k) * sigma**2))


def test_two_flags_of_opposite_sign_are_a_gross_error_of_the_centre_between() -> None:
    d = np.zeros((8, 3))
    d[3, 2] = 0.5  # 10 sigma of one centre in Z at photo 3
    (f,) = classify(_profile(d))
    assert (f.kind, f.photo, f.component) == ("gross", 3, 2)
    assert f.size[2] == pytest.approx(0.5)
    assert f.w == pytest.approx(0.5 / (0.05 * np.sqrt(2.0)))


def test_a_single_flag_is_a_step_from_its_second_centre_on() -> None:
    d = np.zeros((8, 3))
    d[5:, 0] = -0.4
    (f,) = classify(_profile(d))
    assert (f.kind, f.photo, f.component) == ("step", 5, 0)
    assert f.size[0] == pytest.approx(-0.4)


def test_two_steps_of_the_same_sign_stay_two_steps_and_an_end_centre_is_gross() -> None:
    d = np.zeros((10, 3))
    d[4:, 1] += 0.4
    d[5:, 1] += 0.4  # two consecutive flags of the same sign: two steps
    d[9, 0] = 0.6  # the last centre: one flag, called gross (no part of one centre)
    found = classify(_profile(d))
    assert [(f.kind, f.photo, f.component) for f in found] == [
        ("step", 4, 1), ("step", 5, 1), ("gross", 9, 0)]


def test_no_flag_below_the_critical_value() -> None:
    d = np.zeros((6, 3))
    d[3:, 2] = 0.05 * np.sqrt(2.0) * 2.9
    assert classify(_profile(d)) == ()


def test_clean_profiles_raise_no_more_flags_than_alpha_predicts() -> None:
    from solver.reliability.gnss_check import _snoop

    rng = np.random.default_rng(11)
    k, n_profiles = 12, 300
    base = _spd(rng, 3 * k)
    chol = np.linalg.cholesky(base)
    offsets = DenseOffsets(base)
    bands = band_blocks(base)
    times = np.arange(k, dtype=float) * 4.0
    flags = pairs = snooped = 0
    for _ in range(n_profiles):
        d = (chol @ rng.normal(size=3 * k)).reshape(k, 3)
        tests = vector_neighbours(np.arange(k), d, *bands, critical=3.0)
        flags += sum(t.flagged for t in tests)
        pairs += len(tests)
        _, found, _ = _snoop(d.ravel(), offsets, times, drift_ok=True)
        snooped += len(found)
    per_pair = 1.0 - (1.0 - 2.0 * stats.norm.sf(3.0)) ** 3  # at most, for correlated w
    assert flags <= pairs * per_pair + 4.0 * np.sqrt(pairs * per_pair)
    # snooping: at most one false alarm per alternative tested at alpha0 = 0.1 %
    alternatives = n_profiles * (3 * k + 3 * (k - 3) + 3)
    assert snooped <= alternatives * 0.001 + 4.0 * np.sqrt(alternatives * 0.001)
