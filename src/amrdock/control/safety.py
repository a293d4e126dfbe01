"""Protective fields as safety lidars have them: speed-dependent stop and slow-down zones.

Both zones are convex polygons in ``base_footprint`` built from the footprint
polygon ``(M, 2)``:

* **stop zone** = footprint grown by ``stop_margin_m``, swept in the
  direction of travel by the stopping distance
  ``d_stop = v * response_time_s + v**2 / (2 * decel_mps2)`` and, when the base
  turns, rotated through the braking angle ``wz**2 / (2 * decel_rps2)``
  (plus ``wz * response_time_s``);
* **slow zone** = footprint inflated by ``slow_margin_m``, swept by
  ``d_stop + slow_extra_m + v * slow_lookahead_s`` in the direction of travel and
  through the same braking angle as the stop zone (a warning field looks ahead
  along the motion, not around the robot: turning in a doorway must not slow it).

:class:`ProtectiveField` evaluates the merged scan points ``(N, 2)`` (in
``base_footprint``) against both zones, vectorized (half-plane tests, a few
~0.1 ms for hundreds of points), with hysteresis: a violated field stays
active until its zone has been free for ``clear_time_s``. The output is a
speed scale in ``[0, 1]`` (0 stop, ``slow_speed_scale`` slow, 1 free), the stop
flag and which field was violated; :func:`limit_twist` applies it to a twist.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from amrdock.config import rule
from amrdock.control._path import F64
from amrdock.control.errors import ControlError
from amrdock.control.interfaces import Twist2D
from amrdock.geometry.se2 import Points2D

__all__ = [
    "FieldKind",
    "ProtectiveField",
    "ProtectiveFieldParams",
    "ProtectiveFieldResult",
    "limit_twist",
    "points_in_convex_polygon",
    "protective_zones",
]

_RECT = ((0.5, 0.4), (-0.5, 0.4), (-0.5, -0.4), (0.5, -0.4))


@dataclass(frozen=True, slots=True, kw_only=True)
class ProtectiveFieldParams:
    """``safety: ros__parameters`` (m, s, m/s^2, rad/s^2; ``footprint`` in ``base_footprint``).

    ``footprint`` is a convex polygon (any vertex order); ``enabled`` false turns the
    fields off (benchmarks with a scripted driver). ``min_points``
    points inside a zone violate it (noise rejection). ``decel_mps2`` /
    ``decel_rps2`` are the braking decelerations the zones assume (the
    base's acceleration limits); ``response_time_s`` covers the scan period
    (40 ms), processing, the mux, the drive's update (10 ms) and its lag (50 ms),
    with room to spare; ``stop_margin_m`` is what is left between the robot and
    a person who steps in at the edge of the stop field.
    """

    footprint: tuple[tuple[float, float], ...] = _RECT
    enabled: bool = True
    stop_margin_m: float = field(default=0.15, metadata=rule(ge=0.0))
    slow_margin_m: float = field(default=0.2, metadata=rule(ge=0.0))
    decel_mps2: float = field(default=0.5, metadata=rule(gt=0.0))
    decel_rps2: float = field(default=0.8, metadata=rule(gt=0.0))
    response_time_s: float = field(default=0.2, metadata=rule(ge=0.0))
    slow_extra_m: float = field(default=0.2, metadata=rule(ge=0.0))
    slow_lookahead_s: float = field(default=0.5, metadata=rule(ge=0.0))
    slow_speed_scale: float = field(default=0.5, metadata=rule(ge=0.0, le=1.0))
    clear_time_s: float = field(default=0.5, metadata=rule(ge=0.0))
    min_points: int = field(default=1, metadata=rule(ge=1))

    def __post_init__(self) -> None:
        if len(self.footprint) < 3:
            raise ValueError("footprint: needs at least 3 vertices")
        if self.slow_margin_m < self.stop_margin_m:
            raise ValueError("slow_margin_m: must be >= stop_margin_m")


class FieldKind(enum.Enum):
    """Which protective field is active (most severe first)."""

    STOP = "stop"
    SLOW = "slow"
    NONE = "none"


@dataclass(frozen=True, slots=True)
class ProtectiveFieldResult:
    """One evaluation.

    Attributes:
        speed_scale: allowed fraction of the velocity limits, ``[0, 1]``.
        stop: the stop field is active (command zero).
        violated: the active field (after hysteresis).
        stop_zone / slow_zone: the zones used, ``(K, 2)`` counter-clockwise in ``base_footprint``.
        points_in_stop / points_in_slow: points inside each zone in this scan.
    """

    speed_scale: float
    stop: bool
    violated: FieldKind
    stop_zone: Points2D
    slow_zone: Points2D
    points_in_stop: int
    points_in_slow: int


_DIRS = 32  # support directions of the zone polygons (outer approximation: < 0.5 % of the size)
_ANG = np.arange(_DIRS) * (2.0 * math.pi / _DIRS)
_U = np.stack([np.cos(_ANG), np.sin(_ANG)], axis=1)  # (K, 2) unit normals, counter-clockwise


def points_in_convex_polygon(points: Points2D, polygon: Points2D) -> NDArray[np.bool_]:
    """Mask ``(N,)``: which ``points`` ``(N, 2)`` lie inside or on the CCW convex ``polygon`` ``(K, 2)``.

    NaN and infinite points are outside.
    """
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    a = polygon
    e = np.roll(polygon, -1, axis=0) - a  # (K, 2) edges
    rel_x = pts[None, :, 0] - a[:, None, 0]
    rel_y = pts[None, :, 1] - a[:, None, 1]
    with np.errstate(invalid="ignore"):
        inside: NDArray[np.bool_] = np.all(e[:, None, 0] * rel_y - e[:, None, 1] * rel_x >= -1e-12, axis=0)
    out: NDArray[np.bool_] = inside & np.all(np.isfinite(pts), axis=1)
    return out


def _support(footprint: Points2D, margin_m: float, twist: Twist2D, dist_m: float, angle_rad: float) -> F64:
    """Support values ``(K,)`` along ``_U`` of the swept, inflated footprint (an exact Minkowski margin)."""
    copies = [footprint]
    if angle_rad > 1e-9:
        sign = 1.0 if twist.wz_rps >= 0.0 else -1.0
        for frac in (0.25, 0.5, 0.75, 1.0):
            a = sign * frac * angle_rad
            c, s = math.cos(a), math.sin(a)
            copies.append(footprint @ np.array([[c, s], [-s, c]]))
    q = np.concatenate(copies)
    v = math.hypot(twist.vx_mps, twist.vy_mps)
    if v > 1e-9 and dist_m > 0.0:
        q = np.concatenate([q, q + dist_m * np.array([twist.vx_mps, twist.vy_mps]) / v])
    h: F64 = np.max(q[:, 0:1] * _U[None, :, 0] + q[:, 1:2] * _U[None, :, 1], axis=0) + margin_m
    return h


def _polygon(h: F64) -> Points2D:
    """Vertices ``(K, 2)`` (CCW) of the intersection of the half-planes ``x . u_k <= h_k``."""
    u0, u1 = _U, np.roll(_U, -1, axis=0)
    h0, h1 = h, np.roll(h, -1)
    det = u0[:, 0] * u1[:, 1] - u0[:, 1] * u1[:, 0]
    x = (h0 * u1[:, 1] - h1 * u0[:, 1]) / det
    y = (u0[:, 0] * h1 - u1[:, 0] * h0) / det
    out: Points2D = np.stack([x, y], axis=1)
    return out


def _inside(points: Points2D, h: F64) -> NDArray[np.bool_]:
    """Mask ``(N,)`` of ``points`` inside ``x . u_k <= h_k`` for all k (a disc test prunes far points)."""
    mask = np.zeros(points.shape[0], dtype=bool)
    with np.errstate(invalid="ignore"):
        near = np.nonzero(np.einsum("ij,ij->i", points, points) <= float(np.max(h)) ** 2)[0]
        if near.size:
            q = points[near]
            proj = q[:, 0:1] * _U[None, :, 0] + q[:, 1:2] * _U[None, :, 1]  # no BLAS threads
            mask[near] = np.all(proj <= h, axis=1)
    return mask


def _supports(params: ProtectiveFieldParams, twist: Twist2D) -> tuple[F64, F64]:
    p = params
    fp = np.asarray(p.footprint, dtype=np.float64)
    v = math.hypot(twist.vx_mps, twist.vy_mps)
    w = abs(twist.wz_rps)
    d_stop = v * p.response_time_s + v * v / (2.0 * p.decel_mps2)
    a_stop = w * p.response_time_s + w * w / (2.0 * p.decel_rps2)
    d_slow = d_stop + p.slow_extra_m + v * p.slow_lookahead_s
    a_slow = a_stop
    return (
        _support(fp, p.stop_margin_m, twist, d_stop, min(a_stop, math.pi)),
        _support(fp, p.slow_margin_m, twist, d_slow, min(a_slow, math.pi)),
    )


def protective_zones(params: ProtectiveFieldParams, twist: Twist2D) -> tuple[Points2D, Points2D]:
    """``(stop_zone, slow_zone)``, each ``(K, 2)`` CCW in ``base_footprint``, for the body ``twist``.

    Each zone is the convex hull of the footprint swept by its distance and
    braking angle, grown by its margin, as a 32-gon circumscribing it.
    """
    h_stop, h_slow = _supports(params, twist)
    return _polygon(h_stop), _polygon(h_slow)


class ProtectiveField:
    """Stateful protective-field monitor with clear-time hysteresis (one per base)."""

    def __init__(self, params: ProtectiveFieldParams | None = None) -> None:
        self.params = params if params is not None else ProtectiveFieldParams()
        self.reset()

    def reset(self) -> None:
        self._stop_seen_s: float | None = None  # last time the stop zone was violated
        self._slow_seen_s: float | None = None

    def update(self, points: Points2D, twist: Twist2D, now_s: float) -> ProtectiveFieldResult:
        """Evaluate the scan ``points`` ``(N, 2)`` (``base_footprint``) at body ``twist`` and ``now_s``.

        ``twist`` should be the larger of the measured and the commanded twist
        (the zones must cover where the base is about to go).
        """
        p = self.params
        pts = np.asarray(points, dtype=np.float64)
        if pts.size and (pts.ndim != 2 or pts.shape[1] != 2):
            raise ControlError(f"points must have shape (N, 2) (got {pts.shape})")
        h_stop, h_slow = _supports(p, twist)
        pts = pts.reshape(-1, 2)
        n_stop = int(np.count_nonzero(_inside(pts, h_stop)))
        n_slow = int(np.count_nonzero(_inside(pts, h_slow)))
        if n_stop >= p.min_points:
            self._stop_seen_s = now_s
        if n_slow >= p.min_points:
            self._slow_seen_s = now_s

        def active(seen: float | None) -> bool:
            return seen is not None and (seen == now_s or now_s - seen < p.clear_time_s)

        if active(self._stop_seen_s):
            kind, scale = FieldKind.STOP, 0.0
        elif active(self._slow_seen_s):
            kind, scale = FieldKind.SLOW, p.slow_speed_scale
        else:
            kind, scale = FieldKind.NONE, 1.0
        return ProtectiveFieldResult(
            scale, kind is FieldKind.STOP, kind, _polygon(h_stop), _polygon(h_slow), n_stop, n_slow
        )


def limit_twist(
    twist: Twist2D,
    result: ProtectiveFieldResult,
    *,
    max_vel_x: float,
    max_vel_y: float,
    max_rot_vel: float,
) -> Twist2D:
    """Apply a protective-field result to a body twist command (``base_footprint``).

    Stop: zero. Otherwise the twist is scaled down uniformly (direction kept)
    until ``|vx| <= scale * max_vel_x``, ``|vy| <= scale * max_vel_y`` and
    ``|wz| <= scale * max_rot_vel``; a twist already inside is unchanged, so
    a follower that plans with the same scale is not slowed twice.
    """
    if result.stop or result.speed_scale <= 0.0:
        return Twist2D()
    s = result.speed_scale
    f = 1.0
    for value, limit in ((twist.vx_mps, max_vel_x), (twist.vy_mps, max_vel_y), (twist.wz_rps, max_rot_vel)):
        if abs(value) > s * limit:
            f = min(f, s * limit / abs(value))
    return Twist2D(twist.vx_mps * f, twist.vy_mps * f, twist.wz_rps * f)
