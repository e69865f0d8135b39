"""The vector neighbour test of a GNSS profile (the method's rule 2, in 3D).

Along a profile in exposure order, the difference of the baseline between neighbouring
centres k, k+1 as GNSS and as the photo-only adjustment give it,
``D_k = (G_k+1 - G_k) - (X_k+1 - X_k) = d_k+1 - d_k`` (3,), with its covariance
``C_D = C[k+1,k+1] + C[k,k] - C[k,k+1] - C[k+1,k]`` (3, 3): the GNSS sigmas of both centres
and the photo-only pair covariance (``C`` = Sigma_G + s0^2 Q_XX of
:mod:`solver.reliability.gnss_check`). Each component is tested on its own,
``w_a = D_k,a / sqrt(C_D,aa)``, the pair flagged when ``max |w_a|`` exceeds the critical
value (3 by default, the method's 3 sigma); ``chi2 = D^T C_D^-1 D`` (3 degrees of freedom) is
reported with it.

Classification, pair by pair in exposure order: two consecutive flagged pairs whose largest
components have opposite signs around one centre (+e then -e) are a **gross error** of that
centre, its size ``(D_k - D_k+1) / 2``; any other flagged pair is a **step** of the shift
from its second centre on, its size ``D_k``. A flag of the first or last pair cannot tell a
gross end centre from a step that leaves one centre alone: it is called a gross error of the
end centre (a part of one centre cannot carry a shift of its own).

Unlike the distance test, the vector sees offsets across the flight line and in height; like
it, it compares only neighbours, so it is blind to a shift common to the profile and has the
sigma of a difference (about sqrt 2 times that of one centre): the GLS data snooping of
:mod:`solver.reliability.gnss_check`, which uses every centre of the profile, decides.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import stats

from solver.block import FloatArray, IntArray

NEIGHBOUR_CRITICAL = 3.0
"""The method's 3 sigma."""


@dataclass(frozen=True)
class VectorNeighbour:
    """The 3D baseline difference ``difference`` (3,) [m] of the neighbouring centres
    ``photos`` (photo indices) and its covariance ``cov`` (3, 3); ``critical`` of the
    per-component test."""

    photos: tuple[int, int]
    difference: FloatArray
    cov: FloatArray
    critical: float

    @property
    def w(self) -> FloatArray:
        """Per component: difference / its sigma."""
        return np.asarray(self.difference / np.sqrt(np.diag(self.cov)), dtype=np.float64)

    @property
    def component(self) -> int:
        """The component (0/1/2: X/Y/Z) of the largest |w|."""
        return int(np.argmax(np.abs(self.w)))

    @property
    def statistic(self) -> float:
        """max |w| over the components."""
        return float(np.max(np.abs(self.w)))

    @property
    def chi2(self) -> float:
        """D^T C_D^-1 D (3 degrees of freedom)."""
        return float(self.difference @ np.linalg.solve(self.cov, self.difference))

    @property
    def chi2_critical(self) -> float:
        """The chi-square bound at the false-alarm rate of the max-|w| test (Sidak)."""
        alpha = 1.0 - (1.0 - 2.0 * stats.norm.sf(self.critical)) ** 3
        return float(stats.chi2.isf(alpha, 3))

    @property
    def flagged(self) -> bool:
        return self.statistic > self.critical


@dataclass(frozen=True)
class NeighbourFinding:
    """What the flagged pairs say: ``kind`` "gross" (of centre ``photo``) or "step" (a new
    shift from ``photo`` on), the ``component`` of the largest test value ``w`` and the
    ``size`` (3,) [m]."""

    kind: str
    photo: int
    component: int
    w: float
    size: FloatArray


def vector_neighbours(photos: IntArray, d: FloatArray, diag: FloatArray, nxt: FloatArray,
                      critical: float = NEIGHBOUR_CRITICAL) -> tuple[VectorNeighbour, ...]:
    """The vector test of every neighbouring pair of a profile: ``photos`` in exposure order,
    ``d`` (k, 3) their offsets G - X; of the offsets' covariance C only the 3x3 blocks
    ``diag`` C[j, j] (k, 3, 3) and ``nxt`` C[j, j+1] (k-1, 3, 3)."""
    tests = []
    for k in range(len(photos) - 1):
        cov = diag[k] + diag[k + 1] - nxt[k] - nxt[k].T
        tests.append(VectorNeighbour((int(photos[k]), int(photos[k + 1])), d[k + 1] - d[k],
                                     0.5 * (cov + cov.T), critical))
    return tuple(tests)


def classify(tests: tuple[VectorNeighbour, ...]) -> tuple[NeighbourFinding, ...]:
    """Gross errors and steps from the flagged pairs (see the module docstring)."""
    found: list[NeighbourFinding] = []
    k = 0
    while k < len(tests):
        t = tests[k]
        if not t.flagged:
            k += 1
            continue
        nxt = tests[k + 1] if k + 1 < len(tests) else None
        a = t.component
        if nxt is not None and nxt.flagged and np.sign(t.w[a]) == -np.sign(nxt.w[a]):
            size = 0.5 * (t.difference - nxt.difference)
            found.append(NeighbourFinding("gross", t.photos[1], a,
                                          max(t.statistic, nxt.statistic), size))
            k += 2
            continue
        if k == 0:
            found.append(NeighbourFinding("gross", t.photos[0], a, t.statistic,
                                          -t.difference))
        elif k == len(tests) - 1:
            found.append(NeighbourFinding("gross", t.photos[1], a, t.statistic,
                                          t.difference.copy()))
        else:
            found.append(NeighbourFinding("step", t.photos[1], a, t.statistic,
                                          t.difference.copy()))
        k += 1
    return tuple(found)
