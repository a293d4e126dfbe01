"""Errors of :mod:`amrdock.perception` (all derive from :class:`amrdock.errors.AmrdockError`)."""

from __future__ import annotations

from amrdock.errors import AmrdockError, ConfigError

__all__ = ["ConfigError", "DetectorError", "PerceptionError", "RegistryError"]


class PerceptionError(AmrdockError):
    """Marker detection or pose estimation failed for a reason the caller must know."""


class DetectorError(PerceptionError):
    """A detector backend (OpenCV, AprilTag 3) rejected its input or configuration."""


class RegistryError(PerceptionError):
    """A named implementation is unknown, or a name is registered twice."""
