"""Fiducial marker images and dictionaries (OpenCV ArUco / AprilTag families)."""

from __future__ import annotations

import math

import cv2
import numpy as np
from numpy.typing import NDArray

from amrdock.errors import ConfigError

__all__ = ["aruco_dictionary", "marker_texture"]


def aruco_dictionary(name: str) -> cv2.aruco.Dictionary:
    """OpenCV predefined dictionary by name (``DICT_5X5_250``, ``DICT_APRILTAG_36h11`` ...)."""
    code = getattr(cv2.aruco, name, None)
    if not name.startswith("DICT_") or not isinstance(code, int):
        raise ConfigError("<marker>", "dictionary", f"unknown OpenCV dictionary {name!r}")
    return cv2.aruco.getPredefinedDictionary(code)


def marker_bits(name: str) -> int:
    """Side of the marker's inner bit grid (5 for ``DICT_5X5_*``, 6 for ``APRILTAG_36h11``)."""
    return int(aruco_dictionary(name).markerSize)


def marker_texture(
    dictionary: str, marker_id: int, *, size_m: float, quiet_zone_m: float, px_per_cell: int = 32
) -> tuple[NDArray[np.uint8], float]:
    """Render a marker with its white quiet zone as an RGB texture.

    The quiet zone is rounded *up* to whole marker cells, so every black/white
    edge falls on a multiple of ``px_per_cell`` texels (keep it a power of two):
    the renderer's mipmaps (2x2 box filters) then keep the edges where they
    are down to one texel per cell. With a quiet zone of a fractional cell
    count (e.g. 45 texels) the mip levels shifted the rendered edges and made
    markers look 0.4-0.6 % larger at 2-3 m, a simulator artefact that
    corner-accurate detectors measured (``amrdock.eval.corner_study``).

    Returns:
        ``(image, side_m)``: ``image`` is ``(S, S, 3)`` uint8 (row 0 at the top
        of the marker as seen by a viewer), ``side_m`` the physical side of the
        whole texture including the quiet zone.
    """
    cells = marker_bits(dictionary) + 2  # one black border cell each side
    d = aruco_dictionary(dictionary)
    if not 0 <= marker_id < int(d.bytesList.shape[0]):
        raise ConfigError("<marker>", "id", f"marker id {marker_id} is not in {dictionary}")
    img = cv2.aruco.generateImageMarker(d, marker_id, cells * px_per_cell, borderBits=1)
    cell_m = size_m / cells
    q_px = math.ceil(quiet_zone_m / cell_m - 1e-9) * px_per_cell
    img = np.pad(img, q_px, constant_values=255)
    side_m = size_m * img.shape[0] / (cells * px_per_cell)
    return np.ascontiguousarray(np.repeat(img[:, :, None], 3, axis=2)), side_m
