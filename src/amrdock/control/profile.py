"""Time-optimal velocity profiles along a path (forward/backward pass over arc length).

The profile is the largest speed ``v(s)`` that respects, at every pose of the
path, a speed limit and a set of acceleration constraints of the form
``|a_coef * a_t + v2_coef * v**2| <= limit`` (``a_t``: tangential
acceleration, m/s^2). It is found by the classic two-pass method: a forward
pass accelerates as hard as allowed, a backward pass brakes as late as
allowed, and the minimum of the two is time-optimal for this constraint
class (Bobrow, Dubowsky and Gibson 1985; the numerical integration of Pham's
TOPP-RA without the reachability LP).

:func:`time_optimal_bound` is the benchmark's ``bound_s``: the minimum time
of a point robot along the path from rest to rest, with the translational
speed at most ``max_vel_x``, the tangential acceleration at most
``acc_lim_x`` and the centripetal acceleration at most ``acc_lim_y``. The
per-axis box of an omnidirectional base would allow a diagonal speed of
``hypot(max_vel_x, max_vel_y)``; the followers cap the translational speed at
``max_vel_x`` (neo's ``max_trans_vel``), so the bound is a lower bound for them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from amrdock.control._path import F64, as_path, map_speed_cap, path_geometry

__all__ = ["AccelConstraint", "TranslationLimits", "VelocityProfile", "plan_profile", "time_optimal_bound"]


class TranslationLimits(Protocol):
    """Anything with the translational limits (``Limits``, the follower params)."""

    @property
    def max_vel_x(self) -> float: ...
    @property
    def acc_lim_x(self) -> float: ...
    @property
    def acc_lim_y(self) -> float: ...


@dataclass(frozen=True, slots=True)
class AccelConstraint:
    """``|a_coef * a_t + v2_coef * v**2| <= limit`` at each of the ``N`` poses.

    ``a_coef`` and ``v2_coef`` have shape ``(N,)``; ``limit`` > 0 is in m/s^2
    (or rad/s^2 for a yaw constraint written in the same form).
    """

    a_coef: F64
    v2_coef: F64
    limit: float


@dataclass(frozen=True, slots=True)
class VelocityProfile:
    """Speed along a path: ``s`` (m), ``v`` (m/s) and arrival time ``t`` (s), each ``(N,)``.

    ``t[-1]`` is infinite when the profile stops before the end (a zero speed cap).
    """

    s: F64
    v: F64
    t: F64

    @property
    def duration_s(self) -> float:
        return float(self.t[-1])

    def speed_at(self, s_m: float) -> float:
        """Profile speed (m/s) at arc length ``s_m``, linearly interpolated in ``v**2``."""
        return math.sqrt(max(float(np.interp(s_m, self.s, self.v * self.v)), 0.0))

    def speed_after(self, s_m: float, ahead_s: float) -> float:
        """Profile speed (m/s) ``ahead_s`` seconds after passing ``s_m`` (0 beyond the end or a stop)."""
        t = np.minimum(self.t, 1e12)
        t_now = float(np.interp(s_m, self.s, t))
        return float(np.interp(t_now + ahead_s, t, self.v, right=float(self.v[-1])))

    def time_at(self, s_m: float) -> float:
        """Profile time (s) at arc length ``s_m``."""
        return float(np.interp(s_m, self.s, self.t))


def _accel_bounds(
    i: int, v2: float, rows: list[tuple[list[float], list[float], float]]
) -> tuple[float, float]:
    lo, hi = -math.inf, math.inf
    for a_coef, v2_coef, limit in rows:
        a = a_coef[i]
        if abs(a) < 1e-12:
            continue
        b = v2_coef[i] * v2
        x0, x1 = (-limit - b) / a, (limit - b) / a
        if x0 > x1:
            x0, x1 = x1, x0
        lo = max(lo, x0)
        hi = min(hi, x1)
    return lo, hi


def plan_profile(
    s: F64,
    v_max: F64,
    constraints: list[AccelConstraint],
    *,
    v_start: float = 0.0,
    v_end: float = 0.0,
) -> VelocityProfile:
    """Time-optimal speed along arc length ``s`` ``(N,)`` under ``v <= v_max`` ``(N,)`` and ``constraints``.

    ``v_start`` and ``v_end`` (m/s) are the speeds at ``s[0]`` and ``s[-1]``
    (``v_start`` above the limit is kept: the profile then brakes from it).
    The speed limit is tightened so that ``a_t = 0`` satisfies every
    constraint, which keeps both passes feasible.
    """
    n = s.size
    vmax2 = np.minimum(np.asarray(v_max, dtype=np.float64), 1e9) ** 2
    for c in constraints:
        b = np.abs(c.v2_coef)
        with np.errstate(divide="ignore"):
            vmax2 = np.minimum(vmax2, np.where(b > 1e-12, c.limit / np.maximum(b, 1e-300), np.inf))
    rows = [(c.a_coef.tolist(), c.v2_coef.tolist(), float(c.limit)) for c in constraints]
    ds = np.diff(s).tolist()
    cap = vmax2.tolist()
    v2 = [0.0] * n
    v2[0] = max(v_start, 0.0) ** 2
    for i in range(n - 1):
        _, hi = _accel_bounds(i, v2[i], rows)
        v2[i + 1] = min(cap[i + 1], v2[i] + 2.0 * max(hi, 0.0) * ds[i])
    v2[-1] = min(v2[-1], max(v_end, 0.0) ** 2)
    for i in range(n - 2, -1, -1):
        lo, _ = _accel_bounds(i + 1, v2[i + 1], rows)
        v2[i] = min(v2[i], v2[i + 1] - 2.0 * min(lo, 0.0) * ds[i])
    v = np.sqrt(np.maximum(np.array(v2), 0.0))
    vsum = v[:-1] + v[1:]
    with np.errstate(divide="ignore"):
        dt = np.where(vsum > 1e-12, 2.0 * np.diff(s) / np.maximum(vsum, 1e-300), np.inf)
    dt = np.where(np.diff(s) <= 0.0, 0.0, dt)
    t = np.concatenate([[0.0], np.cumsum(dt)])
    return VelocityProfile(np.asarray(s, dtype=np.float64).copy(), v, t)


def time_optimal_bound(path: F64, limits: TranslationLimits, *, speed_cap: F64 | None = None) -> float:
    """Minimum time (s) along ``path`` ``(N, 3)`` (``map``) from rest to rest.

    Point-robot model: translational speed <= ``limits.max_vel_x`` (and
    <= ``speed_cap`` ``(N,)`` m/s per pose, if given), tangential
    acceleration <= ``limits.acc_lim_x``, centripetal acceleration
    ``v**2 * curvature`` <= ``limits.acc_lim_y``. Yaw is free. A one-pose
    path takes 0 s.

    Raises:
        ControlError: on an invalid path or a ``speed_cap`` of the wrong shape.
    """
    p = as_path(path)
    geom = path_geometry(p)
    if geom.s.size < 2:
        return 0.0
    v_max = np.full(geom.s.size, float(limits.max_vel_x))
    if speed_cap is not None:
        v_max = np.minimum(v_max, map_speed_cap(path, p, speed_cap))
    ones, zeros = np.ones_like(geom.s), np.zeros_like(geom.s)
    constraints = [
        AccelConstraint(ones, zeros, float(limits.acc_lim_x)),
        AccelConstraint(zeros, geom.curvature, float(limits.acc_lim_y)),
    ]
    return plan_profile(geom.s, v_max, constraints).duration_s
