"""A scripted route follower on ground truth, for demos and benchmarks that must
measure something apart from navigation. It is not part of the stack."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from amrdock.geometry.se2 import wrap_angle
from amrdock.messages import Twist, Vector3
from amrdock.runtime.bus import Bus
from amrdock.sim.simulator import Simulator

__all__ = ["RouteDriver"]


class RouteDriver:
    """Drives through ``waypoints`` (map, m) and publishes ``/cmd_vel``.

    Far from a waypoint it turns toward it and drives forward (differential
    style); ``speed_mps`` caps the forward speed. ``done`` is set after the last
    waypoint is reached within ``tolerance_m``.
    """

    def __init__(
        self,
        sim: Simulator,
        bus: Bus,
        waypoints: Sequence[tuple[float, float]],
        *,
        speed_mps: float = 0.8,
        tolerance_m: float = 0.15,
        rate_hz: float = 20.0,
    ) -> None:
        self.name = "route_driver"
        self.sim, self.bus = sim, bus
        self.waypoints = np.asarray(waypoints, dtype=np.float64).reshape(-1, 2)
        self.speed, self.tol = speed_mps, tolerance_m
        self.period_ns = round(1e9 / rate_hz)
        self.index = 0
        self.done = len(self.waypoints) == 0
        self.trace: list[tuple[float, float, float]] = []
        bus.advertise("/cmd_vel", Twist)

    def tick(self, now_ns: int) -> None:
        pose = self.sim.true_pose()
        self.trace.append((pose.x, pose.y, pose.yaw))
        if self.done:
            self.bus.publish("/cmd_vel", Twist())
            return
        tx, ty = self.waypoints[self.index]
        dx, dy = tx - pose.x, ty - pose.y
        dist = math.hypot(dx, dy)
        if dist < self.tol:
            self.index += 1
            self.done = self.index >= len(self.waypoints)
            return
        heading_err = wrap_angle(math.atan2(dy, dx) - pose.yaw)
        lim = self.sim.robot.limits
        wz = max(-lim.max_vel_theta, min(lim.max_vel_theta, 1.5 * heading_err))
        # slow down for sharp turns and for the final waypoint
        v = self.speed * max(0.0, math.cos(heading_err)) ** 2
        if self.index == len(self.waypoints) - 1:
            v = min(v, 0.6 * dist + 0.05)
        self.bus.publish("/cmd_vel", Twist(Vector3(v, 0.0, 0.0), Vector3(0.0, 0.0, wz)))
