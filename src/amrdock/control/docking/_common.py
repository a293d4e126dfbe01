"""Checks and helpers shared by the docking controllers (private)."""

from __future__ import annotations

import math
from typing import Protocol

from amrdock.control.docking.interfaces import DockingFailure
from amrdock.geometry.se2 import SE2

__all__ = ["TargetLimits", "check_target", "clamp_scale", "step_dt"]


class TargetLimits(Protocol):
    """The target limits every docking controller's parameters carry (m, rad)."""

    @property
    def max_target_dist(self) -> float: ...
    @property
    def max_target_yaw(self) -> float: ...
    @property
    def max_behind_dist(self) -> float: ...


def check_target(target: SE2, limits: TargetLimits) -> DockingFailure:
    """Why ``target`` (contact pose in ``base_footprint``) cannot be docked to, or ``NONE``.

    With ``limits``' values: not finite -> ``TARGET_INVALID``; farther than ``max_target_dist`` (m) or
    yawed more than ``max_target_yaw`` (rad) -> ``TARGET_TOO_FAR``; more than
    ``max_behind_dist`` (m) behind the base (``x < -max_behind_dist``) ->
    ``TARGET_BEHIND``.
    """
    if not all(math.isfinite(v) for v in (target.x, target.y, target.yaw)):
        return DockingFailure.TARGET_INVALID
    if math.hypot(target.x, target.y) > limits.max_target_dist or abs(target.yaw) > limits.max_target_yaw:
        return DockingFailure.TARGET_TOO_FAR
    if target.x < -limits.max_behind_dist:
        return DockingFailure.TARGET_BEHIND
    return DockingFailure.NONE


def clamp_scale(speed_scale: float) -> float:
    """``speed_scale`` clipped to ``[0, 1]`` (NaN -> 0: stop)."""
    if not math.isfinite(speed_scale):
        return 0.0
    return min(max(speed_scale, 0.0), 1.0)


def step_dt(last_s: float | None, now_s: float, max_dt_s: float = 0.2) -> float:
    """Seconds since ``last_s`` (0 on the first step), clipped to ``[0, max_dt_s]``."""
    if last_s is None:
        return 0.0
    return min(max(now_s - last_s, 0.0), max_dt_s)
