"""The GNSS profile check as the first stage of a QC run (the method's rule 2).

:func:`gnss_check_stage` checks the block's GNSS profiles against a photo-only adjustment
(:mod:`solver.reliability.gnss_check`) and returns the block the QC run then adjusts:

- every change of a profile's shift found by the data snooping **splits** the profile there:
  the centres from the step on form a new profile ``NAME/2`` (``NAME/3``, ...) with the
  parent's model (its override in ``[adjustment.gnss.profiles]`` applies to the parts; a
  parent without a shift gets one per part, since a step means the shift is not zero);
- every **gross** centre's GNSS row is left out of the adjustment (the archive keeps it);
- an accepted camera-GNSS **time offset** dt (or **lever arm** dl) is applied to the GNSS
  observations, not to the adjustment's unknowns: every centre of the profile is corrected
  by -v_i dt (-R_i dl) before the QC run adjusts it (v_i the velocity, R_i the rotation of
  the photo-only run), and the run's notes say so;
- significant shifts and drifts are findings only (the profile models are the run's).

The data snooping decides; the vector neighbour test's classification is reported beside it
(:mod:`solver.reliability.gnss_neighbours`). A block without GNSS centres is returned
unchanged ("no GNSS centres"); one with too little control for the photo-only adjustment is
returned unchanged with the reason, and what would be needed.
"""

from __future__ import annotations

import time
import warnings as pywarnings
from dataclasses import dataclass, replace

import numpy as np

from solver.adjustment.prepare import SolverWarning
from solver.block import Block, FloatArray, GnssProfile, IntArray, ProfileModel
from solver.config import AdjustmentConfig
from solver.errors import DatumDefectError, SolverError
from solver.reliability.gnss_check import (
    W_CRITICAL,
    GnssCheckResult,
    ModelTest,
    ProfileCheck,
    check_gnss_profiles,
)
from solver.reliability.gnss_motion import MotionTest
from solver.reliability.gnss_neighbours import NEIGHBOUR_CRITICAL

NO_GNSS = "no GNSS centres"
AXES = "XYZ"


@dataclass(frozen=True)
class Finding:
    """One finding of the check: ``test`` "snooping" (deciding) or "neighbour" (reported),
    ``kind`` gross / step / drift / shift / latency / lever_arm / alternating, ``photo``
    index (-1 for a shift, drift, latency or lever arm),
    ``component`` 0/1/2 of the test value, ``size`` (3,) [m; drift m/s], ``sigma`` (3,) or None,
    ``test_value`` (w, or max |t| of a shift/drift) and the ``action`` the run took."""

    profile: str
    test: str
    kind: str
    photo: int
    component: int
    size: FloatArray
    sigma: FloatArray | None
    test_value: float
    action: str


@dataclass(frozen=True)
class ProfilePart:
    """A profile as the QC run adjusts it: ``name`` (the parent's, or ``parent/2`` ...),
    its ``model``, ``first_photo`` (index) and number of ``centres``."""

    profile: str
    name: str
    model: ProfileModel
    first_photo: int
    centres: int


@dataclass(frozen=True)
class ModelChoice:
    """The model the check chose for a profile: ``chosen`` ("shift", "shift+drift",
    "shift+latency", ...) and the ``reason``; the accepted ``latency`` dt [s] and
    ``lever_arm`` dl [m, camera frame] (``ModelTest`` or None), ``corrected`` whether the
    run's GNSS observations were corrected by them, ``alternating`` the finding of steps
    that alternate with the flight direction (None: none) and ``tests`` the motion tests."""

    profile: str
    chosen: str
    reason: str
    latency: ModelTest | None
    lever_arm: ModelTest | None
    corrected: bool
    alternating: str | None
    tests: tuple[MotionTest, ...]


@dataclass(frozen=True)
class GnssStage:
    """The stage's outcome: ``status`` "applied" (the block changed), "clean" (checked,
    nothing to change) or "skipped" (with the ``reason``); the ``check`` itself, the
    ``findings``, the ``parts`` of the split profiles, ``kept_rows`` (the GNSS rows of the
    delivered block that the run adjusts), ``notes`` for the run's warnings, ``seconds``,
    and per profile the ``models`` chosen and why."""

    status: str
    reason: str | None
    check: GnssCheckResult | None
    findings: tuple[Finding, ...]
    parts: tuple[ProfilePart, ...]
    kept_rows: IntArray
    notes: tuple[str, ...]
    seconds: float
    models: tuple[ModelChoice, ...] = ()

    @property
    def left_out(self) -> int:
        return sum(1 for f in self.findings if f.test == "snooping" and f.kind == "gross")

    @property
    def splits(self) -> int:
        return sum(1 for f in self.findings if f.test == "snooping" and f.kind == "step")


def gnss_check_stage(block: Block, config: AdjustmentConfig | None = None,
                     w_critical: float = W_CRITICAL,
                     neighbour_critical: float = NEIGHBOUR_CRITICAL,
                     photo_only: AdjustmentConfig | None = None
                     ) -> tuple[Block, AdjustmentConfig, GnssStage]:
    """Check ``block``'s GNSS profiles; the block and configuration (``config`` with the
    parts' models) the QC run adjusts, and the stage's outcome (see the module docstring).
    ``photo_only``: the configuration of the adjustment without GNSS (default ``config``)."""
    cfg = config or AdjustmentConfig()
    t0 = time.perf_counter()
    all_rows = np.arange(len(block.gnss.photo), dtype=np.int64)

    def skipped(reason: str, note: bool = True) -> tuple[Block, AdjustmentConfig, GnssStage]:
        notes = (f"GNSS check skipped: {reason}",) if note else ()
        return block, cfg, GnssStage("skipped", reason, None, (), (), all_rows, notes,
                                     time.perf_counter() - t0)

    if len(block.gnss.photo) == 0:
        return skipped(NO_GNSS, note=False)
    if not cfg.gnss.use:
        return skipped("the run does not use the GNSS centres ([adjustment.gnss] use = false)")
    try:
        with pywarnings.catch_warnings():  # of the photo-only run, not of the QC run's
            pywarnings.simplefilter("ignore", SolverWarning)
            check = check_gnss_profiles(block, photo_only or cfg, w_critical=w_critical,
                                        neighbour_critical=neighbour_critical)
    except DatumDefectError as exc:
        return skipped(f"too little control to adjust without GNSS ({exc})")
    except SolverError as exc:
        return skipped(f"the adjustment without GNSS failed: {exc}")
    corrected, new_cfg, kept, parts = corrected_block(block, cfg, check)
    findings = tuple(f for p in check.profiles for f in _findings(block, cfg, p))
    changed = (len(kept) < len(all_rows) or len(corrected.profiles) > len(block.profiles)
               or check.corrected_xyz is not None)
    models = tuple(_choice(p) for p in check.profiles)
    notes = tuple(_note(block, f) for f in findings
                  if f.test == "snooping" and f.kind in ("gross", "step")) + tuple(
        n for m in models for n in _motion_notes(m)) + tuple(
        f"GNSS check: {w}" for w in check.warnings)
    return corrected, new_cfg, GnssStage("applied" if changed else "clean", None, check,
                                         findings, parts, kept, notes,
                                         time.perf_counter() - t0, models)


def corrected_block(block: Block, config: AdjustmentConfig, check: GnssCheckResult
                    ) -> tuple[Block, AdjustmentConfig, IntArray, tuple[ProfilePart, ...]]:
    """``block`` with its profiles split where the check found a step, the gross centres'
    GNSS rows left out and the accepted time offsets and lever arms taken off the GNSS
    centres; the configuration with the parts' models; the kept rows."""
    profiles = list(block.profiles)
    photo_profile = block.photo_profile.copy()
    overrides = dict(config.gnss.profile_models)
    named = set(overrides)
    parts: list[ProfilePart] = []
    gross: set[int] = set()
    for p in check.profiles:
        gross |= {e.photo for e in p.gross_errors}
        model = config.gnss.model_of(p.name, p.model)
        promoted = bool(p.splits) and model == "none"
        if promoted:
            model = "shift"
        starts = sorted(list(p.photos).index(s.photo) for s in p.splits)
        bounds = [0, *starts, len(p.photos)]
        for j in range(len(bounds) - 1):
            name = p.name if j == 0 else f"{p.name}/{j + 1}"
            members = p.photos[bounds[j]:bounds[j + 1]]
            if j > 0:
                photo_profile[members] = len(profiles)
                profiles.append(GnssProfile(name, model))
            if p.splits:
                if promoted or p.name in named:  # else each part's model by its own length
                    overrides[name] = model
                centres = int(np.isin(members, list(gross), invert=True).sum())
                parts.append(ProfilePart(p.name, name, model, int(members[0]), centres))
    kept = np.flatnonzero(~np.isin(block.gnss.photo, list(gross))).astype(np.int64)
    g = block.gnss
    xyz = g.xyz if check.corrected_xyz is None else check.corrected_xyz
    gnss = replace(g, photo=g.photo[kept], xyz=xyz[kept], sigma=g.sigma[kept],
                   group=g.group[kept])
    new_cfg = replace(config, gnss=replace(config.gnss,
                                           profile_models=tuple(sorted(overrides.items()))))
    return (replace(block, profiles=tuple(profiles), photo_profile=photo_profile, gnss=gnss),
            new_cfg, kept, tuple(parts))


def _findings(block: Block, config: AdjustmentConfig, p: ProfileCheck) -> list[Finding]:
    model = config.gnss.model_of(p.name, p.model)
    out = [Finding(p.name, "snooping", "gross", e.photo, e.component, e.offset, None, e.w,
                   "left out") for e in p.gross_errors]
    order = list(p.photos)  # exposure order: the order corrected_block numbers parts in
    for k, s in enumerate(sorted(p.splits, key=lambda s: order.index(s.photo)), start=2):
        out.append(Finding(p.name, "snooping", "step", s.photo, s.component, s.jump, s.sigma,
                           s.w, f"split: {p.name}/{k}"))
    if p.shift.significant:
        out.append(Finding(p.name, "snooping", "shift", -1, _largest(p.shift.t), p.shift.value,
                           p.shift.sigma,
                           p.shift.statistic, "estimated" if model != "none"
                           else f"none: the profile's model is {model}"))
    if p.drift is not None and p.drift.significant:
        out.append(Finding(p.name, "snooping", "drift", -1, _largest(p.drift.t), p.drift.value,
                           p.drift.sigma,
                           p.drift.statistic, "estimated" if model == "shift+drift"
                           else f"none: the profile's model is {model}"))
    out += _motion_findings(p)
    out += [Finding(p.name, "neighbour", f.kind, f.photo, f.component, f.size, None, f.w,
                    "reported") for f in p.vector_findings]
    return out


def _motion_findings(p: ProfileCheck) -> list[Finding]:
    """The accepted time offset (``size`` x: dt [s]) and lever arm (dl [m], camera frame),
    and the steps that alternate with the flight direction (at the first of their photos)."""
    out = []
    accepted = {t.kind: t.accepted_w for t in p.motion_tests}
    for kind, est in (("latency", p.latency), ("lever_arm", p.lever_arm)):
        if est is None:
            continue
        size = np.full(3, np.nan)
        size[:len(est.value)] = est.value
        sigma = np.full(3, np.nan)
        sigma[:len(est.sigma)] = est.sigma
        w = accepted.get("latency" if kind == "latency" else "lever")
        out.append(Finding(p.name, "snooping", kind, -1, _largest(est.t), size, sigma,
                           float(w) if w is not None else est.statistic,
                           "centres corrected before the adjustment"))
    if p.alternating is not None:
        first = int(p.alternating.photos[0]) if len(p.alternating.photos) else -1
        ws = [abs(t.w) for t in p.alternating.tests if t.w is not None]
        out.append(Finding(p.name, "snooping", "alternating", first, -1, np.full(3, np.nan),
                           None, max(ws) if ws else np.nan, p.alternating.text))
    return out


def _largest(t: FloatArray) -> int:
    return int(np.argmax(np.abs(t)))


def _note(block: Block, f: Finding) -> str:
    photo = block.photo_ids[f.photo]
    size = f"{f.size[f.component]:+.3f} m in {AXES[f.component]}, w {f.test_value:.1f}"
    if f.kind == "gross":
        return (f"GNSS check: centre {photo} of profile {f.profile} is a gross error "
                f"({size}): its GNSS row left out of the adjustment")
    part = f.action.split(": ", 1)[1]
    return (f"GNSS check: profile {f.profile} changes its shift at photo {photo} ({size}): "
            f"split there, its centres from {photo} on adjusted as profile {part}")


def _choice(p: ProfileCheck) -> ModelChoice:
    return ModelChoice(p.name, p.chosen, p.reason, p.latency, p.lever_arm,
                       p.correction is not None,
                       p.alternating.text if p.alternating is not None else None,
                       p.motion_tests)


def _motion_notes(m: ModelChoice) -> list[str]:
    """The run's notes of a profile's accepted time offset, lever arm, alternating steps."""
    out = []
    if m.latency is not None:
        out.append(f"GNSS check: profile {m.profile} has a camera-GNSS time offset of "
                   f"{m.latency.value[0]:+.4f} +- {m.latency.sigma[0]:.4f} s: its GNSS "
                   "centres corrected by -v*dt before the adjustment (model "
                   f"{m.chosen})")
    if m.lever_arm is not None:
        dl = ", ".join(f"{v:+.3f}" for v in m.lever_arm.value)
        out.append(f"GNSS check: profile {m.profile} has a lever arm error of ({dl}) m "
                   "(camera frame): its GNSS centres corrected by -R*dl before the "
                   f"adjustment (model {m.chosen})")
    if m.alternating is not None:
        out.append(f"GNSS check: {m.alternating}")
    return out
