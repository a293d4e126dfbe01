"""DockRobot and UndockRobot: goal, feedback and result as value objects.

Fields mirror ``nav2_msgs/action/DockRobot.action`` and ``UndockRobot.action``
(Nav2 Jazzy) with units in the names: Nav2's ``max_staging_time`` is
``max_staging_time_s`` here, ``docking_time`` is ``docking_time_s``,
``max_undocking_time`` is ``max_undocking_time_s``. Poses are :class:`SE2`
values; the frame is in each docstring (no ``PoseStamped``: the host node
converts). Feedback adds ``thesis_state`` (the thesis's approach state
machine) and ``distance_to_contact_m``.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

from amrdock.docking.errors import DockErrorCode
from amrdock.geometry.se2 import SE2

__all__ = [
    "DockRobotFeedback",
    "DockRobotGoal",
    "DockRobotResult",
    "DockingState",
    "ThesisState",
    "UndockRobotGoal",
    "UndockRobotResult",
]


class DockingState(enum.IntEnum):
    """DockRobot feedback ``state`` (Nav2's constants)."""

    NONE = 0
    NAV_TO_STAGING_POSE = 1
    INITIAL_PERCEPTION = 2
    CONTROLLING = 3
    WAIT_FOR_CHARGE = 4
    RETRY = 5


class ThesisState(enum.IntEnum):
    """The thesis's ``ApproachState`` (section 4.8), reported next to Nav2's phase.

    Mapping: NONE and INITIAL_PERCEPTION (and any search for the dock) are
    READ_POSE; NAV_TO_STAGING_POSE is GO_TO_POSE on the step that sends the
    navigation goal and WAIT_REACH_POSE while it runs (as is backing off to the
    staging pose in RETRY); CONTROLLING is GO_TO_DOCK; WAIT_FOR_CHARGE and a
    finished docking are TARGET_REACHED.
    """

    READ_POSE = 0
    GO_TO_POSE = 1
    WAIT_REACH_POSE = 2
    GO_TO_DOCK = 3
    TARGET_REACHED = 4


@dataclass(frozen=True, slots=True, kw_only=True)
class DockRobotGoal:
    """A DockRobot goal.

    ``use_dock_id``: dock at the database instance ``dock_id``; otherwise at the
    ad-hoc ``dock_pose`` (the dock frame in ``map``) of type ``dock_type`` (may be
    empty when the database has exactly one type). ``max_staging_time_s`` bounds
    the navigation to the staging pose; ``navigate_to_staging_pose=False`` assumes
    the robot is already there. Defaults are Nav2's.
    """

    use_dock_id: bool = True
    dock_id: str = ""
    dock_pose: SE2 = field(default_factory=SE2)
    dock_type: str = ""
    max_staging_time_s: float = 1000.0
    navigate_to_staging_pose: bool = True


@dataclass(frozen=True, slots=True, kw_only=True)
class DockRobotFeedback:
    """DockRobot feedback: Nav2's ``state``, ``docking_time_s`` (since the goal was accepted, s) and
    ``num_retries``; ours: ``thesis_state`` and ``distance_to_contact_m`` (``base_footprint`` to
    the estimated ``dock_contact``, m; ``None`` before the dock was first seen)."""

    state: DockingState
    thesis_state: ThesisState
    docking_time_s: float
    num_retries: int
    distance_to_contact_m: float | None = None


@dataclass(frozen=True, slots=True, kw_only=True)
class DockRobotResult:
    """DockRobot result: ``error_code`` NONE on success; ``error_msg`` says what happened."""

    success: bool
    error_code: DockErrorCode = DockErrorCode.NONE
    num_retries: int = 0
    error_msg: str = ""


@dataclass(frozen=True, slots=True, kw_only=True)
class UndockRobotGoal:
    """An UndockRobot goal: ``dock_type`` (empty: the type of the last docking, or the database's only
    type) and ``max_undocking_time_s`` (Nav2's default 30 s)."""

    dock_type: str = ""
    max_undocking_time_s: float = 30.0


@dataclass(frozen=True, slots=True, kw_only=True)
class UndockRobotResult:
    """UndockRobot result: ``error_code`` is NONE, DOCK_NOT_VALID, FAILED_TO_CONTROL or UNKNOWN."""

    success: bool
    error_code: DockErrorCode = DockErrorCode.NONE
    error_msg: str = ""
