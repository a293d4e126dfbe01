"""Small motion generators of the behaviours: the search sweep and the straight back-off move.

Both are closed loop on ``base_footprint`` in the fixed frame and return body twists in
``base_footprint``; time comes in as ``now_s``.
"""

from __future__ import annotations

import math

from amrdock.control.interfaces import Twist2D
from amrdock.docking.params import StraightMoveParams
from amrdock.geometry.se2 import SE2, wrap_angle

__all__ = ["StraightMove", "YawSweep", "settled_step"]

_YAW_TOL_RAD = 0.005


class YawSweep:
    """Turn in place to ``+amplitude``, then ``-amplitude``, then back to the start yaw, at
    ``rate_rps``. :meth:`step` returns the twist, or ``None`` once done (or after twice the nominal
    duration plus a second, should the base not turn)."""

    def __init__(self, *, start_yaw_rad: float, amplitude_rad: float, rate_rps: float, now_s: float) -> None:
        self._start = start_yaw_rad
        self._legs = (amplitude_rad, -amplitude_rad, 0.0)
        self._leg = 0
        self._rate = rate_rps
        self._deadline_s = now_s + 2.0 * (4.0 * amplitude_rad / rate_rps) + 1.0

    def step(self, now_s: float, robot_yaw_rad: float) -> Twist2D | None:
        if now_s > self._deadline_s:
            return None
        rel = wrap_angle(robot_yaw_rad - self._start)
        while self._leg < len(self._legs):
            target = self._legs[self._leg]
            prev = self._legs[self._leg - 1] if self._leg else 0.0
            direction = 1.0 if target > prev else -1.0
            err = target - rel
            if abs(err) > _YAW_TOL_RAD and err * direction > 0.0:
                return Twist2D(0.0, 0.0, direction * self._rate)
            self._leg += 1
        return None


class StraightMove:
    """Drive ``base_footprint`` straight to ``target_in_fixed`` (omnidirectional, no turning onto
    the line): accelerate, cruise, brake so as to stop at the target; heading corrected along the
    way. :meth:`step` returns ``None`` once within the tolerances."""

    def __init__(self, target_in_fixed: SE2, params: StraightMoveParams) -> None:
        self.target_in_fixed = target_in_fixed
        self._p = params
        self._speed = 0.0
        self._last_s: float | None = None

    def error_in_base(self, robot_in_fixed: SE2) -> SE2:
        """The target in ``base_footprint``."""
        return robot_in_fixed.inverse() * self.target_in_fixed

    def reached(self, robot_in_fixed: SE2) -> bool:
        e = self.error_in_base(robot_in_fixed)
        near = math.hypot(e.x, e.y) <= self._p.linear_tolerance_m
        return near and abs(e.yaw) <= self._p.angular_tolerance_rad

    def step(self, now_s: float, robot_in_fixed: SE2) -> Twist2D | None:
        if self.reached(robot_in_fixed):
            self._speed = 0.0
            return None
        p = self._p
        dt = 0.0 if self._last_s is None else max(0.0, now_s - self._last_s)
        self._last_s = now_s
        e = self.error_in_base(robot_in_fixed)
        d = math.hypot(e.x, e.y)
        wz = max(-p.max_yaw_rate_rps, min(p.max_yaw_rate_rps, p.yaw_gain_per_s * e.yaw))
        if d <= p.linear_tolerance_m:
            self._speed = 0.0
            return Twist2D(0.0, 0.0, wz)
        v = min(p.max_speed_mps, self._speed + p.accel_mps2 * dt, math.sqrt(2.0 * p.accel_mps2 * d))
        v = max(v, p.min_speed_mps)
        self._speed = v
        return Twist2D(v * e.x / d, v * e.y / d, wz)


def settled_step(
    prev: tuple[float, SE2] | None, now_s: float, pose: SE2, *, linear_mps: float, angular_rps: float
) -> bool | None:
    """Whether the robot stood still between the previous ``(t_s, pose)`` and now (poses in the
    fixed frame); ``None`` when it cannot tell (no previous pose, or no time passed)."""
    if prev is None or now_s <= prev[0]:
        return None
    dt = now_s - prev[0]
    d = prev[1].inverse() * pose
    return math.hypot(d.x, d.y) / dt < linear_mps and abs(d.yaw) / dt < angular_rps
