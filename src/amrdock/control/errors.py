"""Errors of the control layer."""

from __future__ import annotations

from amrdock.errors import AmrdockError

__all__ = ["ControlError"]


class ControlError(AmrdockError):
    """A path, a parameter set or a follower name is unusable, or a name is registered twice."""
