"""``UndockBehavior``: from docked, straight back out along the dock's axis to the staging pose.

As Nav2's ``undockRobot``: the robot is taken to be at ``dock_contact`` when the goal starts, so
the staging pose in the fixed frame is ``robot_in_fixed * staging_in_contact``; for a dock whose
contact faces into the dock that is a straight reverse along the dock's x, which is the way out
(no turning near the dock). The move is an acceleration-limited straight profile
(:class:`~amrdock.docking.params.StraightMoveParams`). Success at the staging pose within the
undock tolerances, with charging stopped (if the battery state says so). Codes: DOCK_NOT_VALID
(no or unknown dock type), FAILED_TO_CONTROL (timeout, still charging). Cancel stops at once and
ends CANCELED; a new goal preempts (ABORTED).
"""

from __future__ import annotations

from amrdock.control.interfaces import Twist2D
from amrdock.docking._motion import StraightMove
from amrdock.docking.action import UndockRobotGoal, UndockRobotResult
from amrdock.docking.behavior import staging_in_dock
from amrdock.docking.errors import DockingError, DockNotValidError, FailedToControlError
from amrdock.docking.interfaces import Commands, DockCatalog, Finish, UndockInputs
from amrdock.docking.params import UndockParams
from amrdock.geometry.se2 import SE2
from amrdock.stack.action import GoalStatus

__all__ = ["UndockBehavior", "UndockCommands"]

UndockCommands = Commands[None, UndockRobotResult]  # UndockRobot has no feedback


class UndockBehavior:
    """The undocking behaviour; ``catalog`` gives the dock types (staging offsets)."""

    def __init__(self, catalog: DockCatalog, params: UndockParams | None = None) -> None:
        self.catalog = catalog
        self.params = params if params is not None else UndockParams()
        self._goal: UndockRobotGoal | None = None
        self._current_type = ""
        self._start_s = 0.0
        self._move: StraightMove | None = None

    @property
    def active(self) -> bool:
        return self._goal is not None

    @property
    def staging_in_fixed(self) -> SE2 | None:
        """Where the robot is going (fixed frame), once the first step has run."""
        return None if self._move is None else self._move.target_in_fixed

    def start(
        self, goal: UndockRobotGoal, now_s: float, *, current_dock_type: str = ""
    ) -> Finish[UndockRobotResult] | None:
        """Accept ``goal``; ``current_dock_type`` is the type of the last docking (used when the goal
        names none). A running goal is preempted and its end returned."""
        preempted = None
        if self._goal is not None:
            preempted = Finish(
                GoalStatus.ABORTED,
                UndockRobotResult(success=False, error_msg="preempted by a new UndockRobot goal"),
            )
        self._goal, self._current_type, self._start_s, self._move = goal, current_dock_type, now_s, None
        return preempted

    def step(self, now_s: float, inputs: UndockInputs) -> UndockCommands:
        """One control period: the twist (``base_footprint``) out of the dock, or the end."""
        goal = self._goal
        if goal is None:
            return Commands()
        if inputs.cancel_requested:
            return self._end(GoalStatus.CANCELED, UndockRobotResult(success=False, error_msg="canceled"))
        try:
            if self._move is None:
                self._move = StraightMove(
                    inputs.robot_in_fixed * self._staging_in_contact(goal), self.params.move
                )
            if now_s - self._start_s > goal.max_undocking_time_s:
                raise FailedToControlError(f"undocking timed out after {goal.max_undocking_time_s:g} s")
            twist = self._move.step(now_s, inputs.robot_in_fixed)
            if twist is not None:
                return Commands(cmd_twist=twist)
            ch = inputs.charge
            if self.params.require_charging_stopped and ch is not None and ch.charging:
                raise FailedToControlError(
                    f"reached the staging pose but still charging ({ch.current_a:.2f} A)"
                )
        except DockingError as exc:
            return self._end(
                GoalStatus.ABORTED, UndockRobotResult(success=False, error_code=exc.code, error_msg=str(exc))
            )
        return self._end(GoalStatus.SUCCEEDED, UndockRobotResult(success=True))

    def _staging_in_contact(self, goal: UndockRobotGoal) -> SE2:
        types = self.catalog.types
        name = goal.dock_type or self._current_type
        if not name:
            if len(types) != 1:
                raise DockNotValidError(
                    "no dock information to undock from: the goal names no dock_type, there was no "
                    f"docking, and the database has {len(types)} dock types"
                )
            name = next(iter(types))
        dtype = types.get(name)
        if dtype is None:
            raise DockNotValidError(
                f"dock type {name!r} is not in the dock database (known: {', '.join(types) or 'none'})"
            )
        return dtype.contact.inverse() * staging_in_dock(dtype)

    def _end(self, status: GoalStatus, result: UndockRobotResult) -> UndockCommands:
        self._goal = None
        return Commands(cmd_twist=Twist2D(), finish=Finish(status, result))
