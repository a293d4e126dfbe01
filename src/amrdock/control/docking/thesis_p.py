"""``thesis_p``: the thesis's ``PlanarController`` (section 4.6) as written.

Each control step (10 Hz, the action server's ``create_rate(10)``; between
updates the last command is held):

1. **rotate first**: until ``|yaw error| < rotation_error_tolerance`` the
   base only turns, ``wz = angular_k * e_yaw``; the flag then latches;
2. **then proportional in x and y**: ``vx = linear_k * e_x``, ``vy = linear_k
   * e_y`` (body frame), each axis stopping for good once its own error is
   below ``dist_error_tolerance`` (latched per axis, as in the thesis);
3. each velocity clipped to ``[-linear_max, linear_max]`` /
   ``[-angular_max, angular_max]``; no acceleration planning;
4. REACHED once both the x and y flags are set (the thesis does not wait for
   the base to stop).

The thesis does not publish ``linear_k``/``angular_k``; we take 0.5 1/s
for both (1 m then takes about 9 s, the thesis reports about 17 s for the
whole final approach). The clip values are the thesis's ``FollowPath``
limits (``max_vel_y`` 0.5 m/s for both planar axes, one ``linear_max``;
``max_rot_vel`` 1.0 rad/s); the tolerances are its ``xy_goal_tolerance``
0.01 m and ``yaw_goal_tolerance`` 0.005 rad (0.29 deg).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from amrdock.config import rule
from amrdock.control.docking._common import check_target, clamp_scale
from amrdock.control.docking.interfaces import DockingFailure, DockingOutput, DockingStatus
from amrdock.control.interfaces import Twist2D
from amrdock.geometry.se2 import SE2

__all__ = ["ThesisPlanarController", "ThesisPlanarParams"]


@dataclass(frozen=True, slots=True, kw_only=True)
class ThesisPlanarParams:
    """Parameters of ``thesis_p`` (thesis names). Units: 1/s, m/s, rad/s, m, rad, Hz.

    Attributes:
        linear_k / angular_k: proportional gains on the body x/y and yaw errors.
        linear_max / angular_max: symmetric clip of each planar / the yaw command.
        dist_error_tolerance: per-axis x and y tolerance (m).
        rotation_error_tolerance: yaw tolerance (rad).
        rate_hz: control rate; commands are held between updates.
        max_target_dist / max_target_yaw / max_behind_dist: FAILED beyond these (m, rad, m).
    """

    linear_k: float = field(default=0.5, metadata=rule(gt=0.0))
    angular_k: float = field(default=0.5, metadata=rule(gt=0.0))
    linear_max: float = field(default=0.5, metadata=rule(gt=0.0))
    angular_max: float = field(default=1.0, metadata=rule(gt=0.0))
    dist_error_tolerance: float = field(default=0.01, metadata=rule(gt=0.0))
    rotation_error_tolerance: float = field(default=0.005, metadata=rule(gt=0.0))
    rate_hz: float = field(default=10.0, metadata=rule(gt=0.0, le=1000.0))
    max_target_dist: float = field(default=3.0, metadata=rule(gt=0.0))
    max_target_yaw: float = field(default=1.0, metadata=rule(gt=0.0, le=math.pi))
    max_behind_dist: float = field(default=0.05, metadata=rule(ge=0.0))


class ThesisPlanarController:
    """The thesis's rotate-then-translate P controller (module docstring); a ``DockingController``."""

    name = "thesis_p"

    def __init__(self, params: ThesisPlanarParams | None = None) -> None:
        self.params = params if params is not None else ThesisPlanarParams()
        self.reset()

    def reset(self) -> None:
        self._rot_ok = False
        self._x_ok = False
        self._y_ok = False
        self._last_update_s: float | None = None
        self._held: DockingOutput | None = None
        self._latched: DockingOutput | None = None

    def compute(
        self, target: SE2, twist: Twist2D, now_s: float, *, speed_scale: float = 1.0
    ) -> DockingOutput:
        """One step; ``target`` in ``base_footprint``, command in ``base_footprint``."""
        del twist  # the thesis's law uses the pose only
        p = self.params
        if self._latched is not None:
            return self._latched
        dist = math.hypot(target.x, target.y)
        failure = check_target(target, p)
        if failure is not DockingFailure.NONE:
            self._latched = DockingOutput(Twist2D(), DockingStatus.FAILED, dist, failure)
            return self._latched
        held, last = self._held, self._last_update_s
        if held is not None and last is not None and now_s - last < 1.0 / p.rate_hz - 1e-6:
            return DockingOutput(held.twist, held.status, dist)
        self._last_update_s = now_s
        e_x, e_y, e_yaw = target.x, target.y, target.yaw
        if abs(e_yaw) < p.rotation_error_tolerance:
            self._rot_ok = True
        if self._rot_ok and abs(e_y) < p.dist_error_tolerance:
            self._y_ok = True
        if self._rot_ok and abs(e_x) < p.dist_error_tolerance:
            self._x_ok = True
        if self._x_ok and self._y_ok:
            self._latched = DockingOutput(Twist2D(), DockingStatus.REACHED, dist)
            return self._latched
        vx = p.linear_k * e_x if self._rot_ok and not self._x_ok else 0.0
        vy = p.linear_k * e_y if self._rot_ok and not self._y_ok else 0.0
        wz = p.angular_k * e_yaw if not self._rot_ok else 0.0
        s = clamp_scale(speed_scale)
        cmd = Twist2D(s * _clip(vx, p.linear_max), s * _clip(vy, p.linear_max), s * _clip(wz, p.angular_max))
        self._held = DockingOutput(cmd, DockingStatus.RUNNING, dist)
        return self._held


def _clip(value: float, limit: float) -> float:
    return min(max(value, -limit), limit)
