"""Rounded corners: the any-angle plan's vertices replaced by circular arcs that stay clear.

The planner's smoothed path is a polyline; its vertices have infinite curvature, so
any follower that stays on it must stop there. Here each vertex is replaced by the
largest arc (of the candidate radii) whose tangent points fit on the neighbouring
segments (at most half of each) and whose every pose stays below ``max_cost`` on
the costmap. Headings follow the new geometry; the last pose keeps the goal's yaw.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from amrdock.navigation.costmap import Costmap2D

__all__ = ["path_vertices", "round_corners"]

F64 = NDArray[np.float64]


def path_vertices(path: F64, *, tol_rad: float = 1e-3) -> F64:
    """The polyline ``(K, 2)`` behind a densely sampled path ``(N, 3)``: its ends and every
    sample where the direction of travel turns by more than ``tol_rad``."""
    xy = path[:, :2]
    if len(xy) < 3:
        return xy.copy()
    d = np.diff(xy, axis=0)
    h = np.arctan2(d[:, 1], d[:, 0])
    turn = np.abs(np.angle(np.exp(1j * np.diff(h))))
    keep = np.concatenate([[True], turn > tol_rad, [True]])
    out: F64 = xy[keep].copy()
    return out


def _arc(p0: F64, p1: F64, p2: F64, radius: float) -> F64 | None:
    """Points of the arc of ``radius`` tangent to segments ``p0-p1`` and ``p1-p2`` (from the
    first tangent point to the second), or ``None`` if it does not fit in half of each."""
    a, b = p0 - p1, p2 - p1
    la, lb = float(np.linalg.norm(a)), float(np.linalg.norm(b))
    if la < 1e-9 or lb < 1e-9:
        return None
    ua, ub = a / la, b / lb
    cos_t = float(np.clip(ua @ ub, -1.0, 1.0))
    theta = math.acos(cos_t)  # interior angle
    if theta > math.pi - 1e-3:  # straight
        return None
    t = radius / math.tan(theta / 2.0)  # tangent length
    if t > 0.5 * min(la, lb):
        return None
    q0, q1 = p1 + ua * t, p1 + ub * t
    bis = ua + ub
    bis /= np.linalg.norm(bis)
    c = p1 + bis * (radius / math.sin(theta / 2.0))
    a0 = math.atan2(q0[1] - c[1], q0[0] - c[0])
    a1 = math.atan2(q1[1] - c[1], q1[0] - c[0])
    sweep = math.atan2(math.sin(a1 - a0), math.cos(a1 - a0))
    n = max(2, math.ceil(abs(sweep) * radius / 0.02))
    ang = a0 + np.linspace(0.0, sweep, n)
    out: F64 = np.stack([c[0] + radius * np.cos(ang), c[1] + radius * np.sin(ang)], axis=1)
    return out


def _resample(xy: F64, spacing_m: float, goal_yaw: float) -> F64:
    seg = np.linalg.norm(np.diff(xy, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    n = max(2, math.ceil(s[-1] / spacing_m) + 1)
    t = np.linspace(0.0, s[-1], n)
    x, y = np.interp(t, s, xy[:, 0]), np.interp(t, s, xy[:, 1])
    yaw = np.arctan2(np.gradient(y), np.gradient(x))
    yaw[-1] = goal_yaw
    out: F64 = np.stack([x, y, yaw], axis=1)
    return out


def round_corners(
    path: F64,
    costmap: Costmap2D,
    *,
    radii: tuple[float, ...] = (2.0, 1.5, 1.0, 0.7, 0.5, 0.3, 0.2),
    max_cost: int = 200,
    spacing_m: float = 0.05,
) -> F64:
    """``path`` ``(N, 3)`` (x, y, yaw in the costmap frame) with its corners rounded (see the
    module docstring); a corner with no clear arc stays sharp."""
    verts = path_vertices(path)
    if len(verts) < 3:
        return path.copy()
    pts: list[F64] = [verts[:1]]
    for i in range(1, len(verts) - 1):
        done = False
        for r in radii:
            arc = _arc(verts[i - 1], verts[i], verts[i + 1], r)
            if arc is None:
                continue
            if int(costmap.cost_at(arc).max()) <= max_cost:
                pts.append(arc)
                done = True
                break
        if not done:
            pts.append(verts[i : i + 1])
    pts.append(verts[-1:])
    xy = np.vstack(pts)
    keep = np.concatenate([[True], np.linalg.norm(np.diff(xy, axis=0), axis=1) > 1e-6])
    return _resample(xy[keep], spacing_m, float(path[-1, 2]))
