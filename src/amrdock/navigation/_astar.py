"""Compiled 8-connected A* / Dijkstra on a cost-multiplier grid (private; numba).

The graph: cell ``(r, c)`` with finite multiplier ``m = lut[costs[r, c]]``
is a node; moving to one of its 8 neighbours costs ``step * (m_a + m_b) / 2``
(step 1 or sqrt 2, in cells); a diagonal move needs both orthogonal cells
finite (no corner cutting). The heuristic is the octile distance times
``h_scale`` (at most the smallest multiplier), so it is admissible and
consistent; ties in ``f`` go to the smaller ``h`` through a 1e-7 relative
nudge, so the cost is optimal to that relative tolerance.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray

__all__ = ["STATUS_FOUND", "STATUS_ITERATIONS", "STATUS_NO_PATH", "grid_astar"]

STATUS_FOUND = 0
STATUS_NO_PATH = 1
STATUS_ITERATIONS = 2

_SQRT2 = math.sqrt(2.0)


@numba.njit(cache=True, nogil=True)
def _astar_kernel(  # noqa: PLR0917 - numba kernels take positional arguments only
    costs: NDArray[np.uint8],
    lut: NDArray[np.float64],
    start: int,
    goal: int,
    h_scale: float,
    max_iterations: int,
) -> tuple[int, NDArray[np.int32], float, int]:
    rows, cols = costs.shape
    flat = costs.ravel()
    n = rows * cols
    g = np.full(n, np.inf)
    parent = np.full(n, -1, dtype=np.int32)
    closed = np.zeros(n, dtype=np.bool_)
    cap = 1024
    hk = np.empty(cap, dtype=np.float64)
    hv = np.empty(cap, dtype=np.int64)
    size = 0
    gr, gc = goal // cols, goal % cols
    g[start] = 0.0
    hk[0] = 0.0
    hv[0] = start
    size = 1
    dr8 = (-1, -1, -1, 0, 0, 1, 1, 1)
    dc8 = (-1, 0, 1, -1, 1, -1, 0, 1)
    expansions = 0
    while size > 0:
        # pop min
        cur = hv[0]
        size -= 1
        if size > 0:
            lk = hk[size]
            lv = hv[size]
            i = 0
            while True:
                child = 2 * i + 1
                if child >= size:
                    break
                if child + 1 < size and hk[child + 1] < hk[child]:
                    child += 1
                if hk[child] < lk:
                    hk[i] = hk[child]
                    hv[i] = hv[child]
                    i = child
                else:
                    break
            hk[i] = lk
            hv[i] = lv
        if closed[cur]:
            continue
        closed[cur] = True
        if cur == goal:
            break
        expansions += 1
        if expansions > max_iterations:
            return STATUS_ITERATIONS, parent, np.inf, expansions
        r = cur // cols
        c = cur % cols
        mc = lut[flat[cur]]
        gcur = g[cur]
        for k in range(8):
            dr = dr8[k]
            dc = dc8[k]
            nr = r + dr
            nc = c + dc
            if nr < 0 or nr >= rows or nc < 0 or nc >= cols:
                continue
            nb = nr * cols + nc
            if closed[nb]:
                continue
            mn = lut[flat[nb]]
            if not math.isfinite(mn):
                continue
            if dr != 0 and dc != 0:
                if not (math.isfinite(lut[flat[r * cols + nc]]) and math.isfinite(lut[flat[nr * cols + c]])):
                    continue
                step = _SQRT2
            else:
                step = 1.0
            ng = gcur + step * 0.5 * (mc + mn)
            if ng < g[nb]:
                g[nb] = ng
                parent[nb] = cur
                adr = abs(nr - gr)
                adc = abs(nc - gc)
                h = h_scale * (adr + adc + (_SQRT2 - 2.0) * min(adr, adc))
                if size == cap:
                    cap *= 2
                    nk = np.empty(cap, dtype=np.float64)
                    nv = np.empty(cap, dtype=np.int64)
                    nk[:size] = hk[:size]
                    nv[:size] = hv[:size]
                    hk = nk
                    hv = nv
                # push (sift up)
                key = ng + h * (1.0 + 1e-7)
                i = size
                size += 1
                while i > 0:
                    par = (i - 1) // 2
                    if hk[par] > key:
                        hk[i] = hk[par]
                        hv[i] = hv[par]
                        i = par
                    else:
                        break
                hk[i] = key
                hv[i] = nb
    if not closed[goal]:
        return STATUS_NO_PATH, parent, np.inf, expansions
    return STATUS_FOUND, parent, g[goal], expansions


def grid_astar(
    costs: NDArray[np.uint8],
    lut: NDArray[np.float64],
    start_rc: tuple[int, int],
    goal_rc: tuple[int, int],
    *,
    use_heuristic: bool = True,
    max_iterations: int = 2_000_000,
) -> tuple[int, NDArray[np.int64], float, int]:
    """Optimal 8-connected path on ``costs`` ``(rows, cols)`` through multipliers ``lut`` ``(256,)``.

    ``lut[c]`` is the multiplier of a cell of cost ``c`` (``inf`` = blocked,
    finite ones >= 1).

    Returns:
        ``(status, cells, cost, expansions)``: status ``STATUS_*``; ``cells``
        ``(K, 2)`` as ``(row, col)`` from start to goal (empty unless found);
        ``cost`` in cell lengths times multiplier; node expansions.
    """
    c = np.ascontiguousarray(costs, dtype=np.uint8)
    table = np.ascontiguousarray(lut, dtype=np.float64)
    finite = table[np.isfinite(table)]
    h_scale = float(finite.min()) if (use_heuristic and finite.size) else 0.0
    cols = c.shape[1]
    s = int(start_rc[0]) * cols + int(start_rc[1])
    t = int(goal_rc[0]) * cols + int(goal_rc[1])
    status, parent, cost, expansions = _astar_kernel(c, table, s, t, h_scale, int(max_iterations))
    if status != STATUS_FOUND:
        return status, np.zeros((0, 2), dtype=np.int64), math.inf, int(expansions)
    idx = _backtrack(parent, s, t)
    cells = np.stack([idx // cols, idx % cols], axis=1)
    return status, cells, float(cost), int(expansions)


@numba.njit(cache=True, nogil=True)
def _backtrack(parent: NDArray[np.int32], start: int, goal: int) -> NDArray[np.int64]:
    n = 1
    cur = goal
    while cur != start:
        cur = parent[cur]
        n += 1
    out = np.empty(n, dtype=np.int64)
    cur = goal
    for i in range(n - 1, -1, -1):
        out[i] = cur
        if i > 0:
            cur = parent[cur]
    return out
