"""Omnidirectional drive model: a mecanum base as real ones are.

Pure numpy; the simulator feeds its output to stiff MuJoCo velocity servos.
Body velocities are in the base frame: ``(vx_mps, vy_mps, wz_rps)``; wheel
speeds are rim speeds (m/s, the nominal radius times the angular speed), wheel
order front-left, front-right, rear-left, rear-right
(:class:`~amrdock.description.robot.MecanumWheels`).

A command goes through, in order (the scenario's ``noise.base``,
:class:`~amrdock.config.scenario.BaseNoise`):

1. the command latency (a command acts ``latency_s`` after it was given);
2. the velocity limits (clamp) and the acceleration limits (ramp), on the body twist;
3. the wheels' setpoints (inverse kinematics), each with a deadband (below
   ``wheel_deadband_mps`` the wheel does not turn) and quantized to ``wheel_quantum_mps``;
4. the motors' first-order lag ``actuator_lag_s`` (the wheel's rotation);
5. per wheel, the ground speed: rotation times the wheel's seeded gain error (its
   effective rolling radius) times ``1 - slip`` (slip only on a dock lip's edge);
6. the body twist of those ground speeds (least squares, forward kinematics).

Encoders see the wheels' rotation, not the gain error or the slip:
:meth:`DriveModel.encoder_increment` turns the true body motion into wheel
rotations (ground travel divided by gain and by ``1 - slip``).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from amrdock.config.scenario import BaseNoise
from amrdock.description.robot import Limits, MecanumWheels
from amrdock.geometry.se2 import SE2

__all__ = ["IDEAL_BASE", "DriveModel", "LipEdge", "se2_log"]

F64 = NDArray[np.float64]

IDEAL_BASE = BaseNoise(
    latency_s=0.0, wheel_deadband_mps=0.0, wheel_quantum_mps=0.0, wheel_gain_std=0.0, lip_slip_max=0.0
)


def se2_log(inc: SE2) -> F64:
    """``(dx, dy, dyaw)`` (m, m, rad): the constant body twist times time that moves by ``inc``."""
    th = inc.yaw
    if abs(th) < 1e-9:
        return np.array([inc.x, inc.y, th])
    s, c = math.sin(th), math.cos(th)
    a, b = s / th, (1.0 - c) / th
    det = a * a + b * b
    return np.array([(a * inc.x + b * inc.y) / det, (-b * inc.x + a * inc.y) / det, th])


@dataclass(frozen=True, slots=True)
class LipEdge:
    """The outer edge of a dock's lip (a floor plate's step), where wheels lose traction.

    ``dock`` is the dock frame in ``map`` (x out of the dock); the edge runs across
    the dock at ``x = edge_x_m`` for ``|y| <= half_width_m``; a wheel within
    ``zone_m / 2`` of it (along the dock's x) is on it.
    """

    dock: SE2
    edge_x_m: float
    half_width_m: float
    zone_m: float

    def contains(self, points_map: F64) -> NDArray[np.bool_]:
        """Which of ``points_map`` ``(N, 2)`` (m, map) are on the edge ``(N,)``."""
        local = self.dock.inverse().apply(points_map)
        return (np.abs(local[:, 0] - self.edge_x_m) <= self.zone_m / 2.0) & (
            np.abs(local[:, 1]) <= self.half_width_m
        )


@dataclass
class DriveModel:
    """Shapes a commanded body twist into the twist the base actually follows (module docstring).

    With ``noise`` :data:`IDEAL_BASE` (the default) it is the ideal base: the command
    clamped, ramped and low-passed, nothing else. ``rng`` seeds the wheels' gain
    errors (drawn once) and the slip of each lip crossing.
    """

    limits: Limits
    noise: BaseNoise = IDEAL_BASE
    wheels: MecanumWheels = field(default_factory=MecanumWheels)
    rng: np.random.Generator | None = None

    def __post_init__(self) -> None:
        lim, nz = self.limits, self.noise
        self.vmax = np.array([lim.max_vel_x, lim.max_vel_y, lim.max_vel_theta])
        self.amax = np.array([lim.acc_lim_x, lim.acc_lim_y, lim.acc_lim_theta])
        self.jac: F64 = self.wheels.jacobian()
        self.jac_pinv: F64 = np.asarray(np.linalg.pinv(self.jac), dtype=np.float64)
        self.latency_ns = round(nz.latency_s * 1e9)
        self.gains: F64 = np.ones(4)
        if nz.wheel_gain_std > 0.0:
            if self.rng is None:
                raise ValueError("DriveModel: a gain error needs a seeded rng")
            cap = 3.0 * nz.wheel_gain_std
            e = np.clip(self.rng.normal(0.0, nz.wheel_gain_std, 4), -cap, cap)
            self.gains = 1.0 + e
        self.reset()

    def reset(self) -> None:
        """Stop: no queued command, every stage at rest (the gain errors stay)."""
        self._queue: deque[tuple[int, F64]] = deque()
        self.target: F64 = np.zeros(3)
        self.ramped: F64 = np.zeros(3)
        self.setpoint: F64 = np.zeros(4)  # wheel rim-speed setpoints after deadband/quantization
        self.wheel: F64 = np.zeros(4)  # wheel rotation as rim speed (m/s, nominal radius)
        self.slip: F64 = np.zeros(4)  # fraction of traction lost now, per wheel
        self._on_lip = np.zeros(4, dtype=bool)
        self.output: F64 = np.zeros(3)

    def command(self, twist: F64, now_ns: int = 0) -> None:
        """Command the body twist ``(3,)`` at ``now_ns``; it acts ``latency_s`` later."""
        cmd = np.clip(np.asarray(twist, dtype=np.float64), -self.vmax, self.vmax)
        if self.latency_ns == 0:
            self._queue.clear()
            self.target = cmd
        else:
            self._queue.append((now_ns + self.latency_ns, cmd))

    def _wheel_setpoints(self, body: F64) -> F64:
        nz = self.noise
        s = self.jac @ body
        if nz.wheel_deadband_mps > 0.0:
            s = np.where(np.abs(s) < nz.wheel_deadband_mps, 0.0, s)
        if nz.wheel_quantum_mps > 0.0:
            s = np.round(s / nz.wheel_quantum_mps) * nz.wheel_quantum_mps
        return s

    def _update_slip(self, on_lip: NDArray[np.bool_] | None) -> None:
        if on_lip is None or self.noise.lip_slip_max <= 0.0:
            self.slip[:] = 0.0
            return
        entering = on_lip & ~self._on_lip
        if entering.any():
            if self.rng is None:
                raise ValueError("DriveModel: lip slip needs a seeded rng")
            drawn = self.rng.uniform(0.0, self.noise.lip_slip_max, int(entering.sum()))
            self.slip[entering] = drawn
        self.slip[~on_lip] = 0.0
        self._on_lip = on_lip.copy()

    def update(self, dt_s: float, now_ns: int = 0, on_lip: NDArray[np.bool_] | None = None) -> F64:
        """Advance by ``dt_s`` to ``now_ns``; ``on_lip`` ``(4,)``: which wheels are on a lip edge
        now. Returns the body twist to follow ``(3,)`` (m/s, m/s, rad/s)."""
        while self._queue and self._queue[0][0] <= now_ns:
            self.target = self._queue.popleft()[1]
        step = self.amax * dt_s
        self.ramped = self.ramped + np.clip(self.target - self.ramped, -step, step)
        self.setpoint = self._wheel_setpoints(self.ramped)
        tau = self.limits.actuator_lag_s
        k = 1.0 if tau <= 0.0 else 1.0 - math.exp(-dt_s / tau)
        self.wheel = self.wheel + k * (self.setpoint - self.wheel)
        self._update_slip(on_lip)
        ground = self.gains * (1.0 - self.slip) * self.wheel
        self.output = self.jac_pinv @ ground
        return self.output

    def encoder_increment(self, body_increment: F64) -> F64:
        """Wheel rotations ``(4,)`` (m of rim at the nominal radius) for a true body motion
        ``(dx, dy, dyaw)`` (:func:`se2_log` of the increment): the ground travel under each
        wheel divided by its gain and by ``1 - slip`` (a slipping wheel turns further)."""
        travel: F64 = self.jac @ np.asarray(body_increment, dtype=np.float64)
        return travel / (self.gains * (1.0 - self.slip))

    def odometry_twist(self, wheel_increments: F64) -> F64:
        """Body motion ``(dx, dy, dyaw)`` that wheel rotations ``(4,)`` mean with the nominal
        geometry (what the robot's odometry computes from its encoders)."""
        out: F64 = self.jac_pinv @ np.asarray(wheel_increments, dtype=np.float64)
        return out
