"""The docking-controller seam: a small Protocol, its output type and a registry of implementations.

A docking controller drives ``base_footprint`` onto the dock contact pose from
the filtered dock estimate, as Nav2's ``opennav_docking`` controller does in
its ``CONTROLLING`` phase. It is a pure object: time comes in as ``now_s``;
no middleware types cross the seam.

Frames: ``target`` is the dock contact pose **in** ``base_footprint`` (where
``base_footprint`` must end; x forward, y left, yaw counter-clockwise);
twists are body twists in ``base_footprint`` (m/s, m/s, rad/s).
"""

from __future__ import annotations

import enum
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

from amrdock.control._registry import PluginRegistry, PluginSpec
from amrdock.control.interfaces import Twist2D
from amrdock.geometry.se2 import SE2

__all__ = [
    "DockingController",
    "DockingFactory",
    "DockingFailure",
    "DockingOutput",
    "DockingRegistry",
    "DockingSpec",
    "DockingStatus",
]


class DockingStatus(enum.Enum):
    """Result of one docking step."""

    RUNNING = "running"
    REACHED = "reached"  # within the controller's tolerance (and, where it says so, stopped)
    FAILED = "failed"  # see :class:`DockingFailure`; latched until ``reset``


class DockingFailure(enum.Enum):
    """Why a docking step failed (``NONE`` unless the status is ``FAILED``)."""

    NONE = "none"
    TARGET_INVALID = "target_invalid"  # not finite
    TARGET_TOO_FAR = "target_too_far"  # farther than ``max_target_dist`` or yawed beyond ``max_target_yaw``
    TARGET_BEHIND = "target_behind"  # contact behind the base by more than ``max_behind_dist``
    TIMEOUT = "timeout"  # approach took longer than the controller's timeout


@dataclass(frozen=True, slots=True)
class DockingOutput:
    """One docking step.

    Attributes:
        twist: body twist command in ``base_footprint`` (m/s, m/s, rad/s).
        status: running, reached or failed.
        distance_m: straight-line distance from ``base_footprint`` to the contact pose (m).
        failure: the reason when ``status`` is ``FAILED``.
    """

    twist: Twist2D
    status: DockingStatus
    distance_m: float
    failure: DockingFailure = DockingFailure.NONE


@runtime_checkable
class DockingController(Protocol):
    """A docking controller (``thesis_p``, ``graceful``, ``amrdock``, ...).

    ``compute`` takes ``target`` (the dock contact pose in ``base_footprint``,
    the latest filtered estimate), the measured body ``twist``
    (``base_footprint``), ``now_s`` and ``speed_scale`` in ``[0, 1]`` (the
    safety layer's slow-down) and returns the command, the status and the
    distance to contact. ``reset`` forgets all internal state.
    """

    name: str

    def compute(
        self, target: SE2, twist: Twist2D, now_s: float, *, speed_scale: float = 1.0
    ) -> DockingOutput: ...

    def reset(self) -> None:
        """Forget all internal state (latched status, last command, timers)."""
        ...


DockingFactory = Callable[[object], DockingController]


# a registered docking controller: parameter dataclass and factory
DockingSpec = PluginSpec[DockingController]


class DockingRegistry(PluginRegistry[DockingController]):
    """Named docking controllers; refuses duplicate names."""

    kind = "docking controller"
