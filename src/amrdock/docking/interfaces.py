"""What the host tells the docking behaviours each step, and what they tell it to do.

Frames: ``map`` (navigation goals, database dock poses), the *fixed* frame of the
dock estimate (``odom`` in the stack: smooth, so the estimate stays valid while
the robot moves) and ``base_footprint`` (controller targets, body twists).
Times are host time in seconds (sim time in the stack), given as ``now_s``.

Requests carry a ``request_id``; the host echoes it in its reports so that a
stale report (of a navigation goal or controller run that the behaviour has
since replaced) is never mistaken for the current one.
"""

from __future__ import annotations

import enum
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Generic, Protocol, TypeVar

from amrdock.control.interfaces import Twist2D
from amrdock.geometry.se2 import SE2
from amrdock.stack.action import GoalStatus

__all__ = [
    "ChargeState",
    "Commands",
    "ControllerCommand",
    "ControllerReport",
    "ControllerStatus",
    "DockCatalog",
    "DockEstimate",
    "DockInstanceLike",
    "DockTypeLike",
    "DockingInputs",
    "Finish",
    "NavReport",
    "NavRequest",
    "UndockInputs",
]


# --- the dock database, structurally (amrdock.perception.docks.DockDatabase satisfies it) ---


class DockTypeLike(Protocol):
    """A dock type: where the robot docks and how far out it stages."""

    @property
    def contact(self) -> SE2:
        """``dock_contact`` (where ``base_footprint`` is when docked) in the dock frame."""
        ...

    @property
    def staging_offset_m(self) -> float:
        """The staging pose is the contact pose moved this far out along the dock's x."""
        ...


class DockInstanceLike(Protocol):
    """A dock instance: its type name, the frame of its pose and the pose."""

    @property
    def type(self) -> str: ...
    @property
    def frame(self) -> str: ...
    @property
    def pose_se2(self) -> SE2:
        """The dock frame in ``frame``."""
        ...


class DockCatalog(Protocol):
    """Dock types and instances by name (:class:`~amrdock.perception.docks.DockDatabase`)."""

    @property
    def types(self) -> Mapping[str, DockTypeLike]: ...
    @property
    def docks(self) -> Mapping[str, DockInstanceLike]: ...


# --- inputs ---


@dataclass(frozen=True, slots=True, kw_only=True)
class DockEstimate:
    """The latest filtered dock estimate: ``contact_in_fixed`` (``dock_contact`` in the fixed frame)
    and the ``stamp_s`` of the image it came from."""

    contact_in_fixed: SE2
    stamp_s: float


@dataclass(frozen=True, slots=True, kw_only=True)
class NavReport:
    """Status of the NavigateToPose goal sent for ``request_id``; on a failure the navigator's
    ``error_code`` and ``error_msg``."""

    request_id: int
    status: GoalStatus
    error_code: int = 0
    error_msg: str = ""


class ControllerStatus(enum.Enum):
    """Outcome of the docking controller's last step."""

    RUNNING = "running"
    REACHED = "reached"  # the controller considers the target reached (it has stopped)
    FAILED = "failed"


@dataclass(frozen=True, slots=True, kw_only=True)
class ControllerReport:
    """The docking controller's last step for ``request_id``: status, distance left to its target (m)
    and, on failure, why."""

    request_id: int
    status: ControllerStatus
    distance_m: float = float("nan")
    message: str = ""


@dataclass(frozen=True, slots=True, kw_only=True)
class ChargeState:
    """``sensor_msgs/BatteryState`` as far as docking cares: ``charging`` (power supply status
    CHARGING) and ``current_a`` (A, positive into the battery)."""

    charging: bool
    current_a: float = 0.0


@dataclass(frozen=True, slots=True, kw_only=True)
class DockingInputs:
    """What the world said since the last step of :class:`~amrdock.docking.ApproachAndDock`.

    ``robot_in_fixed``: ``base_footprint`` in the fixed frame (required: settling, targets);
    ``robot_in_map``: ``base_footprint`` in ``map`` if known (skips navigation when already at the
    staging pose); ``dock_estimate``: the latest estimate or ``None``; ``nav`` / ``controller``:
    the latest reports; ``charge``: ``None`` when there is no battery information (never charging);
    ``cancel_requested``: the client asked to cancel.
    """

    robot_in_fixed: SE2
    robot_in_map: SE2 | None = None
    dock_estimate: DockEstimate | None = None
    nav: NavReport | None = None
    controller: ControllerReport | None = None
    charge: ChargeState | None = None
    cancel_requested: bool = False


@dataclass(frozen=True, slots=True, kw_only=True)
class UndockInputs:
    """What :class:`~amrdock.docking.UndockBehavior` reads: ``base_footprint`` in the fixed frame,
    the charge state (``None``: unknown) and the cancel request."""

    robot_in_fixed: SE2
    charge: ChargeState | None = None
    cancel_requested: bool = False


# --- outputs ---


@dataclass(frozen=True, slots=True, kw_only=True)
class NavRequest:
    """Send a NavigateToPose goal: ``base_footprint`` to ``pose_in_map``."""

    request_id: int
    pose_in_map: SE2


@dataclass(frozen=True, slots=True, kw_only=True)
class ControllerCommand:
    """Run the docking controller one step towards ``target_in_base`` (``dock_contact`` in
    ``base_footprint`` now; the same target as ``target_in_fixed`` in the fixed frame). A new
    ``request_id`` starts a new controller run (reset its state)."""

    request_id: int
    target_in_base: SE2
    target_in_fixed: SE2


F = TypeVar("F")
R = TypeVar("R")


@dataclass(frozen=True, slots=True)
class Finish(Generic[R]):
    """End the goal with a terminal ``status`` and its ``result``."""

    status: GoalStatus
    result: R

    def __post_init__(self) -> None:
        if not self.status.terminal:
            raise ValueError(f"{self.status} is not terminal")


@dataclass(frozen=True, slots=True, kw_only=True)
class Commands(Generic[F, R]):
    """What the host does now.

    Motion (at most one): ``controller`` (step the docking controller and send its twist),
    ``cmd_twist`` (send this body twist in ``base_footprint``; ``Twist2D()`` is *stop*), or
    neither (docking sends nothing: navigation drives, or the behaviour is idle).
    ``send_nav``: send this NavigateToPose goal; ``cancel_nav``: cancel the navigation goal of
    that request id (sent before ``send_nav``). ``feedback``: publish it; ``finish``: end the goal.
    """

    controller: ControllerCommand | None = None
    cmd_twist: Twist2D | None = None
    send_nav: NavRequest | None = None
    cancel_nav: int | None = None
    feedback: F | None = None
    finish: Finish[R] | None = None

    def __post_init__(self) -> None:
        if self.controller is not None and self.cmd_twist is not None:
            raise ValueError("at most one of controller and cmd_twist may drive")

    @property
    def stop(self) -> bool:
        """The robot is commanded to stand still."""
        return self.cmd_twist is not None and self.cmd_twist == Twist2D()
