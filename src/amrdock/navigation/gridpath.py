"""Shortest collision-free path length on an occupancy grid (8-connected Dijkstra)."""

from __future__ import annotations

import math

import numpy as np
from scipy import ndimage, sparse
from scipy.sparse import csgraph

from amrdock.maps.grid import FREE, OccupancyGrid

__all__ = ["shortest_path_length"]


def shortest_path_length(
    grid: OccupancyGrid,
    start_xy: tuple[float, float],
    goal_xy: tuple[float, float],
    *,
    clearance_m: float,
) -> float:
    """Length (m) of the shortest 8-connected path between two points keeping
    ``clearance_m`` from occupied and unknown cells; ``inf`` if none exists.

    The grid path over-estimates a smooth path by up to about 8 % on diagonals.
    """
    free = grid.data == FREE
    dist_m = ndimage.distance_transform_edt(free) * grid.resolution_m
    ok = dist_m > clearance_m
    rows, cols = ok.shape
    idx = np.arange(rows * cols).reshape(rows, cols)
    src: list[np.ndarray] = []
    dst: list[np.ndarray] = []
    w: list[np.ndarray] = []
    for dr, dc in ((0, 1), (1, 0), (1, 1), (1, -1)):
        r0, r1 = 0, rows - dr
        c0, c1 = max(0, -dc), cols - max(0, dc)
        a = ok[r0:r1, c0:c1] & ok[r0 + dr : r1 + dr, c0 + dc : c1 + dc]
        ia = idx[r0:r1, c0:c1][a]
        ib = idx[r0 + dr : r1 + dr, c0 + dc : c1 + dc][a]
        src.append(ia)
        dst.append(ib)
        w.append(np.full(ia.shape, math.hypot(dr, dc) * grid.resolution_m))
    s = np.concatenate(src)
    t = np.concatenate(dst)
    g = sparse.coo_matrix((np.concatenate(w), (s, t)), shape=(rows * cols, rows * cols)).tocsr()
    (rs, cs), (rg, cg) = grid.world_to_cell(np.array([start_xy, goal_xy]))
    if not (ok[rs, cs] and ok[rg, cg]):
        return math.inf
    dist = csgraph.dijkstra(g, directed=False, indices=int(idx[rs, cs]))
    return float(dist[idx[rg, cg]])
