"""The path-follower seam: a small Protocol, its output type and a registry of implementations.

A follower turns a path (poses in ``map``) and the robot's state into a body
twist command for ``base_footprint``, as a Nav2 controller plugin does
(``FollowPath``). It is a pure object: time comes in as ``now_s``.
"""

from __future__ import annotations

import enum
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from amrdock.control._registry import PluginRegistry, PluginSpec
from amrdock.geometry.se2 import SE2

__all__ = [
    "FollowerFactory",
    "FollowerOutput",
    "FollowerRegistry",
    "FollowerSpec",
    "FollowerStatus",
    "PathFollower",
    "Twist2D",
]

Path = NDArray[np.float64]  # (N, 3): x_m, y_m, yaw_rad in map; last row is the goal
SpeedCap = NDArray[np.float64]  # (N,): m/s per path pose


@dataclass(frozen=True, slots=True)
class Twist2D:
    """A planar body twist in ``base_footprint``: ``vx_mps``, ``vy_mps``, ``wz_rps``."""

    vx_mps: float = 0.0
    vy_mps: float = 0.0
    wz_rps: float = 0.0

    def as_array(self) -> NDArray[np.float64]:
        """``[vx, vy, wz]``, shape ``(3,)``."""
        return np.array([self.vx_mps, self.vy_mps, self.wz_rps])

    @staticmethod
    def from_array(values: NDArray[np.float64] | tuple[float, float, float]) -> Twist2D:
        vx, vy, wz = (float(v) for v in values)
        return Twist2D(vx, vy, wz)


class FollowerStatus(enum.Enum):
    """Result of one control step (Nav2's controller outcome)."""

    RUNNING = "running"
    SUCCEEDED = "succeeded"  # goal pose within tolerance and the base stopped
    FAILED = "failed"  # no path, or too far from it to follow


@dataclass(frozen=True, slots=True)
class FollowerOutput:
    """One follower step.

    Attributes:
        twist: body twist command in ``base_footprint`` (m/s, m/s, rad/s).
        status: running, succeeded or failed.
        distance_remaining_m: along the path to the goal (straight to the goal in the final approach).
        eta_s: estimated time to reach the goal at the current speed scale (s; ``inf`` if stopped for good).
    """

    twist: Twist2D
    status: FollowerStatus
    distance_remaining_m: float
    eta_s: float


@runtime_checkable
class PathFollower(Protocol):
    """A path follower (``neo_thesis``, ``amrdock``, ...).

    ``set_path`` replaces the path (``(N, 3)`` poses in ``map``, last = goal)
    and optionally a speed cap per pose ``(N,)`` (m/s; clearance or cost
    slow-downs). ``compute`` takes ``pose`` (``base_footprint`` in ``map``),
    the measured body ``twist`` (``base_footprint``) and ``now_s``, and
    ``max_speed_scale`` in ``[0, 1]``: the safety layer's current slow-down,
    so that the follower plans its deceleration knowing it is slowed.
    """

    name: str

    def set_path(self, path: Path, now_s: float, *, speed_cap: SpeedCap | None = None) -> None:
        """Follow ``path`` from now on.

        Raises:
            ControlError: on a malformed path or speed cap.
        """
        ...

    def compute(
        self, pose: SE2, twist: Twist2D, now_s: float, *, max_speed_scale: float = 1.0
    ) -> FollowerOutput: ...

    def reset(self) -> None:
        """Forget the path and all internal state (filters, last command)."""
        ...


FollowerFactory = Callable[[object], PathFollower]


FollowerSpec = PluginSpec[PathFollower]  # a registered path follower: parameter dataclass and factory


class FollowerRegistry(PluginRegistry[PathFollower]):
    """Named path followers; refuses duplicate names."""

    kind = "path follower"
