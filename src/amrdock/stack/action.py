"""Action semantics without middleware: goal, feedback, result, cancel and preempt.

A node that serves an action (NavigateToPose, DockRobot ...) owns an
:class:`ActionServer`. Clients hold a :class:`GoalHandle`: its ``status``,
latest ``feedback`` and final ``result``, and :meth:`GoalHandle.cancel`. A
new goal preempts the running one (ROS 2's single-goal policy, as Nav2's
servers): the old goal ends ``ABORTED`` with a "preempted" message left to the
server. The ROS 2 adapters map this onto ``rclpy.action.ActionServer``.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field
from typing import Generic, TypeVar

__all__ = ["ActionServer", "GoalHandle", "GoalStatus"]


class GoalStatus(enum.Enum):
    """``action_msgs/GoalStatus`` values."""

    ACCEPTED = 1
    EXECUTING = 2
    CANCELING = 3
    SUCCEEDED = 4
    CANCELED = 5
    ABORTED = 6

    @property
    def terminal(self) -> bool:
        return self in (GoalStatus.SUCCEEDED, GoalStatus.CANCELED, GoalStatus.ABORTED)


G = TypeVar("G")
F = TypeVar("F")
R = TypeVar("R")


@dataclass(eq=False)
class GoalHandle(Generic[G, F, R]):
    """One goal as a client sees it (sim-time stamps in ns)."""

    goal_id: int
    goal: G
    accepted_ns: int
    status: GoalStatus = GoalStatus.ACCEPTED
    feedback: F | None = None
    result: R | None = None
    ended_ns: int | None = None
    feedback_log: list[F] = field(default_factory=list)
    keep_feedback: bool = False

    @property
    def done(self) -> bool:
        return self.status.terminal

    def cancel(self) -> None:
        """Ask the server to cancel (it ends the goal ``CANCELED`` once it has stopped)."""
        if not self.status.terminal:
            self.status = GoalStatus.CANCELING


class ActionServer(Generic[G, F, R]):
    """The server side: at most one active goal."""

    def __init__(self) -> None:
        self._next_id = 1
        self.active: GoalHandle[G, F, R] | None = None

    def accept(
        self, goal: G, now_ns: int, *, keep_feedback: bool = False
    ) -> tuple[GoalHandle[G, F, R], GoalHandle[G, F, R] | None]:
        """Accept ``goal``; returns its handle and the preempted one (still to be ended)."""
        handle: GoalHandle[G, F, R] = GoalHandle(self._next_id, goal, now_ns, keep_feedback=keep_feedback)
        self._next_id += 1
        old, self.active = self.active, handle
        return handle, (old if old is not None and not old.done else None)

    def publish_feedback(self, feedback: F) -> None:
        if self.active is not None:
            self.active.feedback = feedback
            if self.active.keep_feedback:
                self.active.feedback_log.append(feedback)

    def finish(self, handle: GoalHandle[G, F, R], status: GoalStatus, result: R, now_ns: int) -> None:
        """End ``handle`` with a terminal ``status`` and its ``result``."""
        if not status.terminal:
            raise ValueError(f"{status} is not terminal")
        handle.status, handle.result, handle.ended_ns = status, result, now_ns
        if self.active is handle:
            self.active = None
