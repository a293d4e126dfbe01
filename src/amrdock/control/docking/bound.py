"""The kinematic lower bound on docking time (the benchmark's ``bound_s``)."""

from __future__ import annotations

import math

from amrdock.description.robot import Limits
from amrdock.geometry.se2 import SE2

__all__ = ["axis_time_optimal", "time_optimal_dock_bound"]


def axis_time_optimal(distance: float, max_vel: float, max_acc: float) -> float:
    """Rest-to-rest time (s) to move one axis by ``distance`` with ``|v| <= max_vel``, ``|a| <= max_acc``.

    Bang-bang: ``2 sqrt(d / a)`` when the peak speed ``sqrt(a d)`` stays below
    ``max_vel``, else ``d / v + v / a`` (accelerate, cruise, brake). Units are
    those of the axis (m, m/s, m/s^2 or rad, rad/s, rad/s^2).
    """
    if max_vel <= 0.0 or max_acc <= 0.0:
        raise ValueError("max_vel and max_acc must be positive")
    d = abs(distance)
    if d <= max_vel * max_vel / max_acc:
        return 2.0 * math.sqrt(d / max_acc)
    return d / max_vel + max_vel / max_acc


def time_optimal_dock_bound(target: SE2, limits: Limits) -> float:
    """Lower bound (s) on moving ``base_footprint`` by ``target`` (the contact pose in ``base_footprint``).

    Rest to rest, each body axis on its own with its own limits
    (``x``: ``max_vel_x``/``acc_lim_x``, ``y``: ``max_vel_y``/``acc_lim_y``,
    yaw: ``max_vel_theta``/``acc_lim_theta``); the bound is the slowest axis.
    1 m straight ahead with the default limits: ``2 sqrt(1 / 0.5) = 2.83 s``.
    """
    return max(
        axis_time_optimal(target.x, limits.max_vel_x, limits.acc_lim_x),
        axis_time_optimal(target.y, limits.max_vel_y, limits.acc_lim_y),
        axis_time_optimal(target.yaw, limits.max_vel_theta, limits.acc_lim_theta),
    )
