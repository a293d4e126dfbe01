"""``neo_thesis``: neo_local_planner2's control law with the thesis's ``FollowPath`` parameters.

A port of ``NeoLocalPlanner::computeVelocityCommands`` (neobotix/neo_local_planner2,
BSD) onto plain arrays. One step:

1. predict the pose ``lookahead_time`` ahead (midpoint rule on the measured twist);
2. take the closest path pose to the prediction as the target; if the goal is
   within ``max_goal_dist`` along the path from it, the goal becomes the target;
3. far from the goal: drive at ``max_trans_vel`` (cut by ``max_curve_vel``
   times lookahead over yaw error, and by a braking law ``sqrt(2 * 0.8 *
   acc_lim_x * goal_dist)``), turn with ``static_yaw_gain`` towards the
   point ``lookahead_dist`` further on (pure pursuit), correct the lateral
   error with ``pos_y_gain`` (holonomic, ``differential_drive: false``) or
   with the yaw rate (``pos_y_yaw_gain``, differential); stand and turn while
   the yaw error exceeds 30 degrees;
4. at the goal: ``pos_x_gain`` / ``pos_y_gain`` on the position error and
   ``static_yaw_gain`` on the goal yaw (holonomic final positioning);
5. low-pass with ``low_pass_gain`` per step, limit the change per step by the
   acceleration limits, clamp to the velocity limits.

Costmap terms (``cost_*_gain``, ``max_cost``, ``min_stop_dist``) use an
optional ``cost_fn`` (costs in ``[0, 1]`` at ``map`` points); without one the
costs are zero, as on an empty costmap. The goal check is Nav2's
``SimpleGoalChecker`` (not stateful by default, see
:class:`FollowPathParams`) plus a stopped check.

Deviations from the C++: time comes in as ``now_s`` (dt clamped to
``[0, 0.1]`` s as there); the ``reset_lastvel`` shortcut on a changed goal is
not ported (``set_path`` with a new goal resets the filters, as neo does);
``max_speed_scale`` and the per-pose ``speed_cap`` cut ``max_trans_vel``.
Unset parameters take the defaults of neo's ``get_parameter_or`` calls
(neo2 declares them all with 0.2 first, so on a real robot an unset
parameter is 0.2; the thesis sets all that matter).
"""

from __future__ import annotations

import enum
import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from amrdock.config import rule
from amrdock.control._path import F64, as_path, map_speed_cap
from amrdock.control.interfaces import FollowerOutput, FollowerStatus, Path, SpeedCap, Twist2D
from amrdock.geometry.se2 import SE2, Points2D, wrap_angle

__all__ = ["CostFn", "FollowPathParams", "NeoThesisFollower"]

CostFn = Callable[[Points2D], NDArray[np.float64]]  # map points (N, 2) -> cost in [0, 1] (N,)

_THIRTY_DEG = math.pi / 6.0


@dataclass(frozen=True, slots=True, kw_only=True)
class FollowPathParams:
    """``controller_server: ros__parameters: FollowPath:`` (neo_local_planner names, thesis 4.3.4 values).

    Units: m, m/s, m/s^2, rad, rad/s, rad/s^2, s; gains are per their term
    (``pos_x_gain``: 1/s ...); ``low_pass_gain`` is per control step.
    ``min_*`` velocities are signed lower limits (``min_vel_x: -0.5``).
    Goal check (Nav2 goal checker names, amrdock defaults): the goal counts
    as reached when the pose is within the tolerances and the speed is below
    ``goal_trans_stopped_vel`` / ``goal_rot_stopped_vel``. ``stateful: true``
    is Nav2's ``SimpleGoalChecker`` default (once within ``xy_goal_tolerance``
    the position is not checked again): with the thesis gains the robot
    passes the goal at speed and would stop ~10 cm beyond it, so it is off.
    """

    acc_lim_x: float = field(default=0.5, metadata=rule(gt=0.0))
    acc_lim_y: float = field(default=0.5, metadata=rule(gt=0.0))
    acc_lim_theta: float = field(default=0.8, metadata=rule(gt=0.0))
    max_vel_x: float = field(default=1.2, metadata=rule(gt=0.0))
    min_vel_x: float = -0.5
    max_vel_y: float = field(default=0.5, metadata=rule(ge=0.0))
    min_vel_y: float = -0.5
    max_rot_vel: float = field(default=1.0, metadata=rule(gt=0.0))
    min_rot_vel: float = -1.0
    max_trans_vel: float = field(default=1.2, metadata=rule(gt=0.0))
    min_trans_vel: float = -0.5
    yaw_goal_tolerance: float = field(default=0.005, metadata=rule(gt=0.0))
    xy_goal_tolerance: float = field(default=0.01, metadata=rule(gt=0.0))
    goal_tune_time: float = field(default=2.0, metadata=rule(ge=0.0))  # declared by neo, unused there too
    lookahead_time: float = field(default=0.4, metadata=rule(ge=0.0))
    lookahead_dist: float = field(default=1.0, metadata=rule(gt=0.0))
    start_yaw_error: float = field(default=0.5, metadata=rule(ge=0.0))
    pos_x_gain: float = field(default=10.0, metadata=rule(ge=0.0))
    pos_y_gain: float = field(default=10.0, metadata=rule(ge=0.0))
    pos_y_yaw_gain: float = field(default=1.0, metadata=rule(ge=0.0))
    yaw_gain: float = field(default=1.0, metadata=rule(ge=0.0))
    static_yaw_gain: float = field(default=15.0, metadata=rule(ge=0.0))
    cost_x_gain: float = field(default=0.1, metadata=rule(ge=0.0))
    cost_y_gain: float = field(default=0.1, metadata=rule(ge=0.0))
    cost_y_yaw_gain: float = field(default=0.1, metadata=rule(ge=0.0))
    cost_y_lookahead_dist: float = field(default=0.0, metadata=rule(ge=0.0))
    cost_y_lookahead_time: float = field(default=0.3, metadata=rule(ge=0.0))
    cost_yaw_gain: float = field(default=2.0, metadata=rule(ge=0.0))
    low_pass_gain: float = field(default=0.1, metadata=rule(gt=0.0, le=1.0))
    max_cost: float = field(default=0.95, metadata=rule(gt=0.0, le=1.0))
    max_curve_vel: float = field(default=0.3, metadata=rule(ge=0.0))
    max_goal_dist: float = field(default=0.2, metadata=rule(ge=0.0))
    max_backup_dist: float = field(default=0.0, metadata=rule(ge=0.0))
    min_stop_dist: float = field(default=0.6, metadata=rule(ge=0.0))
    emergency_acc_lim_x: float = field(default=0.5, metadata=rule(gt=0.0))
    differential_drive: bool = False
    allow_reversing: bool = False
    goal_trans_stopped_vel: float = field(default=0.05, metadata=rule(gt=0.0))
    goal_rot_stopped_vel: float = field(default=0.05, metadata=rule(gt=0.0))
    stateful: bool = False

    def __post_init__(self) -> None:
        if self.min_vel_x > self.max_vel_x:
            raise ValueError("min_vel_x: must be <= max_vel_x")
        if self.min_vel_y > self.max_vel_y:
            raise ValueError("min_vel_y: must be <= max_vel_y")


class _State(enum.Enum):
    IDLE = 0
    TRANSLATING = 1
    ROTATING = 2
    ADJUSTING = 3
    TURNING = 4


def _move_along(xy: F64, start: int, dist: float) -> int:
    """Index reached by walking ``dist`` (m) along ``xy`` from ``start`` (the last index at the end)."""
    seg = np.hypot(*np.diff(xy[start:], axis=0).T)
    if seg.size == 0:
        return start
    k = int(np.searchsorted(np.cumsum(seg), dist, side="left"))
    return min(start + k + 1, int(xy.shape[0]) - 1)


def _line_cost(cost_fn: CostFn, a: F64, b: F64, kind: str) -> float:
    """Average or maximum cost on the segment ``a -> b`` (``map``), sampled every 2.5 cm."""
    n = max(2, int(np.hypot(*(b - a)) / 0.025) + 1)
    t = np.linspace(0.0, 1.0, n)[:, None]
    c = np.asarray(cost_fn(a + t * (b - a)), dtype=np.float64)
    return float(c.mean() if kind == "avg" else c.max())


class NeoThesisFollower:
    """neo_local_planner2's ``computeVelocityCommands`` as a pure :class:`PathFollower`.

    Poses are ``base_footprint`` in ``map``; twists are in ``base_footprint``.
    """

    name = "neo_thesis"

    def __init__(self, params: FollowPathParams | None = None, *, cost_fn: CostFn | None = None) -> None:
        self.params = params if params is not None else FollowPathParams()
        self.cost_fn = cost_fn
        # neo: trans_stopped_vel = 0.5 * min_vel_trans (negative with the thesis's values).
        self._trans_stopped_vel = 0.5 * self.params.min_trans_vel
        self.reset()

    def reset(self) -> None:
        self._path: F64 | None = None
        self._cap: F64 | None = None
        self._last_ctrl = np.zeros(3)
        self._last_cmd = np.zeros(3)
        self._last_time: float | None = None
        self._state = _State.IDLE
        self._direction = 1.0
        self._direction_known = False
        self._xy_reached = False
        self._done = False

    def set_path(self, path: Path, now_s: float, *, speed_cap: SpeedCap | None = None) -> None:
        p = as_path(path)
        cap = None if speed_cap is None else map_speed_cap(path, p, speed_cap)
        if self._path is None or not np.array_equal(self._path[-1], p[-1]):
            # neo's reset_lastvel: a new goal forgets the filters and the last command.
            self._last_ctrl = np.zeros(3)
            self._last_cmd = np.zeros(3)
            self._direction_known = False
            self._xy_reached = False
            self._done = False
        self._path = p
        self._cap = cap
        self._last_time = now_s if self._last_time is None else self._last_time

    def _goal_check(self, pose: SE2, twist: Twist2D) -> bool:
        assert self._path is not None
        p = self.params
        goal = self._path[-1]
        xy_ok = math.hypot(goal[0] - pose.x, goal[1] - pose.y) <= p.xy_goal_tolerance
        self._xy_reached = (self._xy_reached and p.stateful) or xy_ok
        if not self._xy_reached:
            return False
        moving = math.hypot(twist.vx_mps, twist.vy_mps) > p.goal_trans_stopped_vel or (
            abs(twist.wz_rps) > p.goal_rot_stopped_vel
        )
        return abs(wrap_angle(goal[2] - pose.yaw)) <= p.yaw_goal_tolerance and not moving

    def compute(
        self, pose: SE2, twist: Twist2D, now_s: float, *, max_speed_scale: float = 1.0
    ) -> FollowerOutput:
        """One step (module docstring); ``pose`` in ``map``, ``twist`` in ``base_footprint``."""
        if self._path is None:
            return FollowerOutput(Twist2D(), FollowerStatus.FAILED, 0.0, math.inf)
        path, p = self._path, self.params
        xy = path[:, :2]
        goal_d = math.hypot(path[-1, 0] - pose.x, path[-1, 1] - pose.y)
        if self._done or self._goal_check(pose, twist):
            self._done = True
            self._last_ctrl = np.zeros(3)
            self._last_cmd = np.zeros(3)
            return FollowerOutput(Twist2D(), FollowerStatus.SUCCEEDED, goal_d, 0.0)
        scale = min(max(max_speed_scale, 0.0), 1.0)

        last_time = now_s if self._last_time is None else self._last_time
        dt = min(max(now_s - last_time, 0.0), 0.1)

        if p.allow_reversing and not self._direction_known:
            ahead = path[min(5, path.shape[0] - 1)]
            in_base = pose.inverse() * SE2(float(ahead[0]), float(ahead[1]))
            self._direction = 1.0 if in_base.x >= 0.0 else -1.0
            self._direction_known = True
        direction = self._direction

        vx0, vy0, wz0 = twist.vx_mps, twist.vy_mps, twist.wz_rps
        lookahead_dist = p.lookahead_dist + abs(vx0) * p.lookahead_time
        cost_y_lookahead_dist = p.cost_y_lookahead_dist + max(vx0, 0.0) * p.cost_y_lookahead_time

        # Predicted pose (second-order midpoint).
        mid_yaw = pose.yaw + wz0 * p.lookahead_time / 2.0
        c, s = math.cos(mid_yaw), math.sin(mid_yaw)
        ax = pose.x + (c * vx0 - s * vy0) * p.lookahead_time
        ay = pose.y + (s * vx0 + c * vy0) * p.lookahead_time
        a_yaw = pose.yaw + wz0 * p.lookahead_time
        actual = SE2(ax, ay, a_yaw)
        actual_pos = np.array([ax, ay])

        center_cost, dcx, dcy, dcyaw, have_obstacle, obstacle_dist = self._costs(
            actual, cost_y_lookahead_dist, vx0, wz0, direction
        )

        max_trans_vel = max(p.max_trans_vel * (p.max_cost - center_cost) / p.max_cost, p.min_trans_vel)
        max_rot_vel = max(p.max_rot_vel * (p.max_cost - center_cost) / p.max_cost, p.min_rot_vel)

        i_target = int(np.argmin(np.einsum("ij,ij->i", xy - actual_pos, xy - actual_pos)))
        i_next = _move_along(xy, i_target, p.max_goal_dist)
        is_goal_target = i_next + 1 >= path.shape[0]
        if is_goal_target:
            i_target = i_next
        if self._cap is not None:
            max_trans_vel = min(max_trans_vel, float(self._cap[i_target]))
        max_trans_vel *= scale

        if is_goal_target:
            target_yaw = float(path[i_target, 2])
        else:
            j = _move_along(xy, i_target, lookahead_dist)
            target_yaw = math.atan2(xy[j, 1] - xy[i_target, 1], xy[j, 0] - xy[i_target, 0])
        if direction == 1.0 or is_goal_target:
            yaw_error = wrap_angle(target_yaw - a_yaw)
        else:
            yaw_error = wrap_angle(target_yaw - (a_yaw + 3.14))

        goal_dist = float(np.hypot(*(xy[-1] - actual_pos)))
        pos_error = actual.inverse() * SE2(float(xy[i_target, 0]), float(xy[i_target, 1]))

        is_emergency_brake = False
        vel_x = vel_y = yawrate = 0.0
        if is_goal_target:
            vel_x = pos_error.x * p.pos_x_gain
        else:
            vel_x = direction * max_trans_vel
            if self._state != _State.TRANSLATING and abs(yaw_error) > p.start_yaw_error:
                vel_x = 0.0
            if abs(yaw_error) > 0.0:
                curve = p.max_curve_vel * (lookahead_dist / abs(yaw_error))
                vel_x = direction * min(abs(vel_x), curve) if direction < 0 else min(vel_x, curve)
            if abs(vx0) > 0.0:
                stop_accel = 0.8 * p.acc_lim_x
                stop_time = math.sqrt(2.0 * max(goal_dist, 0.0) / stop_accel)
                lim = max(stop_accel * stop_time, p.min_trans_vel)
                vel_x = direction * min(abs(vel_x), abs(lim)) if direction < 0 else min(vel_x, lim)
            if have_obstacle and abs(vx0) > 0.0:
                stop_accel = 0.9 * p.acc_lim_x
                lim = stop_accel * math.sqrt(2.0 * max(obstacle_dist, 0.0) / stop_accel)
                if abs(lim) < 0.5 * abs(vx0):
                    is_emergency_brake = True
                vel_x = direction * min(abs(vel_x), lim) if direction < 0 else min(vel_x, lim)
            if have_obstacle and obstacle_dist <= 0.0:
                vel_x = 0.0
            if not p.allow_reversing:
                vel_x = max(vel_x, 0.0)

        backing = self._state == _State.TURNING
        if is_goal_target and p.max_backup_dist > 0.0 and abs(pos_error.x) < (0.0 if backing else -1.0):
            vel_x = 0.0
            self._state = _State.TURNING
        elif self._state == _State.TURNING:
            self._state = _State.IDLE

        if p.differential_drive:
            stopped = self._trans_stopped_vel
            if abs(vx0) > (stopped if self._state == _State.TRANSLATING else 2.0 * stopped):
                yawrate = pos_error.y / vx0 * p.pos_y_yaw_gain
                if not is_goal_target:
                    yawrate += yaw_error * p.yaw_gain
                    yawrate -= dcy / vx0 * p.cost_y_yaw_gain
                    yawrate -= dcyaw * p.cost_yaw_gain
                self._state = _State.TRANSLATING
            elif self._state == _State.TURNING:
                yawrate = (1.0 if wz0 > 0 else -1.0) * max_rot_vel
            elif (
                is_goal_target
                and (self._state == _State.ADJUSTING or abs(yaw_error) < _THIRTY_DEG)
                and abs(pos_error.y)
                > (0.25 if self._state == _State.ADJUSTING else 0.5) * p.xy_goal_tolerance
            ):
                yawrate = (1.0 if pos_error.y > 0 else -1.0) * max_rot_vel
                self._state = _State.ADJUSTING
            else:
                yawrate = yaw_error * p.static_yaw_gain
                self._state = _State.ROTATING
        else:
            vel_y = pos_error.y * p.pos_y_gain
            if self._state == _State.TURNING:
                yawrate = (1.0 if wz0 > 0 else -1.0) * max_rot_vel
            else:
                yawrate = yaw_error * p.static_yaw_gain
                moving = abs(vx0) > self._trans_stopped_vel
                self._state = _State.TRANSLATING if moving else _State.ROTATING
            if self._state == _State.ROTATING and abs(yaw_error) > _THIRTY_DEG:
                vel_x -= dcx * p.cost_x_gain
            if not is_goal_target or (self._state == _State.ROTATING and abs(yaw_error) > _THIRTY_DEG):
                vel_y -= dcy * p.cost_y_gain
            if not is_goal_target:
                yawrate -= dcyaw * p.cost_yaw_gain

        g = p.low_pass_gain
        ctrl = np.array([vel_x, vel_y, yawrate]) * g + self._last_ctrl * (1.0 - g)
        vel_x, vel_y, yawrate = (float(v) for v in ctrl)
        last = self._last_cmd
        acc_x = p.acc_lim_x
        dec_x = p.emergency_acc_lim_x if is_emergency_brake else p.acc_lim_x
        if direction < 0:
            if not is_goal_target:
                vel_x = min(abs(vel_x), abs(last[0] + acc_x * dt))
                vel_x = direction * max(abs(vel_x), abs(last[0] + dec_x * dt))
        else:
            vel_x = max(min(vel_x, last[0] + acc_x * dt), last[0] - dec_x * dt)
        vel_y = max(min(vel_y, last[1] + p.acc_lim_y * dt), last[1] - p.acc_lim_y * dt)
        yawrate = max(min(yawrate, last[2] + p.acc_lim_theta * dt), last[2] - p.acc_lim_theta * dt)

        if abs(yaw_error) > _THIRTY_DEG and not is_goal_target:
            vel_x = vel_y = 0.0

        if direction < 0:
            cmd_x = max(min(vel_x, direction * p.min_vel_x), direction * p.max_vel_x)
        else:
            cmd_x = min(max(vel_x, p.min_vel_x), p.max_vel_x)
        cmd = np.array(
            [
                cmd_x,
                min(max(vel_y, p.min_vel_y), p.max_vel_y),
                min(max(yawrate, -p.max_rot_vel), p.max_rot_vel),
            ]
        )
        self._last_time = now_s
        self._last_ctrl = np.array([vel_x, vel_y, yawrate])
        self._last_cmd = cmd
        remaining = float(np.sum(np.hypot(*np.diff(xy[i_target:], axis=0).T))) if not is_goal_target else 0.0
        remaining += (
            goal_d if is_goal_target else math.hypot(xy[i_target, 0] - pose.x, xy[i_target, 1] - pose.y)
        )
        speed = max(abs(vx0), 0.05 * max(scale, 1e-3) * p.max_trans_vel)
        eta = remaining / speed if scale > 0.0 else math.inf
        return FollowerOutput(Twist2D.from_array(cmd), FollowerStatus.RUNNING, remaining, eta)

    def _costs(
        self, actual: SE2, cost_y_lookahead_dist: float, vx0: float, wz0: float, direction: float
    ) -> tuple[float, float, float, float, bool, float]:
        """Centre cost, gradients (x, y, yaw), obstacle ahead, its distance (m) past ``min_stop_dist``."""
        cost_fn, p = self.cost_fn, self.params
        if cost_fn is None:
            return 0.0, 0.0, 0.0, 0.0, False, 10.0 - p.min_stop_dist
        dx, dy, dyaw = 0.3, 0.2, 0.1
        o = actual.as_array()[:2]

        def at(x: float, y: float, pose: SE2 = actual) -> F64:
            q = pose * SE2(x, y)
            return np.array([q.x, q.y])

        center = float(np.asarray(cost_fn(o[None, :]))[0])
        dcx = (_line_cost(cost_fn, o, at(dx, 0.0), "avg") - _line_cost(cost_fn, o, at(-dx, 0.0), "avg")) / dx
        dcy = (
            _line_cost(cost_fn, o, at(cost_y_lookahead_dist, dy), "avg")
            - _line_cost(cost_fn, o, at(cost_y_lookahead_dist, -dy), "avg")
        ) / dy
        left, right = actual * SE2(0.0, 0.0, dyaw), actual * SE2(0.0, 0.0, -dyaw)
        dcyaw = (
            _line_cost(cost_fn, at(dx, 0.0, left), at(-dx, 0.0, left), "avg")
            - _line_cost(cost_fn, at(dx, 0.0, right), at(-dx, 0.0, right), "avg")
        ) / (2.0 * dyaw)
        # March forward along the predicted arc in 5 cm steps up to 10 m (neo's obstacle search).
        step = 0.05
        dt = step / abs(vx0) if abs(vx0) > self._trans_stopped_vel else 0.0
        k = np.arange(201, dtype=np.float64)
        yaw = actual.yaw + wz0 * dt * k
        inc = np.stack([np.cos(yaw), np.sin(yaw)], axis=1) * step * direction
        pts = o + np.concatenate([np.zeros((1, 2)), np.cumsum(inc[:-1], axis=0)])
        costs = np.asarray(cost_fn(pts), dtype=np.float64)
        hit = np.nonzero(costs >= p.max_cost)[0]
        have = hit.size > 0
        dist = (float(hit[0]) * step if have else 10.0) - p.min_stop_dist
        return center, dcx, dcy, dcyaw, have, dist
