"""Test support: linear Gauss-Markov models of simulated blocks, and a dense reference.

The design matrix A is the collinearity Jacobian at the true geometry of a simulated block
(finite differences of :func:`solver.geometry.project`), with a 3-parameter camera model
(principal distance, principal point) and a GNSS shift per profile as global unknowns.
Observations are l = A x_true + e with x_true = 0 (increments), so the linear model holds
exactly and the statistics can be checked against their distributions.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import scipy.sparse as sp

from solver.block import Block
from solver.geometry import project, rotation_matrix
from solver.normals.factor import cholesky
from solver.reliability.redundancy import (
    LinearizedObservations,
    ObservationGroupSpec,
    camera_matrix,
    point_matrix,
)

FloatArray = np.ndarray


def _image_jacobian(block: Block, eo: FloatArray, xyz: FloatArray) -> tuple[FloatArray, ...]:
    img = block.image
    cam = block.photo_camera[img.photo]
    c = np.array([block.cameras[k].principal_distance for k in cam])

    def f(e: FloatArray, x: FloatArray, cc: FloatArray) -> FloatArray:
        return project(e[:, :3], rotation_matrix(e[:, 3:]), x, cc)

    e0, x0 = eo[img.photo], xyz[img.point]
    base = f(e0, x0, c)
    j_eo = np.empty((len(c), 2, 6))
    for t, h in enumerate([1e-3, 1e-3, 1e-3, 1e-7, 1e-7, 1e-7]):
        d = np.zeros(6)
        d[t] = h
        j_eo[:, :, t] = (f(e0 + d, x0, c) - f(e0 - d, x0, c)) / (2 * h)
    j_pt = -j_eo[:, :, :3].copy()
    j_cam = np.zeros((len(c), 2, 3))
    j_cam[:, :, 0] = base / c[:, None]
    j_cam[:, 0, 1] = 1.0
    j_cam[:, 1, 2] = 1.0
    return j_eo, j_pt, j_cam, cam


@dataclass(frozen=True)
class LinearBlock:
    """A linear model of a block: ``obs`` (residual None) and the true errors ``e``."""

    obs: LinearizedObservations
    errors: FloatArray  # true errors e per row, the observation l = e
    n_photos: int


def _rows(block: Block, with_camera: bool) -> dict[str, list[FloatArray]]:
    eo, xyz = block.photo_eo, block.point_xyz
    n_ph = block.n_photos
    n_glob_cam = 3 * len(block.cameras) if with_camera else 0
    shift0 = 6 * n_ph + n_glob_cam
    out: dict[str, list[FloatArray]] = {k: [] for k in
                                       ("cols", "jac", "point", "jp", "sigma", "group", "comp",
                                        "unit", "photo")}
    width = 9

    def add(cols, jac, point, jp, sigma, group, comp, unit, photo):  # type: ignore[no-untyped-def]
        pad = width - cols.shape[1]
        out["cols"].append(np.pad(cols, ((0, 0), (0, pad)), constant_values=-1))
        out["jac"].append(np.pad(jac, ((0, 0), (0, pad))))
        for k, v in zip(("point", "jp", "sigma", "group", "comp", "unit", "photo"),
                        (point, jp, sigma, group, comp, unit, photo), strict=True):
            out[k].append(v)

    img = block.image
    k = len(img.photo)
    j_eo, j_pt, j_cam, cam = _image_jacobian(block, eo, xyz)
    cols = 6 * img.photo[:, None] + np.arange(6)
    jac = j_eo
    if with_camera:
        cols = np.c_[cols, shift0 - n_glob_cam + 3 * cam[:, None] + np.arange(3)]
        jac = np.concatenate([j_eo, j_cam], axis=2)
    add(np.repeat(cols, 2, axis=0), jac.reshape(2 * k, -1), np.repeat(img.point, 2),
        j_pt.reshape(2 * k, 3), img.sigma.ravel(), np.repeat(img.group, 2),
        np.tile([0, 1], k), np.repeat(np.arange(k), 2), np.repeat(img.photo, 2))
    unit = k
    ctl = block.control
    kinds = block.point_kind
    for i in range(len(ctl.point)):
        if kinds[ctl.point[i]] == "check":
            continue
        comps = {"full": [0, 1, 2], "horizontal": [0, 1], "vertical": [2]}[ctl.use[i]]
        for c in comps:
            if ctl.sigma[i, c] <= 0:
                continue
            jp = np.zeros((1, 3))
            jp[0, c] = 1.0
            add(np.zeros((1, 0), np.int64), np.zeros((1, 0)), np.array([ctl.point[i]]), jp,
                np.array([ctl.sigma[i, c]]), np.array([ctl.group[i]]), np.array([c]),
                np.array([unit]), np.array([-1]))
        unit += 1
    g = block.gnss
    for i in range(len(g.photo)):
        j, prof = g.photo[i], block.photo_profile[g.photo[i]]
        cols3 = np.c_[6 * j + np.arange(3), shift0 + 3 * prof + np.arange(3)]
        add(cols3, np.ones((3, 2)), np.full(3, -1), np.zeros((3, 3)), g.sigma[i],
            np.full(3, g.group[i]), np.arange(3), np.full(3, unit), np.full(3, j))
        unit += 1
    m = block.imu
    for i in range(len(m.photo)):
        j = m.photo[i]
        add((6 * j + 3 + np.arange(3))[:, None], np.ones((3, 1)), np.full(3, -1),
            np.zeros((3, 3)), m.sigma[i], np.full(3, m.group[i]), np.arange(3),
            np.full(3, unit), np.full(3, j))
        unit += 1
    return out


def linear_block(block: Block, seed: int = 0, with_camera: bool = True) -> LinearBlock:
    """The linear model of ``block`` at its true geometry (``photo_eo``/``point_xyz``
    must hold the truth) with errors drawn from the a-priori sigmas."""
    out = _rows(block, with_camera)
    cat = {k: np.concatenate(v) for k, v in out.items()}
    n_ph = block.n_photos
    n_prof = len(block.profiles)
    n_cam = 6 * n_ph + (3 * len(block.cameras) if with_camera else 0) + 3 * n_prof
    centre = np.full(n_cam, -1, np.int64)
    centre[: 6 * n_ph] = np.tile([0, 1, 2, -1, -1, -1], n_ph)
    photo = np.full(n_cam, -1, np.int64)
    photo[: 6 * n_ph] = np.repeat(np.arange(n_ph), 6)
    groups = tuple(ObservationGroupSpec(g.name, g.kind) for g in block.groups)
    obs = LinearizedObservations(
        cols=cat["cols"].astype(np.int64), jac=cat["jac"], point=cat["point"].astype(np.int64),
        jac_point=cat["jp"], sigma=cat["sigma"], residual=None,
        group=cat["group"].astype(np.int64), component=cat["comp"].astype(np.int64),
        unit=cat["unit"].astype(np.int64), photo=cat["photo"].astype(np.int64),
        n_camera=n_cam, n_points=block.n_points, groups=groups, camera_centre=centre,
        camera_photo=photo,
    )
    rng = np.random.default_rng(seed)
    return LinearBlock(obs, rng.normal(size=obs.n_rows) * obs.sigma, n_ph)


def design_matrix(obs: LinearizedObservations) -> sp.csr_matrix:
    """A = [A_c, A_p] (unweighted), columns: camera side, then 3 per point."""
    return sp.hstack([camera_matrix(obs), point_matrix(obs)]).tocsr()


def adjust_linear(obs: LinearizedObservations, observed: FloatArray) -> LinearizedObservations:
    """Least squares x = N^-1 A^T P l on the active rows; v = A x - l for all rows
    (l = ``observed``)."""
    a = design_matrix(obs)
    p = obs.weight
    n = (a.T @ sp.diags(p) @ a).tocsc()
    unused = np.asarray(abs(n).sum(axis=0)).ravel() == 0.0
    n = n + sp.diags(unused.astype(float))
    x = cholesky(n.tocsc())(a.T @ (p * observed))
    return replace(obs, residual=a @ x - observed)


def dense_reference(obs: LinearizedObservations) -> dict[str, FloatArray]:
    """r_i, sigmas (cofactor-based) via the full dense inverse Q_xx = N^-1."""
    a = design_matrix(obs).toarray()
    p = obs.weight
    n = a.T @ (p[:, None] * a)
    unused = np.abs(n).sum(axis=0) == 0.0
    n[unused, unused] = 1.0
    q = np.linalg.inv(n)
    aqa = np.einsum("ij,jk,ik->i", a, q, a)
    r = 1.0 - p * aqa
    return {"r": r, "q_diag": np.diag(q), "u": np.array(int((~unused).sum())), "aqa": aqa}


def linear_adjuster(obs: LinearizedObservations, errors: FloatArray):  # type: ignore[no-untyped-def]
    """``adjust(scale, active)`` for :mod:`solver.reliability.vce` on a linear model with l =
    errors."""
    base = obs.sigma.copy()

    def adjust(scale: FloatArray, active: np.ndarray | None):  # type: ignore[no-untyped-def]
        act = np.ones(obs.n_rows, bool) if active is None or active.size == 0 else active
        o = replace(obs, sigma=base * np.asarray(scale)[obs.group], active=act)
        return adjust_linear(o, errors), None

    return adjust
