"""Bundle block adjustment: damped Gauss-Newton with the object points eliminated.

Each iteration linearizes the model at the current estimate (:mod:`solver.adjustment.model`),
reduces the normal equations to the camera system by the Schur complement of the 3x3 point
blocks (:mod:`solver.normals.normal`, :mod:`solver.normals.schur`), factors it with CHOLMOD
(one symbolic analysis for the whole adjustment, :mod:`solver.normals.factor`), solves and
back-substitutes the point corrections.

Damping (Levenberg-Marquardt): the first trial of an iteration is the plain Gauss-Newton
step (lambda = 0, or the previous lambda / 10). If it increases the cost v^T P v, lambda
becomes max(10 lambda, 1e-4) (the diagonals of U and V multiplied by 1 + lambda) and the
step is recomputed from the same linearization, up to 12 times.

Convergence: the iteration stops when the largest correction, in units of its conditional
standard deviation, max_i |dx_i| sqrt(N_ii), is below ``config.tolerance`` (default 1e-3),
or when the cost changes by less than 1e-14 relative while the correction no longer
shrinks (at least halving), i.e. the iteration has reached the rounding-noise floor.
Otherwise it stops after ``config.max_iterations`` (the result says ``converged=False``
and carries a warning saying so).

Weak points found while iterating (first adjustment of a :class:`Readjustment` only): a point
whose 3x3 normal block V is ill-conditioned (condition number above
``POINT_CONDITION_LIMIT``, when the factorization fails) or whose correction exceeds
``POINT_STEP_LIMIT`` times its distance to the nearest of its projection centres is left
out (with a warning naming it and its photos, :mod:`solver.adjustment.prepare`) and the
adjustment starts again without it. Parameters the observations still do not determine raise
:class:`solver.errors.UndeterminableParameterError` naming the photo and the parameter.

A re-adjustment that starts warm (:class:`Readjustment` with the previous solution as
``start``: the same block with other weights, as in the rounds of a QC run; or any
adjustment asked to ``predict``, as the first one of a QC run) also stops when
the *next* correction, predicted from the contraction of the last two undamped ones as
dx_k^2 / dx_(k-1) (Gauss-Newton from a close start converges at least linearly with that
ratio), is below the tolerance: the solution is then within the tolerance of its sigma
without paying for the iteration that would show it. Its normal system (for r_i and the
factor of the reduced camera system) is then that of its last, undamped iteration, with
the residuals at the solution: the Jacobian is taken a converged correction (a fraction of
a standard deviation) away from the solution, which changes r_i by far less than their
rounding, and saves a linearization and a factorization per re-adjustment.
"""

from __future__ import annotations

import copy
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from functools import partial

import numpy as np

from solver.adjustment.apmodel import AdditionalParameterModel
from solver.adjustment.datum import (
    check_additional_parameters,
    check_datum,
    minimal_constraints,
    to_inner_constraints,
)
from solver.adjustment.finish import build_result
from solver.adjustment.model import (
    State,
    control_residuals,
    gnss_residuals,
    image_residuals,
    imu_residuals,
    wrap_angle,
)
from solver.adjustment.params import EO_NAMES, BoolArray, ParameterLayout
from solver.adjustment.prepare import Prepared, prepare
from solver.adjustment.result import AdjustmentResult, IterationRecord, NormalSystem
from solver.block import Block, FloatArray
from solver.config import AdjustmentConfig
from solver.errors import NotConvergedError, UndeterminableParameterError
from solver.normals.factor import CameraSystemFactor
from solver.normals.normal import Linearization, Observations, ReducedSystemBuilder
from solver.normals.schur import Reduction, back_substitute, reduce

MAX_TRIALS = 12
POINT_CONDITION_LIMIT = 1e8
"""A point whose normal block V has a larger condition number is weak (two rays meeting at
less than about 0.01 deg)."""
POINT_STEP_LIMIT = 0.5
"""A point correction above this fraction of the point's distance to its nearest projection
centre means its linearization is meaningless (a bad start on a weak intersection)."""
MAX_RESTARTS = 3


class _WeakPoints(Exception):
    """Points found weak while iterating (indices into the block's points)."""

    def __init__(self, points: np.ndarray) -> None:
        super().__init__(f"{len(points)} weak point(s)")
        self.points = points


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
    run = Readjustment(block, config, ap_models)
    start = None
    if initial_globals is not None and initial_globals.shape == run.prep.state.globals_.shape:
        st = run.prep.state
        start = State(st.eo, st.xyz, np.array(initial_globals, dtype=np.float64))
    return run.adjust(start=start, on_iteration=on_iteration)


class Readjustment:
    """Adjustments of one block that differ only in the weights of its observations.

    The set-up (local frame, unknowns, prepared observations, the pattern of the reduced
    camera system and its CHOLMOD symbolic analysis) is done once; every :meth:`adjust`
    reuses it, so that the re-adjustments of a QC run (VCE and snooping change weights, not
    the pattern) cost only their iterations. A row weight of 0 is a native mask: the
    observation takes no part in the adjustment (its residual is still computed); a point
    left with fewer than two rays and no control is held at its current coordinates.

    Rows are the scalar observations in the order of
    :func:`solver.reliability.linearized.linearized_observations` (image x, y per measurement,
    control components, GNSS X, Y, Z, IMU omega, phi, kappa). The factor of a result's
    :attr:`AdjustmentResult.normal` stays valid until the next :meth:`adjust`.
    """

    def __init__(self, block: Block, config: AdjustmentConfig | None = None,
                 ap_models: tuple[AdditionalParameterModel | None, ...] | None = None) -> None:
        t0 = time.perf_counter()
        self.block = block
        self.config = config or AdjustmentConfig()
        self._ap_models = ap_models
        self._setup(frozenset())
        self._started: float | None = t0
        self._adjusted = False

    def _setup(self, excluded: frozenset[int], check_parameters: bool = True) -> None:
        block, cfg = self.block, self.config
        prep = prepare(block, cfg, self._ap_models, excluded)
        check_datum(block, prep.layout, prep.obs, prep.state.xyz, cfg.free_network)
        if check_parameters:
            check_additional_parameters(block, prep.obs, prep.ap_models)
        if cfg.free_network:
            minimal_constraints(prep.layout, prep.state)
        self.excluded = excluded
        self.prep = prep
        self.builder = ReducedSystemBuilder(prep.layout, prep.obs)
        self._nearest = _nearest_centre(self.builder, prep.state)
        self._factor: CameraSystemFactor | None = None

    def hold(self, names: tuple[str, ...]) -> None:
        """Hold further global parameters at their start values in the adjustments that
        follow. The rows, the points left out and the pattern of the reduced camera system
        stay; the symbolic factorization is made again without the held couplings (a few
        hundredths of a second; the factorizations that follow have less fill). The
        parameters left were determined before (a subset of determined parameters is), so
        they are not checked again."""
        wg = self.config.weak_geometry
        self.config = replace(self.config, weak_geometry=replace(
            wg, fixed_parameters=(*wg.fixed_parameters, *names)))
        self._setup(self.excluded, check_parameters=False)

    @property
    def n_rows(self) -> int:
        """Scalar observations (rows of ``weight_factor``)."""
        o = self.prep.obs
        return 2 * len(o.image.photo) + len(o.control.point) + 3 * (len(o.gnss.photo)
                                                                     + len(o.imu.photo))

    def adjust(self, weight_factor: FloatArray | None = None, start: State | None = None,
               on_iteration: Callable[[IterationRecord], None] | None = None,
               tolerance: float | None = None, block: Block | None = None,
               predict: bool | None = None) -> AdjustmentResult:
        """Adjust with the a-priori weights times ``weight_factor`` (n_rows,; 0 masks a
        row; None: all 1), from ``start`` (a previous solution's ``state``; None: the
        block's approximations) until the largest correction is below ``tolerance``
        (default ``config.tolerance``) of its conditional sigma (see the module docstring).
        ``block`` (same observations, other sigmas) is what the result's group statistics
        report; by default the block given at construction. ``predict``: stop on the
        predicted next correction and keep the last linearization (see the module
        docstring); by default for warm starts only.

        The first adjustment leaves out the points it finds weak and starts again (see the
        module docstring); later ones (other weights) raise NotConvergedError naming them."""
        for _ in range(MAX_RESTARTS + 1):
            try:
                result = self._adjust_once(weight_factor, start, on_iteration, tolerance,
                                           block, predict)
            except _WeakPoints as weak:
                if self._adjusted or weight_factor is not None:  # rows fixed by the caller
                    raise NotConvergedError(
                        "weak points make the re-adjustment fail: "
                        + ", ".join(self.block.point_ids[int(p)] for p in weak.points[:10])
                        ) from None
                self._setup(self.excluded | frozenset(int(p) for p in weak.points))
                continue
            self._adjusted = True
            return result
        raise NotConvergedError(f"weak points found again after {MAX_RESTARTS} restarts")

    def _adjust_once(self, weight_factor: FloatArray | None, start: State | None,
                     on_iteration: Callable[[IterationRecord], None] | None,
                     tolerance: float | None, block: Block | None,
                     predict: bool | None) -> AdjustmentResult:
        clock = _Clock()
        if self._started is not None:  # the first adjustment's time includes the set-up
            clock.start, self._started = self._started, None
            clock.add("setup", clock.start)
        prep, builder = self._weighted(weight_factor)
        state = prep.state if start is None else _held_at_start(start, prep)
        t = time.perf_counter()
        lin = builder.linearize(state)
        t = clock.add("jacobian", t)
        if self._factor is None:
            # a partial, not a closure over self: the factor must not hold its adjustment
            self._factor = CameraSystemFactor(
                builder.matrix(lin.u_data),
                partial(parameter_name, prep.layout, self.block.photo_ids))
            clock.add("setup", t)
        tol = self.config.tolerance if tolerance is None else tolerance
        return self._iterations(prep, builder, self._factor, lin, state, tol, clock,
                                on_iteration, block or self.block,
                                predict=start is not None if predict is None else predict)

    def _weighted(self, factor: FloatArray | None) -> tuple[Prepared, ReducedSystemBuilder]:
        if factor is None:
            return self.prep, self.builder
        o, lay = self.prep.obs, self.prep.layout
        f = np.asarray(factor, dtype=np.float64)
        if f.shape != (self.n_rows,):
            raise ValueError(f"weight_factor has shape {f.shape}, expected ({self.n_rows},)")
        k, c, g = len(o.image.photo), len(o.control.point), len(o.gnss.photo)
        parts = np.split(f, np.cumsum([2 * k, c, 3 * g]))
        obs = Observations(
            replace(o.image, weight=o.image.weight * parts[0].reshape(k, 2)),
            replace(o.gnss, weight=o.gnss.weight * parts[2].reshape(g, 3)),
            replace(o.imu, weight=o.imu.weight * parts[3].reshape(-1, 3)),
            replace(o.control, weight=o.control.weight * parts[1]))
        layout = replace(lay, point_fixed=lay.point_fixed | _unheld(lay, obs)[:, None])
        builder = copy.copy(self.builder)
        builder.layout, builder.obs = layout, obs
        return replace(self.prep, layout=layout, obs=obs), builder

    def _iterations(self, prep: Prepared, builder: ReducedSystemBuilder,
                    factor: CameraSystemFactor, lin: Linearization, state: State, tol: float,
                    clock: _Clock, on_iteration: Callable[[IterationRecord], None] | None,
                    block: Block, predict: bool) -> AdjustmentResult:
        redundancy = _redundancy(prep)
        history: list[IterationRecord] = []
        converged, damping, previous = False, 0.0, float("inf")
        for it in range(1, self.config.max_iterations + 1):
            step = _iterate(builder, factor, lin, state, damping, clock, first=it == 1,
                            photo_ids=self.block.photo_ids)
            history.append(IterationRecord(it, step.cost, _sigma0(step.cost, redundancy),
                                           step.normalized, step.norm, step.damping,
                                           step.trials))
            if on_iteration is not None:
                on_iteration(history[-1])
            _check_point_steps(builder, self._nearest, state, step.state)
            state = step.state
            stalled = (abs(lin.cost - step.cost) <= 1e-14 * lin.cost
                       and step.normalized > 0.5 * previous)
            predicted = (step.normalized**2 / previous
                         if predict and step.damping == 0.0 and np.isfinite(previous)
                         and step.normalized < 0.5 * previous else float("inf"))
            previous = step.normalized if step.damping == 0.0 else float("inf")
            if step.normalized < tol or stalled or predicted < tol:
                converged = True
                break
            damping = step.damping / 10 if step.damping > 1e-6 else 0.0
            t = time.perf_counter()
            lin = builder.linearize(state)
            clock.add("jacobian", t)
        if self.config.free_network:
            state = to_inner_constraints(state, prep.state.xyz, prep.layout.point_active)
        final = state
        last = [(lin, step.reduction)] if (predict and converged and step.damping == 0.0
                                           and not self.config.free_network) else []

        def normal() -> NormalSystem:
            if last:  # once: the factor holds this system only until the next factorization
                kept, red = last.pop()
                return NormalSystem(prep.layout, prep.obs, builder, _at(kept, builder, final),
                                    red, factor)
            final_lin = builder.linearize(final)
            red = reduce(builder, final_lin, 0.0)
            factor.factorize(builder.matrix(red.s_data))
            return NormalSystem(prep.layout, prep.obs, builder, final_lin, red, factor)

        return build_result(block, prep, builder, state, normal, history, converged,
                            redundancy, clock.phases, time.perf_counter() - clock.start,
                            self.config.weak_geometry.max_correlation)


def _at(lin: Linearization, builder: ReducedSystemBuilder, state: State) -> Linearization:
    """``lin`` with the residuals (and cost) at ``state``: the normal system of a warm
    re-adjustment is its last iteration's, at most a converged correction away."""
    o = builder.obs
    return replace(lin, v_image=image_residuals(state, o.image),
                   v_gnss=gnss_residuals(state, o.gnss), v_imu=imu_residuals(state, o.imu),
                   v_control=control_residuals(state, o.control), cost=builder.cost(state))


def _held_at_start(state: State, prep: Prepared) -> State:
    """``state`` with the global parameters held fixed at their start values."""
    held = prep.layout.camera_fixed[6 * prep.layout.n_photos:]
    if not held.any() or np.array_equal(state.globals_[held], prep.state.globals_[held]):
        return state
    globals_ = state.globals_.copy()
    globals_[held] = prep.state.globals_[held]
    return State(state.eo, state.xyz, globals_)


def _unheld(layout: ParameterLayout, obs: Observations) -> BoolArray:
    """Active points that the weighted observations no longer determine: fewer than two
    image rays and no control component of non-zero weight."""
    img = obs.image
    ray = (img.weight > 0).any(axis=1)
    rays = np.bincount(img.point[ray], minlength=layout.n_points)
    ctl = np.zeros(layout.n_points, dtype=bool)
    ctl[obs.control.point[obs.control.weight > 0]] = True
    return layout.point_active & (rays < 2) & ~ctl


def _redundancy(prep: Prepared) -> int:
    o = prep.obs
    n = int((o.image.weight > 0).sum() + (o.control.weight > 0).sum()
            + (o.gnss.weight > 0).sum() + (o.imu.weight > 0).sum())
    # A free network holds 7 centre coordinates fixed: they are the datum, not unknowns.
    return n - prep.layout.n_unknowns


def _sigma0(cost: float, redundancy: int) -> float:
    return float(np.sqrt(cost / redundancy)) if redundancy > 0 else float("nan")


def _iterate(builder: ReducedSystemBuilder, factor: CameraSystemFactor, lin: Linearization,
             state: State, damping: float, clock: _Clock, first: bool,
             photo_ids: tuple[str, ...]) -> _Step:
    """One accepted step from ``lin`` (damping raised until the cost does not increase)."""
    for trial in range(1, MAX_TRIALS + 1):
        t = time.perf_counter()
        red = reduce(builder, lin, damping)
        t = clock.add("schur", t)
        try:
            factor.factorize(builder.matrix(red.s_data),
                             check_pivots=first and trial == 1)
        except UndeterminableParameterError as exc:
            raise _diagnosed(exc, builder, lin, photo_ids) from None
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
    weak = ill_conditioned_points(builder, lin)
    if len(weak):
        raise _WeakPoints(weak)
    raise NotConvergedError(
        f"the cost did not decrease after {MAX_TRIALS} damped trials (lambda = {damping:g}); "
        "the approximate values are probably too far from the solution")


def parameter_name(layout: ParameterLayout, photo_ids: tuple[str, ...], column: int) -> str:
    """A camera-side column as a user reads it: ``photo 1042 Z0`` (the photo's own id) or
    the global parameter's name (e.g. ``ap[RC30].dc``)."""
    if column < 6 * layout.n_photos:
        return f"photo {photo_ids[column // 6]} {EO_NAMES[column % 6]}"
    return layout.global_names[column - 6 * layout.n_photos]


def _free_points(builder: ReducedSystemBuilder) -> BoolArray:
    """Points whose three coordinates are unknowns and which no control observes."""
    lay = builder.layout
    free = lay.point_active & ~lay.point_fixed.any(axis=1)
    free[builder.obs.control.point] = False
    return free


def ill_conditioned_points(builder: ReducedSystemBuilder, lin: Linearization) -> np.ndarray:
    """Free points whose normal block V has a condition number above
    ``POINT_CONDITION_LIMIT`` (or is not positive definite)."""
    free = np.flatnonzero(_free_points(builder))
    if not len(free):
        return free
    ev = np.linalg.eigvalsh(lin.v_point[free])
    with np.errstate(divide="ignore", invalid="ignore"):
        bad = ~(ev[:, 0] > ev[:, 2] / POINT_CONDITION_LIMIT)
    return free[bad]


def _nearest_centre(builder: ReducedSystemBuilder, state: State) -> FloatArray:
    """Per point, the distance to the nearest projection centre of its rays at ``state``
    (inf for points without rays); the yardstick of a point's correction."""
    img, st = builder.obs.image, builder.structure
    out = np.full(builder.layout.n_points, np.inf)
    if not len(img.point):
        return out
    rows = st.by_point
    dist = np.linalg.norm(state.xyz[img.point[rows]] - state.eo[img.photo[rows], :3], axis=1)
    has = np.diff(st.point_ptr) > 0
    out[has] = np.minimum.reduceat(dist, st.point_ptr[:-1][has])
    return out


def _check_point_steps(builder: ReducedSystemBuilder, nearest: FloatArray, before: State,
                       after: State) -> None:
    """Raise _WeakPoints for free points that moved more than ``POINT_STEP_LIMIT`` times
    their distance to the nearest of their projection centres (at the start)."""
    step = np.linalg.norm(after.xyz - before.xyz, axis=1)
    weak = np.flatnonzero((step > POINT_STEP_LIMIT * nearest) & _free_points(builder))
    if len(weak):
        raise _WeakPoints(weak)


def _diagnosed(exc: UndeterminableParameterError, builder: ReducedSystemBuilder,
               lin: Linearization, photo_ids: tuple[str, ...]) -> Exception:
    """Weak points when some explain a failed factorization; else ``exc`` with its reason."""
    weak = ill_conditioned_points(builder, lin)
    if len(weak):
        return _WeakPoints(weak)
    names = exc.parameters
    named = {n.rsplit(" ", 1)[0] for n in names if n.startswith("photo ")}
    photos = [i for i, p in enumerate(photo_ids) if f"photo {p}" in named]
    counts = np.bincount(builder.obs.image.photo, minlength=builder.layout.n_photos)
    seen = "; ".join(f"photo {photo_ids[i]} has {counts[i]} image points" for i in photos[:5])
    shown = ", ".join(names[:10]) + (f" and {len(names) - 10} more" if len(names) > 10 else "")
    return UndeterminableParameterError(
        f"parameters not determined by the observations: {shown}"
        + (f" ({seen})" if seen else "")
        + ": the reduced normal equations are singular there (too few or badly distributed, "
        "e.g. collinear, image points of the photo, or parameters that cannot be "
        "separated); no weak point explains it", names)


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
