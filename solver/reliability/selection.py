"""Which global parameters a QC run keeps: self-calibration and GNSS drift chosen by
significance (the method's rules 1 and 3).

A QC run starts from the full set of the chosen additional-parameter (AP) model (Gruen's 44
by default, :mod:`solver.adjustment.selfcal`) and, on a GNSS profile long enough for a drift
(:func:`profile_models_by_length`), shift + drift. After each round's adjustment and
reliability analysis (:mod:`solver.reliability.quality`) it removes, from the parameters it
may select (APs and drift components):

1. of every pair correlated above ``max_correlation`` (|rho_jk| = |q_jk| / sqrt(q_jj q_kk)),
   the less significant one, strongest pair first (a pair with a parameter that may not be
   removed, e.g. a GNSS shift, loses its selectable member);
2. every parameter correlated above ``max_correlation`` with an element of a photo's
   exterior orientation;
3. only when 1 and 2 remove nothing: every parameter whose t = x_j / (s0 sqrt(q_jj)) is
   below ``critical_t`` in absolute value (s0 the round's a-posteriori sigma naught).

A removed parameter is held at its start value (0 for an AP's correction and a drift) and the
run goes on; the set is stable when a round removes nothing. Significance is tested only
once the robust start has re-scaled the groups (round 2 on, with data snooping): before it,
gross errors and a-priori sigmas 2-3x wrong would make real parameters look insignificant.
Parameters are only ever removed, never added back.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from solver.block import Block, FloatArray, ProfileModel
from solver.config import AdjustmentConfig
from solver.reliability.redundancy import Cofactors

SELECTABLE = ("ap[", "gnss_drift[")
"""Kinds of global parameters the selection may remove."""


@dataclass(frozen=True)
class SelectionSettings:
    """The selection's test and limits (``[selection]`` of ``qc.toml``).

    ``critical_t``: two-sided, 3.29 is 0.1 % (the level of data snooping: with 44
    parameters tested, 0.04 kept by chance per block). ``max_correlation``: with another global
    parameter or with a photo's exterior orientation. A profile gets shift + drift only with
    at least ``drift_min_photos`` GNSS centres spanning ``drift_min_duration`` seconds.
    """

    critical_t: float = 3.29
    max_correlation: float = 0.90
    drift_min_photos: int = 10
    drift_min_duration: float = 120.0


@dataclass(frozen=True)
class ParameterDecision:
    """One parameter's fate: ``kept`` or removed in ``round`` for ``reason``; ``t`` its
    test value when decided (NaN: not tested)."""

    name: str
    kept: bool
    reason: str
    t: float
    round: int

    def to_json(self) -> dict[str, object]:
        return {"name": self.name, "kept": self.kept, "reason": self.reason,
                "t": float(self.t) if np.isfinite(self.t) else None, "round": self.round}


@dataclass
class ParameterSelection:
    """The selection's state over the rounds of a QC run."""

    settings: SelectionSettings = field(default_factory=SelectionSettings)
    removed: dict[str, ParameterDecision] = field(default_factory=dict)
    profiles: list[str] = field(default_factory=list)
    """What the length rule decided per profile (display text)."""
    final: tuple[ParameterDecision, ...] = ()
    tested: bool = False
    """Whether a round has tested significance yet (the set is not stable before)."""

    def held_inseparable(self, reasons: dict[str, str]) -> None:
        """Record the selectable parameters the first adjustment held as inseparable."""
        for name, why in reasons.items():
            if name.startswith(SELECTABLE):
                self.removed[name] = ParameterDecision(name, False, why, float("nan"), 0)

    def step(self, names: tuple[str, ...], free: np.ndarray, values: FloatArray,
             cof: Cofactors, sigma0: float, n_eo: int, rnd: int,
             test_significance: bool) -> tuple[str, ...]:
        """The parameters to remove after round ``rnd`` (empty: the set is stable).

        ``names``/``values``/``free`` of all global parameters; ``cof`` the round's cofactors
        (camera-side columns: ``n_eo`` EO columns, then the globals)."""
        self.tested |= test_significance
        cols = np.flatnonzero(free)
        chosen = [names[int(c)] for c in cols]
        selectable = np.array([n.startswith(SELECTABLE) for n in chosen], dtype=bool)
        if not selectable.any():  # nothing left to remove: no statistics (solves) needed
            return ()
        t, rho, rho_eo = parameter_statistics(cof, n_eo, cols, values[cols], sigma0,
                                              needed=selectable)
        drop = self._correlated(chosen, selectable, rho, t, rho_eo, rnd)
        if not drop and test_significance:
            for i in np.flatnonzero(selectable & ~(np.abs(t) >= self.settings.critical_t)):
                drop[chosen[i]] = ParameterDecision(
                    chosen[i], False, "not significant", float(t[i]), rnd)
        self.removed.update(drop)
        verdict = "significant" if test_significance and not drop else "not tested yet"
        kept = [ParameterDecision(n, True, verdict, float(t[i]), rnd)
                for i, n in enumerate(chosen)
                if selectable[i] and n not in drop]
        self.final = tuple(kept) + tuple(self.removed.values())
        return tuple(drop)

    def _correlated(self, names: list[str], selectable: np.ndarray, rho: FloatArray,
                    t: FloatArray, rho_eo: FloatArray, rnd: int) -> dict[str, ParameterDecision]:
        limit = self.settings.max_correlation
        drop: dict[str, ParameterDecision] = {}
        iu = np.triu_indices(len(names), 1)
        pairs = [(abs(float(rho[i, j])), int(i), int(j)) for i, j in zip(*iu, strict=True)
                 if abs(rho[i, j]) > limit and (selectable[i] or selectable[j])]
        for _, i, j in sorted(pairs, reverse=True):
            if names[i] in drop or names[j] in drop:
                continue
            weaker = _weaker(i, j, selectable, t)
            other = j if weaker == i else i
            drop[names[weaker]] = ParameterDecision(
                names[weaker], False, f"correlated with {names[other]} (rho "
                f"{float(rho[i, j]):+.3f})", float(t[weaker]), rnd)
        worst = rho_eo.max(axis=0) if rho_eo.size else np.zeros(len(names))
        for k in np.flatnonzero(selectable & (worst > limit)):
            if names[k] not in drop:
                drop[names[k]] = ParameterDecision(
                    names[k], False, f"correlated with an EO element (|rho| "
                    f"{worst[k]:.3f})", float(t[k]), rnd)
        return drop

    def to_json(self) -> dict[str, object]:
        """The summary's ``parameter_selection``: settings, profiles, every decision."""
        s = self.settings
        return {"critical_t": s.critical_t, "max_correlation": s.max_correlation,
                "drift_min_photos": s.drift_min_photos,
                "drift_min_duration": s.drift_min_duration,
                "profiles": list(self.profiles),
                "kept": [d.name for d in self.final if d.kept],
                "removed": [d.name for d in self.final if not d.kept],
                "decisions": [d.to_json() for d in self.final]}


def _weaker(i: int, j: int, selectable: np.ndarray, t: FloatArray) -> int:
    """Of a correlated pair, the one to remove: the only selectable one, else the one with
    the smaller |t|."""
    if not selectable[j]:
        return i
    if not selectable[i]:
        return j
    return i if abs(t[i]) < abs(t[j]) else j


def parameter_statistics(cof: Cofactors, n_eo: int, cols: np.ndarray, values: FloatArray,
                         sigma0: float, needed: np.ndarray | None = None,
                         ) -> tuple[FloatArray, FloatArray, FloatArray]:
    """For the global parameters ``cols`` (0-based among the globals) with ``values``: t
    = x_j / (s0 sqrt(q_jj)), their correlations rho (k, k) and |rho| with every EO element
    (n_eo, k; 0 for a held EO element).

    ``needed`` (k,): the parameters whose whole columns of Q_cc are taken (default all).
    The others get t and their correlations with the needed ones only (rho between two of
    them and their rho_eo are 0), which saves a solve with the factor for every one of them
    that the selected inverse does not hold whole (e.g. a GNSS profile's shift)."""
    need = np.ones(len(cols), dtype=bool) if needed is None else np.asarray(needed, bool)
    q = cof.camera_columns(n_eo + cols[need])
    q_g = q[n_eo + cols]  # Q[cols, needed]
    d = np.sqrt(np.maximum(cof.camera_diagonal[n_eo + cols], 0.0))
    d[need] = np.sqrt(np.maximum(q_g[need], 0.0).diagonal())
    eo_d = np.sqrt(np.maximum(cof.camera_diagonal[:n_eo], 0.0))
    rho = np.zeros((len(cols), len(cols)))
    rho_eo = np.zeros((n_eo, len(cols)))
    with np.errstate(divide="ignore", invalid="ignore"):
        t = values / (sigma0 * d)
        rho[:, need] = q_g / np.outer(d, d[need])
        rho_eo[:, need] = np.abs(q[:n_eo] / np.outer(eo_d, d[need]))
    rho[np.ix_(need, ~need)] = rho[np.ix_(~need, need)].T
    rho_eo = np.nan_to_num(rho_eo, nan=0.0, posinf=0.0)
    rho_eo[eo_d == 0] = 0.0
    return t, rho, rho_eo


def profile_models_by_length(block: Block, config: AdjustmentConfig,
                             settings: SelectionSettings
                             ) -> tuple[AdjustmentConfig, list[str]]:
    """``config`` with shift + drift for every GNSS profile with at least
    ``drift_min_photos`` centres spanning ``drift_min_duration`` seconds and shift for the
    others; profiles the configuration names (``[gnss] profile_model`` or
    ``[gnss.profiles]``) and profiles the block adjusts without GNSS keep their model.
    Returns the configuration and a line per profile saying what was decided."""
    gnss = config.gnss
    if gnss.profile_model is not None or not gnss.use:
        return config, []
    named = dict(gnss.profile_models)
    prof = block.photo_profile[block.gnss.photo]
    decided: list[tuple[str, ProfileModel]] = []
    lines: list[str] = []
    for i, p in enumerate(block.profiles):
        if p.name in named or p.model == "none":
            continue
        t = block.photo_time[block.gnss.photo[prof == i]]
        n = int(t.size)
        span = float(t.max() - t.min()) if n and np.all(np.isfinite(t)) else float("nan")
        long = (n >= settings.drift_min_photos and np.isfinite(span)
                and span >= settings.drift_min_duration)
        model: ProfileModel = "shift+drift" if long else "shift"
        decided.append((p.name, model))
        what = f"{n} centres, {span:.0f} s" if np.isfinite(span) else \
            f"{n} centres, no exposure times"
        lines.append(f"{p.name} {model} ({what})")
    if not decided:
        return config, lines
    models = tuple(sorted((*gnss.profile_models, *decided)))
    return replace(config, gnss=replace(gnss, profile_models=models)), lines
