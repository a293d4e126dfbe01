"""``graceful``: Nav2's docking controller (Park & Kuipers 2011 smooth control law).

As ``nav2_graceful_controller``'s ``SmoothControlLaw::calculateRegularVelocity``
driven by ``opennav_docking``'s ``DockingServer::approachDock``:

* the target is the contact pose **projected** ``backward_projection``
  (0.25 m) further along the dock's x axis, so the spiral never ends (where
  its ``atan2`` terms explode) before the base is on the dock;
* egocentric polar coordinates of that target (``r``, ``phi``, ``delta``),
  curvature ``kappa = -(k_delta (delta - atan(-k_phi phi)) + (1 + k_phi / (1 +
  (k_phi phi)^2)) sin delta) / r``;
* ``v = v_linear_max / (1 + beta |kappa|^lambda)``, capped by
  ``v_linear_max r / slowdown_radius`` and ``sqrt(2 r deceleration_max)``,
  clamped to ``[v_linear_min, v_linear_max]``; ``w = kappa v`` clipped to
  ``v_angular_max`` and ``v = w / kappa`` then, so the curvature is kept;
* a differential-drive law: ``vy = 0``. Nav2's docking adds no final lateral
  or yaw correction, so neither do we; REACHED (Nav2's ``isDocked`` for a
  ``SimpleChargingDock`` without stall detection) once the base is within
  ``docking_threshold`` of the contact, and the command drops to zero;
* FAILED after ``dock_approach_timeout`` (Nav2's ``FailedToControl``).

Defaults are ``opennav_docking``'s ``controller.*`` defaults (``controller.cpp``:
k_phi 3.0, k_delta 2.0, beta 0.4, lambda 2.0, v_linear_min 0.1, v_linear_max
0.25, v_angular_max 0.75, slowdown_radius 0.25, deceleration_max 2.5) and its
server defaults (``controller_frequency`` 50 Hz: every step; ``docking_threshold``
0.05 m; ``dock_approach_timeout`` 30 s). ``speed_scale`` scales ``v`` and ``w``
together (the curvature is kept).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from amrdock.config import rule
from amrdock.control.docking._common import check_target, clamp_scale
from amrdock.control.docking.interfaces import DockingFailure, DockingOutput, DockingStatus
from amrdock.control.interfaces import Twist2D
from amrdock.geometry.se2 import SE2, wrap_angle

__all__ = ["GracefulDockingController", "GracefulParams", "smooth_control_law"]


@dataclass(frozen=True, slots=True, kw_only=True)
class GracefulParams:
    """Parameters of ``graceful`` (Nav2 names, ``opennav_docking`` defaults). Units: m, m/s, rad/s, s.

    Attributes:
        k_phi / k_delta / beta / lambda_: the smooth control law's constants
            (``lambda`` in Nav2; ``lambda_`` here, a Python keyword).
        v_linear_min / v_linear_max / v_angular_max: speed clamps.
        slowdown_radius: linear slow-down within this distance of the (projected) target.
        deceleration_max: ``v <= sqrt(2 r deceleration_max)`` (m/s^2).
        backward_projection: the target is pushed this far beyond the contact along the dock's x.
        docking_threshold: REACHED within this distance of the contact.
        dock_approach_timeout: FAILED after this long (s) since the first step.
        max_target_dist / max_target_yaw / max_behind_dist: FAILED beyond these (m, rad, m).
    """

    k_phi: float = field(default=3.0, metadata=rule(gt=0.0))
    k_delta: float = field(default=2.0, metadata=rule(gt=0.0))
    beta: float = field(default=0.4, metadata=rule(ge=0.0))
    lambda_: float = field(default=2.0, metadata=rule(gt=0.0))
    v_linear_min: float = field(default=0.1, metadata=rule(ge=0.0))
    v_linear_max: float = field(default=0.25, metadata=rule(gt=0.0))
    v_angular_max: float = field(default=0.75, metadata=rule(gt=0.0))
    slowdown_radius: float = field(default=0.25, metadata=rule(gt=0.0))
    deceleration_max: float = field(default=2.5, metadata=rule(gt=0.0))
    backward_projection: float = field(default=0.25, metadata=rule(ge=0.0))
    docking_threshold: float = field(default=0.05, metadata=rule(gt=0.0))
    dock_approach_timeout: float = field(default=30.0, metadata=rule(gt=0.0))
    max_target_dist: float = field(default=3.0, metadata=rule(gt=0.0))
    max_target_yaw: float = field(default=1.0, metadata=rule(gt=0.0, le=math.pi))
    max_behind_dist: float = field(default=0.05, metadata=rule(ge=0.0))

    def __post_init__(self) -> None:
        if self.v_linear_min > self.v_linear_max:
            raise ValueError("v_linear_min: must not exceed v_linear_max")


def smooth_control_law(target: SE2, params: GracefulParams) -> tuple[float, float]:
    """Park & Kuipers' law toward ``target`` (in ``base_footprint``): ``(v_mps, w_rps)``, forward only.

    ``SmoothControlLaw::calculateRegularVelocity`` with ``current`` at the
    origin and ``backward = false``. At ``r == 0`` it returns ``(0, 0)``.
    """
    p = params
    d_x, d_y = target.x, target.y
    r = math.hypot(d_x, d_y)
    if r < 1e-9:
        return 0.0, 0.0
    line_of_sight = math.atan2(-d_y, d_x)
    phi = wrap_angle(target.yaw + line_of_sight)
    delta = wrap_angle(line_of_sight)
    prop = p.k_delta * (delta - math.atan(-p.k_phi * phi))
    feedback = (1.0 + p.k_phi / (1.0 + (p.k_phi * phi) ** 2)) * math.sin(delta)
    kappa = -(prop + feedback) / r
    v = p.v_linear_max / (1.0 + p.beta * abs(kappa) ** p.lambda_)
    v = min(p.v_linear_max * r / p.slowdown_radius, v)
    v = min(math.sqrt(2.0 * r * p.deceleration_max), v)
    v = min(max(v, p.v_linear_min), p.v_linear_max)
    w = kappa * v
    w_bound = min(max(w, -p.v_angular_max), p.v_angular_max)
    if kappa != 0.0:
        v = w_bound / kappa
    return v, w_bound


class GracefulDockingController:
    """Nav2's graceful docking approach (module docstring); a ``DockingController``."""

    name = "graceful"

    def __init__(self, params: GracefulParams | None = None) -> None:
        self.params = params if params is not None else GracefulParams()
        self.reset()

    def reset(self) -> None:
        self._start_s: float | None = None
        self._latched: DockingOutput | None = None

    def compute(
        self, target: SE2, twist: Twist2D, now_s: float, *, speed_scale: float = 1.0
    ) -> DockingOutput:
        """One step; ``target`` in ``base_footprint``, command in ``base_footprint`` (``vy = 0``)."""
        del twist  # Nav2's docking law is a pure pose law
        p = self.params
        if self._latched is not None:
            return self._latched
        if self._start_s is None:
            self._start_s = now_s
        dist = math.hypot(target.x, target.y)
        failure = check_target(target, p)
        if failure is DockingFailure.NONE and now_s - self._start_s > p.dock_approach_timeout:
            failure = DockingFailure.TIMEOUT
        if failure is not DockingFailure.NONE:
            self._latched = DockingOutput(Twist2D(), DockingStatus.FAILED, dist, failure)
            return self._latched
        if dist < p.docking_threshold:
            self._latched = DockingOutput(Twist2D(), DockingStatus.REACHED, dist)
            return self._latched
        projected = target * SE2(p.backward_projection, 0.0, 0.0)
        v, w = smooth_control_law(projected, p)
        s = clamp_scale(speed_scale)
        return DockingOutput(Twist2D(s * v, 0.0, s * w), DockingStatus.RUNNING, dist)
