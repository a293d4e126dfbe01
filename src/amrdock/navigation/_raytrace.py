"""Vectorized Bresenham line traversal on a grid (private helper of the obstacle layer)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["bresenham_cells"]


def bresenham_cells(
    start_rc: NDArray[np.int64],
    end_rc: NDArray[np.int64],
    *,
    include_end: NDArray[np.bool_],
) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.float64]]:
    """Cells of the Bresenham lines from ``start_rc`` to ``end_rc`` (both ``(N, 2)`` as ``(row, col)``).

    Each line takes one cell per step along its major axis (nav2's
    ``bresenham2D``), from the start cell to the end cell; the end cell is
    kept only where ``include_end`` ``(N,)`` is true.

    Returns:
        ``(rows, cols, frac)``, flat arrays of the visited cells and, for
        each, the fraction ``k / n`` (0 at the start, 1 at the end) of its line.
    """
    s = np.asarray(start_rc, dtype=np.int64).reshape(-1, 2)
    e = np.asarray(end_rc, dtype=np.int64).reshape(-1, 2)
    d = e - s
    n = np.max(np.abs(d), axis=1)
    if n.size == 0:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty, np.zeros(0, dtype=np.float64)
    k = np.arange(int(n.max()) + 1, dtype=np.int64)[None, :]
    last = np.where(np.asarray(include_end, dtype=bool), n, n - 1)
    keep = k <= last[:, None]
    nz = np.maximum(n, 1)[:, None].astype(np.float64)
    frac = k / nz
    rows = s[:, 0:1] + np.floor(d[:, 0:1] * frac + 0.5).astype(np.int64)
    cols = s[:, 1:2] + np.floor(d[:, 1:2] * frac + 0.5).astype(np.int64)
    fr = np.broadcast_to(frac, keep.shape)
    return rows[keep], cols[keep], fr[keep]
