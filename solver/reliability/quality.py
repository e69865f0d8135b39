"""The full QC run of a block: data snooping and VCE in one sequence of warm re-adjustments.

Every *round* is one adjustment (warm-started from the previous solution, the set-up and
the symbolic factorization reused: :class:`solver.adjustment.adjust.Readjustment`) and one
reliability
analysis (r_i, w_i of every row); from that one analysis the round both

- re-weights: the variance factor s_k^2 = v_k^T P_k v_k / r_k of every group k (the
  method's rule 5), over the rows that pass the test (the measurements about to be
  rejected are left out, so that a gross error does not inflate its group's sigma and
  hide itself), multiplies the group's sigma by s_k; in round 1, with snooping, the robust
  estimate 1.4826 median |w_i| per group instead;
- rejects: the measurements (units: both coordinates of an image point, the three of a
  GNSS centre, ...) above the critical value, from the largest down, several per round
  when they share no photo and no point (``multiple=True``, :func:`solver.reliability.snooping.
  pick_rejections`), else the worst one. While the variance factors are not yet near 1
  the statistic is the test on the a-posteriori sigma of the row's group, |w_i| / s_k,
  so that sigmas 2-3x too optimistic do not make thousands of rows fail; once every
  estimated |s_k - 1| <= ``threshold`` it is Baarda's w_i itself (or Pope's tau_i with
  ``tau=True``).

With ``selection`` the rounds also choose the self-calibration and drift parameters by
significance (:mod:`solver.reliability.selection`): a round that removes parameters rejects
nothing (an extra parameter can fake a gross error, or hide one), and the held parameters
keep their start values from the next adjustment on.

The run ends at the first round that rejects nothing with the variance components within
``threshold`` (VCE converged) and the parameter set stable: that round's adjustment is the
final one, and its r_i, w_i, MDB_i, external reliability, group statistics and verified
sigmas form the result.
At most ``max_rounds`` rounds are run; a run that reaches the bound says so
(``converged`` False and a warning). A clean block whose sigmas are right costs one
adjustment and one analysis.

Before the rounds, the first adjustment is checked for global parameters that cannot be
separated (:mod:`solver.adjustment.separability`: |rho| above
``weak_geometry.max_correlation``, e.g. the principal distance and a GNSS height shift on a
flat nadir block): the weaker of each such pair is held fixed at its start value, with a
warning naming both and the correlation, and the block is adjusted again (at most
``MAX_HOLD_ROUNDS`` times). A first adjustment that still does not converge raises
:class:`solver.errors.NotConvergedError`: rounds of VCE and snooping on it would mean
nothing.

Groups: the block's groups, control split into horizontal (X, Y) and height (Z) variance
components. A rejected measurement takes no part in the following adjustments (weight 0,
a native mask; its residual is still computed and reported), nor in any statistic.
"""

from __future__ import annotations

import time
import warnings as pywarnings
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from solver.adjustment.adjust import Readjustment
from solver.adjustment.precision import ParameterTest, parameter_tests
from solver.adjustment.prepare import SolverWarning
from solver.adjustment.result import AdjustmentResult, IterationRecord
from solver.adjustment.separability import global_correlations, inseparable_pairs, to_hold
from solver.block import Block
from solver.config import AdjustmentConfig
from solver.errors import NotConvergedError
from solver.reliability.linearized import (
    camera_factor,
    linearized_observations,
    split_control_groups,
    split_gnss_by_profile,
)
from solver.reliability.redundancy import (
    BoolArray,
    Cofactors,
    FloatArray,
    IntArray,
    LinearizedObservations,
)
from solver.reliability.result import DEFAULT_SETTINGS, ReliabilityResult, TestSettings, analyze
from solver.reliability.selection import (
    SELECTABLE,
    ParameterSelection,
    SelectionSettings,
    profile_models_by_length,
)
from solver.reliability.snooping import (
    SnoopingResult,
    SnoopingRound,
    orphaned_rows,
    pick_rejections,
    snooping_statistic,
)
from solver.reliability.vce import (
    VceIteration,
    VceResult,
    robust_scale,
    variance_factors,
    verified_sigmas,
)

MAX_HOLD_ROUNDS = 3
Progress = Callable[[dict[str, Any]], None]
"""Receives what the QC run is doing: stage, round, adjustment, iteration, sigma0."""


def scaled_block(block: Block, obs: LinearizedObservations, row_scale: FloatArray) -> Block:
    """``block`` with the sigma of each row's observation component times ``row_scale``."""
    arrays = {"image": block.image.sigma.copy(), "control": block.control.sigma.copy(),
              "gnss": block.gnss.sigma.copy(), "imu": block.imu.sigma.copy()}
    kind = obs.kind
    for code, name in enumerate(("image", "control", "gnss", "imu")):
        sel = kind == code
        arrays[name][obs.source_row[sel], obs.component[sel]] *= row_scale[sel]
    return replace(
        block,
        image=replace(block.image, sigma=arrays["image"]),
        control=replace(block.control, sigma=arrays["control"]),
        gnss=replace(block.gnss, sigma=arrays["gnss"]),
        imu=replace(block.imu, sigma=arrays["imu"]),
    )


class BlockAdjuster:
    """Re-adjusts a block with per-group sigma factors and rejected rows (the callback of
    :mod:`solver.reliability.vce` and :mod:`solver.reliability.snooping`): warm starts from the
    previous solution, one set-up and symbolic factorization for all
    (:class:`solver.adjustment.adjust.Readjustment`)."""

    def __init__(self, block: Block, config: AdjustmentConfig | None = None,
                 split_control: bool = True, split_gnss_profiles: bool = False,
                 progress: Progress | None = None, selecting: bool = False) -> None:
        self.block = block
        self.selecting = selecting
        """Holds of selectable parameters are the selection's to report, not warnings."""
        self.progress = progress
        self.stage: dict[str, Any] = {"stage": "adjustment"}
        self.config = config or AdjustmentConfig()
        self.split = split_control
        self.split_gnss = split_gnss_profiles
        self.calls = 0
        self.seconds = 0.0
        self.iterations: list[int] = []
        self.notes: list[str] = []
        self.separated: dict[str, str] = {}
        """The parameters held because they cannot be separated, and why."""
        t = time.perf_counter()
        self.run = Readjustment(block, self.config)
        self.last = self.run.adjust(on_iteration=self._report, predict=True)
        self._separate()
        if not self.last.converged:
            raise NotConvergedError(
                f"block {block.name}: the adjustment did not converge: "
                + "; ".join(w for w in self.last.warnings if w.startswith("not converged")))
        self.rows = self._rows(self.last, block)
        self.seconds += time.perf_counter() - t
        self.iterations.append(self.last.iterations)

    def _separate(self) -> None:
        """Hold the weaker parameter of every inseparable pair fixed and adjust again."""
        limit = self.config.weak_geometry.max_correlation
        for _ in range(MAX_HOLD_ROUNDS):
            if not self.last.global_names:
                return
            pairs = inseparable_pairs(global_correlations(self.last.normal), limit)
            hold = to_hold(pairs)
            for p in pairs:
                if p.weaker in hold:
                    note = (p.describe(limit) + f": {p.weaker} held fixed at its start "
                            "value, the block adjusted again")
                    other = p.second if p.weaker == p.first else p.first
                    self.separated[p.weaker] = (f"inseparable from {other} (rho "
                                                f"{p.correlation:+.3f})")
                elif p.weaker is None:
                    note = p.describe(limit) + ": GNSS shifts are not held fixed"
                else:
                    continue  # separated by holding a parameter of a stronger pair
                listed = self.selecting and (p.weaker or "").startswith(SELECTABLE)
                if note in self.notes or (listed and p.weaker in self.separated):
                    continue
                self.notes.append(note)
                pywarnings.warn(note, SolverWarning, stacklevel=2)
            if not hold:
                return
            wg = self.config.weak_geometry
            self.config = replace(self.config, weak_geometry=replace(
                wg, fixed_parameters=(*wg.fixed_parameters, *hold)))
            self.iterations.append(self.last.iterations)
            self.calls += 1
            del self.last
            self.run = Readjustment(self.block, self.config)
            self.last = self.run.adjust(on_iteration=self._report, predict=True)

    def hold(self, names: tuple[str, ...]) -> None:
        """Hold ``names`` at their start values in the adjustments that follow."""
        self.run.hold(names)
        self.config = self.run.config

    @property
    def free_globals(self) -> np.ndarray:
        """Which global parameters are estimated (not held)."""
        lay = self.run.prep.layout
        return ~lay.camera_fixed[6 * lay.n_photos:]

    def take_rows(self) -> LinearizedObservations:
        """The first adjustment's rows; the adjuster keeps only what it needs of them (the
        groups, sigmas and source rows, not the Jacobians)."""
        rows = self.rows
        n = rows.n_rows  # new empty arrays: views would keep the Jacobians alive
        self.rows = replace(rows, cols=np.zeros((n, 0), np.int64), jac=np.zeros((n, 0)),
                            jac_point=np.zeros((n, 0)), residual=None)
        return rows

    def _rows(self, res: AdjustmentResult, block: Block) -> LinearizedObservations:
        obs = linearized_observations(res.normal, block)
        if self.split_gnss:
            obs = split_gnss_by_profile(obs, block.photo_profile,
                                        tuple(p.name for p in block.profiles))
        return split_control_groups(obs) if self.split else obs

    def _report(self, record: IterationRecord) -> None:
        if self.progress is not None:
            self.progress({**self.stage, "adjustment": self.calls + 1,
                           "iteration": record.iteration, "sigma0": record.sigma0})

    @property
    def n_groups(self) -> int:
        return len(self.rows.groups)

    def __call__(self, scale: FloatArray, active: BoolArray | None
                 ) -> tuple[LinearizedObservations, Any | None]:
        """Adjust with the sigmas of group k times ``scale[k]`` and only the ``active``
        rows (None or empty: all), from the previous solution."""
        n = self.rows.n_rows
        act = np.ones(n, bool) if active is None or active.size == 0 else active
        row_scale = np.asarray(scale, dtype=np.float64)[self.rows.group]
        blk = scaled_block(self.block, self.rows, row_scale)
        t = time.perf_counter()
        start = self.last.state
        del self.last  # its normal system is not needed any more: free it before adjusting
        self.calls += 1
        self.last = self.run.adjust(np.where(act, row_scale**-2, 0.0), start=start,
                                    on_iteration=self._report, block=blk)
        obs = self._rows(self.last, blk)
        factor = camera_factor(self.last.normal)
        self.last.drop_normal()  # the rows have all of it that the QC run needs
        self.seconds += time.perf_counter() - t
        self.iterations.append(self.last.iterations)
        if not np.array_equal(obs.source_row, self.rows.source_row):
            raise RuntimeError("the re-adjustment changed the set of observations")
        obs = replace(obs, sigma=self.rows.sigma * row_scale, active=act)
        return obs, factor


@dataclass(frozen=True, eq=False)
class QualityControlResult:
    """The outcome of :func:`quality_control`: the final ``adjustment`` and its
    ``reliability`` (with ``rejected_round`` and the verified sigmas), the final
    ``observations`` rows, the group ``scale`` factors (verified sigma = a-priori sigma x
    scale), the VCE and snooping histories (one :class:`solver.reliability.vce.VceResult` and, with
    snooping, one :class:`solver.reliability.snooping.SnoopingResult` over all rounds), the number
    of
    adjustments and timings [s]; ``parameters`` the significance tests and high
    correlations of the global parameters (self-calibration, shift/drift, lever arm,
    boresight; :mod:`solver.adjustment.precision`); ``rounds`` the rounds run, ``converged`` False
    when ``max_rounds`` stopped the run before it was done."""

    adjustment: AdjustmentResult
    reliability: ReliabilityResult
    observations: LinearizedObservations
    scale: FloatArray
    sigma_verified: FloatArray
    vce: tuple[VceResult, ...]
    snooping: tuple[SnoopingResult, ...]
    rejected_round: IntArray
    adjustments: int
    timings: dict[str, float]
    parameters: ParameterTest | None = None
    rounds: int = 0
    converged: bool = True
    warnings: tuple[str, ...] = ()
    selection: ParameterSelection | None = None


@dataclass
class _Run:
    """The state of a QC run between rounds."""

    obs: LinearizedObservations
    factor: Any | None
    active: BoolArray
    scale: FloatArray
    rounds_of: IntArray
    estimated: BoolArray
    rejection_w: FloatArray
    first_rk: FloatArray | None = None
    vce_ok: bool = False
    history: list[VceIteration] = field(default_factory=list)
    snoop_rounds: list[SnoopingRound] = field(default_factory=list)


@dataclass(frozen=True)
class _Decision:
    """What one round's analysis says: the rows to reject, the next scale, and whether
    the variance components are within the threshold."""

    reject: IntArray
    test_values: FloatArray
    next_scale: FloatArray
    vce_ok: bool
    statistic: float
    critical: float


def _decide(run: _Run, result: ReliabilityResult, rnd: int, snooping: bool, multiple: bool,
            tau: bool, threshold: float, min_redundancy: float) -> _Decision:
    obs = run.obs
    values, crit = snooping_statistic(result, tau)
    values = np.where(run.active, values, np.nan)
    suspect = np.zeros(obs.n_rows, bool)
    if snooping:
        suspect = np.isin(obs.unit, obs.unit[np.nan_to_num(values, nan=0.0) > crit])
    s2, rk = variance_factors(replace(obs, active=obs.active & ~suspect),
                              result.observations.redundancy)
    run.history.append(VceIteration(rnd, run.scale.copy(), s2, rk, result.precision.sigma0))
    run.first_rk = rk if run.first_rk is None else run.first_rk
    run.estimated &= (rk >= min_redundancy) & (rk >= 0.5 * run.first_rk)
    s = np.sqrt(s2)
    passed = ~run.estimated | ~np.isfinite(s) | (np.abs(s - 1.0) <= threshold)
    robust = rnd == 1 and snooping
    factor = robust_scale(obs, result) if robust else np.where(passed, 1.0, s)
    factor = np.where(np.isfinite(factor) & (factor > 0), factor, 1.0)
    # the robust start is applied even without VCE (threshold inf): the w-tests need it
    run.vce_ok = bool(np.all(passed)) and (not robust or bool(np.all(
        np.abs(factor - 1.0) <= min(threshold, 0.05))))
    reject = np.zeros(0, np.int64)
    stat = 0.0
    signed = result.observations.tau_test if tau else result.observations.w_test
    if snooping:
        if not run.vce_ok and not tau:
            values = values / factor[obs.group]  # the test on the a-posteriori sigma
            signed = signed / factor[obs.group]
        reject = pick_rejections(obs, values, crit, multiple)
        stat = float(np.nanmax(values[reject])) if reject.size else 0.0
    return _Decision(reject, signed, run.scale * factor, run.vce_ok, stat, crit)


def _reject(run: _Run, d: _Decision, rnd: int) -> None:
    run.active[d.reject] = False
    dropped = orphaned_rows(run.obs, run.active)
    run.active[dropped] = False
    run.rounds_of[d.reject] = rnd
    run.rounds_of[dropped] = rnd
    run.rejection_w[d.reject] = d.test_values[d.reject]
    run.rejection_w[dropped] = d.test_values[dropped]
    run.snoop_rounds.append(SnoopingRound(rnd, d.reject, d.statistic, d.critical, dropped))


def quality_control(
    block: Block,
    config: AdjustmentConfig | None = None,
    settings: TestSettings = DEFAULT_SETTINGS,
    threshold: float = 0.05,
    snooping: bool = True,
    multiple: bool = False,
    tau: bool = False,
    external: str | bool = "local",
    max_rounds: int = 40,
    split_gnss_profiles: bool = False,
    progress: Progress | None = None,
    min_redundancy: float = 5.0,
    selection: SelectionSettings | None = None,
) -> QualityControlResult:
    """Data snooping + VCE + final reliability of ``block`` (see the module docstring);
    ``threshold`` the VCE bound on |s_k - 1| (inf: no VCE); ``split_gnss_profiles``: one
    GNSS variance component per profile; ``progress`` is called with the stage (adjustment,
    snooping, vce, reliability), round, adjustment, iteration and sigma0; groups with
    fewer than ``min_redundancy`` redundant observations keep their sigma
    (:mod:`solver.reliability.vce`); ``selection``: keep only the significant
    self-calibration and drift parameters (:mod:`solver.reliability.selection`), the
    profiles' drift by their length."""
    t0 = time.perf_counter()
    chooser = None
    if selection is not None:
        config, lines = profile_models_by_length(block, config or AdjustmentConfig(), selection)
        chooser = ParameterSelection(selection, profiles=lines)
    adj = BlockAdjuster(block, config, split_gnss_profiles=split_gnss_profiles,
                        progress=progress, selecting=chooser is not None)
    if chooser is not None:
        chooser.held_inseparable(adj.separated)
    n, k = adj.rows.n_rows, adj.n_groups
    run = _Run(adj.take_rows(), camera_factor(adj.last.normal), np.ones(n, bool), np.ones(k),
               np.full(n, -1, np.int64), np.ones(k, bool), np.full(n, np.nan))
    adj.last.drop_normal()
    analysis = 0.0
    converged = False
    for rnd in range(1, max_rounds + 1):
        t = time.perf_counter()
        result, cof = analyze(run.obs, run.factor, settings, rejected_round=run.rounds_of)
        d = _decide(run, result, rnd, snooping, multiple, tau, threshold, min_redundancy)
        held = () if chooser is None else _select(chooser, adj, cof, result, rnd, snooping)
        analysis += time.perf_counter() - t
        stable = chooser is None or (chooser.tested and not held)
        if not stable:  # rejections wait for the parameter set: an extra AP can fake one
            d = replace(d, reject=np.zeros(0, np.int64), statistic=0.0)
        if d.reject.size == 0 and d.vce_ok and stable:
            converged = True
            break
        if d.reject.size:
            _reject(run, d, rnd)
        if held:
            adj.hold(held)
        run.scale = d.next_scale
        adj.stage = {"stage": "snooping" if d.reject.size else "vce" if not held else
                     "selection", "round": rnd + 1,
                     "rejected": len(np.unique(run.obs.unit[run.rounds_of >= 0]))}
        del result, cof  # this round's analysis: freed before the re-adjustment
        run.obs, run.factor = None, None  # type: ignore[assignment]
        run.obs, run.factor = adj(run.scale, run.active)
    rounds = len(run.history)
    warnings: tuple[str, ...] = tuple(adj.notes)
    if not converged:
        warnings += (f"the QC run stopped after {max_rounds} round(s) with rejections, "
                     "variance components or the parameter selection still pending",)
        _, cof = analyze(run.obs, run.factor, settings, rejected_round=run.rounds_of)
    out = _finish(adj, run, cof, settings, external, snooping, multiple, tau, threshold,
                  converged, rounds, warnings, progress, {"t0": t0, "analysis": analysis})
    return out if chooser is None else replace(out, selection=chooser)


def _select(chooser: ParameterSelection, adj: BlockAdjuster, cof: Cofactors,
            result: ReliabilityResult, rnd: int, snooping: bool) -> tuple[str, ...]:
    """The parameters this round's analysis removes (:mod:`solver.reliability.selection`);
    significance is tested once the robust start has re-scaled the groups."""
    res = adj.last
    return chooser.step(res.global_names, adj.free_globals, res.state.globals_, cof,
                        result.precision.sigma0, 6 * len(res.photo_ids), rnd,
                        test_significance=rnd > 1 or not snooping)


def _finish(adj: BlockAdjuster, run: _Run, cof: Cofactors, settings: TestSettings,
            external: str | bool, snooping: bool, multiple: bool, tau: bool,
            threshold: float, converged: bool, rounds: int, warnings: tuple[str, ...],
            progress: Progress | None, clock: dict[str, float]) -> QualityControlResult:
    """The final reliability (external, verified sigmas) and the result."""
    t1 = time.perf_counter()
    if progress is not None:
        progress({"stage": "reliability", "round": rounds})
    obs = run.obs
    verified = verified_sigmas(obs)
    result, final_cof = analyze(obs, run.factor, settings, rejected_round=run.rounds_of,
                                verified=verified, external=external, precomputed=cof,
                                rejection_w=run.rejection_w.copy())
    t2 = time.perf_counter()
    vce = VceResult(run.vce_ok, threshold, run.scale, verified, tuple(run.history), obs,
                    run.factor, result, final_cof, run.estimated.copy())
    snoops = (SnoopingResult(run.rounds_of, tuple(run.snoop_rounds), obs, run.factor, result,
                             multiple, tau, final_cof),) if snooping else ()
    timings = {"total": t2 - clock["t0"], "adjustments": adj.seconds,
               "analysis": clock["analysis"], "final_reliability": t2 - t1,
               "iterations": float(sum(adj.iterations)), "rounds": float(rounds)}
    final = adj.last if not warnings else replace(adj.last,
                                                  warnings=adj.last.warnings + warnings)
    return QualityControlResult(final, result, obs, run.scale, verified, (vce,), snoops,
                                run.rounds_of, adj.calls + 1, timings,
                                _global_tests(final, final_cof, result.precision.sigma0,
                                              adj.free_globals),
                                rounds, converged, warnings)


def _global_tests(res: AdjustmentResult, cof: Any, sigma0: float,
                  free: np.ndarray) -> ParameterTest | None:
    """Significance and correlations of the global parameters of the final adjustment;
    a parameter held fixed (not ``free``) has no sigma, t or correlations."""
    n_eo = 6 * len(res.photo_ids)
    if not res.global_names:
        return None
    columns = np.arange(n_eo, n_eo + len(res.global_names))
    values = res.state.globals_
    if free.all():
        return parameter_tests(cof, columns, values, sigma0)
    k = np.flatnonzero(free)  # only these: a held column would cost a solve for nothing
    sub = parameter_tests(cof, columns[k], values[k], sigma0)
    sigma, t = np.full(len(columns), np.nan), np.full(len(columns), np.nan)
    sigma[k], t[k] = sub.sigma, sub.t
    significant = np.zeros(len(columns), dtype=bool)
    significant[k] = sub.significant
    rho = np.full((len(columns), len(columns)), np.nan)
    rho[np.ix_(k, k)] = sub.correlation
    high = tuple((int(k[i]), int(k[j])) for i, j in sub.high)
    return ParameterTest(columns, np.asarray(values, dtype=np.float64), sigma, t,
                         significant, rho, high)
