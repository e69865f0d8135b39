"""Pre-adjustment check of the GNSS profiles (the method's re-adjustment rule 2, Ziobro 2006).

Two independent determinations of every projection centre are compared: X, the antenna
positions from an adjustment *without* the GNSS centres (images, control, IMU), and G, the
GNSS antenna positions. All in the local frame of the adjustment; per GNSS observation k of
a profile, in exposure order, ``d_k = G_k - X_k`` with covariance
``C = Sigma_G + s0^2 Q_XX`` (Sigma_G the a-priori GNSS sigmas, Q_XX the cofactors of the
photo-only antenna positions of the whole profile, correlations included, s0 that
adjustment's a-posteriori sigma0, never taken below 1: a photo-only block that fits better than
its a-priori sigmas does not make the comparison stricter).

Per profile:

- **data snooping** from the shift-only model ``d = H theta + e`` (generalised least
  squares, ``theta = (H^T C^-1 H)^-1 H^T C^-1 d``) over these one-component alternatives c:
  a **gross error** of one centre, a **change of the shift** from one centre on (the profile
  must be split there), a **drift** ``g (t - t_mean)`` and, where the exposure times are
  known, the antenna's motion (:mod:`solver.reliability.gnss_motion`): a camera-GNSS **time
  offset** (c = the antenna velocity v_i per centre, from the photo-only X and the times,
  d = H theta + c dt + e) and a **lever arm** error (c = R_i e_a per camera axis a, R_i the
  photo-only rotation). Baarda's ``w = c^T C^-1 e / sqrt(c^T C^-1 Q_ee C^-1 c)``; the
  alternative with the largest ``|w| > 3.29`` is accepted (the centre left out, a shift, the
  drift, dt or the three components of dl added) and the test repeated until none is left.
  The lever arm is tested axis by axis, not by the joint T = e^T C^-1 A (A^T Q A)^-1 A^T C^-1
  e / 3: its error is usually one axis (an antenna height, an offset along the flight), which
  the joint test dilutes, and every alternative then competes by the same |w| at the same
  alpha0 (the drift's way). Steps that flip with the flight direction are one time offset
  (or lever arm) in the model, so its w collects every turn and beats any single split:
  it is accepted instead of a chain of splits. When splits are accepted all the same
  (no exposure times, or another cause) and 3 or more at turns have one sign along the new
  flight direction, the check says so (``alternating``) and names the causes;
- **shift and drift** of the final model, each component tested on its own:
  ``t = theta_j / sigma_j``, significant when ``|t|`` exceeds the two-sided critical value at
  ``alpha`` (default 0.1 %, 3.29, as the w-test's alpha0; one-dimensional, because an offset
  is usually one component, e.g. a wrong antenna height, which a joint chi-square test of the
  three would dilute);
- **recommended model**: "shift+drift" when the drift is significant, else "shift" when the
  shift is (or the profile has a change of shift), else "none"; the **chosen** model adds
  "+latency" / "+lever-arm" where they were accepted ("shift+latency", ...), with the reason;
- the method's **neighbour test**, reported: the difference of the distances between
  neighbouring centres, ``D_k = |G_k+1 - G_k| - |X_k+1 - X_k|``, with
  ``sigma_D^2 = u^T C_dd u`` (u the unit baseline, C_dd the covariance of d_k+1 - d_k),
  flagged when ``|D_k| > 3 sigma_D`` (a gross error flags both pairs of its centre, a change
  of shift one pair; a distance is blind to offsets across the flight line).

C is never formed: :mod:`solver.reliability.gnss_covariance` applies C^-1 by Woodbury with
the sparse ``M = S / s0^2 + E^T Sigma_G^-1 E`` and gets diag(C^-1), the quadratic forms of
the step alternatives and the neighbours' 3x3 blocks of C from selected inversions;
:mod:`solver.reliability.gnss_gls` does the GLS and the w-tests from those in O(k) per
round (k centres), so a profile of thousands of centres costs seconds, not hours.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import scipy.sparse as sp
from scipy import stats

from solver.adjustment.adjust import adjust
from solver.adjustment.result import AdjustmentResult
from solver.block import Block, FloatArray, IntArray, ProfileModel
from solver.config import AdjustmentConfig
from solver.errors import BlockError, DatumDefectError
from solver.geometry import rotation_matrix
from solver.normals.factor import cholesky
from solver.reliability.gnss_covariance import KeptOffsets, OffsetCovariance, SparseOffsets
from solver.reliability.gnss_gls import (
    MIN_DRIFT_CENTRES,
    GlsFit,
    MotionColumns,
    SnoopModel,
    gls_fit,
    w_tests,
)
from solver.reliability.gnss_motion import (
    AlternatingSteps,
    Found,
    MotionTest,
    alternating,
    chosen_model,
    directions,
    lever_columns,
    motion_tests,
    reason,
    velocities,
)
from solver.reliability.gnss_neighbours import (
    NEIGHBOUR_CRITICAL,
    NeighbourFinding,
    VectorNeighbour,
    classify,
    vector_neighbours,
)
from solver.reliability.linearized import camera_factor, linearized_observations
from solver.reliability.redundancy import reduced_camera_system

W_CRITICAL = 3.29
"""Baarda's w-test, alpha0 = 0.1 % two-sided."""
NEIGHBOUR_FACTOR = 3.0
"""The method's neighbour test: a distance difference above 3 sigma."""


@dataclass(frozen=True)
class ModelTest:
    """A 3-vector of a profile model (shift [m] or drift [m/s]): ``value``, ``sigma``,
    ``t`` = value / sigma per component, ``statistic`` max |t|, ``critical`` value and
    ``significant`` statistic > critical."""

    value: FloatArray
    sigma: FloatArray
    critical: float

    @property
    def t(self) -> FloatArray:
        return np.asarray(self.value / self.sigma, dtype=np.float64)

    @property
    def statistic(self) -> float:
        return float(np.max(np.abs(self.t)))

    @property
    def significant(self) -> bool:
        return self.statistic > self.critical


@dataclass(frozen=True)
class NeighbourDifference:
    """Distance difference [m] of the neighbouring centres of ``photos`` (photo indices),
    its ``sigma`` and ``ratio`` |difference| / sigma."""

    photos: tuple[int, int]
    difference: float
    sigma: float

    @property
    def ratio(self) -> float:
        return abs(self.difference) / self.sigma if self.sigma > 0 else float("inf")

    @property
    def flagged(self) -> bool:
        return self.ratio > NEIGHBOUR_FACTOR


@dataclass(frozen=True)
class GrossError:
    """A centre left out by data snooping: ``photo`` index, the ``w`` of its ``component``
    (0/1/2: X/Y/Z) when it was left out, ``offset`` d = G - X [m] (3,)."""

    photo: int
    component: int
    w: float
    offset: FloatArray


@dataclass(frozen=True)
class Split:
    """A change of the profile's shift from ``photo`` on (the profile must be split there):
    the ``component`` whose ``w`` found it, the ``jump`` (3,) [m] and its ``sigma``."""

    photo: int
    component: int
    w: float
    jump: FloatArray
    sigma: FloatArray


@dataclass(frozen=True)
class ProfileCheck:
    """The check of one GNSS profile (index ``profile`` in ``Block.profiles``).

    ``photos`` in exposure order, ``offsets`` d = G - X (k, 3) [m] of their GNSS rows;
    ``shift`` (of the first part when the profile has splits) and ``drift`` (None when it
    cannot be estimated; when snooping did not add it, from the final model with a drift
    added) of the final model: without the ``gross_errors``, with a shift of its own after
    every one of the ``splits``;
    ``neighbours`` the method's distance tests, ``vectors`` the vector neighbour tests and
    ``vector_findings`` their classification (:mod:`solver.reliability.gnss_neighbours`,
    reported: the snooping decides); ``variance_factor`` e^T C^-1 e / redundancy of the
    recommended model.

    The antenna's motion (:mod:`solver.reliability.gnss_motion`): ``latency`` the time
    offset dt [s] (1,) and ``lever_arm`` dl [m, camera frame] (3,) when snooping accepted
    them, ``motion_tests`` their w against the shift-only model, ``alternating`` the finding
    of steps alternating with the flight direction, ``chosen`` the model ("shift",
    "shift+drift", "shift+latency", ...) and the ``reason``, ``correction`` (k, 3) [m] the
    accepted dt and dl's offsets v_i dt + R_i dl (None: none accepted)."""

    profile: int
    name: str
    model: ProfileModel
    photos: IntArray
    offsets: FloatArray
    shift: ModelTest
    drift: ModelTest | None
    gross_errors: tuple[GrossError, ...]
    splits: tuple[Split, ...]
    neighbours: tuple[NeighbourDifference, ...]
    variance_factor: float | None
    recommended: ProfileModel
    vectors: tuple[VectorNeighbour, ...] = ()
    vector_findings: tuple[NeighbourFinding, ...] = ()
    latency: ModelTest | None = None
    lever_arm: ModelTest | None = None
    motion_tests: tuple[MotionTest, ...] = ()
    alternating: AlternatingSteps | None = None
    chosen: str = ""
    reason: str = ""
    correction: FloatArray | None = None


@dataclass(frozen=True)
class GnssCheckResult:
    """Per-profile checks, the photo-only adjustment's ``sigma0``, ``alpha`` of the
    shift and drift tests, the critical values of the snooping and the neighbour test."""

    profiles: tuple[ProfileCheck, ...]
    sigma0: float
    alpha: float
    warnings: tuple[str, ...]
    w_critical: float = W_CRITICAL
    neighbour_critical: float = NEIGHBOUR_CRITICAL
    corrected_xyz: FloatArray | None = None
    """The GNSS centres (block frame, every row) less the accepted time offsets' and lever
    arms' offsets; None when none was accepted."""


def photo_only_adjustment(block: Block, config: AdjustmentConfig | None = None
                          ) -> AdjustmentResult:
    """The block adjusted without its GNSS centres (the datum from the control)."""
    cfg = config or AdjustmentConfig()
    return adjust(block, replace(cfg, gnss=replace(cfg.gnss, use=False), free_network=False))


def check_gnss_profiles(block: Block, config: AdjustmentConfig | None = None,
                        alpha: float = 0.001, w_critical: float = W_CRITICAL,
                        neighbour_critical: float = NEIGHBOUR_CRITICAL) -> GnssCheckResult:
    """Check every GNSS profile of ``block`` against a photo-only adjustment: data snooping
    at ``w_critical``, the vector neighbour test at ``neighbour_critical``."""
    if len(block.gnss.photo) == 0:
        raise BlockError(f"block {block.name}: no GNSS centres to check")
    try:
        res = photo_only_adjustment(block, config)
    except DatumDefectError as exc:
        raise DatumDefectError(f"the adjustment without GNSS (the photo-only solution the "
                               f"centres are compared with) needs ground control: {exc}"
                               ) from exc
    antenna, system = _antenna_positions(block, res), _camera_system(block, res)
    g_local = res.frame.to_local(block.gnss.xyz)
    critical = float(stats.norm.ppf(1.0 - alpha / 2.0))
    checks, warnings = [], []
    for p, prof in enumerate(block.profiles):
        rows = _profile_rows(block, p)
        if len(rows) < 2:
            warnings.append(f"profile {prof.name}: {len(rows)} GNSS centre(s), not checked")
            continue
        cov = _offset_covariance(block, res, rows, system)
        opk = res.state.eo[block.gnss.photo[rows], 3:]
        checks.append(_check_profile(block, p, rows, g_local[rows], antenna[rows], cov,
                                     critical, w_critical, neighbour_critical, opk))
    return GnssCheckResult(tuple(checks), float(res.sigma0), alpha, tuple(warnings),
                           w_critical, neighbour_critical,
                           _corrected(block, res, g_local, checks))


def _corrected(block: Block, res: AdjustmentResult, g_local: FloatArray,
               checks: list[ProfileCheck]) -> FloatArray | None:
    """The GNSS centres less the accepted motion offsets (None: nothing accepted)."""
    fixed = [(_profile_rows(block, c.profile), c.correction) for c in checks
             if c.correction is not None]
    if not fixed:
        return None
    xyz = block.gnss.xyz.copy()
    for rows, corr in fixed:
        xyz[rows] = res.frame.from_local(g_local[rows] - corr)
    return np.asarray(xyz, dtype=np.float64)


def _profile_rows(block: Block, p: int) -> IntArray:
    """GNSS rows of profile ``p`` in exposure order (photo order where times are unknown)."""
    rows = np.flatnonzero(block.photo_profile[block.gnss.photo] == p)
    t = block.photo_time[block.gnss.photo[rows]]
    key = np.where(np.isfinite(t), t, np.inf)
    return rows[np.lexsort((block.gnss.photo[rows], key))]


def _antenna_positions(block: Block, res: AdjustmentResult) -> FloatArray:
    """Antenna positions (g, 3) of the GNSS rows from the photo-only EO (local frame)."""
    photo = block.gnss.photo
    eo = res.state.eo[photo]
    lever = np.array([c.lever_arm for c in block.cameras], dtype=np.float64)
    lever = lever.reshape(-1, 3)[block.photo_camera[photo]]
    return eo[:, :3] + np.einsum("kij,kj->ki", rotation_matrix(eo[:, 3:]).reshape(-1, 3, 3),
                                 lever)


def _camera_system(block: Block, res: AdjustmentResult) -> tuple[sp.spmatrix, Any]:
    """S, the reduced camera system of the photo-only run (sparse, whole or its lower
    triangle), and its CHOLMOD factor: the run's own when its last S was undamped."""
    factor = camera_factor(res.normal)
    if factor is not None:
        return res.normal.factor.matrix, factor
    s = reduced_camera_system(linearized_observations(res.normal, block))
    return s, cholesky(s)


def _offset_covariance(block: Block, res: AdjustmentResult, rows: IntArray,
                       system: tuple[sp.spmatrix, Any]) -> SparseOffsets:
    """C = Sigma_G + s0^2 Q_XX of the offsets of GNSS ``rows``, never formed densely
    (:mod:`solver.reliability.gnss_covariance`); the lever arm's rotation is neglected (its
    attitude error moves the antenna by millimetres)."""
    cols = 6 * block.gnss.photo[rows][:, None] + np.arange(3)
    return SparseOffsets(system[0], system[1], max(res.sigma0, 1.0), cols,
                         block.gnss.sigma[rows])


def _snoop(d: FloatArray, c: OffsetCovariance, times: FloatArray, drift_ok: bool,
           w_critical: float = W_CRITICAL) -> tuple[SnoopModel, Found, KeptOffsets]:
    """:func:`_snooped` without the motion alternatives: the final model, what was found
    and C restricted to the centres kept."""
    model, found, kept, _ = _snooped(d, c, times, drift_ok, w_critical)
    return model, found, kept


def _snooped(d: FloatArray, c: OffsetCovariance, times: FloatArray, drift_ok: bool,
             w_critical: float = W_CRITICAL, motion: MotionColumns | None = None
             ) -> tuple[SnoopModel, Found, KeptOffsets, tuple[MotionTest, ...]]:
    """Data snooping from the shift-only model over five alternatives: a blunder (its
    centre is left out), a change of the shift (a shift from there on is added), a drift, a
    time offset and a lever arm of ``motion`` (added); the one with the largest
    |w| > ``w_critical`` is accepted, until none is left or the model would have 3 or fewer
    redundant observations. Returns the final model, what was found (kind, position,
    component, w), C restricted to the centres kept and the motion alternatives' tests."""
    model = SnoopModel(tuple(range(len(times))), (), False)
    found: Found = []
    kept = c.kept(np.ones(len(times), dtype=bool))
    first: list[tuple[FloatArray, list[tuple[str, int, int]]]] = []
    while 3 * len(model.kept) - model.parameters > 3:
        fit = gls_fit(d, kept, model, times, motion)
        w, what = w_tests(fit, kept, model, times, drift_ok, motion)
        first = first or [(w, what)]
        best = int(np.argmax(np.abs(w)))
        if not abs(w[best]) > w_critical:
            break
        kind, pos, comp = what[best]
        found.append((kind, pos, comp, float(w[best])))
        if kind == "gross":
            model = replace(model, kept=tuple(k for k in model.kept if k != pos))
            mask = np.zeros(len(times), dtype=bool)
            mask[list(model.kept)] = True
            kept = c.kept(mask)
        elif kind == "split":
            model = replace(model, steps=tuple(sorted((*model.steps, pos))))
        else:
            model = replace(model, drift=model.drift or kind == "drift",
                            latency=model.latency or kind == "latency",
                            lever=model.lever or kind == "lever")
    return model, found, kept, motion_tests(motion is not None and motion.velocity is not None,
                                          motion is not None and motion.lever is not None,
                                          first, found)


def _test(value: FloatArray, cov: FloatArray, critical: float) -> ModelTest:
    return ModelTest(value, np.sqrt(np.diag(cov)), critical)


def _neighbours(photos: IntArray, g: FloatArray, x: FloatArray, diag: FloatArray,
                nxt: FloatArray) -> tuple[NeighbourDifference, ...]:
    """The method's test of the distances between neighbouring centres: ``diag`` (k, 3, 3)
    and ``nxt`` (k-1, 3, 3) the blocks C[j, j] and C[j, j+1] of the offsets' covariance."""
    tests = []
    for k in range(len(photos) - 1):
        bx = x[k + 1] - x[k]
        u = bx / np.linalg.norm(bx)
        c_dd = diag[k] + diag[k + 1] - nxt[k] - nxt[k].T
        diff = float(np.linalg.norm(g[k + 1] - g[k]) - np.linalg.norm(bx))
        tests.append(NeighbourDifference((int(photos[k]), int(photos[k + 1])), diff,
                                         float(np.sqrt(u @ c_dd @ u))))
    return tuple(tests)


def _final_fits(flat: FloatArray, kept: KeptOffsets, model: SnoopModel, times: FloatArray,
                drift_ok: bool, critical: float, motion: MotionColumns | None = None
                ) -> tuple[GlsFit, ModelTest, ModelTest | None]:
    """The fit of the final model, its shift test and the drift test (of the model itself,
    or of the model with a drift added when snooping did not add one)."""
    chosen = gls_fit(flat, kept, model, times, motion)
    shift = _test(chosen.theta[:3], chosen.cov[:3, :3], critical)
    drift = None
    if model.drift:
        drift = _test(chosen.theta[3:6], chosen.cov[3:6, 3:6], critical)
    elif drift_ok and len(model.kept) >= MIN_DRIFT_CENTRES:
        with_drift = gls_fit(flat, kept, replace(model, drift=True), times, motion)
        drift = _test(with_drift.theta[3:6], with_drift.cov[3:6, 3:6], critical)
    return chosen, shift, drift


def _motion_columns(x: FloatArray, times: FloatArray, opk: FloatArray | None
                    ) -> MotionColumns | None:
    """The time offset's and lever arm's columns of a profile with exposure times (its
    antenna positions ``x``, attitudes ``opk``); None without times."""
    if opk is None or not (np.all(np.isfinite(times)) and np.ptp(times) > 0
                           and len(x) >= MIN_DRIFT_CENTRES):
        return None
    return MotionColumns(velocities(x, times).ravel(), lever_columns(opk))


def _motion_estimates(chosen: GlsFit, model: SnoopModel, motion: MotionColumns | None,
                      critical: float) -> tuple[ModelTest | None, ModelTest | None,
                                                FloatArray | None]:
    """The accepted time offset and lever arm tests, and their offsets (k, 3) per centre."""
    if motion is None or not (model.latency or model.lever):
        return None, None, None
    at = 3 + 3 * model.drift + 3 * len(model.steps)
    cols = np.hstack([v for _, v in motion.columns(model)])
    part = slice(at, at + cols.shape[1])
    correction = (cols @ chosen.theta[part]).reshape(-1, 3)
    latency = lever = None
    if model.latency:
        latency = _test(chosen.theta[at : at + 1], chosen.cov[at : at + 1, at : at + 1],
                        critical)
        at += 1
    if model.lever:
        lever = _test(chosen.theta[at : at + 3], chosen.cov[at : at + 3, at : at + 3],
                      critical)
    return latency, lever, np.asarray(correction, dtype=np.float64)


def _check_profile(block: Block, p: int, rows: IntArray, g: FloatArray, x: FloatArray,
                   c: OffsetCovariance, critical: float, w_critical: float,
                   neighbour_critical: float, opk: FloatArray | None = None) -> ProfileCheck:
    photos = block.gnss.photo[rows]
    times = block.photo_time[photos]
    d = g - x
    flat = d.ravel()
    drift_ok = bool(np.all(np.isfinite(times)) and np.ptp(times) > 0
                    and len(rows) >= MIN_DRIFT_CENTRES)
    motion = _motion_columns(x, times, opk)
    model, found, kept, tests = _snooped(flat, c, times, drift_ok, w_critical, motion)
    chosen, shift, drift = _final_fits(flat, kept, model, times, drift_ok, critical, motion)
    latency, lever, correction = _motion_estimates(chosen, model, motion, critical)
    recommended: ProfileModel = ("shift+drift" if model.drift or (drift and drift.significant)
                                 else "shift" if shift.significant or model.steps else "none")
    first = 6 if model.drift else 3
    diag, nxt = c.bands()
    vectors = vector_neighbours(photos, d, diag, nxt, neighbour_critical)
    gross = tuple(GrossError(int(photos[pos]), comp, w, d[pos].copy())
                  for kind, pos, comp, w in found if kind == "gross")
    splits = tuple(Split(int(photos[pos]), comp, w,
                         chosen.theta[first + 3 * k : first + 3 * k + 3],
                         np.sqrt(np.diag(chosen.cov))[first + 3 * k : first + 3 * k + 3])
                   for kind, pos, comp, w in found if kind == "split"
                   for k in [model.steps.index(pos)])
    name = block.profiles[p].name
    jumps = [(chosen.theta[first + 3 * k : first + 3 * k + 3],
              chosen.cov[first + 3 * k : first + 3 * k + 3, first + 3 * k : first + 3 * k + 3])
             for k in range(len(model.steps))]
    alt = alternating(name, list(model.steps), jumps, photos, directions(x, times),
                      tests or _untested(), w_critical)
    return ProfileCheck(
        p, name, block.profiles[p].model, photos, d, shift, drift, gross,
        splits, _neighbours(photos, g, x, diag, nxt),
        chosen.omega / chosen.redundancy if chosen.redundancy > 0 else None, recommended,
        vectors, classify(vectors), latency, lever, tests, alt,
        chosen_model(recommended, model.latency, model.lever),
        reason(len(model.steps), model.drift, found, shift, drift, latency, lever,
               w_critical), correction)


def _untested() -> tuple[MotionTest, ...]:
    return (MotionTest("latency", None, -1, None), MotionTest("lever", None, -1, None))
