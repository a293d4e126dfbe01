"""A scripted route follower on ground truth, for demos and benchmarks that must
measure something apart from navigation. It is not part of the stack."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from amrdock.geometry.se2 import SE2, wrap_angle
from amrdock.messages import Twist, Vector3
from amrdock.runtime.bus import Bus
from amrdock.sim.simulator import Simulator

__all__ = ["RouteDriver"]

TURN_IN_PLACE_RAD = 0.25


class RouteDriver:
    """Drives the polyline ``waypoints`` (map, m) leg by leg and publishes a Twist on ``topic``.

    On each leg the base faces along the leg, holds the line with a lateral
    (omnidirectional) correction, and brakes within its acceleration limit so
    it stops at the leg's end; there it turns in place toward the next leg.
    ``speed_mps`` caps the forward speed. ``done`` is set at the last waypoint.
    """

    def __init__(
        self,
        sim: Simulator,
        bus: Bus,
        waypoints: Sequence[tuple[float, float]],
        *,
        speed_mps: float = 0.8,
        tolerance_m: float = 0.05,
        rate_hz: float = 20.0,
        topic: str = "/cmd_vel",
    ) -> None:
        self.name = "route_driver"
        self.topic = topic  # e.g. a cmd_vel mux's teleop input
        self.sim, self.bus = sim, bus
        start = sim.true_pose()
        pts = np.asarray(waypoints, dtype=np.float64).reshape(-1, 2)
        self.waypoints = np.vstack([[start.x, start.y], pts])
        self.speed, self.tol = speed_mps, tolerance_m
        self.period_ns = round(1e9 / rate_hz)
        self.leg = 0  # driving from waypoints[leg] to waypoints[leg + 1]
        self.done = len(pts) == 0
        self.trace: list[tuple[float, float, float]] = []
        bus.advertise(topic, Twist)

    def _publish(self, vx: float, vy: float, wz: float) -> None:
        self.bus.publish(self.topic, Twist(Vector3(vx, vy, 0.0), Vector3(0.0, 0.0, wz)))

    def tick(self, now_ns: int) -> None:
        pose = self.sim.true_pose()
        self.trace.append((pose.x, pose.y, pose.yaw))
        if self.done:
            self._publish(0.0, 0.0, 0.0)
            return
        a, b = self.waypoints[self.leg], self.waypoints[self.leg + 1]
        seg = b - a
        length = float(np.hypot(*seg))
        if length < 1e-9:
            self._advance()
            return
        u = seg / length
        rel = np.array([pose.x, pose.y]) - a
        along = float(rel @ u)
        cross = float(u[0] * rel[1] - u[1] * rel[0])  # left of the leg is positive
        remaining = length - along
        lim = self.sim.robot.limits
        heading_err = wrap_angle(math.atan2(u[1], u[0]) - pose.yaw)
        wz = max(-lim.max_vel_theta, min(lim.max_vel_theta, 2.0 * heading_err))
        if remaining < self.tol:
            self._advance()
            self._publish(0.0, 0.0, 0.0)
            return
        if abs(heading_err) > TURN_IN_PLACE_RAD:
            self._publish(0.0, 0.0, wz)
            return
        brake = math.sqrt(2.0 * 0.8 * lim.acc_lim_x * max(remaining - self.tol, 0.0))
        v_path = min(self.speed, brake, lim.max_vel_x)
        v_lat = max(-lim.max_vel_y, min(lim.max_vel_y, -1.5 * cross))
        # path-frame velocity -> base frame
        c, s = math.cos(heading_err), math.sin(heading_err)
        self._publish(c * v_path - s * v_lat, s * v_path + c * v_lat, wz)

    def _advance(self) -> None:
        self.leg += 1
        self.done = self.leg >= len(self.waypoints) - 1


class LineDriver:
    """Drives ``base_footprint`` along ``origin + s * direction`` (map) outward from where it
    stands at ``speed_mps`` with a cross-track correction, yaw toward ``look_at`` (map), and
    stops at ``s_end`` (m); publishes a Twist on ``topic`` (a benchmark fixture on ground truth)."""

    def __init__(
        self,
        sim: Simulator,
        bus: Bus,
        *,
        origin: SE2,
        direction_rad: float,
        s_end: float,
        look_at: tuple[float, float],
        speed_mps: float = 0.3,
        rate_hz: float = 50.0,
        topic: str = "/cmd_vel",
    ) -> None:
        self.name = "line_driver"
        self.sim, self.bus, self.topic = sim, bus, topic
        self.origin, self.dir, self.s_end, self.look_at = origin, direction_rad, s_end, look_at
        self.speed = speed_mps
        self.done = False
        self.period_ns = round(1e9 / rate_hz)
        bus.advertise(topic, Twist)

    def _publish(self, vx: float, vy: float, wz: float) -> None:
        self.bus.publish(self.topic, Twist(Vector3(vx, vy, 0.0), Vector3(0.0, 0.0, wz)))

    def tick(self, now_ns: int) -> None:
        p = self.sim.true_pose()
        ux, uy = math.cos(self.dir), math.sin(self.dir)
        ex, ey = p.x - self.origin.x, p.y - self.origin.y
        if ex * ux + ey * uy >= self.s_end:
            self.done = True
            self._publish(0.0, 0.0, 0.0)
            return
        cross = -ex * uy + ey * ux  # left of the line > 0
        vx_w = self.speed * ux - 1.5 * cross * (-uy)
        vy_w = self.speed * uy - 1.5 * cross * ux
        c, sn = math.cos(p.yaw), math.sin(p.yaw)
        yaw_des = math.atan2(self.look_at[1] - p.y, self.look_at[0] - p.x)
        wz = 2.0 * wrap_angle(yaw_des - p.yaw)
        self._publish(c * vx_w + sn * vy_w, -sn * vx_w + c * vy_w, wz)
