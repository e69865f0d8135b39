"""The covariance C of a GNSS profile's offsets d = G - X, never formed densely.

``C = Sigma_G + s0^2 E S^-1 E^T`` (3k x 3k for k centres; E picks the X0, Y0, Z0
camera-side columns of the profile's photos, S the reduced camera system of the photo-only
adjustment) is dense, but it is a diagonal plus a low-rank term of a *sparse* inverse, so
everything the GLS data snooping needs costs a sparse factorization, not O(k^2) or O(k^3):

- **Woodbury**: with W = Sigma_G^-1 (diagonal) and ``M = S / s0^2 + E^T W E`` (S with the
  profile's GNSS weights added on its diagonal, as sparse as S),
  ``C^-1 = W - W E M^-1 E^T W``. Leaving a centre out of C (restricting C to the kept rows)
  is the same as giving it zero weight in W: vectors keep the profile's full length and
  C^-1 v is zero on the rows left out.
- **unit alternatives** need diag(C^-1) = ``W - W^2 diag(E M^-1 E^T)``: diagonal entries of
  M^-1, from the selected inversion (:mod:`solver.normals.selinv`) of its factor.
- **step alternatives** ``c_j = sum_{i >= j} e_i`` (one component a) need
  ``c_j^T C^-1 c_j = sum_{i>=j} W_i - b_j^T M^-1 b_j``, ``b_j = sum_{i>=j} W_i f_i`` (f_i the
  unit camera vector of centre i): the variances of cumulative sums of the entries of
  xi ~ N(0, M^-1). They are diagonal entries of an inverse too: a chain of 3k auxiliary
  variables ``s_j = s_j+1 + W_j xi_f(j) + eps_j`` (eps_j ~ N(0, tau_j) independent, s_k+1 = 0)
  has the sparse joint precision ``A = [[M, 0], [0, 0]] + sum_j a_j a_j^T / tau_j``
  (a_j = d r_j / d(xi, s), r_j = s_j - s_j+1 - W_j xi_f(j)), whose xi block of the inverse is
  still M^-1, and ``Var(s_j) = b_j^T M^-1 b_j + sum_{i>=j} tau_i`` exactly. The chain follows
  the profile, whose neighbouring centres are neighbours in S already, so A fills in about
  as M does; one factorization and one selected inversion of A (the cost of a factorization)
  give every diagonal entry needed, and the factor applies M^-1 (A^-1 on [r; 0]).
  tau_j = W_j keeps A as well scaled as M.
- the **neighbour tests** need the 3x3 diagonal and first off-diagonal blocks of C: entries
  of S^-1 from the selected inversion of the photo-only factor (by solves where a pair of
  consecutive centres lies outside the factor's pattern).

Centres left out (the gross errors, r) are taken out of C^-1 of the whole profile, not by a
new factorization: ``C_kept^-1 = [C^-1 - Z K^-1 Z^T]_kept`` with ``Z = C^-1 E_r`` (3 solves
per centre) and ``K = Z_rr``, the inverse of a restriction being the Schur complement of the
inverse. C^-1 of the design's columns (shift, time, step, d: the same full-length vectors in
every round) is cached, so a round of the snooping costs no solve but for a new step or a
new gross centre; the suffix forms of the kept centres follow from those of all centres and
Z in O(k g^2) for g centres left out.

:class:`DenseOffsets` gives the same answers from an explicit C (synthetic profiles in the
tests); the block check always uses :class:`SparseOffsets`.
"""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np
import numpy.typing as npt
import scipy.sparse as sp
from numba import njit

from solver.block import FloatArray, IntArray
from solver.normals.factor import analyze
from solver.normals.selinv import lookup_entry, selected_inversion

BoolArray = npt.NDArray[np.bool_]


class KeptOffsets(Protocol):
    """C restricted to the ``kept`` centres (a boolean mask over the profile), applied in
    the profile's full length (3k rows; rows left out are ignored in, and zero out)."""

    kept: BoolArray

    def inverse(self, key: tuple[object, ...], v: FloatArray) -> FloatArray:
        """C_kept^-1 v for v (3k, m); ``key`` names v (the same key, the same v), C^-1 v of
        the whole profile is kept under it."""
        ...

    def inverse_diagonal(self) -> FloatArray:
        """diag(C_kept^-1) (3k,)."""
        ...

    def inverse_suffix(self) -> FloatArray:
        """(k, 3): c^T C_kept^-1 c for c the sum of the unit vectors of component a of the
        kept centres from centre j on."""
        ...


class OffsetCovariance(Protocol):
    """The covariance C of a profile's offsets (k centres)."""

    n: int

    def kept(self, mask: BoolArray) -> KeptOffsets:
        """C restricted to the centres of ``mask``."""
        ...

    def bands(self) -> tuple[FloatArray, FloatArray]:
        """The 3x3 blocks C[j, j] (k, 3, 3) and C[j, j+1] (k-1, 3, 3)."""
        ...


class _Inverse:
    """C^-1 of the whole profile: ``solve``, its diagonal and suffix forms (subclasses),
    and C^-1 v cached by key."""

    n: int
    diagonal: FloatArray  # diag(C^-1) (3k,)
    suffix: FloatArray  # (k, 3) c_j^T C^-1 c_j over all centres

    def __init__(self) -> None:
        self._cache: dict[tuple[object, ...], FloatArray] = {}

    def solve(self, v: FloatArray) -> FloatArray:
        raise NotImplementedError

    def cached(self, key: tuple[object, ...], v: FloatArray) -> FloatArray:
        if key not in self._cache:
            self._cache[key] = self.solve(v)
        return self._cache[key]

    def kept(self, mask: BoolArray) -> Kept:
        return Kept(self, np.asarray(mask, dtype=bool))


class Kept:
    """:class:`KeptOffsets` from C^-1 of the whole profile and the centres left out."""

    def __init__(self, base: _Inverse, mask: BoolArray) -> None:
        self.kept = mask
        self.base = base
        self.removed = np.flatnonzero(~mask)
        self.rows = (3 * self.removed[:, None] + np.arange(3)).ravel()
        units = [base.cached(("unit", int(r)), _unit_columns(base.n, int(r)))
                 for r in self.removed]
        self.z = np.hstack(units) if units else np.zeros((3 * base.n, 0))
        k = self.z[self.rows]
        self.k_inv = np.linalg.inv(0.5 * (k + k.T)) if len(self.rows) else k

    def inverse(self, key: tuple[object, ...], v: FloatArray) -> FloatArray:
        v = np.asarray(v, dtype=np.float64).reshape(3 * self.base.n, -1)
        u = self.base.cached(key, v) - self.z @ v[self.rows]
        out = u - self.z @ (self.k_inv @ u[self.rows])
        out[self.rows] = 0.0
        return np.asarray(out, dtype=np.float64)

    def inverse_diagonal(self) -> FloatArray:
        out = self.base.diagonal - np.einsum("ij,jk,ik->i", self.z, self.k_inv, self.z)
        out[self.rows] = 0.0
        return np.asarray(out, dtype=np.float64)

    def inverse_suffix(self) -> FloatArray:
        if not len(self.removed):
            return self.base.suffix.copy()
        n, out = self.base.n, np.empty((self.base.n, 3))
        later = (self.removed[None, :] >= np.arange(n)[:, None]).astype(np.float64)  # r >= j
        for a in range(3):
            za = self.z[a::3]  # (k, 3g): rows of component a
            own = za[:, a::3]  # columns (r, a)
            cross = np.sum(later * _suffix(own), axis=1)
            self_ = np.einsum("jm,mn,jn->j", later, own[self.removed], later)
            full = self.base.suffix[:, a] - 2.0 * cross + self_
            zk = za * self.kept[:, None]
            y = _suffix(zk)
            out[:, a] = full - np.einsum("ij,jk,ik->i", y, self.k_inv, y)
        return out


def _unit_columns(n: int, r: int) -> FloatArray:
    """E_r (3k, 3): the unit vectors of centre r."""
    e = np.zeros((3 * n, 3))
    e[3 * r + np.arange(3), np.arange(3)] = 1.0
    return e


def band_blocks(c: FloatArray) -> tuple[FloatArray, FloatArray]:
    """The 3x3 diagonal blocks (k, 3, 3) and first upper off-diagonal blocks (k-1, 3, 3)
    of a dense C (3k, 3k)."""
    k = c.shape[0] // 3
    blocks = c.reshape(k, 3, k, 3)
    j = np.arange(k)
    return blocks[j, :, j, :].copy(), blocks[j[:-1], :, j[:-1] + 1, :].copy()


class DenseOffsets(_Inverse):
    """:class:`OffsetCovariance` of an explicit C (3k, 3k)."""

    def __init__(self, c: FloatArray) -> None:
        super().__init__()
        self.c = np.asarray(c, dtype=np.float64)
        self.n = self.c.shape[0] // 3
        self.ci = np.linalg.inv(self.c)
        self.diagonal = np.asarray(np.diag(self.ci), dtype=np.float64).copy()
        self.suffix = np.empty((self.n, 3))
        for a in range(3):
            q = self.ci[a::3, a::3][::-1, ::-1].cumsum(axis=0).cumsum(axis=1)
            self.suffix[:, a] = np.diag(q)[::-1]

    def solve(self, v: FloatArray) -> FloatArray:
        return np.asarray(self.ci @ v, dtype=np.float64)

    def bands(self) -> tuple[FloatArray, FloatArray]:
        return band_blocks(self.c)


def _suffix(x: FloatArray) -> FloatArray:
    """Sums from row j to the end, per column."""
    return np.asarray(np.cumsum(x[::-1], axis=0)[::-1], dtype=np.float64)


def symmetric(s: sp.spmatrix) -> sp.csc_matrix:
    """The full symmetric matrix of S given whole or as its lower triangle."""
    lower = sp.tril(s, format="csc")
    return sp.csc_matrix(lower + sp.tril(lower, -1, format="csc").T)


class SparseOffsets(_Inverse):
    """:class:`OffsetCovariance` ``Sigma_G + s0^2 E S^-1 E^T`` of k centres: ``s`` the
    reduced camera system (sparse, whole or lower triangle), ``s_factor`` its CHOLMOD
    factor (applies S^-1), ``s0``, ``cols`` (k, 3) the X0/Y0/Z0 columns of the centres'
    photos, ``sigma`` (k, 3) their GNSS sigmas."""

    def __init__(self, s: sp.spmatrix, s_factor: Any, s0: float, cols: IntArray,
                 sigma: FloatArray) -> None:
        super().__init__()
        self.s = symmetric(s)
        self.s_factor = s_factor
        self.s0 = float(s0)
        self.cols = np.asarray(cols, dtype=np.int64).reshape(-1, 3)
        self.n = self.cols.shape[0]
        self.weight = 1.0 / np.asarray(sigma, dtype=np.float64).reshape(-1, 3) ** 2
        n_cam, k = self.s.shape[0], self.n
        self.e = sp.csr_matrix((np.ones(3 * k), (np.arange(3 * k), self.cols.ravel())),
                               shape=(3 * k, n_cam))
        a = self._augmented()
        self.factor = analyze(a, mode="supernodal", ordering_method="metis")
        self.factor.cholesky_inplace(a)
        inv = selected_inversion(self.factor)
        idx = np.concatenate([self.cols.ravel(), n_cam + np.arange(3 * k)])
        diag = inv.entries(idx, idx)
        w = self.weight.ravel()
        self.diagonal = w - w**2 * diag[: 3 * k]  # W - W^2 diag(E M^-1 E^T)
        var_s = diag[3 * k :].reshape(3, k).T  # Var(s_j) (k, 3); tau = W
        self.suffix = 2.0 * _suffix(self.weight) - var_s

    def solve(self, v: FloatArray) -> FloatArray:
        """C^-1 v = W v - W E M^-1 E^T W v (M^-1 r: the xi part of A^-1 [r; 0])."""
        v = np.asarray(v, dtype=np.float64)
        flat = v.reshape(v.shape[0], -1)
        w = self.weight.ravel()[:, None]
        n_cam = self.s.shape[0]
        rhs = np.zeros((n_cam + 3 * self.n, flat.shape[1]))
        rhs[:n_cam] = self.e.T @ (w * flat)
        x = np.asarray(self.factor(rhs)).reshape(rhs.shape)[:n_cam]
        return np.asarray((w * (flat - self.e @ x)).reshape(v.shape), dtype=np.float64)

    def _augmented(self) -> sp.csc_matrix:
        """The lower triangle of A (N + 3k square) of the chains, tau_j = W_j (see the
        module docstring)."""
        n_cam, k = self.s.shape[0], self.n
        s = sp.tril(self.s, format="coo")  # CHOLMOD reads the lower triangle
        rows, cols = [s.row, self.cols.ravel()], [s.col, self.cols.ravel()]
        vals = [s.data / self.s0**2, self.weight.ravel()]
        chain = n_cam + np.arange(3 * k).reshape(3, k).T  # (k, 3): s_j of component a
        nxt = np.vstack([chain[1:], np.full((1, 3), -1)])
        for (vi, vj), (ci, cj) in self._chain_terms(chain, nxt):
            ok = (vj >= 0) & (vi >= vj)
            rows.append(vi[ok])
            cols.append(vj[ok])
            vals.append((ci * cj)[ok])
        size = n_cam + 3 * k
        return sp.csc_matrix((np.concatenate(vals), (np.concatenate(rows),
                                                     np.concatenate(cols))),
                             shape=(size, size))

    def _chain_terms(self, chain: IntArray, nxt: IntArray
                     ) -> list[tuple[tuple[IntArray, IntArray], tuple[FloatArray, FloatArray]]]:
        """The 9 (row, column) products of a_j a_j^T / tau_j: the variables (s_j, s_j+1,
        xi_f(j)) with coefficients (1, -1, -W_j) / sqrt(tau_j), tau_j = W_j; a missing
        s_k+1 is -1."""
        root = 1.0 / np.sqrt(self.weight.ravel())
        var = [chain.ravel(), nxt.ravel(), self.cols.ravel()]
        coef = [root, -root, -self.weight.ravel() * root]
        return [((var[p], var[q]), (coef[p], coef[q])) for p in range(3) for q in range(3)]

    def bands(self) -> tuple[FloatArray, FloatArray]:
        inv = selected_inversion(self.s_factor)
        diag = _entries(inv, self.cols[:, :, None], self.cols[:, None, :])
        nxt = _entries(inv, self.cols[:-1, :, None], self.cols[1:, None, :])
        missing = np.flatnonzero(np.isnan(nxt).any(axis=(1, 2)))
        if missing.size:
            nxt[missing] = self._solved_pairs(missing)
        diag = self.s0**2 * 0.5 * (diag + diag.transpose(0, 2, 1))
        diag[:, np.arange(3), np.arange(3)] += 1.0 / self.weight
        return diag, self.s0**2 * nxt

    def _solved_pairs(self, pairs: IntArray) -> FloatArray:
        """S^-1[cols_j, cols_j+1] (m, 3, 3) of the ``pairs`` j by solves."""
        unit = np.zeros((self.s.shape[0], 3 * len(pairs)))
        later = self.cols[pairs + 1].ravel()
        unit[later, np.arange(len(later))] = 1.0
        q = np.asarray(self.s_factor(unit)).reshape(self.s.shape[0], len(pairs), 3)
        return np.stack([q[self.cols[j], m, :] for m, j in enumerate(pairs)])


def _entries(inv: Any, rows: IntArray, cols: IntArray) -> FloatArray:
    """Selected-inverse entries Q[rows, cols] (broadcast), NaN outside the pattern."""
    r, c = np.broadcast_arrays(rows, cols)
    out = _lookup_many(inv.inverse_perm[r.ravel()], inv.inverse_perm[c.ravel()],
                       *inv.kernel_arrays())
    return np.asarray(out.reshape(r.shape), dtype=np.float64)


@njit(cache=True)
def _lookup_many(pi: IntArray, pj: IntArray, start: IntArray, sn_of: IntArray,
                 rows_ptr: IntArray, rows_idx: IntArray, pan_ptr: IntArray, z: FloatArray
                 ) -> FloatArray:  # pragma: no cover - numba
    out = np.empty(pi.shape[0])
    for k in range(pi.shape[0]):
        out[k] = lookup_entry(pi[k], pj[k], start, sn_of, rows_ptr, rows_idx, pan_ptr, z)
    return out
