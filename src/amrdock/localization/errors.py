"""Errors of the localization layer."""

from __future__ import annotations

from amrdock.errors import AmrdockError

__all__ = ["CarmenError", "LocalizationError"]


class LocalizationError(AmrdockError):
    """A localizer was used wrongly (no map, not initialized, unknown implementation)."""


class CarmenError(LocalizationError):
    """A CARMEN log line could not be parsed; the message names the file and line number."""

    def __init__(self, file: str, line: int, rule: str) -> None:
        self.file = file
        self.line = line
        self.rule = rule
        super().__init__(f"{file}:{line}: {rule}")
