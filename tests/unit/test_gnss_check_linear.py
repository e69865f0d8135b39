"""The GNSS check at linear cost against the dense computation it replaces: C formed by
solving S for every centre's columns, inverted per round, every alternative's w from the
dense Q (the former ``gls_fit`` / ``w_tests``, kept here as the obviously correct
reference). Every w of every snooping round, the findings and the neighbour covariances
must agree on simulated blocks with gross GNSS centres, a change of shift and a UAV
profile."""

from __future__ import annotations

import dataclasses
import warnings
from typing import Any

import numpy as np
import pytest

from solver.block import Block
from solver.reliability import gnss_check as gc
from solver.reliability.gnss_covariance import DenseOffsets, SparseOffsets, band_blocks
from solver.reliability.gnss_gls import MIN_DRIFT_CENTRES, SnoopModel, gls_fit, w_tests
from solver.simulation.simulate import Blunder, ProfileBreak, design_for_scale, simulate
from solver.simulation.uav import uav_design

W_CRITICAL = 3.29


def _dense_fit(d: np.ndarray, c: np.ndarray, h: np.ndarray) -> tuple[np.ndarray, ...]:
    ci = np.linalg.inv(c)
    cov = np.linalg.inv(h.T @ ci @ h)
    theta = cov @ h.T @ ci @ d
    cie = ci @ (d - h @ theta)
    return theta, cov, cie, ci - ci @ h @ cov @ h.T @ ci


def _dense_w(cie: np.ndarray, q: np.ndarray, alternatives: np.ndarray) -> np.ndarray:
    num = alternatives.T @ cie
    den = np.einsum("ij,ik,kj->j", alternatives, q, alternatives)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(den > 1e-12 * np.max(den, initial=1.0), num / np.sqrt(den), 0.0)


def _dense_alternatives(m: SnoopModel, times: np.ndarray, drift_ok: bool) -> np.ndarray:
    kept = np.asarray(m.kept)
    n = 3 * len(kept)
    cols = []
    for j in range(len(kept)):
        for a in range(3):
            col = np.zeros(n)
            col[3 * j + a] = 1.0
            cols.append(col)
    for j in range(2, len(kept) - 1):
        if int(kept[j]) in m.steps:
            continue
        for a in range(3):
            col = np.zeros(n)
            col[3 * j + a :: 3] = 1.0
            cols.append(col)
    if drift_ok and not m.drift and len(kept) >= MIN_DRIFT_CENTRES:
        t = times[kept] - times[kept].mean()
        for a in range(3):
            col = np.zeros(n)
            col[a::3] = t
            cols.append(col)
    return np.array(cols).T


def _rounds(d: np.ndarray, cov: Any, dense: np.ndarray | None, times: np.ndarray,
            drift_ok: bool) -> list[tuple[np.ndarray, np.ndarray | None, tuple[str, int, int]]]:
    """Per snooping round: the new w, the dense reference's w, the alternative accepted."""
    model = SnoopModel(tuple(range(len(times))), (), False)
    kept = cov.kept(np.ones(len(times), dtype=bool))
    out = []
    while 3 * len(model.kept) - model.parameters > 3:
        w, what = w_tests(gls_fit(d, kept, model, times), kept, model, times, drift_ok)
        ref = None
        if dense is not None:
            idx = (3 * np.asarray(model.kept)[:, None] + np.arange(3)).ravel()
            h = model.design(times)[idx]
            *_, cie, q = _dense_fit(d[idx], dense[np.ix_(idx, idx)], h)
            ref = _dense_w(cie, q, _dense_alternatives(model, times, drift_ok))
        best = int(np.argmax(np.abs(w)))
        out.append((w, ref, what[best]))
        if not abs(w[best]) > W_CRITICAL:
            break
        kind, pos, _ = what[best]
        if kind == "gross":
            model = dataclasses.replace(model, kept=tuple(k for k in model.kept if k != pos))
            mask = np.zeros(len(times), dtype=bool)
            mask[list(model.kept)] = True
            kept = cov.kept(mask)
        elif kind == "split":
            model = dataclasses.replace(model, steps=(*model.steps, pos))
            model = dataclasses.replace(model, steps=tuple(sorted(model.steps)))
        else:
            model = dataclasses.replace(model, drift=True)
    return out


def _profile_inputs(block: Block) -> list[tuple[np.ndarray, SparseOffsets, np.ndarray,
                                                np.ndarray, bool]]:
    """Per profile: d, the sparse C, the dense C (the former construction), times, drift."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = gc.photo_only_adjustment(block)
    system = gc._camera_system(block, res)
    factor = system[1]
    antenna = gc._antenna_positions(block, res)
    g_local = res.frame.to_local(block.gnss.xyz)
    out = []
    for p in range(len(block.profiles)):
        rows = gc._profile_rows(block, p)
        cols = (6 * block.gnss.photo[rows][:, None] + np.arange(3)).ravel()
        unit = np.zeros((system[0].shape[0], len(cols)))
        unit[cols, np.arange(len(cols))] = 1.0
        q = np.asarray(factor(unit))[cols]
        dense = 0.5 * (q + q.T) * max(res.sigma0, 1.0) ** 2
        dense += np.diag(block.gnss.sigma[rows].ravel() ** 2)
        times = block.photo_time[block.gnss.photo[rows]]
        drift_ok = bool(np.all(np.isfinite(times)) and np.ptp(times) > 0
                        and len(rows) >= MIN_DRIFT_CENTRES)
        d = (g_local[rows] - antenna[rows]).ravel()
        out.append((d, gc._offset_covariance(block, res, rows, system), dense, times,
                    drift_ok))
    return out


def _aerial() -> Block:
    design = design_for_scale(13000, strips=4, photos_per_strip=12, gnss_shift_sigma=0.0,
                              photos_per_gcp=3.0, sigma_gcp_horizontal=0.03,
                              sigma_gcp_height=0.03, seed=5,
                              blunders=(Blunder("gnss", index=6, size=8.0, component=0),
                                        Blunder("gnss", index=30, size=9.0, component=2),
                                        Blunder("gnss", index=31, size=7.0, component=1)),
                              profile_breaks=(ProfileBreak(1, 6, (1.0, 0.0, 0.0)),))
    return simulate(design).block


def _uav() -> Block:
    return simulate(uav_design(strips=4, photos_per_strip=12, image_points_per_photo=60,
                               rays=4, seed=3, blunders=(Blunder("gnss", count=2,
                                                                 size=10.0),))).block


@pytest.fixture(scope="module", params=["aerial", "uav"])
def profiles(request: pytest.FixtureRequest) -> list[tuple[Any, ...]]:
    return _profile_inputs(_aerial() if request.param == "aerial" else _uav())


def _close(a: np.ndarray, b: np.ndarray) -> None:
    np.testing.assert_allclose(a, b, rtol=1e-6, atol=1e-6)


def test_every_w_of_every_round_equals_the_dense_computation(profiles: list[Any]) -> None:
    findings = 0
    for d, sparse, dense, times, drift_ok in profiles:
        rounds = _rounds(d, sparse, dense, times, drift_ok)
        for w, ref, _ in rounds:
            assert ref is not None
            _close(w, ref)
        dense_rounds = _rounds(d, DenseOffsets(dense), None, times, drift_ok)
        # the accepted alternatives (the last round's largest |w| is below the critical value)
        assert [r[2] for r in rounds[:-1]] == [r[2] for r in dense_rounds[:-1]]
        assert len(rounds) == len(dense_rounds)
        findings += len(rounds) - 1
    assert findings >= 3  # the blocks do exercise gross errors and splits


def test_the_neighbour_blocks_equal_those_of_the_dense_covariance(profiles: list[Any]
                                                                 ) -> None:
    for _, sparse, dense, _, _ in profiles:
        for got, want in zip(sparse.bands(), band_blocks(dense), strict=True):
            np.testing.assert_allclose(got, want, rtol=1e-8, atol=1e-12)


def test_the_kept_inverse_equals_the_inverse_of_the_restricted_covariance(
        profiles: list[Any]) -> None:
    d, sparse, dense, _, _ = profiles[0]
    n = sparse.n
    mask = np.ones(n, dtype=bool)
    mask[[1, 4, n - 2]] = False
    rows = np.flatnonzero(np.repeat(mask, 3))
    ci = np.zeros_like(dense)
    ci[np.ix_(rows, rows)] = np.linalg.inv(dense[np.ix_(rows, rows)])
    kept = sparse.kept(mask)
    scale = np.abs(ci).max()
    np.testing.assert_allclose(kept.inverse(("d",), d[:, None])[:, 0], ci @ d, rtol=1e-8,
                               atol=1e-10 * np.abs(ci @ d).max())
    np.testing.assert_allclose(kept.inverse_diagonal(), np.diag(ci), rtol=1e-8,
                               atol=1e-10 * scale)
    suffix = np.stack([[ci[a::3, a::3][j:, j:].sum() for a in range(3)] for j in range(n)])
    np.testing.assert_allclose(kept.inverse_suffix(), suffix, rtol=1e-7,
                               atol=1e-9 * np.abs(suffix).max())
