"""Slow reference implementations for the navigation tests (pure Python / numpy)."""

from __future__ import annotations

import heapq
import math

import numpy as np


def dijkstra_oracle(mult: np.ndarray, start: tuple[int, int], goal: tuple[int, int]) -> float:
    """Cost (cell units) of the cheapest 8-connected path on ``mult`` (``inf`` = blocked).

    Same graph as the planner: edge ``a -> b`` costs ``step * (m_a + m_b) / 2``;
    a diagonal step needs both orthogonal cells passable. ``inf`` if none.
    """
    rows, cols = mult.shape
    if not (np.isfinite(mult[start]) and np.isfinite(mult[goal])):
        return math.inf
    dist = {start: 0.0}
    heap = [(0.0, start)]
    done: set[tuple[int, int]] = set()
    while heap:
        d, (r, c) = heapq.heappop(heap)
        if (r, c) in done:
            continue
        done.add((r, c))
        if (r, c) == goal:
            return d
        for dr in (-1, 0, 1):
            for dc in (-1, 0, 1):
                if dr == dc == 0:
                    continue
                nr, nc = r + dr, c + dc
                if not (0 <= nr < rows and 0 <= nc < cols) or not np.isfinite(mult[nr, nc]):
                    continue
                if dr and dc and not (np.isfinite(mult[r, nc]) and np.isfinite(mult[nr, c])):
                    continue
                nd = d + math.hypot(dr, dc) * 0.5 * (mult[r, c] + mult[nr, nc])
                if nd < dist.get((nr, nc), math.inf):
                    dist[(nr, nc)] = nd
                    heapq.heappush(heap, (nd, (nr, nc)))
    return math.inf


def inflation_oracle(lethal: np.ndarray, res: float, inscribed: float, radius: float, k: float) -> np.ndarray:
    """nav2 inflation costs by brute force over every lethal cell (cell-centre distances)."""
    rows, cols = lethal.shape
    rr, cc = np.mgrid[0:rows, 0:cols]
    src = np.argwhere(lethal)
    d = np.full(lethal.shape, np.inf)
    for r, c in src:
        d = np.minimum(d, np.hypot(rr - r, cc - c) * res)
    out = np.zeros(lethal.shape, dtype=np.int64)
    near = d <= radius + 1e-9
    out[near] = np.floor(252 * np.exp(-k * (d[near] - inscribed)))
    out[d <= inscribed + 1e-9] = 253
    out[d == 0] = 254
    return out
