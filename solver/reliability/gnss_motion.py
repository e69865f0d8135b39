"""The antenna's motion in the GNSS profile check: a camera-GNSS time offset, a lever arm,
and steps that alternate with the flight direction.

A time offset dt between the exposure and its GNSS epoch puts the GNSS centre where the
antenna was dt later: d_i = G_i - X_i changes by ``v_i dt`` (v_i the antenna velocity); a
lever arm wrong by dl (camera frame) changes it by ``R_i dl``. In a serpentine block flown as
one profile both flip sign with the flight direction, so a shift-only model sees a step at
every turn: steps of ``2 |v| dt`` whose sign along the new flight direction is always the
same. A misread camera (principal point, lens model) moves the photo-only centres the same
way. The check (:mod:`solver.reliability.gnss_check`) tests dt and dl as alternatives of the
snooping (:mod:`solver.reliability.gnss_gls`); this module gives their columns, the flight
directions, the finding of alternating steps and the words for the chosen model.

Velocities: central differences of the photo-only antenna positions X over the exposure
times within *runs* of consecutive exposures (one-sided at a run's ends, as the simulator's
``_velocities``); a run ends where the time to the next exposure exceeds
:data:`RUN_GAP` times the profile's median interval (without times: where the flight turns).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from solver.block import FloatArray, IntArray
from solver.geometry import rotation_matrix

RUN_GAP = 1.5
"""A gap of more than this many median exposure intervals ends a run of exposures."""
MIN_ALTERNATING = 3
"""Splits at turns, with one sign along the new flight direction, for the finding."""
CAUSES = ("a camera-GNSS time offset", "a lever arm", "a misread camera principal point "
          "or lens model")


Found = list[tuple[str, int, int, float]]
"""What snooping accepted: (kind, position, component, w) per round."""


class Tested(Protocol):
    """A tested 3-vector (or 1-vector) of a profile model (``gnss_check.ModelTest``)."""

    @property
    def value(self) -> FloatArray: ...

    @property
    def sigma(self) -> FloatArray: ...

    @property
    def critical(self) -> float: ...

    @property
    def statistic(self) -> float: ...

    @property
    def significant(self) -> bool: ...


@dataclass(frozen=True)
class MotionTest:
    """The test of a motion alternative (``kind`` "latency" or "lever") against the
    shift-only model: its ``w`` (the largest |w| of the lever arm's axes, with its
    ``component``; None: not testable), and the ``w`` when snooping accepted it (else None)."""

    kind: str
    w: float | None
    component: int
    accepted_w: float | None


@dataclass(frozen=True)
class AlternatingSteps:
    """Splits of a profile at turns of the flight whose steps, projected on the new flight
    direction, all have one sign: ``photos`` (where the new shifts start), ``along`` the
    projected steps [m], the ``tests`` of the time offset and lever arm, and the ``text``."""

    profile: str
    photos: tuple[int, ...]
    along: tuple[float, ...]
    tests: tuple[MotionTest, ...]
    text: str


def runs(x: FloatArray, times: FloatArray) -> IntArray:
    """The run index (k,) of every centre (exposure order): where the exposure times are
    known a new run after a gap, else after a turn (a baseline more than 60 deg off the
    previous one; the baseline of a hop between strips starts one run, not two)."""
    k = len(x)
    new = np.zeros(k, dtype=bool)
    dt = np.diff(times)
    if k > 1 and np.all(np.isfinite(dt)) and np.any(dt > 0):
        new[1:] = dt > RUN_GAP * np.median(dt[dt > 0])
    elif k > 2:
        base = np.diff(x, axis=0)
        unit = base / np.maximum(np.linalg.norm(base, axis=1, keepdims=True), 1e-12)
        for j in range(1, k - 1):
            new[j + 1] = not new[j] and float(unit[j] @ unit[j - 1]) < 0.5
    return np.asarray(np.cumsum(new), dtype=np.int64)


def velocities(x: FloatArray, times: FloatArray) -> FloatArray:
    """The antenna velocity (k, 3) [m/s] per centre: central differences of ``x`` over
    ``times`` within runs (one-sided at their ends; zero for a run of one exposure)."""
    v = np.zeros_like(x, dtype=np.float64)
    run = runs(x, times)
    for r in np.unique(run):
        rows = np.flatnonzero(run == r)
        if len(rows) > 1:
            v[rows] = np.gradient(x[rows], times[rows], axis=0)
    return v


def directions(x: FloatArray, times: FloatArray) -> FloatArray:
    """Unit flight directions (k, 3) per centre (by exposure index where times are
    unknown); zero where a run has one exposure."""
    t = times if np.all(np.isfinite(times)) and np.ptp(times) > 0 else np.arange(len(x),
                                                                                  dtype=float)
    v = velocities(x, np.asarray(t, dtype=np.float64))
    norm = np.linalg.norm(v, axis=1, keepdims=True)
    return np.asarray(np.where(norm > 0, v / np.where(norm > 0, norm, 1.0), 0.0),
                      dtype=np.float64)


def lever_columns(opk: FloatArray) -> FloatArray:
    """(3k, 3): R_i e_a, the change of centre i's offset by a unit lever arm along camera
    axis a (R_i from the photo-only attitude ``opk`` (k, 3))."""
    rot = rotation_matrix(opk).reshape(-1, 3, 3)
    return np.asarray(rot.reshape(-1, 3), dtype=np.float64)


def alternating(profile: str, positions: list[int], jumps: list[tuple[FloatArray, FloatArray]],
                photos: IntArray, direction: FloatArray, tests: tuple[MotionTest, ...],
                critical: float) -> AlternatingSteps | None:
    """The finding of alternating steps: the splits at ``positions`` (sorted, in the
    profile) with their ``jumps`` (value (3,), covariance (3, 3)), kept where the flight
    direction reverses (the mean directions of the parts before and after) and the step
    along the new direction exceeds ``critical`` times its sigma; a finding when
    :data:`MIN_ALTERNATING` or more of them all have one sign."""
    bounds = [0, *positions, len(photos)]
    mean = [direction[bounds[j]:bounds[j + 1]].mean(axis=0) for j in range(len(bounds) - 1)]
    along = []
    for k in range(len(positions)):
        u = mean[k + 1] / max(float(np.linalg.norm(mean[k + 1])), 1e-12)
        a, sigma = float(jumps[k][0] @ u), float(np.sqrt(u @ jumps[k][1] @ u))
        if float(mean[k] @ mean[k + 1]) < 0.0 and abs(a) > critical * sigma:
            along.append((k, a))
    signs = {a > 0 for _, a in along}
    if len(along) < MIN_ALTERNATING or len(signs) > 1:
        return None
    at = tuple(int(photos[positions[k]]) for k, _ in along)
    values = [a for _, a in along]
    return AlternatingSteps(profile, at, tuple(values), tests,
                            _alternating_text(profile, values, tests))


def _alternating_text(profile: str, along: list[float], tests: tuple[MotionTest, ...]
                      ) -> str:
    sizes = ", ".join(f"{a:+.3f}" for a in along)
    return (f"profile {profile}: {len(along)} steps at turns alternate in sign with the "
            f"flight direction (along the new direction {sizes} m); causes: "
            f"{', '.join(CAUSES)}; " + "; ".join(describe(t) for t in tests))


def describe(t: MotionTest) -> str:
    """A motion test in words."""
    name = "time offset" if t.kind == "latency" else "lever arm"
    if t.w is None:
        return f"{name}: not tested (no exposure times)"
    axis = f" (camera {'xyz'[t.component]})" if t.kind == "lever" else ""
    text = f"{name} w {t.w:.1f}{axis} against the shift-only model"
    return text + (f", accepted at w {t.accepted_w:.1f}" if t.accepted_w is not None
                   else ", not accepted")


def chosen_model(base: str, latency: bool, lever: bool) -> str:
    """The model's name: "shift", "shift+drift", "shift+latency", "shift+lever-arm", ..."""
    terms = [] if base == "none" else base.split("+")
    terms += ["latency"] * latency + ["lever-arm"] * lever
    return "+".join(terms) or "none"


def motion_tests(velocity: bool, lever: bool,
                 first: list[tuple[FloatArray, list[tuple[str, int, int]]]], found: Found
                 ) -> tuple[MotionTest, ...]:
    """The time offset's and lever arm's w in the ``first`` round of the snooping (the
    shift-only model; None where not testable) and their w when accepted (``found``)."""
    if not (velocity or lever):
        return ()
    out = []
    for kind, tested in (("latency", velocity), ("lever", lever)):
        w: float | None = None
        comp = -1
        idx = [i for i, x in enumerate(first[0][1]) if x[0] == kind] if first else []
        if tested and idx:
            vals = first[0][0][idx]
            j = int(np.argmax(np.abs(vals)))
            w, comp = (float(vals[j]), first[0][1][idx[j]][2]) if vals[j] != 0 else (None, -1)
        accepted = next((x[3] for x in found if x[0] == kind), None)
        out.append(MotionTest(kind, w, comp, accepted))
    return tuple(out)


def reason(steps: int, drift_added: bool, found: Found, shift: Tested, drift: Tested | None,
           latency: Tested | None, lever: Tested | None, w_critical: float) -> str:
    """Why the chosen model: what snooping accepted and which tests were significant."""
    said = []
    accepted = {k: w for k, _, _, w in reversed(found)}
    if latency is not None:
        said.append(f"time offset accepted by snooping (w {accepted['latency']:.1f} > "
                    f"{w_critical:.2f}): dt {latency.value[0]:+.4f} +- {latency.sigma[0]:.4f} s "
                    "explains the offsets that flip with the flight direction with one "
                    "parameter instead of splits at the turns (the same signature: a lever "
                    "arm, a misread camera)")
    if lever is not None:
        dl = ", ".join(f"{v:+.3f}" for v in lever.value)
        sd = ", ".join(f"{v:.3f}" for v in lever.sigma)
        said.append(f"lever arm accepted by snooping (w {accepted['lever']:.1f} > "
                    f"{w_critical:.2f}): dl ({dl}) +- ({sd}) m, camera frame")
    if drift_added:
        said.append(f"drift accepted by snooping (w {accepted['drift']:.1f} > "
                    f"{w_critical:.2f})")
    elif drift is not None and drift.significant:
        said.append(f"drift significant (max |t| {drift.statistic:.1f} > "
                    f"{drift.critical:.2f})")
    if steps:
        said.append(f"{steps} change(s) of the shift: split there")
    if shift.significant:
        said.append(f"shift significant (max |t| {shift.statistic:.1f} > "
                    f"{shift.critical:.2f})")
    return "; ".join(said) or (f"neither shift nor drift significant (max |t| "
                               f"{shift.statistic:.1f} <= {shift.critical:.2f})")
