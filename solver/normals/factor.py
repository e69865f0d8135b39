"""Sparse Cholesky factorization of the reduced camera system (CHOLMOD).

The symbolic analysis (fill-reducing ordering, supernodal structure) is computed once
for the fixed pattern and reused by every numeric factorization of the adjustment.
CHOLMOD errors and vanishing pivots become :class:`solver.errors.SolverError`
subclasses naming the parameter.

Every CHOLMOD factor of the solver comes from :func:`cholesky` or :func:`analyze` here,
never from ``sksparse`` directly: scikit-sparse 0.4's ``Factor`` must be kept out of the
cycle collector (see :func:`_kept_out_of_the_cycle_collector`).
"""

from __future__ import annotations

import ctypes
from collections.abc import Callable
from typing import Any

import numpy as np
import scipy.sparse as sp
from sksparse import cholmod

from solver.block import FloatArray
from solver.errors import NotConvergedError, UndeterminableParameterError

PIVOT_RATIO = 1e-12
"""A pivot d_i of L D L^T below PIVOT_RATIO * S_ii marks parameter i as not determinable."""

_gc_untrack = ctypes.pythonapi.PyObject_GC_UnTrack
_gc_untrack.argtypes = [ctypes.py_object]
_gc_untrack.restype = None


def cholesky(a: sp.csc_matrix, **options: Any) -> cholmod.Factor:
    """``sksparse.cholmod.cholesky(a, **options)``, safe to collect from cyclic garbage."""
    return _kept_out_of_the_cycle_collector(cholmod.cholesky(a, **options))


def analyze(a: sp.csc_matrix, **options: Any) -> cholmod.Factor:
    """``sksparse.cholmod.analyze(a, **options)``, safe to collect from cyclic garbage."""
    return _kept_out_of_the_cycle_collector(cholmod.analyze(a, **options))


def _kept_out_of_the_cycle_collector(factor: cholmod.Factor) -> cholmod.Factor:
    """``factor``, no longer tracked by Python's cycle collector.

    When a Factor is part of cyclic garbage, the collector may clear it (set its
    ``_common`` to None) before it is deallocated; its ``__dealloc__`` then passes the
    memory of ``None`` to ``cholmod_free_factor`` as the CHOLMOD common. CHOLMOD finds
    that common invalid, writes its status (-4) into the interpreter's static data next to
    ``None`` and returns without freeing the factor: a leak of L and a corrupted
    interpreter, seen as a crash at exit (Debian's Python 3.11.2 keeps a deep-frozen
    string there). A Factor refers to nothing but its common, so it cannot be part of a
    cycle itself; untracked, it is freed when the last object holding it is.
    """
    _gc_untrack(factor)
    return factor


class CameraSystemFactor:
    """CHOLMOD factor of the reduced system S (lower triangle, CSC) with reusable analysis.

    ``name_of(column)`` names a camera-side column for error messages.
    """

    def __init__(self, s: sp.csc_matrix, name_of: Callable[[int], str]) -> None:
        self._name_of = name_of
        # METIS: 25-30 % fewer flops than CHOLMOD's default (AMD) on block-sparse reduced
        # systems (3,400 photos 1.9 against 2.5 Gflop, 10,000 photos 9.9 against 14.2).
        self.factor = analyze(s, mode="supernodal", ordering_method="metis")
        self.matrix = s

    def factorize(self, s: sp.csc_matrix, check_pivots: bool = False) -> None:
        """Numeric factorization of ``s`` (same pattern as at construction)."""
        self.matrix = s
        try:
            self.factor.cholesky_inplace(s)
        except cholmod.CholmodNotPositiveDefiniteError as exc:
            raise self._undeterminable(s, str(exc)) from exc
        except cholmod.CholmodError as exc:
            raise NotConvergedError(f"sparse factorization failed: {exc}") from exc
        if check_pivots:
            self._check_pivots(s)

    def solve(self, rhs: FloatArray) -> FloatArray:
        """S^-1 rhs; non-finite results raise NotConvergedError."""
        x = np.asarray(self.factor(rhs)).ravel()
        if not np.all(np.isfinite(x)):
            raise NotConvergedError("the reduced normal equations gave non-finite corrections")
        return x

    def _pivot_ratios(self, s: sp.csc_matrix) -> tuple[FloatArray, FloatArray]:
        d = np.asarray(self.factor.D())
        perm = np.asarray(self.factor.P())
        diag = s.diagonal()[perm]
        return d / np.where(diag > 0, diag, 1.0), perm

    def _check_pivots(self, s: sp.csc_matrix) -> None:
        ratio, perm = self._pivot_ratios(s)
        bad = perm[~(ratio > PIVOT_RATIO)]
        if len(bad):
            raise self._named(bad)

    def _undeterminable(self, s: sp.csc_matrix, detail: str) -> UndeterminableParameterError:
        # The failing column is reported by CHOLMOD only as text; the simplicial LDL^T
        # of a slightly regularized copy locates every vanishing pivot instead.
        n = s.shape[0]
        scale = np.where(s.diagonal() > 0, s.diagonal(), 1.0)
        reg = s + sp.diags(1e-10 * scale, format="csc")
        try:
            f = cholesky(reg, mode="simplicial", ordering_method="default")
            d = np.asarray(f.D())
            perm = np.asarray(f.P())
            bad = perm[~(d / scale[perm] > 1e-9)]
        except cholmod.CholmodError:
            bad = np.arange(min(n, 1))
        if not len(bad):
            bad = np.arange(min(n, 1))
        return self._named(bad, detail)

    def _named(self, columns: np.ndarray, detail: str = "") -> UndeterminableParameterError:
        names = tuple(self._name_of(int(c)) for c in sorted(columns))
        shown = ", ".join(names[:10]) + (f" and {len(names) - 10} more" if len(names) > 10 else "")
        extra = f" ({detail})" if detail else ""
        return UndeterminableParameterError(
            f"parameters not determined by the observations: {shown}{extra}", names)
