"""``amrdock``: a time-optimal, overshoot-free docking controller for the omnidirectional base.

Every step, from the **measured** state and the latest contact estimate (so
visual feedback stays continuous while the estimate updates):

1. express the base in the **dock frame** (the contact pose; fixed in the
   world, so straight-line motion there is straight in the world) and rotate
   the measured body velocity into it;
2. per axis ``x``, ``y``, yaw at once (lateral and yaw corrections run while
   driving in, none of them reverses), :func:`axis_speed`: the bang-bang
   switching curve ``sqrt(2 a e)`` at ``acc_scale`` of the axis's
   acceleration limit on the error predicted ``delay_compensation`` ahead,
   linear with ``gain_xy`` / ``gain_yaw`` in the last centimetres, and a
   minimum speed above the drive's deadband until within ``precision_xy`` /
   ``precision_yaw`` (well inside the tolerance), where the axis stops;
3. rotate the planar command into ``base_footprint`` as it will be when the
   command acts (yaw predicted over the delay), saturate it to the
   (speed-scaled) velocity limits keeping its direction, and limit its change
   per step: per dock axis (each axis keeps its plan, travel stays straight
   in the dock frame), then by one common fraction so that no body axis
   exceeds its acceleration limit.

Limits: a target that jumps *closer* while the base is already braking hard
cannot be met without overshoot; ``delay_compensation`` should match the real
latency plus actuator lag (at +70 ms unmodelled delay it overshoots by ~8 mm).

REACHED (latched until ``reset``) once within ``xy_tolerance`` /
``yaw_tolerance`` and slower than ``stopped_trans_vel`` / ``stopped_rot_vel``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from amrdock.config import rule
from amrdock.control._law import saturate_xy
from amrdock.control._path import F64
from amrdock.control.docking._axis import axis_speed
from amrdock.control.docking._common import check_target, clamp_scale, step_dt
from amrdock.control.docking.interfaces import DockingFailure, DockingOutput, DockingStatus
from amrdock.control.interfaces import Twist2D
from amrdock.description.robot import Limits
from amrdock.geometry.se2 import SE2

__all__ = ["AmrdockDockingController", "AmrdockDockingParams"]


@dataclass(frozen=True, slots=True, kw_only=True)
class AmrdockDockingParams:
    """Parameters of the ``amrdock`` docking controller. Units: m, m/s, m/s^2, rad, rad/s, rad/s^2, s.

    Attributes:
        max_vel_* / acc_lim_*: the base's limits (``Limits`` names; see :meth:`from_limits`).
        acc_scale: fraction of each acceleration limit the braking curve plans with
            (the rest is headroom for the rotating dock frame and the feedback).
        delay_compensation: command latency plus actuator lag (s) the error is predicted over.
        gain_xy / gain_yaw: linear gain (1/s) of the law near the contact.
        min_speed_xy / min_speed_yaw: least speed commanded until within precision
            (above the drive's deadband of about 3 mm/s and 0.3 deg/s).
        precision_xy / precision_yaw: per-axis band around the contact where the axis stops.
        xy_tolerance / yaw_tolerance: REACHED within these (m, rad) ...
        stopped_trans_vel / stopped_rot_vel: ... and slower than these.
        max_target_dist / max_target_yaw / max_behind_dist: FAILED beyond these (m, rad, m).
    """

    max_vel_x: float = field(default=1.2, metadata=rule(gt=0.0))
    max_vel_y: float = field(default=0.5, metadata=rule(gt=0.0))
    max_vel_theta: float = field(default=1.0, metadata=rule(gt=0.0))
    acc_lim_x: float = field(default=0.5, metadata=rule(gt=0.0))
    acc_lim_y: float = field(default=0.5, metadata=rule(gt=0.0))
    acc_lim_theta: float = field(default=0.8, metadata=rule(gt=0.0))
    acc_scale: float = field(default=0.9, metadata=rule(gt=0.0, le=1.0))
    delay_compensation: float = field(default=0.08, metadata=rule(ge=0.0, le=1.0))
    gain_xy: float = field(default=6.0, metadata=rule(gt=0.0))
    gain_yaw: float = field(default=6.0, metadata=rule(gt=0.0))
    min_speed_xy: float = field(default=0.005, metadata=rule(ge=0.0))
    min_speed_yaw: float = field(default=math.radians(0.4), metadata=rule(ge=0.0))
    precision_xy: float = field(default=0.0004, metadata=rule(gt=0.0))
    precision_yaw: float = field(default=math.radians(0.02), metadata=rule(gt=0.0))
    xy_tolerance: float = field(default=0.002, metadata=rule(gt=0.0))
    yaw_tolerance: float = field(default=math.radians(0.1), metadata=rule(gt=0.0))
    stopped_trans_vel: float = field(default=0.002, metadata=rule(gt=0.0))
    stopped_rot_vel: float = field(default=math.radians(0.2), metadata=rule(gt=0.0))
    max_target_dist: float = field(default=3.0, metadata=rule(gt=0.0))
    max_target_yaw: float = field(default=1.0, metadata=rule(gt=0.0, le=math.pi))
    max_behind_dist: float = field(default=0.05, metadata=rule(ge=0.0))

    def __post_init__(self) -> None:
        if self.precision_xy >= self.xy_tolerance:
            raise ValueError("precision_xy: must be below xy_tolerance")
        if self.precision_yaw >= self.yaw_tolerance:
            raise ValueError("precision_yaw: must be below yaw_tolerance")

    @classmethod
    def from_limits(cls, limits: Limits, **overrides: float) -> AmrdockDockingParams:
        """Parameters with the robot's velocity and acceleration limits (``Limits``), plus ``overrides``."""
        base: dict[str, float] = {
            "max_vel_x": limits.max_vel_x,
            "max_vel_y": limits.max_vel_y,
            "max_vel_theta": limits.max_vel_theta,
            "acc_lim_x": limits.acc_lim_x,
            "acc_lim_y": limits.acc_lim_y,
            "acc_lim_theta": limits.acc_lim_theta,
        }
        base.update(overrides)
        return cls(**base)


class AmrdockDockingController:
    """The ``amrdock`` docking controller (module docstring); a ``DockingController``."""

    name = "amrdock"

    def __init__(self, params: AmrdockDockingParams | None = None) -> None:
        self.params = params if params is not None else AmrdockDockingParams()
        p = self.params
        self._acc = np.array([p.acc_lim_x, p.acc_lim_y, p.acc_lim_theta])
        self.reset()

    def reset(self) -> None:
        self._last_cmd: F64 | None = None
        self._last_s: float | None = None
        self._latched: DockingOutput | None = None

    def compute(
        self, target: SE2, twist: Twist2D, now_s: float, *, speed_scale: float = 1.0
    ) -> DockingOutput:
        """One step; ``target`` (the contact), ``twist`` and the command all in ``base_footprint``."""
        p = self.params
        measured = twist.as_array()
        if self._last_cmd is None:
            self._last_cmd = measured.copy()
        dt = step_dt(self._last_s, now_s)
        self._last_s = now_s
        if self._latched is not None:
            return self._latched
        dist = math.hypot(target.x, target.y)
        failure = check_target(target, p)
        if failure is not DockingFailure.NONE:
            self._latched = DockingOutput(Twist2D(), DockingStatus.FAILED, dist, failure)
            return self._latched
        stopped = (
            math.hypot(measured[0], measured[1]) <= p.stopped_trans_vel
            and abs(measured[2]) <= p.stopped_rot_vel
        )
        if dist <= p.xy_tolerance and abs(target.yaw) <= p.yaw_tolerance and stopped:
            self._last_cmd = np.zeros(3)
            self._latched = DockingOutput(Twist2D(), DockingStatus.REACHED, dist)
            return self._latched
        cmd = self._command(target, measured, clamp_scale(speed_scale), dt)
        return DockingOutput(Twist2D.from_array(cmd), DockingStatus.RUNNING, dist)

    def _command(self, target: SE2, measured: F64, scale: float, dt: float) -> F64:
        """Body twist ``(3,)`` toward ``target`` (in ``base_footprint``) from the measured twist ``(3,)``."""
        p = self.params
        base_in_dock = target.inverse()
        c, s = math.cos(base_in_dock.yaw), math.sin(base_in_dock.yaw)
        v_dock = (c * measured[0] - s * measured[1], s * measured[0] + c * measured[1])
        common = {"delay_s": p.delay_compensation}
        if scale > 0.0:
            ux = axis_speed(
                -base_in_dock.x,
                v_dock[0],
                max_vel=scale * p.max_vel_x,
                decel=p.acc_scale * p.acc_lim_x,
                gain=p.gain_xy,
                min_speed=p.min_speed_xy,
                precision=p.precision_xy,
                **common,
            )
            uy = axis_speed(
                -base_in_dock.y,
                v_dock[1],
                max_vel=scale * p.max_vel_y,
                decel=p.acc_scale * p.acc_lim_y,
                gain=p.gain_xy,
                min_speed=p.min_speed_xy,
                precision=p.precision_xy,
                **common,
            )
            uw = axis_speed(
                target.yaw,
                float(measured[2]),
                max_vel=scale * p.max_vel_theta,
                decel=p.acc_scale * p.acc_lim_theta,
                gain=p.gain_yaw,
                min_speed=p.min_speed_yaw,
                precision=p.precision_yaw,
                **common,
            )
        else:
            ux = uy = uw = 0.0
        # into the body frame as it will be when the command acts (rotated on by the delay)
        yaw_act = base_in_dock.yaw + float(measured[2]) * p.delay_compensation
        ca, sa = math.cos(yaw_act), math.sin(yaw_act)
        bx, by = saturate_xy(
            ca * ux + sa * uy, -sa * ux + ca * uy, scale * p.max_vel_x, scale * p.max_vel_y, math.inf
        )
        bw = min(max(uw, -scale * p.max_vel_theta), scale * p.max_vel_theta)
        last = self._last_cmd if self._last_cmd is not None else np.zeros(3)
        # Acceleration limits: per dock axis first (so each axis keeps its own plan and the
        # direction of travel in the dock frame stays straight), then one common fraction of
        # that change so that no body axis exceeds its limit.
        lx, ly = ca * last[0] - sa * last[1], sa * last[0] + ca * last[1]
        dx, dy = ca * bx - sa * by - lx, sa * bx + ca * by - ly
        step = self._acc * dt
        dx, dy = _clip(dx, step[0]), _clip(dy, step[1])
        dbx, dby = ca * dx + sa * dy, -sa * dx + ca * dy
        f = 1.0
        for d, lim in ((dbx, step[0]), (dby, step[1])):
            if abs(d) > lim:
                f = min(f, lim / abs(d))
        cmd: F64 = np.array([last[0] + f * dbx, last[1] + f * dby, last[2] + _clip(bw - last[2], step[2])])
        self._last_cmd = cmd
        return cmd


def _clip(value: float, limit: float) -> float:
    return min(max(value, -limit), limit)
