"""Omnidirectional drive model: velocity limits, acceleration limits, first-order lag.

Pure numpy; the simulator feeds its output to stiff MuJoCo velocity servos.
Velocities are in the base frame: ``(vx_mps, vy_mps, wz_rps)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from amrdock.description.robot import Limits

__all__ = ["DriveModel"]


@dataclass
class DriveModel:
    """Shapes a commanded body twist into the twist the base actually follows.

    ``command`` is clamped to the velocity limits, followed with at most the
    acceleration limits, then low-passed with time constant ``actuator_lag_s``.
    """

    limits: Limits

    def __post_init__(self) -> None:
        lim = self.limits
        self.vmax = np.array([lim.max_vel_x, lim.max_vel_y, lim.max_vel_theta])
        self.amax = np.array([lim.acc_lim_x, lim.acc_lim_y, lim.acc_lim_theta])
        self.target = np.zeros(3)
        self.ramped = np.zeros(3)
        self.output = np.zeros(3)

    def command(self, twist: NDArray[np.float64]) -> None:
        """Set the commanded body twist ``(3,)``; clamped to the velocity limits."""
        self.target = np.clip(np.asarray(twist, dtype=np.float64), -self.vmax, self.vmax)

    def update(self, dt_s: float) -> NDArray[np.float64]:
        """Advance by ``dt_s`` and return the body twist to follow ``(3,)``."""
        step = self.amax * dt_s
        self.ramped = self.ramped + np.clip(self.target - self.ramped, -step, step)
        tau = self.limits.actuator_lag_s
        k = 1.0 if tau <= 0.0 else 1.0 - math.exp(-dt_s / tau)
        self.output = self.output + k * (self.ramped - self.output)
        return self.output

    def reset(self) -> None:
        self.target = np.zeros(3)
        self.ramped = np.zeros(3)
        self.output = np.zeros(3)
