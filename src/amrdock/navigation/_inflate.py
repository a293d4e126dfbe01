"""Compiled exact squared Euclidean distance transform and inflation (private; numba).

Felzenszwalb & Huttenlocher's separable lower-envelope transform on cell
centres, truncated: distances beyond ``cap`` cells are reported as
``>= cap**2`` (enough for an inflation radius of fewer than ``cap`` cells).
Tested against ``scipy.ndimage.distance_transform_edt``.
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray

__all__ = ["inflate_into", "squared_edt"]

_NO_INFORMATION = 255
_INSCRIBED = 253


@numba.njit(cache=True, nogil=True)
def squared_edt(source: NDArray[np.bool_], cap: int) -> NDArray[np.int64]:
    """Squared distance (cells^2) ``(rows, cols)`` from each cell centre to the nearest ``source`` cell.

    Exact below ``cap**2``; at least ``cap**2`` elsewhere (also with no source).
    """
    rows, cols = source.shape
    big = cap
    g = np.empty((rows, cols), dtype=np.int64)
    run = np.full(cols, big, dtype=np.int64)
    for r in range(rows):  # column distances, swept row by row (contiguous memory)
        for c in range(cols):
            run[c] = 0 if source[r, c] else min(run[c] + 1, big)
            g[r, c] = run[c]
    run[:] = big
    for r in range(rows - 1, -1, -1):
        for c in range(cols):
            run[c] = 0 if source[r, c] else min(run[c] + 1, big)
            g[r, c] = min(g[r, c], run[c])
    out = np.empty((rows, cols), dtype=np.int64)
    v = np.empty(cols, dtype=np.int64)
    z = np.empty(cols + 1, dtype=np.float64)
    for r in range(rows):
        k = 0
        v[0] = 0
        z[0] = -np.inf
        z[1] = np.inf
        for q in range(1, cols):
            fq = g[r, q] * g[r, q] + q * q
            p = v[k]
            s = (fq - (g[r, p] * g[r, p] + p * p)) / (2.0 * (q - p))
            while s <= z[k]:
                k -= 1
                p = v[k]
                s = (fq - (g[r, p] * g[r, p] + p * p)) / (2.0 * (q - p))
            k += 1
            v[k] = q
            z[k] = s
            z[k + 1] = np.inf
        k = 0
        for q in range(cols):
            while z[k + 1] < q:
                k += 1
            p = v[k]
            out[r, q] = (q - p) * (q - p) + g[r, p] * g[r, p]
    return out


@numba.njit(cache=True, nogil=True)
def inflate_into(
    master: NDArray[np.uint8], source: NDArray[np.bool_], table: NDArray[np.uint8], threshold: int
) -> None:
    """Combine inflation costs ``table[d2]`` (``d2`` = squared cell distance to ``source``) into ``master``.

    Known cells take the max; ``NO_INFORMATION`` cells take the inflation
    cost only when it is ``>= threshold`` (nav2's ``inflate_unknown`` rule).
    """
    n = table.shape[0]
    cap = int(np.sqrt(n)) + 1
    d2 = squared_edt(source, cap)
    rows, cols = master.shape
    for r in range(rows):
        for c in range(cols):
            d = d2[r, c]
            if d >= n:
                continue
            cost = table[d]
            old = master[r, c]
            if old == _NO_INFORMATION:
                if cost >= threshold:
                    master[r, c] = cost
            elif cost > old:
                master[r, c] = cost
