"""A noiseless kinematic plant and a closed-loop runner for the follower tests.

The plant is the simulator's drive model written out again (an independent
oracle): the body twist command is clamped to the velocity limits, ramped
with the acceleration limits, low-passed with ``actuator_lag_s``, and the
pose is integrated exactly for a constant twist over each 20 ms step.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field

import numpy as np

from amrdock.control import FollowerStatus, PathFollower, Twist2D
from amrdock.description.robot import Limits
from amrdock.geometry.se2 import SE2

DT_S = 0.02  # 50 Hz


@dataclass
class Plant:
    limits: Limits
    pose: SE2 = field(default_factory=SE2)
    ramped: np.ndarray = field(default_factory=lambda: np.zeros(3))
    twist: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def step(self, cmd: np.ndarray, dt_s: float = DT_S) -> None:
        lim = self.limits
        vmax = np.array([lim.max_vel_x, lim.max_vel_y, lim.max_vel_theta])
        amax = np.array([lim.acc_lim_x, lim.acc_lim_y, lim.acc_lim_theta])
        target = np.clip(cmd, -vmax, vmax)
        self.ramped = self.ramped + np.clip(target - self.ramped, -amax * dt_s, amax * dt_s)
        k = 1.0 - math.exp(-dt_s / lim.actuator_lag_s) if lim.actuator_lag_s > 0 else 1.0
        self.twist = self.twist + k * (self.ramped - self.twist)
        vx, vy, wz = self.twist
        th = wz * dt_s
        if abs(th) < 1e-9:
            dx, dy = vx * dt_s, vy * dt_s
        else:
            s, c = math.sin(th), math.cos(th)
            dx = (vx * s - vy * (1.0 - c)) / wz
            dy = (vx * (1.0 - c) + vy * s) / wz
        self.pose = self.pose * SE2(dx, dy, th)


@dataclass
class Trace:
    t: np.ndarray  # (K,) s
    poses: np.ndarray  # (K, 3) map
    cmds: np.ndarray  # (K, 3) body
    status: list[FollowerStatus]
    final: SE2
    t_done_s: float  # first SUCCEEDED time, inf if never


def run(
    follower: PathFollower,
    path: np.ndarray,
    start: SE2,
    limits: Limits,
    *,
    t_max_s: float = 60.0,
    settle_s: float = 1.0,
    scale_fn: object = None,
) -> Trace:
    """Close the loop at 50 Hz until SUCCEEDED (then ``settle_s`` more of zero commands) or ``t_max_s``."""
    plant = Plant(limits, pose=start)
    follower.set_path(path, 0.0)
    ts, poses, cmds, status = [], [], [], []
    t_done = math.inf
    t = 0.0
    while t < t_max_s:
        scale = 1.0 if scale_fn is None else float(scale_fn(t))  # type: ignore[operator]
        out = follower.compute(plant.pose, Twist2D.from_array(plant.twist), t, max_speed_scale=scale)
        cmd = out.twist.as_array()
        ts.append(t)
        poses.append(plant.pose.as_array())
        cmds.append(cmd)
        status.append(out.status)
        if out.status is FollowerStatus.SUCCEEDED and math.isinf(t_done):
            t_done = t
        if out.status is FollowerStatus.FAILED:
            break
        if t > t_done + settle_s:
            break
        plant.step(cmd)
        t += DT_S
    return Trace(np.array(ts), np.array(poses), np.array(cmds), status, plant.pose, t_done)


def line(x0: float, y0: float, x1: float, y1: float, yaw_goal: float, step: float = 0.05) -> np.ndarray:
    """Straight path from ``(x0, y0)`` to ``(x1, y1)``: tangent yaw, goal yaw at the end."""
    n = max(2, round(math.hypot(x1 - x0, y1 - y0) / step) + 1)
    t = np.linspace(0.0, 1.0, n)
    yaw = math.atan2(y1 - y0, x1 - x0)
    p = np.stack([x0 + t * (x1 - x0), y0 + t * (y1 - y0), np.full(n, yaw)], axis=1)
    p[-1, 2] = yaw_goal
    return p


def polyline(points: list[tuple[float, float]], yaw_goal: float, step: float = 0.05) -> np.ndarray:
    parts = []
    for (xa, ya), (xb, yb) in itertools.pairwise(points):
        seg = line(xa, ya, xb, yb, 0.0, step)
        seg[-1, 2] = seg[0, 2]
        parts.append(seg if not parts else seg[1:])
    p = np.concatenate(parts)
    p[-1, 2] = yaw_goal
    return p
