"""Whole-map correlative search: the scan matcher's relocalization for a kidnapped robot.

Every free position of a coarse grid (``step_xy_m``) at least ``clearance_m`` from
any surface, times every yaw of a coarse circle (``step_yaw_rad``), is scored by
the mean surface likelihood of a subsample of the scan (a wide ``sigma_m`` so that
a coarse candidate near the truth still scores); the best ``keep`` distinct
candidates are then refined by the local two-pass :func:`correlative_search` and
returned as solver seeds. Pure numpy, chunked to bound memory (about
``chunk * yaws * points * 4`` bytes).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from amrdock.localization.correlative import correlative_search

__all__ = ["global_search"]

F64 = NDArray[np.float64]


def global_search(
    sdf: NDArray[np.float32],
    origin_xy: tuple[float, float],
    res: float,
    pts: F64,
    *,
    step_xy_m: float = 0.25,
    step_yaw_rad: float = math.radians(4.0),
    clearance_m: float = 0.2,
    sigma_m: float = 0.15,
    max_points: int = 60,
    keep: int = 8,
    chunk: int = 1024,
) -> tuple[F64, F64]:
    """Candidate poses ``(K, 3)`` (x_m, y_m, yaw_rad in ``map``), best first, and their
    refined scores ``(K,)`` in ``[0, 1]`` for the scan points ``pts`` ``(P, 2)`` (base frame).

    ``sdf``: signed distance (m) to mapped surfaces, positive in free space, on the
    grid of resolution ``res`` whose cell ``(0, 0)`` has its lower-left corner at
    ``origin_xy``. Returns empty arrays when the map has no free position or the
    scan no point.
    """
    p = np.asarray(pts, dtype=np.float64).reshape(-1, 2)
    if p.shape[0] == 0:
        return np.zeros((0, 3)), np.zeros(0)
    if p.shape[0] > max_points:
        p = p[np.linspace(0, p.shape[0] - 1, max_points).astype(np.int64)]
    rows, cols = sdf.shape
    stride = max(1, round(step_xy_m / res))
    rr, cc = np.mgrid[0:rows:stride, 0:cols:stride]
    ok = sdf[rr, cc] >= clearance_m
    cand = np.column_stack([origin_xy[0] + (cc[ok] + 0.5) * res, origin_xy[1] + (rr[ok] + 0.5) * res])
    if cand.shape[0] == 0:
        return np.zeros((0, 3)), np.zeros(0)
    yaws = np.arange(0.0, 2.0 * math.pi, step_yaw_rad) - math.pi
    c, s = np.cos(yaws), np.sin(yaws)
    rx = (c[:, None] * p[None, :, 0] - s[:, None] * p[None, :, 1]).astype(np.float32)  # (Y, P)
    ry = (s[:, None] * p[None, :, 0] + c[:, None] * p[None, :, 1]).astype(np.float32)
    flat = sdf.reshape(-1)
    inv = np.float32(1.0 / res)
    k2 = np.float32(-0.5 / sigma_m**2)
    best = np.empty((cand.shape[0], 2))  # (score, yaw index) per position
    for a in range(0, cand.shape[0], chunk):
        tx = (cand[a : a + chunk, 0] - origin_xy[0]).astype(np.float32)
        ty = (cand[a : a + chunk, 1] - origin_xy[1]).astype(np.float32)
        col = np.floor((rx[None, :, :] + tx[:, None, None]) * inv).astype(np.int32)
        row = np.floor((ry[None, :, :] + ty[:, None, None]) * inv).astype(np.int32)
        np.clip(col, 0, cols - 1, out=col)
        np.clip(row, 0, rows - 1, out=row)
        d = flat[row * cols + col]  # (T, Y, P)
        sc = np.exp(d * d * k2).mean(axis=2)  # (T, Y)
        iy = np.argmax(sc, axis=1)
        best[a : a + chunk, 0] = sc[np.arange(sc.shape[0]), iy]
        best[a : a + chunk, 1] = iy
    order = np.argsort(-best[:, 0])
    picked: list[int] = []
    for i in order:  # distinct: at least a metre apart
        if all(np.hypot(*(cand[i] - cand[j])) >= 1.0 for j in picked):
            picked.append(int(i))
            if len(picked) >= keep:
                break
    poses = np.empty((len(picked), 3))
    scores = np.empty(len(picked))
    for k, i in enumerate(picked):
        seed = np.array([cand[i, 0], cand[i, 1], yaws[int(best[i, 1])]])
        poses[k], scores[k] = correlative_search(
            sdf, origin_xy, res, pts, seed, window_xy_m=step_xy_m, window_yaw_rad=step_yaw_rad
        )
    ranked = np.argsort(-scores)
    return poses[ranked], scores[ranked]
