"""``amrdock``: a time-optimal path follower for an omnidirectional base.

Plan (on the first ``compute`` after ``set_path``, when the start pose is known):

* **yaw plan** ``psi(s)``: the smoothed path tangent far from both ends, blended
  (quintic, over ``yaw_blend_dist``) from the start yaw at ``s = 0`` and into
  the goal yaw at the end; on a path shorter than two blends the yaw goes
  straight from start to goal yaw and the base strafes;
* **velocity profile** ``v(s)`` (:func:`plan_profile`): per pose, the body
  direction of travel ``phi = heading - psi`` sets the speed limit
  (``|v cos phi| <= max_vel_x``, ``|v sin phi| <= max_vel_y``, ``v <=
  max_trans_vel``), the yaw plan sets ``v |psi'| <= max_rot_vel``, an optional
  per-pose cap adds clearance slow-downs; accelerations are limited in the
  body frame (``x``, ``y`` with the rotating-frame term ``v**2 phi'``, yaw
  ``psi'' v**2 + psi' a_t``) and in the path frame (tangential, centripetal),
  each at ``acc_scale`` of its limit so the feedback keeps headroom; the end
  is capped by the final-approach law so the two phases join without a jump.

Track (every ``compute``): project the position on the path (a window after
the last foot point), command the profile speed at the lag-compensated arc
length along the tangent, a PD term on the cross-track error along the
normal, and the yaw plan's rate plus a P term on the yaw error; velocity
limits (scaled by ``max_speed_scale``) keep the direction, and the change per
step is limited by the full acceleration limits.

Final approach (the last ``approach_dist`` along the path): a pose law in
``x, y`` (straight to the goal) and yaw, each ``stop_law``: linear near the
target, ``sqrt(2 a e)`` far, never asking for more than ``acc_scale`` of the
deceleration available, so the base stops on the goal without overshoot.
Succeeded once within ``xy_goal_tolerance`` / ``yaw_goal_tolerance`` and
slower than ``goal_trans_stopped_vel`` / ``goal_rot_stopped_vel``.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field

import numpy as np

from amrdock.config import rule
from amrdock.control._law import (
    rate_limit,
    saturate_xy,
    smootherstep,
    stop_law,
    stop_law_array,
    stop_law_time,
)
from amrdock.control._path import (
    F64,
    PathGeometry,
    as_path,
    map_speed_cap,
    path_geometry,
    project,
    smooth_angle,
)
from amrdock.control.interfaces import FollowerOutput, FollowerStatus, Path, SpeedCap, Twist2D
from amrdock.control.profile import AccelConstraint, VelocityProfile, plan_profile
from amrdock.description.robot import Limits
from amrdock.geometry.se2 import SE2, wrap_angle

__all__ = ["AmrdockFollower", "AmrdockFollowerParams"]


@dataclass(frozen=True, slots=True, kw_only=True)
class AmrdockFollowerParams:
    """``FollowPath`` parameters of the ``amrdock`` follower (neo names for the shared ones).

    Units: m, m/s, m/s^2, rad, rad/s, rad/s^2, s; gains in 1/s.

    Attributes:
        acc_scale: fraction of each acceleration limit the profile and the
            approach law plan with (the rest is headroom for feedback).
        yaw_blend_dist: arc length over which the yaw blends from the start
            yaw into the path tangent, and from the tangent into the goal yaw.
        yaw_smoothing_dist: Gaussian sigma (m) of the tangent the yaw follows.
        lag_compensation_time: the profile is read this far ahead in time
            (the actuator lag), so braking starts early enough.
        cross_track_gain / cross_track_damping: PD on the lateral error
            (m/s per m, and per m/s of lateral speed).
        yaw_gain: P on the yaw error while tracking (rad/s per rad).
        approach_dist: the final approach starts this far from the goal along the path.
        approach_gain / approach_yaw_gain: linear gain of the approach law near the goal.
        max_path_deviation: FAILED beyond this lateral error.
    """

    max_vel_x: float = field(default=1.2, metadata=rule(gt=0.0))
    max_vel_y: float = field(default=0.5, metadata=rule(gt=0.0))
    max_rot_vel: float = field(default=1.0, metadata=rule(gt=0.0))
    max_trans_vel: float = field(default=1.2, metadata=rule(gt=0.0))
    acc_lim_x: float = field(default=0.5, metadata=rule(gt=0.0))
    acc_lim_y: float = field(default=0.5, metadata=rule(gt=0.0))
    acc_lim_theta: float = field(default=0.8, metadata=rule(gt=0.0))
    xy_goal_tolerance: float = field(default=0.01, metadata=rule(gt=0.0))
    yaw_goal_tolerance: float = field(default=0.005, metadata=rule(gt=0.0))
    goal_trans_stopped_vel: float = field(default=0.02, metadata=rule(gt=0.0))
    goal_rot_stopped_vel: float = field(default=0.02, metadata=rule(gt=0.0))
    acc_scale: float = field(default=0.9, metadata=rule(gt=0.0, le=1.0))
    yaw_blend_dist: float = field(default=1.0, metadata=rule(gt=0.0))
    yaw_smoothing_dist: float = field(default=0.5, metadata=rule(ge=0.0))
    lag_compensation_time: float = field(default=0.05, metadata=rule(ge=0.0, le=1.0))
    cross_track_gain: float = field(default=3.0, metadata=rule(ge=0.0))
    cross_track_damping: float = field(default=0.2, metadata=rule(ge=0.0))
    yaw_gain: float = field(default=3.0, metadata=rule(ge=0.0))
    approach_dist: float = field(default=0.1, metadata=rule(gt=0.0))
    approach_gain: float = field(default=3.0, metadata=rule(gt=0.0))
    approach_yaw_gain: float = field(default=3.0, metadata=rule(gt=0.0))
    max_path_deviation: float = field(default=0.5, metadata=rule(gt=0.0))
    search_window_dist: float = field(default=1.0, metadata=rule(gt=0.0))

    @classmethod
    def from_limits(cls, limits: Limits, **overrides: float) -> AmrdockFollowerParams:
        """Parameters with the robot's velocity and acceleration limits (``Limits``), plus ``overrides``."""
        base: dict[str, float] = {
            "max_vel_x": limits.max_vel_x,
            "max_vel_y": limits.max_vel_y,
            "max_rot_vel": limits.max_vel_theta,
            "max_trans_vel": limits.max_vel_x,
            "acc_lim_x": limits.acc_lim_x,
            "acc_lim_y": limits.acc_lim_y,
            "acc_lim_theta": limits.acc_lim_theta,
        }
        base.update(overrides)
        return cls(**base)


class _Phase(enum.Enum):
    TRACK = 0
    APPROACH = 1
    DONE = 2


@dataclass(frozen=True, slots=True)
class _Plan:
    geom: PathGeometry
    yaw: F64  # (N,) planned yaw psi(s), rad, unwrapped
    yaw_rate: F64  # (N,) d psi / ds, rad/m
    v_limit: F64  # (N,) velocity-only limit (m/s), what max_speed_scale scales
    profile: VelocityProfile
    window: int  # projection window in poses


class AmrdockFollower:
    """The ``amrdock`` path follower (module docstring); a :class:`PathFollower`.

    Poses are ``base_footprint`` in ``map``; twists are in ``base_footprint``.
    """

    name = "amrdock"

    def __init__(self, params: AmrdockFollowerParams | None = None) -> None:
        self.params = params if params is not None else AmrdockFollowerParams()
        p = self.params
        self._acc = np.array([p.acc_lim_x, p.acc_lim_y, p.acc_lim_theta])
        self._a_app = p.acc_scale * min(p.acc_lim_x, p.acc_lim_y)
        self._alpha_app = p.acc_scale * p.acc_lim_theta
        self.reset()

    def reset(self) -> None:
        self._path: F64 | None = None
        self._cap: F64 | None = None
        self._plan: _Plan | None = None
        self._phase = _Phase.TRACK
        self._seg = 0
        self._last_cmd: F64 | None = None
        self._last_time: float | None = None

    @property
    def profile(self) -> VelocityProfile | None:
        """The planned velocity profile (after the first ``compute`` on a path), else ``None``."""
        return None if self._plan is None else self._plan.profile

    def set_path(self, path: Path, now_s: float, *, speed_cap: SpeedCap | None = None) -> None:
        p = as_path(path)
        self._cap = None if speed_cap is None else map_speed_cap(path, p, speed_cap)
        self._path = p
        self._plan = None
        self._phase = _Phase.TRACK
        self._seg = 0

    # ----------------------------------------------------------------- planning
    def _make_plan(self, pose: SE2, twist: Twist2D) -> _Plan:
        assert self._path is not None
        p = self.params
        geom = path_geometry(self._path)
        s, n, length = geom.s, geom.s.size, geom.length
        tangent = smooth_angle(geom.heading, s, p.yaw_smoothing_dist)
        d0 = wrap_angle(pose.yaw - float(tangent[0]))
        d1 = wrap_angle(geom.goal_yaw - float(tangent[-1]))
        b = p.yaw_blend_dist
        if length >= 2.0 * b:
            offset = d0 * (1.0 - smootherstep(s / b)) + d1 * smootherstep((s - (length - b)) / b)
        else:
            offset = d0 + (d1 - d0) * smootherstep(s / max(length, 1e-9))
        yaw = tangent + offset
        if n >= 3:
            yaw_rate = np.gradient(yaw, s)
            yaw_acc = np.gradient(yaw_rate, s)
        else:
            yaw_rate = np.full(n, (yaw[-1] - yaw[0]) / max(length, 1e-9))
            yaw_acc = np.zeros(n)
        phi = geom.heading - yaw
        c, sn = np.cos(phi), np.sin(phi)
        phi_rate = geom.curvature - yaw_rate
        with np.errstate(divide="ignore"):
            v_limit = np.minimum.reduce(
                [
                    p.max_vel_x / np.abs(c),
                    p.max_vel_y / np.abs(sn),
                    np.full(n, p.max_trans_vel),
                    p.max_rot_vel / np.abs(yaw_rate),
                ]
            )
        if self._cap is not None:
            v_limit = np.minimum(v_limit, self._cap)
        end_cap = stop_law_array(length - s, p.approach_gain, self._a_app)
        k = p.acc_scale
        ones, zeros = np.ones(n), np.zeros(n)
        constraints = [
            AccelConstraint(c, -phi_rate * sn, k * p.acc_lim_x),  # body x
            AccelConstraint(sn, phi_rate * c, k * p.acc_lim_y),  # body y
            AccelConstraint(yaw_rate, yaw_acc, k * p.acc_lim_theta),  # yaw
            AccelConstraint(ones, zeros, k * p.acc_lim_x),  # tangential (as the bound)
            AccelConstraint(zeros, geom.curvature, k * p.acc_lim_y),  # centripetal (as the bound)
        ]
        v_map = SE2(0.0, 0.0, pose.yaw).apply(np.array([[twist.vx_mps, twist.vy_mps]]))[0]
        t0 = np.array([math.cos(geom.heading[0]), math.sin(geom.heading[0])])
        v_start = max(float(v_map @ t0), 0.0)
        profile = plan_profile(s, np.minimum(v_limit, end_cap), constraints, v_start=v_start)
        ds = float(np.median(np.diff(s))) if n > 1 else 1.0
        window = max(20, math.ceil(p.search_window_dist / max(ds, 1e-3)))
        return _Plan(geom, yaw, yaw_rate, v_limit, profile, window)

    # ------------------------------------------------------------------ control
    def compute(
        self, pose: SE2, twist: Twist2D, now_s: float, *, max_speed_scale: float = 1.0
    ) -> FollowerOutput:
        """One control step; ``pose`` in ``map``, ``twist`` and the command in ``base_footprint``."""
        measured = twist.as_array()
        if self._last_cmd is None:
            self._last_cmd = measured.copy()
        dt = 0.0 if self._last_time is None else min(max(now_s - self._last_time, 0.0), 0.2)
        self._last_time = now_s
        if self._path is None:
            return self._out(np.zeros(3), dt, FollowerStatus.FAILED, 0.0, math.inf)
        if self._plan is None:
            self._plan = self._make_plan(pose, twist)
        plan, p = self._plan, self.params
        scale = min(max(max_speed_scale, 0.0), 1.0)
        goal = self._path[-1]
        pos = np.array([pose.x, pose.y])

        if self._phase is _Phase.TRACK:
            s_p, cross, seg = project(plan.geom, pos, self._seg - 2, self._seg + plan.window)
            self._seg = seg
            if abs(cross) > p.max_path_deviation:
                return self._out(np.zeros(3), dt, FollowerStatus.FAILED, plan.geom.length - s_p, math.inf)
            if plan.geom.length - s_p <= p.approach_dist or seg >= plan.geom.s.size - 1:
                self._phase = _Phase.APPROACH
            else:
                return self._track(pose, measured, s_p, cross, seg, scale=scale, dt=dt)

        e = np.asarray(goal[:2]) - pos
        dist = float(np.hypot(*e))
        e_yaw = wrap_angle(float(goal[2]) - pose.yaw)
        stopped = (
            math.hypot(measured[0], measured[1]) <= p.goal_trans_stopped_vel
            and abs(measured[2]) <= p.goal_rot_stopped_vel
        )
        if self._phase is _Phase.DONE or (
            dist <= p.xy_goal_tolerance and abs(e_yaw) <= p.yaw_goal_tolerance and stopped
        ):
            self._phase = _Phase.DONE
            return self._out(np.zeros(3), dt, FollowerStatus.SUCCEEDED, dist, 0.0)
        speed = stop_law(dist, p.approach_gain, self._a_app)
        v_map = e / dist * speed if dist > 1e-12 else np.zeros(2)
        wz = math.copysign(stop_law(abs(e_yaw), p.approach_yaw_gain, self._alpha_app), e_yaw)
        body = SE2(0.0, 0.0, -pose.yaw).apply(v_map[None, :])[0]
        eta = max(
            stop_law_time(dist, p.approach_gain, self._a_app, 0.5 * p.xy_goal_tolerance),
            stop_law_time(abs(e_yaw), p.approach_yaw_gain, self._alpha_app, 0.5 * p.yaw_goal_tolerance),
        )
        eta = eta / scale if scale > 0.0 else math.inf
        return self._out(np.array([body[0], body[1], wz]), dt, FollowerStatus.RUNNING, dist, eta, scale=scale)

    def _track(
        self, pose: SE2, measured: F64, s_p: float, cross: float, seg: int, *, scale: float, dt: float
    ) -> FollowerOutput:
        plan, p = self._plan, self.params
        assert plan is not None
        xy = plan.geom.xy
        t_hat = xy[seg + 1] - xy[seg]
        t_hat = t_hat / max(float(np.hypot(*t_hat)), 1e-12)
        n_hat = np.array([-t_hat[1], t_hat[0]])
        c, s = math.cos(pose.yaw), math.sin(pose.yaw)
        v_map = np.array([c * measured[0] - s * measured[1], s * measured[0] + c * measured[1]])
        v_along, v_norm = float(v_map @ t_hat), float(v_map @ n_hat)
        length = plan.geom.length
        s_eval = min(s_p + max(v_along, 0.0) * p.lag_compensation_time, length)
        v_lim = float(np.interp(s_eval, plan.geom.s, plan.v_limit))
        # Read the profile ahead in time by the lag and one step: at rest on v(s) = 0 it still starts.
        v_ref = min(plan.profile.speed_after(s_p, p.lag_compensation_time + max(dt, 0.0)), scale * v_lim)
        v_n = -p.cross_track_gain * cross - p.cross_track_damping * v_norm
        cmd_map = v_ref * t_hat + v_n * n_hat
        body_x = c * cmd_map[0] + s * cmd_map[1]
        body_y = -s * cmd_map[0] + c * cmd_map[1]
        yaw_ref = float(np.interp(s_p, plan.geom.s, plan.yaw))
        yaw_rate_ref = float(np.interp(s_p, plan.geom.s, plan.yaw_rate))
        wz = yaw_rate_ref * v_ref + p.yaw_gain * wrap_angle(yaw_ref - pose.yaw)
        eta = self._eta_track(s_p, seg, scale)
        return self._out(
            np.array([body_x, body_y, wz]), dt, FollowerStatus.RUNNING, length - s_p, eta, scale=scale
        )

    def _eta_track(self, s_p: float, seg: int, scale: float) -> float:
        plan = self._plan
        assert plan is not None
        s = np.concatenate([[s_p], plan.geom.s[seg + 1 :]])
        v_tail = np.minimum(plan.profile.v[seg + 1 :], scale * plan.v_limit[seg + 1 :])
        v = np.concatenate([[min(plan.profile.speed_at(s_p), scale * plan.v_limit[seg])], v_tail])
        vsum = v[:-1] + v[1:]
        ds = np.diff(s)
        if np.any((vsum <= 1e-9) & (ds > 0.0)):
            return math.inf
        return float(np.sum(2.0 * ds / np.maximum(vsum, 1e-9)))

    def _out(
        self,
        target: F64,
        dt: float,
        status: FollowerStatus,
        remaining: float,
        eta: float,
        *,
        scale: float = 1.0,
    ) -> FollowerOutput:
        """Saturate ``target`` (body twist) to the scaled limits, rate-limit it, remember and wrap it."""
        p = self.params
        vx, vy = saturate_xy(
            float(target[0]),
            float(target[1]),
            scale * p.max_vel_x,
            scale * p.max_vel_y,
            scale * p.max_trans_vel,
        )
        wz = float(np.clip(target[2], -scale * p.max_rot_vel, scale * p.max_rot_vel))
        last = self._last_cmd if self._last_cmd is not None else np.zeros(3)
        cmd = rate_limit(last, np.array([vx, vy, wz]), self._acc, dt)
        self._last_cmd = cmd
        return FollowerOutput(Twist2D.from_array(cmd), status, max(remaining, 0.0), eta)
