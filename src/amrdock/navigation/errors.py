"""Errors of the navigation core, with nav2 ``ComputePathToPose`` result codes."""

from __future__ import annotations

import enum

from amrdock.errors import AmrdockError

__all__ = ["PlannerResultCode", "PlanningError"]


class PlannerResultCode(enum.IntEnum):
    """``nav2_msgs/action/ComputePathToPose`` result error codes."""

    NONE = 0
    UNKNOWN = 200
    INVALID_PLANNER = 201
    TF_ERROR = 202
    START_OUTSIDE_MAP = 203
    GOAL_OUTSIDE_MAP = 204
    START_OCCUPIED = 205
    GOAL_OCCUPIED = 206
    TIMEOUT = 207
    NO_VALID_PATH = 208


class PlanningError(AmrdockError):
    """A global plan could not be computed.

    ``code`` is the nav2 result code; the message says what failed and where
    (poses in ``map``, metres), as
    ``GOAL_OCCUPIED (206): goal (3.20, 1.00) is in an inscribed cell (cost 253)``.
    """

    def __init__(self, code: PlannerResultCode, message: str) -> None:
        self.code = code
        self.detail = message
        super().__init__(f"{code.name} ({int(code)}): {message}")
