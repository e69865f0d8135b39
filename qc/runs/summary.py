"""The JSON summary of a QC adjustment (``atqc adjust --json``, ``adjustment_run.summary``):
the one place the statistics are put into display form, built once from the typed result.

Documented in ``docs/adjust-json.md``. Group figures are in the group's unit (:data:`UNIT`):
image um, control and GNSS m, IMU deg.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from solver.block import Block
from solver.reliability.gnss_stage import GnssStage, ModelChoice
from solver.reliability.quality import QualityControlResult
from solver.reliability.result import ComponentStatistics, GroupStatistics, ReliabilityResult

# display unit and factor from the solver's unit (image mm, lengths m, IMU rad)
UNIT = {"image": ("um", 1000.0), "control": ("m", 1.0), "gnss": ("m", 1.0),
        "imu": ("deg", 180.0 / math.pi)}
COMPONENTS = {"image": ("x", "y"), "control": ("x", "y", "z"), "gnss": ("x", "y", "z"),
              "imu": ("omega", "phi", "kappa")}


def num(v: Any, scale: float = 1.0) -> float | None:
    """A finite float (times ``scale``) or None."""
    if v is None:
        return None
    x = float(v)
    return x * scale if np.isfinite(x) else None


def _per_component(g: GroupStatistics, attr: str, scale: float = 1.0) -> dict[str, Any]:
    names = COMPONENTS[g.kind]
    out: dict[str, Any] = {}
    for c in g.components:
        c_stats: ComponentStatistics = c
        key = names["xyz".index(c_stats.component)]
        value = getattr(c_stats, attr)
        out[key] = value if isinstance(value, str | int) else num(value, scale)
    return out


def group_summary(g: GroupStatistics, scale: float = 1.0) -> dict[str, Any]:
    """One group; ``scale`` is its VCE factor (verified = a-priori x scale)."""
    unit, k = UNIT[g.kind]
    verified = g.sigma_verified if g.sigma_verified is not None else g.sigma_apriori
    return {
        "name": g.name,
        "kind": g.kind,
        "unit": unit,
        "n": _per_component(g, "n"),
        "sigma_apriori": num(verified / scale, k),
        "sigma_verified": num(g.sigma_verified, k),
        "variance_factor": num(g.variance_factor),
        "redundancy_sum": num(g.redundancy_sum),
        "global_redundancy": _per_component(g, "global_redundancy"),
        "reliability_class": _per_component(g, "reliability_class"),
        "rms": _per_component(g, "rms", k),
        "mean_mdb": _per_component(g, "mean_mdb", k),
        "sigma_apriori_by_component": _per_component(g, "sigma_rms", k / scale),
        "sigma_verified_by_component": _per_component(g, "sigma_rms", k),
        "rms_ratio": _per_component(g, "rms_ratio"),
    }


def summary(name: str, qc: QualityControlResult, gnss: GnssStage | None = None,
            block: Block | None = None) -> dict[str, Any]:
    """The documented summary of a QC adjustment of block ``name``, with its GNSS check
    stage ``gnss`` (None: not run) of ``block`` (for the photo names)."""
    adj, rel = qc.adjustment, qc.reliability
    st = rel.observations
    return {
        "block": name,
        "sigma0": num(rel.precision.sigma0),
        "n_observations": rel.n_observations,
        "n_unknowns": rel.n_unknowns,
        "redundancy": rel.redundancy,
        "iterations": adj.iterations,
        "converged": adj.converged,
        "adjustments": qc.adjustments,
        "groups": [group_summary(g, float(s))
                   for g, s in zip(rel.groups, qc.scale, strict=True)],
        "check_points": {
            "n": len(adj.check_points.point_ids),
            "rmse": {c: num(v) for c, v in zip("xyz", adj.check_points.rmse, strict=True)},
        },
        "vce": {
            "converged": bool(qc.vce[-1].converged) if qc.vce else None,
            "iterations": sum(len(v.history) for v in qc.vce),
            "scale": {g.name: num(s) for g, s in zip(rel.groups, qc.scale, strict=False)},
            "not_estimated": [g.name for g, e in zip(rel.groups, qc.vce[-1].estimated,
                                                     strict=False) if not e] if qc.vce else [],
        },
        "snooping": {
            "rejected": int((qc.rejected_round >= 0).sum()),
            "rounds": int(qc.rejected_round.max(initial=-1)) if qc.rejected_round.size else 0,
            "max_abs_w": num(np.nanmax(np.abs(st.w_test), initial=0.0)),
            "untestable": int((~st.testable & (st.rejected_round < 0)).sum()),
        },
        "parameters": _parameters(qc),
        "parameter_selection": None if qc.selection is None else qc.selection.to_json(),
        "timings": {**_rounded(vars(adj.timings)), **_rounded(qc.timings)},
        "gnss_check": (gnss_check_summary(gnss, block)
                       if gnss is not None and block is not None else None),
        "warnings": [*(gnss.notes if gnss is not None else ()), *adj.warnings],
    }


def gnss_check_summary(stage: GnssStage, block: Block) -> dict[str, Any]:
    """The GNSS check stage: status (applied / clean / skipped) and reason, the photo-only
    sigma0, its notes (also among the run's warnings), the centres left out, the profile
    parts, every finding (m, drift m/s) and per profile the model chosen and why (with an
    accepted time offset [s] or lever arm [m, camera frame], and whether the run's GNSS
    centres were corrected by it)."""
    ids = block.photo_ids
    check = stage.check
    return {
        "status": stage.status, "reason": stage.reason,
        "sigma0_photo_only": num(check.sigma0) if check is not None else None,
        "seconds": round(stage.seconds, 4), "notes": list(stage.notes),
        "left_out": [ids[f.photo] for f in stage.findings
                     if f.test == "snooping" and f.kind == "gross"],
        "parts": [{"profile": p.profile, "part": p.name, "model": p.model,
                   "first_photo": ids[p.first_photo], "centres": p.centres}
                  for p in stage.parts],
        "findings": [{"profile": f.profile, "test": f.test, "kind": f.kind,
                      "photo": ids[f.photo] if f.photo >= 0 else None,
                      "component": "xyz"[f.component] if f.component >= 0 else None,
                      "size": {c: num(v) for c, v in zip("xyz", f.size, strict=True)},
                      "sigma": ({c: num(v) for c, v in zip("xyz", f.sigma, strict=True)}
                                if f.sigma is not None else None),
                      "test_value": num(f.test_value), "action": f.action}
                     for f in stage.findings],
        "models": [_model_choice(m) for m in stage.models],
    }


def _estimate(t: Any, axes: str) -> dict[str, Any] | None:
    """An accepted time offset (axes "t") or lever arm ("xyz"): value and sigma per axis."""
    if t is None:
        return None
    return {"value": {a: num(v) for a, v in zip(axes, t.value, strict=True)},
            "sigma": {a: num(v) for a, v in zip(axes, t.sigma, strict=True)},
            "statistic": num(t.statistic)}


def _model_choice(m: ModelChoice) -> dict[str, Any]:
    """A profile's chosen model: name, reason, motion estimates and tests."""
    latency = _estimate(m.latency, "t")
    return {
        "profile": m.profile, "model": m.chosen, "reason": m.reason,
        "latency_s": None if latency is None else {"value": latency["value"]["t"],
                                                   "sigma": latency["sigma"]["t"]},
        "lever_arm_m": _estimate(m.lever_arm, "xyz"),
        "corrected": ("GNSS centres corrected by -v*dt / -R*dl before the adjustment"
                      if m.corrected else None),
        "alternating_steps": m.alternating,
        "motion_tests": [{"kind": t.kind, "w_shift_only": num(t.w),
                          "component": "xyz"[t.component] if t.component >= 0 else None,
                          "accepted_w": num(t.accepted_w)} for t in m.tests],
    }


def _rounded(seconds: dict[str, float]) -> dict[str, float]:
    return {k: round(v, 4) for k, v in seconds.items()}


def _parameters(qc: QualityControlResult) -> dict[str, Any]:
    """Global parameters: value, sigma, t = value / sigma, significance (|t| > 1.96), and
    the pairs correlated above 0.9 (local frame, solver units; see docs/adjust-json.md)."""
    tests, names = qc.parameters, qc.adjustment.global_names
    if tests is None:
        return {"tests": [], "high_correlations": []}
    return {
        "tests": [{"name": n, "value": num(v), "sigma": num(s), "t": num(t),
                   "significant": bool(sig)}
                  for n, v, s, t, sig in zip(names, tests.value, tests.sigma, tests.t,
                                             tests.significant, strict=True)],
        "high_correlations": [[names[i], names[j], num(tests.correlation[i, j])]
                              for i, j in tests.high],
    }


def prediction_summary(name: str, rel: ReliabilityResult) -> dict[str, Any]:
    """The summary of a design-only prediction: the same group figures as an adjustment
    (redundancy numbers, MDB, classes; no residuals, so no RMS or variance factor)."""
    groups = []
    for g in rel.groups:
        entry = group_summary(g)
        for key in ("sigma_verified", "variance_factor", "rms", "sigma_verified_by_component",
                    "rms_ratio"):
            entry.pop(key)
        groups.append(entry)
    return {
        "block": name,
        "predicted": True,
        "n_observations": rel.n_observations,
        "n_unknowns": rel.n_unknowns,
        "redundancy": rel.redundancy,
        "groups": groups,
    }
