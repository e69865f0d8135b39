"""Generalised least squares of a GNSS profile's offsets and Baarda's w of its alternatives,
at a cost linear in the profile's length.

The profile's offsets d (3k, the k centres in exposure order) follow ``d = H theta + e``,
Cov(e) = C restricted to the kept centres; C is applied only through
:class:`solver.reliability.gnss_covariance.KeptOffsets` (C^-1 on a few columns, diag(C^-1)
and the quadratic forms of the suffix sums), never formed. Vectors keep the profile's full
length: the rows of centres left out are zero in H, in C^-1 v and in every alternative.

Per round, with G = C^-1 H (3 + 3 drift + 3 per step columns) and N = H^T G:
``theta = N^-1 G^T d``, ``C^-1 e = C^-1 d - G theta`` and, for an alternative c,
``w = c^T C^-1 e / sqrt(c^T C^-1 c - (G^T c)^T N^-1 (G^T c))`` (Baarda's
``c^T C^-1 Q_ee C^-1 c`` with ``Q_ee = C - H N^-1 H^T``). For a gross error (unit c) the
numerator and G^T c are entries and rows, for a change of the shift from centre j on (c a
suffix of unit vectors) suffix sums, for a drift (c a ramp) one more solve; so a round costs
a few solves with the factor and O(k p^2), not the O(k^2) per alternative of a dense Q.

Two more alternatives, of the antenna's motion (:mod:`solver.reliability.gnss_motion`),
where :class:`MotionColumns` gives their columns: a **time offset** dt between camera and
GNSS, one column c = the antenna velocity per centre (d changes by v_i dt), and a **lever
arm** error dl in the camera frame, three columns R_i e_a (d changes by R_i dl). Their C^-1
is cached like the others'. An accepted time offset adds its one column to H, an accepted
lever arm all three (tested component by component, as the drift). Either is tested only
while the model does not explain most of its column: when c^T C^-1 Q_ee C^-1 c is below
:data:`SEPARABLE` of c^T C^-1 c (a time offset of one straight strip is a shift), w is set
to 0, since the velocity from noisy positions would make w noise over noise.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from solver.block import FloatArray
from solver.reliability.gnss_covariance import KeptOffsets

MIN_DRIFT_CENTRES = 4
"""Fewer centres (or no exposure times) give a shift only: a drift would be fitted to noise."""
SEPARABLE = {"latency": 1e-3, "lever": 1e-5}
"""The least fraction (in the C^-1 metric) of a motion alternative's column the model must
leave unexplained for it to be tested: the velocity comes from differences of noisy
positions (relative noise ~1e-6 of the speed squared), the rotations are exact to ~1e-8."""


@dataclass(frozen=True)
class MotionColumns:
    """The motion alternatives' columns over all k centres of a profile: ``velocity``
    (3k,) [m/s] (None: no exposure times), ``lever`` (3k, 3) R_i e_a (None: not tested)."""

    velocity: FloatArray | None = None
    lever: FloatArray | None = None

    def columns(self, model: SnoopModel) -> list[tuple[str, FloatArray]]:
        """(key, full-length columns) of the motion terms in ``model``, in H's order."""
        out = []
        if model.latency and self.velocity is not None:
            out.append(("velocity", self.velocity[:, None]))
        if model.lever and self.lever is not None:
            out.append(("lever", self.lever))
        return out


@dataclass(frozen=True)
class SnoopModel:
    """The centres ``kept`` (positions in the profile), the positions where a new shift
    starts (``steps``) and whether a drift is estimated."""

    kept: tuple[int, ...]
    steps: tuple[int, ...]
    drift: bool
    latency: bool = False
    lever: bool = False

    @property
    def parameters(self) -> int:
        """Columns of H: 3 shift, 3 drift, 3 per step, 1 time offset, 3 lever arm."""
        return 3 + 3 * self.drift + 3 * len(self.steps) + self.latency + 3 * self.lever

    def design(self, times: FloatArray, motion: MotionColumns | None = None) -> FloatArray:
        """H (3k, 3 + 3 drift + 3 per step + motion) over all k centres of the profile (zero
        rows for the centres not kept): shift, drift (t - mean t of the kept), a shift per
        step, the time offset's and the lever arm's columns (``motion``)."""
        n = len(times)
        kept = np.zeros(n, dtype=bool)
        kept[list(self.kept)] = True
        pos = np.arange(n)
        eye = np.tile(np.eye(3), (n, 1)) * np.repeat(kept, 3)[:, None]
        cols = [eye]
        if self.drift:
            t = times - times[kept].mean()
            cols.append(np.repeat(np.where(kept, t, 0.0), 3)[:, None] * eye)
        cols += [np.repeat(pos >= k, 3)[:, None] * eye for k in self.steps]
        if motion is not None:
            cols += [v * np.repeat(kept, 3)[:, None] for _, v in motion.columns(self)]
        return np.hstack(cols)


@dataclass(frozen=True)
class GlsFit:
    """``theta`` and its ``cov`` (H^T C^-1 H)^-1, ``cie`` = C^-1 e, ``g`` = C^-1 H,
    ``omega`` = e^T C^-1 e and the ``redundancy``."""

    theta: FloatArray
    cov: FloatArray
    cie: FloatArray
    g: FloatArray
    omega: float
    redundancy: int


def inverse_design(c: KeptOffsets, model: SnoopModel, times: FloatArray,
                   motion: MotionColumns | None = None) -> tuple[FloatArray, FloatArray]:
    """H of ``model`` and C_kept^-1 H, from the cached C^-1 of the whole profile's shift,
    time, step and motion columns (the drift column is time - mean time times the shift's)."""
    n = len(times)
    h = model.design(times, motion)
    one = np.tile(np.eye(3), (n, 1))
    shift = c.inverse(("shift",), one)
    cols = [shift]
    if model.drift:
        cols.append(_drift_inverse(c, model, times, shift))
    cols += [c.inverse(("step", k), one * np.repeat(np.arange(n) >= k, 3)[:, None])
             for k in model.steps]
    if motion is not None:
        cols += [c.inverse((key,), v) for key, v in motion.columns(model)]
    return h, np.hstack(cols)


def _drift_inverse(c: KeptOffsets, model: SnoopModel, times: FloatArray,
                   shift: FloatArray) -> FloatArray:
    """C_kept^-1 of the drift columns (t - mean t of the kept centres)."""
    n = len(times)
    timed = c.inverse(("time",), np.tile(np.eye(3), (n, 1)) * np.repeat(times, 3)[:, None])
    return np.asarray(timed - times[list(model.kept)].mean() * shift, dtype=np.float64)


def gls_fit(d: FloatArray, c: KeptOffsets, model: SnoopModel, times: FloatArray,
            motion: MotionColumns | None = None) -> GlsFit:
    """Generalised least squares of d = H theta + e with Cov(e) = C (kept rows)."""
    h, g = inverse_design(c, model, times, motion)
    cid = c.inverse(("d",), d[:, None])[:, 0]
    normal = h.T @ g
    cov = np.asarray(np.linalg.inv(0.5 * (normal + normal.T)), dtype=np.float64)
    theta = cov @ (h.T @ cid)
    cie = cid - g @ theta
    kept = np.repeat(c.kept, 3)
    omega = float((d - h @ theta)[kept] @ cie[kept])
    return GlsFit(theta, cov, cie, g, omega, int(kept.sum()) - h.shape[1])


def _w(num: FloatArray, den: FloatArray) -> FloatArray:
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(den > 1e-12 * np.max(den, initial=1.0), num / np.sqrt(den), 0.0)


def _reduced(quad: FloatArray, gc: FloatArray, cov: FloatArray) -> FloatArray:
    """c^T C^-1 c - (G^T c)^T N^-1 (G^T c) for rows gc (m, p) of G^T c."""
    return np.asarray(quad - np.einsum("ij,jk,ik->i", gc, cov, gc), dtype=np.float64)


def w_tests(fit: GlsFit, c: KeptOffsets, model: SnoopModel, times: FloatArray,
            drift_ok: bool, motion: MotionColumns | None = None
            ) -> tuple[FloatArray, list[tuple[str, int, int]]]:
    """Baarda's w of the one-component alternatives, in this order: a blunder of one kept
    centre (per component), a new shift from a kept centre on (at least two kept centres on
    each side, not at a step already), a drift, a time offset (component -1) and a lever
    arm (per camera axis) of ``motion``; with what each is (kind, position, comp)."""
    kept = np.asarray(model.kept)
    rows = (3 * kept[:, None] + np.arange(3)).ravel()
    num = [fit.cie[rows]]
    den = [_reduced(c.inverse_diagonal()[rows], fit.g[rows], fit.cov)]
    what = [("gross", int(p), a) for p in kept for a in range(3)]
    split = np.array([p for p in kept[2 : len(kept) - 1] if int(p) not in model.steps],
                     dtype=np.int64)
    if split.size:
        n, p = len(times), fit.g.shape[1]
        suffix = np.cumsum(fit.cie.reshape(n, 3)[::-1], axis=0)[::-1]
        gsuf = np.cumsum(fit.g.reshape(n, 3, p)[::-1], axis=0)[::-1]
        num.append(suffix[split].ravel())
        den.append(_reduced(c.inverse_suffix()[split].ravel(), gsuf[split].reshape(-1, p),
                            fit.cov))
        what += [("split", int(j), a) for j in split for a in range(3)]
    if drift_ok and not model.drift and len(kept) >= MIN_DRIFT_CENTRES:
        ramp = _ramp(model, times)
        num.append(ramp.T @ fit.cie)
        shift = c.inverse(("shift",), np.tile(np.eye(3), (len(times), 1)))
        quad = np.einsum("ij,ij->j", ramp, _drift_inverse(c, model, times, shift))
        den.append(_reduced(quad, ramp.T @ fit.g, fit.cov))
        what += [("drift", -1, a) for a in range(3)]
    if motion is not None:
        for kind, (mn, md) in _motion_tests(fit, c, model, motion).items():
            num.append(mn)
            den.append(md)
            what += [(kind, -1, a if kind == "lever" else -1) for a in range(len(mn))]
    return _w(np.concatenate(num), np.concatenate(den)), what


def _motion_tests(fit: GlsFit, c: KeptOffsets, model: SnoopModel, motion: MotionColumns
                  ) -> dict[str, tuple[FloatArray, FloatArray]]:
    """Numerators and reduced quadratic forms of the motion alternatives not in ``model``
    (a denominator of 0 where the model explains all but :data:`SEPARABLE` of a column)."""
    todo = []
    if motion.velocity is not None and not model.latency:
        todo.append(("latency", "velocity", motion.velocity[:, None]))
    if motion.lever is not None and not model.lever:
        todo.append(("lever", "lever", motion.lever))
    kept = np.repeat(c.kept, 3)[:, None]
    out = {}
    for kind, key, cols in todo:
        alt = cols * kept
        quad = np.einsum("ij,ij->j", alt, c.inverse((key,), cols))
        den = _reduced(quad, alt.T @ fit.g, fit.cov)
        den = np.where(den > SEPARABLE[kind] * quad, den, 0.0)
        out[kind] = (alt.T @ fit.cie, den)
    return out


def _ramp(model: SnoopModel, times: FloatArray) -> FloatArray:
    """(3k, 3): per component, t - mean t on the kept centres."""
    n = len(times)
    kept = np.zeros(n, dtype=bool)
    kept[list(model.kept)] = True
    t = np.where(kept, times - times[kept].mean(), 0.0)
    ramp = np.zeros((3 * n, 3))
    for a in range(3):
        ramp[a::3, a] = t
    return ramp
