"""Bundle block adjustment: damped Gauss-Newton with the object points eliminated.

Each iteration linearizes the model at the current estimate (:mod:`solver.model`),
reduces the normal equations to the camera system by the Schur complement of the 3x3 point
blocks (:mod:`solver.normal`, :mod:`solver.schur`), factors it with CHOLMOD (one symbolic
analysis for the whole adjustment, :mod:`solver.factor`), solves and back-substitutes the
point corrections.

Damping (Levenberg-Marquardt): the first trial of an iteration is the plain Gauss-Newton
step (lambda = 0, or the previous lambda / 10). If it increases the cost v^T P v, lambda
becomes max(10 lambda, 1e-4) (the diagonals of U and V multiplied by 1 + lambda) and the
step is recomputed from the same linearization, up to 12 times.

Convergence: the iteration stops when the largest correction, in units of its conditional
standard deviation, max_i |dx_i| sqrt(N_ii), is below ``config.tolerance`` (default 1e-3),
or when the cost changes by less than 1e-14 relative while the correction no longer
shrinks (at least halving), i.e. the iteration has reached the rounding-noise floor.
Otherwise it stops after ``config.max_iterations`` (the result says ``converged=False``).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from solver.apmodel import AdditionalParameterModel
from solver.block import Block, FloatArray
from solver.config import AdjustmentConfig
from solver.datum import (
    check_additional_parameters,
    check_datum,
    minimal_constraints,
    to_inner_constraints,
)
from solver.errors import NotConvergedError
from solver.factor import CameraSystemFactor
from solver.finish import build_result
from solver.model import State, wrap_angle
from solver.normal import Linearization, ReducedSystemBuilder
from solver.prepare import Prepared, prepare
from solver.result import AdjustmentResult, IterationRecord, NormalSystem
from solver.schur import Reduction, back_substitute, reduce

MAX_TRIALS = 12


@dataclass
class _Clock:
    phases: dict[str, float] = field(default_factory=lambda: dict.fromkeys(
        ("setup", "jacobian", "schur", "factorization", "back_substitution", "residuals"), 0.0))
    start: float = field(default_factory=time.perf_counter)

    def add(self, phase: str, since: float) -> float:
        now = time.perf_counter()
        self.phases[phase] += now - since
        return now


@dataclass
class _Step:
    state: State
    cost: float
    reduction: Reduction
    normalized: float
    norm: float
    damping: float
    trials: int


def adjust(block: Block, config: AdjustmentConfig | None = None,
           ap_models: tuple[AdditionalParameterModel | None, ...] | None = None,
           on_iteration: Callable[[IterationRecord], None] | None = None,
           initial_globals: FloatArray | None = None,
           ) -> AdjustmentResult:
    """Adjust ``block``; ``ap_models`` (one per camera) overrides the configured
    self-calibration models; ``on_iteration`` is called with each iteration's record (for
    progress displays); ``initial_globals`` starts the global parameters (local frame, the
    order of the layout) from a previous adjustment of the same block and configuration.
    Raises :class:`solver.errors.SolverError` subclasses."""
    cfg = config or AdjustmentConfig()
    clock = _Clock()
    prep = prepare(block, cfg, ap_models)
    if initial_globals is not None and initial_globals.shape == prep.state.globals_.shape:
        prep.state.globals_ = np.array(initial_globals, dtype=np.float64)
    check_datum(block, prep.layout, prep.obs, prep.state.xyz, cfg.free_network)
    check_additional_parameters(block, prep.obs, prep.ap_models)
    if cfg.free_network:
        minimal_constraints(prep.layout, prep.state)
    builder = ReducedSystemBuilder(prep.layout, prep.obs)
    redundancy = _redundancy(prep)
    t = clock.add("setup", clock.start)
    state, lin = prep.state, builder.linearize(prep.state)
    t = clock.add("jacobian", t)
    factor = CameraSystemFactor(builder.pattern.matrix(lin.u_data),
                                lambda c: prep.layout.camera_side_name(c, block.photo_ids))
    clock.add("setup", t)
    history: list[IterationRecord] = []
    converged, damping, previous = False, 0.0, float("inf")
    for it in range(1, cfg.max_iterations + 1):
        step = _iterate(builder, factor, lin, state, damping, clock, first=it == 1)
        history.append(IterationRecord(it, step.cost, _sigma0(step.cost, redundancy),
                                       step.normalized, step.norm, step.damping, step.trials))
        if on_iteration is not None:
            on_iteration(history[-1])
        state = step.state
        stalled = (abs(lin.cost - step.cost) <= 1e-14 * lin.cost
                   and step.normalized > 0.5 * previous)
        previous = step.normalized
        if step.normalized < cfg.tolerance or stalled:
            converged = True
            break
        damping = step.damping / 10 if step.damping > 1e-6 else 0.0
        t = time.perf_counter()
        lin = builder.linearize(state)
        clock.add("jacobian", t)
    if cfg.free_network:
        state = to_inner_constraints(state, prep.state.xyz, prep.layout.point_active)
    final = state

    def normal() -> NormalSystem:
        final_lin = builder.linearize(final)
        red = reduce(builder, final_lin, 0.0)
        factor.factorize(builder.pattern.matrix(red.s_data))
        return NormalSystem(prep.layout, prep.obs, builder, final_lin, red, factor)

    return build_result(block, prep, builder, state, normal, history, converged, redundancy,
                        clock.phases, time.perf_counter() - clock.start)


def _redundancy(prep: Prepared) -> int:
    o = prep.obs
    n = 2 * len(o.image.photo) + len(o.control.point) + 3 * len(o.gnss.photo)
    n += 3 * len(o.imu.photo)
    # A free network holds 7 centre coordinates fixed: they are the datum, not unknowns.
    return n - prep.layout.n_unknowns


def _sigma0(cost: float, redundancy: int) -> float:
    return float(np.sqrt(cost / redundancy)) if redundancy > 0 else float("nan")


def _iterate(builder: ReducedSystemBuilder, factor: CameraSystemFactor, lin: Linearization,
             state: State, damping: float, clock: _Clock, first: bool) -> _Step:
    """One accepted step from ``lin`` (damping raised until the cost does not increase)."""
    for trial in range(1, MAX_TRIALS + 1):
        t = time.perf_counter()
        red = reduce(builder, lin, damping)
        t = clock.add("schur", t)
        factor.factorize(builder.pattern.matrix(red.s_data), check_pivots=first and trial == 1)
        t = clock.add("factorization", t)
        dc = factor.solve(red.rhs)
        dp = back_substitute(builder, lin, red, dc)
        t = clock.add("back_substitution", t)
        trial_state = _apply(builder, state, dc, dp)
        cost = builder.cost(trial_state)
        clock.add("residuals", t)
        normalized, norm = _step_size(builder, lin, dc, dp)
        if np.isfinite(cost) and (cost <= lin.cost * (1 + 1e-12) or normalized < 1e-9):
            return _Step(trial_state, cost, red, normalized, norm, damping, trial)
        damping = max(10 * damping, 1e-4)
    raise NotConvergedError(
        f"the cost did not decrease after {MAX_TRIALS} damped trials (lambda = {damping:g}); "
        "the approximate values are probably too far from the solution")


def _apply(builder: ReducedSystemBuilder, s: State, dc: FloatArray, dp: FloatArray) -> State:
    lay = builder.layout
    dc = np.where(builder.colmap >= 0, dc, 0.0)
    eo = s.eo + dc[: 6 * lay.n_photos].reshape(-1, 6)
    eo[:, 3:] = wrap_angle(eo[:, 3:])
    return State(eo, s.xyz + dp, s.globals_ + dc[6 * lay.n_photos :])


def _step_size(builder: ReducedSystemBuilder, lin: Linearization, dc: FloatArray,
               dp: FloatArray) -> tuple[float, float]:
    free = builder.colmap >= 0
    cam = np.abs(dc[free]) * np.sqrt(np.maximum(lin.u_diagonal[free], 0.0))
    idx = np.arange(3)
    pts = np.abs(dp) * np.sqrt(np.maximum(lin.v_point[:, idx, idx], 0.0))
    largest = max(float(cam.max(initial=0.0)), float(pts.max(initial=0.0)))
    return largest, float(np.sqrt((dc[free] ** 2).sum() + (dp**2).sum()))
