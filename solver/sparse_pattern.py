"""Assembly of a symmetric sparse matrix (lower triangle, CSC) from dense blocks.

The pattern is fixed once (the block structure of a bundle adjustment does not change
between iterations); each iteration only sums the block values into the pattern with one
``np.bincount`` per family of blocks, so the symbolic analysis of CHOLMOD can be reused.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from solver.block import FloatArray, IntArray


@dataclass(frozen=True)
class BlockFamily:
    """Blocks with row indices ``rows`` (nb, r) and column indices ``cols`` (nb, c)
    (-1 drops a row or column). ``row_owner``/``col_owner`` (nb,) identify the index
    vectors (e.g. the photo or camera): blocks with equal owners have equal indices."""

    rows: IntArray
    cols: IntArray
    row_owner: IntArray
    col_owner: IntArray


@dataclass(frozen=True)
class _Slot:
    shape: tuple[int, int, int]
    keep: np.ndarray
    target: IntArray


class SymmetricPattern:
    """Lower-triangular CSC pattern of an ``n x n`` symmetric matrix built from block
    families; the full diagonal is always present (``diagonal`` holds its positions)."""

    def __init__(self, n: int, families: list[BlockFamily]) -> None:
        self.n = n
        reps = [_representatives(f) for f in families]
        keys: list[IntArray] = []
        for f, (first, _) in zip(families, reps, strict=True):
            r, c = _expand(f.rows[first], f.cols[first])
            keep = (r >= 0) & (c >= 0) & (r >= c)
            keys.append(c[keep] * n + r[keep])
        diag = np.arange(n, dtype=np.int64) * (n + 1)
        uniq, inverse = np.unique(np.concatenate([*keys, diag]), return_inverse=True)
        self.nnz = len(uniq)
        self.indices = (uniq % n).astype(np.int32)
        self.indptr = np.searchsorted(uniq // n, np.arange(n + 1)).astype(np.int32)
        self.slots: list[_Slot] = []
        start = 0
        for f, (first, block_of), k in zip(families, reps, keys, strict=True):
            self.slots.append(_slot(f, first, block_of, inverse[start:start + len(k)]))
            start += len(k)
        self.diagonal = inverse[start:]

    def accumulate(self, slot: int, blocks: FloatArray) -> FloatArray:
        """Data array (nnz,) holding the sum of ``blocks`` of family ``slot``."""
        s = self.slots[slot]
        if blocks.shape != s.shape:
            raise ValueError(f"block family {slot}: shape {blocks.shape}, expected {s.shape}")
        flat = blocks.reshape(len(blocks), s.shape[1] * s.shape[2])
        out = np.bincount(s.target, weights=flat[s.keep],
                          minlength=self.nnz)
        return out.astype(np.float64, copy=False)

    def matrix(self, data: FloatArray) -> sp.csc_matrix:
        """The lower triangle as a CSC matrix sharing the pattern arrays."""
        return sp.csc_matrix((data, self.indices, self.indptr), shape=(self.n, self.n))


def _expand(rows: IntArray, cols: IntArray) -> tuple[IntArray, IntArray]:
    r = np.broadcast_to(rows[:, :, None], (len(rows), rows.shape[1], cols.shape[1]))
    c = np.broadcast_to(cols[:, None, :], r.shape)
    size = rows.shape[1] * cols.shape[1]
    return r.reshape(len(rows), size), c.reshape(len(rows), size)


def _representatives(f: BlockFamily) -> tuple[IntArray, IntArray]:
    """First block of every distinct (row owner, col owner) and each block's distinct id."""
    width = int(f.col_owner.max(initial=0)) + 1
    key = f.row_owner.astype(np.int64) * width + f.col_owner
    _, first, block_of = np.unique(key, return_index=True, return_inverse=True)
    return first, block_of.ravel()


def _slot(f: BlockFamily, first: IntArray, block_of: IntArray, target_rep: IntArray) -> _Slot:
    r, c = _expand(f.rows[first], f.cols[first])
    keep_rep = (r >= 0) & (c >= 0) & (r >= c)
    # Entries kept are the same for every block of one representative.
    pos = -np.ones(keep_rep.shape, dtype=np.int64)
    pos[keep_rep] = target_rep
    keep = keep_rep[block_of]
    target = pos[block_of][keep]
    shape = (len(f.rows), f.rows.shape[1], f.cols.shape[1])
    return _Slot(shape, keep, target)
