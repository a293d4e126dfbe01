"""Detected markers drawn on a camera image (for the demo's run folder and reports)."""

from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np
from numpy.typing import NDArray

from amrdock.perception.detector import Detection

__all__ = ["draw_detections"]


def draw_detections(rgb: NDArray[np.uint8], detections: Sequence[Detection]) -> NDArray[np.uint8]:
    """A copy of ``rgb`` ``(H, W, 3)`` with each marker's outline (corners in OpenCV's pixel-centre
    convention), its first corner and its id drawn."""
    out = np.ascontiguousarray(rgb.copy())
    for d in detections:
        pts = np.round(np.asarray(d.corners_px, dtype=np.float64)).astype(np.int32).reshape(-1, 1, 2)
        cv2.polylines(out, [pts], isClosed=True, color=(0, 255, 0), thickness=2, lineType=cv2.LINE_AA)
        x0, y0 = (int(v) for v in pts[0, 0])
        cv2.circle(out, (x0, y0), 4, (255, 0, 0), -1, lineType=cv2.LINE_AA)
        cv2.putText(
            out,
            f"id {d.marker_id}",
            (x0, max(12, y0 - 8)),
            cv2.FONT_HERSHEY_SIMPLEX,
            0.5,
            (255, 255, 0),
            1,
            cv2.LINE_AA,
        )
    return out
