"""Local redundancy numbers and parameter precision from selected blocks of Q_xx.

Gauss-Markov model ``l + v = A x`` with weights ``p_i = sigma0^2 / sigma_i^2`` (sigma0 = 1
a priori, so ``p_i = 1 / sigma_i^2``), normal matrix ``N = A^T P A`` and cofactor matrix
``Q_xx = N^-1``. The unknowns split into camera-side ones c (exterior orientation and the
global parameters: self-calibration, GNSS shift/drift, lever arm, boresight) and object
points p (3 each). With the points eliminated, ``S = U - W V^-1 W^T`` is the reduced camera
system; its selected inverse (:mod:`solver.normals.selinv`) gives Q_cc on the pattern of the
Cholesky factor of S, and the point blocks follow from the Schur complement
(:mod:`solver.reliability.kernels`). For every scalar observation i:

    r_i = (Q_vv P)_ii = 1 - p_i a_i Q_xx a_i^T,        0 <= r_i <= 1,  sum r_i = n - u.

The x and y of an image point share a_i's parameters, so their errors are correlated
through Q_xx; r_i is the diagonal of the 2x2 block of Q_vv P, computed per component.

No dense inverse of the whole system is ever formed.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numba
import numpy as np
import numpy.typing as npt
import scipy.sparse as sp

from solver.normals.factor import cholesky
from solver.normals.selinv import SelectedInverse, selected_inversion, single_threaded_blas
from solver.reliability import kernels as kern

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]

MIN_ROWS_PER_RANGE = 10_000
KIND_CODES = {"image": 0, "control": 1, "gnss": 2, "imu": 3}


@dataclass(frozen=True)
class ObservationGroupSpec:
    """A variance-component group: ``kind`` one of image, control, gnss, imu."""

    name: str
    kind: str


@dataclass(frozen=True)
class LinearizedObservations:
    """The final linearized observation equations of an adjustment, one row per scalar
    observation component (image x and y are two rows of one ``unit``).

    ``cols``/``jac`` (n, K): camera-side columns (-1: padding) and their partial derivatives;
    ``point`` (n,) the object point (-1: none) with ``jac_point`` (n, 3);
    ``sigma`` (n,) a-priori sigma (sigma0 = 1); ``residual`` (n,) v = A dx - l at the
    solution (None for a design-only prediction); ``group`` (n,) index into ``groups``;
    ``component`` (n,) 0/1/2 (x/y/z or omega/phi/kappa); ``unit`` (n,) the measurement the
    row belongs to; ``photo`` (n,) its photo (-1: none); ``active`` (n,) False for rows
    rejected (left out of the adjustment, still carried for reporting); ``source_row`` (n,)
    the row in the block's observation array of the row's kind (-1: unknown).
    ``camera_centre`` (n_camera,): 0/1/2 for the X0/Y0/Z0 column of a photo, else -1;
    ``camera_photo`` (n_camera,): the photo of an EO column, else -1.
    """

    cols: IntArray
    jac: FloatArray
    point: IntArray
    jac_point: FloatArray
    sigma: FloatArray
    residual: FloatArray | None
    group: IntArray
    component: IntArray
    unit: IntArray
    photo: IntArray
    n_camera: int
    n_points: int
    groups: tuple[ObservationGroupSpec, ...]
    camera_centre: IntArray
    camera_photo: IntArray
    active: BoolArray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    source_row: IntArray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))

    def __post_init__(self) -> None:
        if self.active.shape[0] != self.n_rows:
            object.__setattr__(self, "active", np.ones(self.n_rows, dtype=bool))
        if self.source_row.shape[0] != self.n_rows:
            object.__setattr__(self, "source_row", np.full(self.n_rows, -1, dtype=np.int64))

    @property
    def n_rows(self) -> int:
        return int(self.sigma.shape[0])

    @property
    def weight(self) -> FloatArray:
        """p_i = 1 / sigma_i^2 for active rows, 0 for rejected ones."""
        return np.where(self.active, 1.0 / self.sigma**2, 0.0)

    @property
    def kind(self) -> IntArray:
        """Kind code per row (see ``KIND_CODES``)."""
        codes = np.array([KIND_CODES[g.kind] for g in self.groups], dtype=np.int64)
        return codes[self.group]

    def with_residual(self, residual: FloatArray | None) -> LinearizedObservations:
        return replace(self, residual=residual)


def camera_matrix(obs: LinearizedObservations, weighted: bool = False) -> sp.csr_matrix:
    """A_c (n, n_camera) as a sparse matrix (times sqrt(p) when ``weighted``)."""
    ok = obs.cols >= 0
    rows = np.broadcast_to(np.arange(obs.n_rows)[:, None], obs.cols.shape)[ok]
    scale = np.sqrt(obs.weight)[:, None] if weighted else np.ones((obs.n_rows, 1))
    vals = (obs.jac * scale)[ok]
    return sp.csr_matrix((vals, (rows, obs.cols[ok])), shape=(obs.n_rows, obs.n_camera))


def point_matrix(obs: LinearizedObservations, weighted: bool = False) -> sp.csr_matrix:
    """A_p (n, 3 n_points) as a sparse matrix (times sqrt(p) when ``weighted``)."""
    on = obs.point >= 0
    rows = np.repeat(np.flatnonzero(on), 3)
    cols = (3 * obs.point[on][:, None] + np.arange(3)).ravel()
    scale = np.sqrt(obs.weight)[on][:, None] if weighted else np.ones((int(on.sum()), 1))
    vals = (obs.jac_point[on] * scale).ravel()
    return sp.csr_matrix((vals, (rows, cols)), shape=(obs.n_rows, 3 * obs.n_points))


def point_normals(obs: LinearizedObservations) -> FloatArray:
    """V_k = sum p a_p^T a_p per point (m, 3, 3), with 1 on the diagonal of components
    no observation touches (fixed components)."""
    on = obs.point >= 0
    ap = obs.jac_point[on]
    outer = obs.weight[on][:, None, None] * ap[:, :, None] * ap[:, None, :]
    v = np.zeros((obs.n_points, 3, 3))
    np.add.at(v, obs.point[on], outer)
    diag = np.einsum("kii->ki", v)
    diag[diag == 0.0] = 1.0
    return v


def reduced_camera_system(obs: LinearizedObservations) -> sp.csc_matrix:
    """S = U - W V^-1 W^T, with 1 on the diagonal of camera columns nothing observes."""
    ac = camera_matrix(obs, weighted=True)
    apm = point_matrix(obs, weighted=True)
    vinv = np.linalg.inv(point_normals(obs))
    w = (ac.T @ apm).tocsr()
    s = (ac.T @ ac - w @ sp.block_diag(list(vinv), format="csr") @ w.T).tocsc()
    empty = np.asarray(abs(ac).sum(axis=0)).ravel() == 0.0
    if empty.any():
        s = s + sp.diags(empty.astype(np.float64), format="csc")
    return ((s + s.T) * 0.5).tocsc()


@dataclass(frozen=True, eq=False)
class PointCoupling:
    """Per point k, on its camera-side support S_k = ``columns[ptr[k]:ptr[k+1]]``:
    ``wv`` = W_k V_k^-1 and ``h`` = Q_cc[S_k, S_k] W_k V_k^-1 = -Q_cp[S_k, k], each
    (|S_k|, 3) row-major at offset ``3 ptr[k]``."""

    ptr: IntArray
    columns: IntArray
    wv: FloatArray
    h: FloatArray

    def block(self, k: int) -> tuple[IntArray, FloatArray, FloatArray]:
        """(S_k, W_k V_k^-1, -Q_cp[S_k, k]) of point k."""
        a, b = int(self.ptr[k]), int(self.ptr[k + 1])
        return self.columns[a:b], self.wv[3 * a : 3 * b].reshape(-1, 3), self.h[
            3 * a : 3 * b].reshape(-1, 3)


@dataclass(frozen=True, eq=False)
class Cofactors:
    """Selected blocks of Q_xx: Q_cc on the factor's pattern, Q_pp per point, and
    a_i Q_xx a_i^T per row."""

    factor: Any  # CHOLMOD factor of S
    selected: SelectedInverse
    camera_diagonal: FloatArray  # diag(Q_cc), (n_camera,)
    point_blocks: FloatArray  # Q_pp, (n_points, 3, 3)
    aqa: FloatArray  # a_i Q_xx a_i^T, (n,)
    coupling: PointCoupling

    def camera_columns(self, columns: npt.ArrayLike) -> FloatArray:
        """Q_cc[:, columns] (n_camera, k): from the selected inverse where the factor's
        pattern holds a column whole (a camera's APs are coupled to nearly every photo), by
        solves with the factor for the others (e.g. the shift of one GNSS profile)."""
        cols = np.asarray(columns, dtype=np.int64)
        q = self.selected.columns(cols)
        solve = np.flatnonzero(np.isnan(q).any(axis=0))
        if solve.size:
            e = np.zeros((q.shape[0], solve.size))
            e[cols[solve], np.arange(solve.size)] = 1.0
            q[:, solve] = np.asarray(self.factor.solve_A(e)).reshape(q.shape[0], -1)
        return q

    def camera_block(self, columns: npt.ArrayLike) -> FloatArray:
        """Q_cc[columns][:, columns] (e.g. the self-calibration parameters)."""
        return self.selected.block(columns, columns)


def factorize(obs: LinearizedObservations) -> Any:
    """CHOLMOD factor of the reduced camera system of ``obs``."""
    return cholesky(reduced_camera_system(obs))


def point_ranges(point_ptr: IntArray) -> IntArray:
    """Bounds of point ranges with about equal numbers of rows for the parallel point
    pass: a few per thread on large blocks (the cost per row varies with the point's
    support), one on small ones (where a thread costs more than it saves)."""
    n_rows = int(point_ptr[-1])
    n = max(1, min(4 * numba.get_num_threads(), n_rows // MIN_ROWS_PER_RANGE))
    bounds = np.searchsorted(point_ptr, np.linspace(0, n_rows, n + 1), side="left")
    bounds[0], bounds[-1] = 0, len(point_ptr) - 1
    return bounds.astype(np.int64)


def cofactors(obs: LinearizedObservations, factor: Any | None = None) -> Cofactors:
    """a_i Q_xx a_i^T for every row, diag(Q_cc) and Q_pp, from the factor of S.

    ``factor`` must be a CHOLMOD factor of S (:func:`reduced_camera_system`) for the same
    weights and active rows; computed here when not given.
    """
    if factor is None:
        factor = factorize(obs)
    sel = selected_inversion(factor)
    st, sn, rp, ri, pp, z = sel.kernel_arrays()
    weight = obs.weight
    on = (obs.point >= 0) & (weight > 0)
    order = np.flatnonzero(on)[np.argsort(obs.point[on], kind="stable")]
    ptr = np.r_[0, np.cumsum(np.bincount(obs.point[on], minlength=obs.n_points))]
    cols = np.ascontiguousarray(obs.cols, dtype=np.int64)
    jac = np.ascontiguousarray(obs.jac, dtype=np.float64)
    ptr = ptr.astype(np.int64)
    order = order.astype(np.int64)
    sup_ptr, sup_idx = kern.point_supports(ptr, order, cols, jac, obs.n_camera)
    aqa = np.zeros(obs.n_rows)
    qpp = np.zeros((obs.n_points, 3, 3))
    wv = np.zeros(3 * sup_idx.shape[0])
    h = np.zeros(3 * sup_idx.shape[0])
    others = np.flatnonzero(obs.point < 0)
    with single_threaded_blas():
        kern.point_pass(ptr, order, cols, jac,
                        np.ascontiguousarray(obs.jac_point, dtype=np.float64), weight, sup_ptr,
                        sup_idx, sel.inverse_perm, st, sn, rp, ri, pp, z, aqa, qpp, wv, h,
                        point_ranges(ptr))
        kern.camera_pass(others.astype(np.int64), cols, jac, obs.active, sel.inverse_perm, st,
                         sn, rp, ri, pp, z, aqa)
    _rejected_rows(obs, sel, qpp, aqa)
    diag = kern.camera_diagonal(sel.inverse_perm, st, sn, rp, ri, pp, z)
    return Cofactors(factor, sel, diag, qpp, aqa, PointCoupling(sup_ptr, sup_idx, wv, h))


def _rejected_rows(
    obs: LinearizedObservations, sel: SelectedInverse, qpp: FloatArray, aqa: FloatArray
) -> None:
    """a Q a^T of rejected rows on points (predicted, not part of the adjustment): used
    only to report their redundancy as if re-inserted; camera-only rows are already done.
    """
    rej = np.flatnonzero((obs.point >= 0) & ~obs.active)
    if rej.size == 0:
        return
    only_point = (obs.cols[rej] < 0).all(axis=1)
    for i in rej[only_point]:
        ap = obs.jac_point[i]
        aqa[i] = ap @ qpp[obs.point[i]] @ ap
    aqa[rej[~only_point]] = np.nan


def redundancy_numbers(obs: LinearizedObservations, cof: Cofactors) -> FloatArray:
    """r_i = 1 - p_i a_i Q_xx a_i^T (NaN for rejected rows whose r is not available).

    For a rejected row, ``1 - p a Q a^T`` of the adjustment without it is reported
    as ``1 / (1 + p a Q a^T)``: the redundancy it would have if re-inserted.
    """
    p = 1.0 / obs.sigma**2
    pa = p * cof.aqa
    return np.where(obs.active, 1.0 - pa, 1.0 / (1.0 + pa))
