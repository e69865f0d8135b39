"""Selected inversion against the dense inverse."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

from solver.normals.factor import cholesky
from solver.normals.selinv import SelectedInverse, selected_inverse, selected_inversion


def random_spd(n: int, density: float, dense: int, seed: int) -> sp.csc_matrix:
    """Sparse SPD matrix with ``dense`` dense rows/columns and badly mixed scales."""
    rng = np.random.default_rng(seed)
    b = sp.random(n, n, density, random_state=seed, format="csc")
    a = (b @ b.T).toarray() + np.diag(rng.uniform(0.1, 2.0, n))
    if dense:
        g = rng.normal(size=(n, dense))
        a[:, -dense:] += 0.1 * g
        a[-dense:, :] += 0.1 * g.T
        a[-dense:, -dense:] = np.eye(dense) * (n * 0.1 * dense) + a[-dense:, -dense:]
        a = 0.5 * (a + a.T)
    scale = 10.0 ** rng.uniform(-3, 3, n)
    return sp.csc_matrix(a * scale[:, None] * scale[None, :])


def factor_pattern(factor: object, n: int) -> np.ndarray:
    """Boolean (n, n) pattern of L in the original order, symmetrized."""
    lower = factor.L().tocoo()  # type: ignore[attr-defined]
    perm = factor.P()  # type: ignore[attr-defined]
    mask = np.zeros((n, n), dtype=bool)
    mask[perm[lower.row], perm[lower.col]] = True
    return mask | mask.T


CASES = [
    (1, 0.5, 0, 0),
    (7, 0.3, 1, 1),
    (40, 0.05, 0, 2),
    (120, 0.02, 3, 3),
    (250, 0.01, 6, 4),
    (300, 0.03, 12, 5),
]


@pytest.mark.parametrize("mode", ["simplicial", "supernodal"])
@pytest.mark.parametrize("ordering", ["natural", "amd", "default"])
@pytest.mark.parametrize(("n", "density", "dense", "seed"), CASES)
def test_selected_inverse_matches_dense_inverse(
    n: int, density: float, dense: int, seed: int, mode: str, ordering: str
) -> None:
    a = random_spd(n, density, dense, seed)
    factor = cholesky(a, mode=mode, ordering_method=ordering)
    q = selected_inverse(factor, a).toarray()
    exact = np.linalg.inv(a.toarray())
    mask = factor_pattern(factor, n)
    assert mask[q != 0.0].all()
    rel = np.abs(q - exact)[mask] / np.sqrt(np.outer(np.diag(exact), np.diag(exact)))[mask]
    assert rel.max() < 1e-10
    assert np.allclose(q, q.T, rtol=0, atol=0)


def block_spd(n_photo: int, n_global: int, seed: int) -> sp.csc_matrix:
    """J^T J of random 'points' seen by 2-4 neighbouring photos (6 unknowns each) plus
    global unknowns seen by all: the block pattern of a reduced camera system."""
    rng = np.random.default_rng(seed)
    n = 6 * n_photo + n_global
    a = np.eye(n) * 0.01
    for _ in range(4 * n_photo):
        first = rng.integers(0, n_photo - 3)
        photos = first + np.sort(rng.choice(4, rng.integers(2, 5), replace=False))
        eo = (6 * photos[:, None] + np.arange(6)).ravel()
        cols = np.concatenate([eo, np.arange(6 * n_photo, n)])
        jac = rng.normal(size=(2, cols.size))
        a[np.ix_(cols, cols)] += jac.T @ jac
    return sp.csc_matrix(a)


def test_block_helpers_agree_with_dense() -> None:
    a = block_spd(30, 5, 7)
    inv = selected_inversion(cholesky(a))
    exact = np.linalg.inv(a.toarray())
    assert isinstance(inv, SelectedInverse)
    assert np.allclose(inv.diagonal(), np.diag(exact), rtol=1e-10, atol=0)
    blocks = np.arange(180).reshape(30, 6)
    d = inv.diagonal_blocks(blocks)
    for k, idx in enumerate(blocks):
        np.testing.assert_allclose(d[k], exact[np.ix_(idx, idx)], rtol=1e-9, atol=1e-14)
    glob = np.arange(180, 185)
    np.testing.assert_allclose(
        inv.block(blocks[3], glob), exact[np.ix_(blocks[3], glob)], rtol=1e-9, atol=1e-14
    )
    both = inv.blocks(blocks[:4], np.tile(glob, (4, 1)))
    assert both.shape == (4, 6, 5)
    np.testing.assert_allclose(both[2], exact[np.ix_(blocks[2], glob)], rtol=1e-9, atol=1e-14)
    np.testing.assert_allclose(
        inv.block(blocks[5], blocks[6]), exact[np.ix_(blocks[5], blocks[6])], rtol=1e-9,
        atol=1e-14,
    )


def test_entries_outside_pattern_raise() -> None:
    a = sp.csc_matrix(sp.block_diag([random_spd(10, 0.3, 0, 1), random_spd(10, 0.3, 0, 2)]))
    inv = selected_inversion(cholesky(a))
    with pytest.raises(KeyError):
        inv.entries([0], [15])


def test_shape_mismatch_is_reported() -> None:
    a = random_spd(20, 0.2, 0, 3)
    with pytest.raises(ValueError, match="shape"):
        selected_inverse(cholesky(a), sp.eye(21, format="csc"))


@pytest.mark.parametrize("mode", ["simplicial", "supernodal"])
@pytest.mark.parametrize(("n", "density", "dense", "seed"), CASES[1:])
def test_columns_are_the_pattern_entries(
    n: int, density: float, dense: int, seed: int, mode: str
) -> None:
    a = random_spd(n, density, dense, seed)
    factor = cholesky(a, mode=mode)
    inv = selected_inversion(factor)
    cols = np.unique(np.r_[0, n // 2, np.arange(n - dense, n)])
    q = inv.columns(cols)
    mask = factor_pattern(factor, n) | np.eye(n, dtype=bool)
    assert np.array_equal(~np.isnan(q), mask[:, cols])
    rows, which = np.nonzero(mask[:, cols])
    assert np.array_equal(q[rows, which], inv.entries(rows, cols[which]))


def test_global_columns_of_a_camera_system_are_whole() -> None:
    a = block_spd(30, 5, 7)
    inv = selected_inversion(cholesky(a))
    glob = np.arange(180, 185)
    q = inv.columns(glob)
    np.testing.assert_allclose(q, np.linalg.inv(a.toarray())[:, glob], rtol=1e-9, atol=1e-14)
