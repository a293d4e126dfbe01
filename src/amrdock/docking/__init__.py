"""Docking: the approach-and-dock and undock behaviours as pure state machines.

:class:`ApproachAndDock` and :class:`UndockBehavior` are stepped by a host (the stack's docking
node) with :class:`DockingInputs` / :class:`UndockInputs` and answer with :class:`Commands`;
goals, feedback and results mirror Nav2's DockRobot / UndockRobot; every failure is a
:class:`DockingError` with its result code. The docking *controllers* live in
``amrdock.control.docking``; the behaviour only asks the host to step one
(:class:`ControllerCommand`) and reads its :class:`ControllerReport`.
"""

from __future__ import annotations

from amrdock.docking.action import (
    DockingState,
    DockRobotFeedback,
    DockRobotGoal,
    DockRobotResult,
    ThesisState,
    UndockRobotGoal,
    UndockRobotResult,
)
from amrdock.docking.behavior import (
    ApproachAndDock,
    DockingCommands,
    ResolvedDock,
    resolve_dock,
    staging_in_dock,
)
from amrdock.docking.errors import (
    DockErrorCode,
    DockingError,
    DockingTimeoutError,
    DockNotInDatabaseError,
    DockNotValidError,
    FailedToChargeError,
    FailedToControlError,
    FailedToDetectDockError,
    FailedToStageError,
    error_class,
)
from amrdock.docking.interfaces import (
    ChargeState,
    Commands,
    ControllerCommand,
    ControllerReport,
    ControllerStatus,
    DockCatalog,
    DockEstimate,
    DockingInputs,
    Finish,
    NavReport,
    NavRequest,
    UndockInputs,
)
from amrdock.docking.params import DockingParams, StraightMoveParams, UndockParams
from amrdock.docking.undock import UndockBehavior, UndockCommands

__all__ = [
    "ApproachAndDock",
    "ChargeState",
    "Commands",
    "ControllerCommand",
    "ControllerReport",
    "ControllerStatus",
    "DockCatalog",
    "DockErrorCode",
    "DockEstimate",
    "DockNotInDatabaseError",
    "DockNotValidError",
    "DockRobotFeedback",
    "DockRobotGoal",
    "DockRobotResult",
    "DockingCommands",
    "DockingError",
    "DockingInputs",
    "DockingParams",
    "DockingState",
    "DockingTimeoutError",
    "FailedToChargeError",
    "FailedToControlError",
    "FailedToDetectDockError",
    "FailedToStageError",
    "Finish",
    "NavReport",
    "NavRequest",
    "ResolvedDock",
    "StraightMoveParams",
    "ThesisState",
    "UndockBehavior",
    "UndockCommands",
    "UndockInputs",
    "UndockParams",
    "UndockRobotGoal",
    "UndockRobotResult",
    "error_class",
    "resolve_dock",
    "staging_in_dock",
]
