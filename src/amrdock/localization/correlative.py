"""Correlative search: a wide-basin seed for the scan matcher's Gauss-Newton solver.

Gauss-Newton on neo's narrow field converges only from a few centimetres and
about a degree; an initial pose set by hand, or odometry that slipped, starts
further away. This search scores every pose of a window around the prediction
(yaw x translation, coarse then fine, as Olson's correlative scan matching) by
how well the scan points fall on mapped surfaces, and hands the best one to the
solver as a seed. Pure numpy; the work is one gather per point per candidate.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

__all__ = ["correlative_search"]

F64 = NDArray[np.float64]


def _scores(
    sdf: NDArray[np.float32],
    *,
    origin_xy: tuple[float, float],
    res: float,
    pts: F64,
    yaws: F64,
    offsets: F64,
    center_xy: F64,
    sigma_m: float,
) -> F64:
    """Mean surface likelihood ``exp(-d^2 / 2 sigma^2)`` of ``pts`` ``(P, 2)`` (base frame) for
    every candidate: ``yaws`` ``(Y,)`` x translations ``center_xy + offsets`` ``(T, 2)``; returns
    ``(Y, T)``. Nearest-cell lookup of the signed distance ``sdf`` (m)."""
    rows, cols = sdf.shape
    c, s = np.cos(yaws), np.sin(yaws)
    rx = c[:, None] * pts[None, :, 0] - s[:, None] * pts[None, :, 1]  # (Y, P)
    ry = s[:, None] * pts[None, :, 0] + c[:, None] * pts[None, :, 1]
    tx = center_xy[0] + offsets[:, 0]  # (T,)
    ty = center_xy[1] + offsets[:, 1]
    inv = 1.0 / res
    col = np.floor((rx[:, None, :] + tx[None, :, None] - origin_xy[0]) * inv).astype(np.int32)
    row = np.floor((ry[:, None, :] + ty[None, :, None] - origin_xy[1]) * inv).astype(np.int32)
    np.clip(col, 0, cols - 1, out=col)
    np.clip(row, 0, rows - 1, out=row)
    d = sdf.reshape(-1)[row * cols + col].astype(np.float32)  # (Y, T, P)
    like = np.exp(d * d * np.float32(-0.5 / sigma_m**2))
    out: F64 = like.mean(axis=2, dtype=np.float64)
    return out


def _grid(half: float, step: float) -> F64:
    n = max(0, math.floor(half / step + 1e-9))
    return np.arange(-n, n + 1, dtype=np.float64) * step


def correlative_search(
    sdf: NDArray[np.float32],
    origin_xy: tuple[float, float],
    res: float,
    pts: F64,
    pred: F64,
    *,
    window_xy_m: float,
    window_yaw_rad: float,
    max_points: int = 150,
) -> tuple[F64, float]:
    """The best pose ``(3,)`` (x_m, y_m, yaw_rad in ``map``) within ``window_xy_m`` /
    ``window_yaw_rad`` of ``pred`` ``(3,)`` for the scan points ``pts`` ``(P, 2)`` (base frame),
    and its score in ``[0, 1]`` (the fraction of points on a surface, softly).

    ``sdf`` is the signed distance to mapped surfaces (m) on a grid of resolution ``res``
    whose cell ``(0, 0)`` has its lower-left corner at ``origin_xy``. Two passes: 5 cm and
    1 deg steps with a 10 cm likelihood over the window, then 1 cm and 0.2 deg steps with a
    4 cm likelihood around the coarse best.
    """
    p = np.asarray(pts, dtype=np.float64).reshape(-1, 2)
    if len(p) > max_points:  # evenly spread subsample (the scan order is the angle order)
        p = p[np.linspace(0, len(p) - 1, max_points).astype(np.int64)]
    best = np.asarray(pred, dtype=np.float64).copy()
    score = 0.0
    passes = (
        (window_xy_m, max(0.05, res), window_yaw_rad, math.radians(1.0), 0.10),
        (0.06, 0.01, math.radians(1.2), math.radians(0.2), 0.04),
    )
    for half_xy, step_xy, half_yaw, step_yaw, sigma in passes:
        ax = _grid(half_xy, step_xy)
        gx, gy = np.meshgrid(ax, ax, indexing="ij")
        offsets = np.stack([gx.ravel(), gy.ravel()], axis=1)
        yaws = best[2] + _grid(half_yaw, step_yaw)
        sc = _scores(
            sdf,
            origin_xy=origin_xy,
            res=res,
            pts=p,
            yaws=yaws,
            offsets=offsets,
            center_xy=best[:2],
            sigma_m=sigma,
        )
        iy, it = np.unravel_index(int(np.argmax(sc)), sc.shape)
        best = np.array([best[0] + offsets[it, 0], best[1] + offsets[it, 1], yaws[iy]])
        score = float(sc[iy, it])
    return best, score
