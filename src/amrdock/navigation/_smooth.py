"""Any-angle shortcutting of a grid path (private; numba).

Points are in cell units: ``x = col + fraction``, ``y = row + fraction``
(cell ``(r, c)`` spans ``[c, c+1) x [r, r+1)``). A segment is exact-traced
(Amanatides & Woo): it is blocked if it touches a non-finite cell, including
both side cells where it passes exactly through a cell corner; its cost is
the integral of the multiplier ``lut[costs[r, c]]`` along it (cell lengths).
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray

__all__ = ["polyline_cost", "segment_cost", "shortcut"]


@numba.njit(cache=True, nogil=True)
def segment_cost(  # noqa: PLR0917 - numba kernels take positional arguments only
    costs: NDArray[np.uint8], lut: NDArray[np.float64], x0: float, y0: float, x1: float, y1: float
) -> float:
    """Integral of the multiplier along the segment (cell units), ``inf`` if it touches a blocked cell."""
    rows, cols = costs.shape
    cx = math.floor(x0)
    cy = math.floor(y0)
    ex = math.floor(x1)
    ey = math.floor(y1)
    if not (0 <= cx < cols and 0 <= cy < rows and 0 <= ex < cols and 0 <= ey < rows):
        return math.inf
    dx = x1 - x0
    dy = y1 - y0
    length = math.hypot(dx, dy)
    if dx > 0:
        sx, tdx, tmx = 1, 1.0 / dx, (cx + 1 - x0) / dx
    elif dx < 0:
        sx, tdx, tmx = -1, -1.0 / dx, (x0 - cx) / -dx
    else:
        sx, tdx, tmx = 0, math.inf, math.inf
    if dy > 0:
        sy, tdy, tmy = 1, 1.0 / dy, (cy + 1 - y0) / dy
    elif dy < 0:
        sy, tdy, tmy = -1, -1.0 / dy, (y0 - cy) / -dy
    else:
        sy, tdy, tmy = 0, math.inf, math.inf
    t = 0.0
    total = 0.0
    guard = abs(ex - cx) + abs(ey - cy) + 2
    for _ in range(guard):
        m = lut[costs[cy, cx]]
        if not math.isfinite(m):
            return math.inf
        tn = min(tmx, tmy, 1.0)
        total += (tn - t) * length * m
        if tn >= 1.0 or (cx == ex and cy == ey):
            break
        if abs(tmx - tmy) <= 1e-12:
            if not (0 <= cx + sx < cols and 0 <= cy + sy < rows):
                return math.inf
            if not (math.isfinite(lut[costs[cy, cx + sx]]) and math.isfinite(lut[costs[cy + sy, cx]])):
                return math.inf
            cx += sx
            cy += sy
            t = tmx
            tmx += tdx
            tmy += tdy
        elif tmx < tmy:
            cx += sx
            t = tmx
            tmx += tdx
        else:
            cy += sy
            t = tmy
            tmy += tdy
        if not (0 <= cx < cols and 0 <= cy < rows):
            return math.inf
    return total


@numba.njit(cache=True, nogil=True)
def polyline_cost(costs: NDArray[np.uint8], lut: NDArray[np.float64], pts: NDArray[np.float64]) -> float:
    """Sum of :func:`segment_cost` over consecutive points ``(K, 2)`` (cell units)."""
    total = 0.0
    for i in range(pts.shape[0] - 1):
        total += segment_cost(costs, lut, pts[i, 0], pts[i, 1], pts[i + 1, 0], pts[i + 1, 1])
    return total


@numba.njit(cache=True, nogil=True)
def shortcut(
    costs: NDArray[np.uint8], lut: NDArray[np.float64], pts: NDArray[np.float64], prefix: NDArray[np.float64]
) -> NDArray[np.int64]:
    """Indices of the kept points of ``pts`` ``(K, 2)`` after greedy line-of-sight shortcuts.

    From each kept point the farthest following point is taken whose straight
    segment is unblocked and costs no more than the path it replaces
    (``prefix`` ``(K,)`` is the cumulative cost of the input path).
    """
    k = pts.shape[0]
    keep = np.empty(k, dtype=np.int64)
    n = 0
    keep[n] = 0
    n += 1
    i = 0
    while i < k - 1:
        best = i + 1
        j = i + 2
        while j < k:
            c = segment_cost(costs, lut, pts[i, 0], pts[i, 1], pts[j, 0], pts[j, 1])
            if c <= (prefix[j] - prefix[i]) * (1.0 + 1e-9) + 1e-9:
                best = j
                j += 1
            else:
                break
        keep[n] = best
        n += 1
        i = best
    return keep[:n]
