"""Perception: fiducial markers (the only OpenCV user besides tests)."""

from __future__ import annotations

from amrdock.perception.markers import aruco_dictionary, marker_texture

__all__ = ["aruco_dictionary", "marker_texture"]
