"""Rigid transforms of the plane."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

Points2D = NDArray[np.float64]  # (N, 2)


def wrap_angle(angle_rad: float) -> float:
    """Wrap an angle to ``[-pi, pi)``."""
    return (angle_rad + math.pi) % (2.0 * math.pi) - math.pi


@dataclass(frozen=True, slots=True)
class SE2:
    """A planar pose ``(x_m, y_m, yaw_rad)``: the child frame expressed in the parent frame.

    ``a * b`` composes (``a_T_b * b_T_c = a_T_c``); ``a.inverse()`` inverts.
    """

    x: float = 0.0
    y: float = 0.0
    yaw: float = 0.0

    def __mul__(self, other: SE2) -> SE2:
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return SE2(
            self.x + c * other.x - s * other.y,
            self.y + s * other.x + c * other.y,
            wrap_angle(self.yaw + other.yaw),
        )

    def inverse(self) -> SE2:
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return SE2(-c * self.x - s * self.y, s * self.x - c * self.y, wrap_angle(-self.yaw))

    def apply(self, points: Points2D) -> Points2D:
        """Map points ``(N, 2)`` from the child frame into the parent frame."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        rot = np.array([[c, -s], [s, c]])
        out: Points2D = np.asarray(points, dtype=np.float64) @ rot.T + np.array([self.x, self.y])
        return out

    def as_array(self) -> NDArray[np.float64]:
        """``[x, y, yaw]``, shape ``(3,)``."""
        return np.array([self.x, self.y, self.yaw])

    def as_matrix(self) -> NDArray[np.float64]:
        """Homogeneous 3x3 matrix."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return np.array([[c, -s, self.x], [s, c, self.y], [0.0, 0.0, 1.0]])

    @staticmethod
    def from_array(values: NDArray[np.float64] | list[float] | tuple[float, ...]) -> SE2:
        x, y, yaw = (float(v) for v in values)
        return SE2(x, y, wrap_angle(yaw))
