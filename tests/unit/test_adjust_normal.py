"""The kept normal system is what its docstring says: checked against a dense build from the
per-observation Jacobians it stores."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from solver.adjustment.adjust import adjust
from solver.config import AdjustmentConfig, ImuConfig, SelfCalibrationConfig
from solver.simulation.simulate import BlockDesign, simulate


def _dense_design(normal) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # type: ignore[no-untyped-def]
    lay, o, lin, bld = normal.layout, normal.observations, normal.linearization, normal.builder
    n_c = lay.n_camera_side
    n = n_c + 3 * lay.n_points
    rows, weights, resid = [], [], []
    img = o.image
    ap_cols = lay.camera_side(lay.ap_index)[img.camera] if bld.n_ap else None
    for k in range(len(img.photo)):
        for r in range(2):
            a = np.zeros(n)
            a[6 * img.photo[k]: 6 * img.photo[k] + 6] = lin.j_eo[k, r]
            p0 = n_c + 3 * img.point[k]
            a[p0: p0 + 3] = lin.j_point[k, r]
            if ap_cols is not None:
                ok = ap_cols[k] >= 0
                a[ap_cols[k][ok]] = lin.j_ap[k, r][ok]
            rows.append(a)
            weights.append(img.weight[k, r])
            resid.append(lin.v_image[k, r])
    for jac, terms, v in ((lin.j_gnss, o.gnss, lin.v_gnss), (lin.j_imu, o.imu, lin.v_imu)):
        for k in range(len(terms.photo)):
            for r in range(3):
                a = np.zeros(n)
                ok = terms.columns[k] >= 0
                a[terms.columns[k][ok]] = jac[k, r][ok]
                rows.append(a)
                weights.append(terms.weight[k, r])
                resid.append(v[k, r])
    for k in range(len(o.control.point)):
        a = np.zeros(n)
        a[n_c + 3 * o.control.point[k] + o.control.component[k]] = 1.0
        rows.append(a)
        weights.append(o.control.weight[k])
        resid.append(lin.v_control[k])
    return np.array(rows), np.array(weights), np.array(resid)


def test_reduced_system_and_factor_match_the_dense_normal_matrix() -> None:
    block = simulate(BlockDesign(strips=2, photos_per_strip=5, imu=True, seed=4,
                                 tie_points_per_photo=15)).block
    r = adjust(block, AdjustmentConfig(self_calibration=SelfCalibrationConfig("ebner12"),
                                       imu=ImuConfig(boresight="block")))
    normal = r.normal
    a, w, v = _dense_design(normal)
    lay = normal.layout
    n_c = lay.n_camera_side
    free_c = np.flatnonzero(normal.builder.colmap >= 0)
    pts = np.flatnonzero(np.repeat(lay.point_active, 3) & ~lay.point_fixed.ravel()) + n_c
    keep = np.r_[free_c, pts]
    nmat = a[:, keep].T @ (a[:, keep] * w[:, None])
    b = -a[:, keep].T @ (w * v)
    nc = len(free_c)
    ncc, ncp, npp = nmat[:nc, :nc], nmat[:nc, nc:], nmat[nc:, nc:]
    s_dense = ncc - ncp @ np.linalg.solve(npp, ncp.T)
    lower = normal.builder.pattern.matrix(normal.reduction.s_data).toarray()
    s_sparse = lower + np.tril(lower, -1).T
    np.testing.assert_allclose(s_sparse[np.ix_(free_c, free_c)], s_dense, rtol=1e-9,
                               atol=1e-9 * np.abs(s_dense).max())
    # The factor solves with S: Q_cc columns equal the dense inverse's.
    e = np.zeros(n_c)
    e[free_c[:5]] = 1.0
    q_sparse = normal.factor.solve(e)[free_c]
    q_dense = np.linalg.inv(nmat)[:nc, :nc] @ np.r_[np.ones(5), np.zeros(nc - 5)]
    np.testing.assert_allclose(q_sparse, q_dense, rtol=1e-7, atol=1e-12)
    # At the solution the gradient vanishes, and the residuals are the final ones.
    assert np.max(np.abs(b) * np.sqrt(1 / np.diag(nmat))) < 1e-3
    np.testing.assert_allclose(normal.linearization.v_image,
                               r.residuals.image[normal.observations.image.index], atol=1e-12)


def test_held_parameters_leave_their_couplings_out_of_the_factored_matrix() -> None:
    block = simulate(BlockDesign(strips=2, photos_per_strip=5, seed=4,
                                 tie_points_per_photo=15)).block
    free = AdjustmentConfig(self_calibration=SelfCalibrationConfig("ebner12"))
    held = replace(free, weak_geometry=replace(
        free.weak_geometry, fixed_parameters=tuple(f"ap[{block.cameras[0].name}].b{k}"
                                                   for k in range(1, 13))))
    normal = adjust(block, held).normal
    bld, data = normal.builder, normal.reduction.s_data
    factored = bld.matrix(data)
    assert factored.nnz < bld.pattern.nnz == len(data)
    np.testing.assert_array_equal(factored.toarray(), bld.pattern.matrix(data).toarray())
    full = adjust(block, free).normal
    assert normal.factor.factor.L().nnz < full.factor.factor.L().nnz
