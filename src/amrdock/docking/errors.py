"""Docking errors, each mapping to one DockRobot / UndockRobot result code.

The codes are Nav2's public contract (``nav2_msgs/action/DockRobot.action``,
Jazzy): 0 and 901-906, 999. Nav2 has no timeout code; :data:`DockErrorCode.TIMEOUT`
(907) is amrdock's, for a goal that ran past the behaviour's overall time
limit. The ROS 2 adapters pass it through as the ``uint16`` it is.
UndockRobot uses the subset NONE, DOCK_NOT_VALID, FAILED_TO_CONTROL, UNKNOWN
(an undock that times out is FAILED_TO_CONTROL, as in Nav2).
"""

from __future__ import annotations

import enum
from typing import ClassVar

from amrdock.errors import AmrdockError

__all__ = [
    "DockErrorCode",
    "DockNotInDatabaseError",
    "DockNotValidError",
    "DockingError",
    "DockingTimeoutError",
    "FailedToChargeError",
    "FailedToControlError",
    "FailedToDetectDockError",
    "FailedToStageError",
    "error_class",
]


class DockErrorCode(enum.IntEnum):
    """DockRobot ``error_code`` (Nav2's values; TIMEOUT is amrdock's)."""

    NONE = 0
    DOCK_NOT_IN_DB = 901
    DOCK_NOT_VALID = 902
    FAILED_TO_STAGE = 903
    FAILED_TO_DETECT_DOCK = 904
    FAILED_TO_CONTROL = 905
    FAILED_TO_CHARGE = 906
    TIMEOUT = 907
    UNKNOWN = 999


class DockingError(AmrdockError):
    """A docking or undocking failure; ``code`` is the result code it maps to, the message says
    what happened."""

    code: ClassVar[DockErrorCode] = DockErrorCode.UNKNOWN


class DockNotInDatabaseError(DockingError):
    """The goal's ``dock_id`` is not in the dock database."""

    code = DockErrorCode.DOCK_NOT_IN_DB


class DockNotValidError(DockingError):
    """The goal's dock type is unknown, or the dock cannot be used (e.g. its frame is not ``map``)."""

    code = DockErrorCode.DOCK_NOT_VALID


class FailedToStageError(DockingError):
    """Navigation to the staging pose failed or ran past ``max_staging_time_s``."""

    code = DockErrorCode.FAILED_TO_STAGE


class FailedToDetectDockError(DockingError):
    """The dock was not seen at the staging pose, or was lost during the approach, and a search did
    not find it."""

    code = DockErrorCode.FAILED_TO_DETECT_DOCK


class FailedToControlError(DockingError):
    """The controller failed, timed out, or ended out of tolerance; or backing off / undocking failed."""

    code = DockErrorCode.FAILED_TO_CONTROL


class FailedToChargeError(DockingError):
    """Docked, but charging current did not start within the timeout."""

    code = DockErrorCode.FAILED_TO_CHARGE


class DockingTimeoutError(DockingError):
    """The goal ran past the behaviour's overall time limit (amrdock's code 907)."""

    code = DockErrorCode.TIMEOUT


_BY_CODE: dict[DockErrorCode, type[DockingError]] = {
    cls.code: cls
    for cls in (
        DockNotInDatabaseError,
        DockNotValidError,
        FailedToStageError,
        FailedToDetectDockError,
        FailedToControlError,
        FailedToChargeError,
        DockingTimeoutError,
        DockingError,
    )
}


def error_class(code: DockErrorCode) -> type[DockingError]:
    """The error class for a failure ``code`` (:class:`DockingError` itself for UNKNOWN);
    ``ValueError`` for NONE."""
    if code is DockErrorCode.NONE:
        raise ValueError("NONE is not a failure code")
    return _BY_CODE[code]
