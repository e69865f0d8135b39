"""Assembly of a symmetric sparse matrix (lower triangle, CSC) from dense blocks.

The pattern is fixed once (the block structure of a bundle adjustment does not change
between iterations); each iteration only sums the block values into the pattern with one
``np.bincount``, so the symbolic analysis of CHOLMOD can be reused.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from solver.block import FloatArray, IntArray


@dataclass(frozen=True)
class BlockSlot:
    """Where the scalar entries of one family of blocks go: ``target`` indexes the
    pattern's data array for the kept entries ``keep`` of the flattened blocks."""

    shape: tuple[int, int, int]
    keep: np.ndarray
    target: IntArray


class SymmetricPattern:
    """Lower-triangular CSC pattern of an ``n x n`` symmetric matrix.

    Built from families of blocks, each given by row indices (nb, r) and column
    indices (nb, c) (-1 drops the row/column). The full diagonal is always present.
    """

    def __init__(self, n: int, families: list[tuple[IntArray, IntArray]]) -> None:
        self.n = n
        keys: list[IntArray] = []
        masks: list[np.ndarray] = []
        for rows, cols in families:
            r = np.broadcast_to(rows[:, :, None], (len(rows), rows.shape[1], cols.shape[1]))
            c = np.broadcast_to(cols[:, None, :], r.shape)
            keep = ((r >= 0) & (c >= 0) & (r >= c)).ravel()
            masks.append(keep)
            keys.append(c.ravel()[keep] * n + r.ravel()[keep])
        diag = np.arange(n, dtype=np.int64) * (n + 1)
        uniq, inverse = np.unique(np.concatenate([*keys, diag]), return_inverse=True)
        self.nnz = len(uniq)
        self.indices = (uniq % n).astype(np.int32)
        col = uniq // n
        self.indptr = np.searchsorted(col, np.arange(n + 1)).astype(np.int32)
        self.slots: list[BlockSlot] = []
        start = 0
        for (rows, cols), keep in zip(families, masks, strict=True):
            stop = start + int(keep.sum())
            shape = (len(rows), rows.shape[1], cols.shape[1])
            self.slots.append(BlockSlot(shape, keep, inverse[start:stop]))
            start = stop
        self.diagonal = inverse[start:]

    def accumulate(self, slot: int, blocks: FloatArray) -> FloatArray:
        """Data array (nnz,) holding the sum of ``blocks`` of family ``slot``."""
        s = self.slots[slot]
        if blocks.shape != s.shape:
            raise ValueError(f"block family {slot}: shape {blocks.shape}, expected {s.shape}")
        out = np.bincount(s.target, weights=blocks.ravel()[s.keep], minlength=self.nnz)
        return out.astype(np.float64, copy=False)

    def matrix(self, data: FloatArray) -> sp.csc_matrix:
        """The lower triangle as a CSC matrix sharing the pattern arrays."""
        return sp.csc_matrix((data, self.indices, self.indptr), shape=(self.n, self.n))
