"""Region-of-interest tracking: search where the markers are predicted first, the full frame only on failure.

The prediction is the pixel positions of the dock's marker corners at the
predicted dock pose (from the filtered dock pose in a fixed frame and the
current odometry), or, without one, the corners detected in the previous
frame. The ROI is the bounding box of the predicted corners grown by a
margin proportional to its size (motion and prediction error scale with the
marker's image size). A ROI search *fails* when it misses a marker id that
was seen in the previous frame; then the full frame is searched.
"""

from __future__ import annotations

from collections.abc import Collection, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from amrdock.perception.detector import Detection, GrayImage, MarkerDetector, Roi

__all__ = ["RoiTracker", "TrackResult", "roi_around"]

F64 = NDArray[np.float64]


def roi_around(
    points_px: F64, *, width: int, height: int, margin_frac: float = 0.5, min_margin_px: float = 16.0
) -> Roi | None:
    """Bounding box of ``points_px`` ``(N, 2)`` grown by ``max(min_margin_px, margin_frac * size)``
    on each side and clipped to the image; ``None`` if empty or entirely outside."""
    p = np.asarray(points_px, dtype=np.float64).reshape(-1, 2)
    p = p[np.isfinite(p).all(axis=1)]
    if p.shape[0] == 0:
        return None
    lo = p.min(axis=0)
    hi = p.max(axis=0)
    size = float(max(hi[0] - lo[0], hi[1] - lo[1]))
    m = max(min_margin_px, margin_frac * size)
    roi = Roi(
        int(np.floor(lo[0] - m)),
        int(np.floor(lo[1] - m)),
        int(np.ceil(hi[0] + m)) + 1,
        int(np.ceil(hi[1] + m)) + 1,
    )
    return roi.clip(width, height)


@dataclass(frozen=True, slots=True)
class TrackResult:
    """Detections of one frame, the ROI searched first (if any) and whether the full frame was searched."""

    detections: tuple[Detection, ...]
    roi: Roi | None
    full_frame: bool


def _merge(rois: list[Roi]) -> list[Roi]:
    """Union overlapping ROIs until none overlap."""
    out = list(rois)
    merged = True
    while merged:
        merged = False
        for i in range(len(out)):
            for j in range(i + 1, len(out)):
                a, b = out[i], out[j]
                if a.x0 < b.x1 and b.x0 < a.x1 and a.y0 < b.y1 and b.y0 < a.y1:
                    out[i] = Roi(min(a.x0, b.x0), min(a.y0, b.y0), max(a.x1, b.x1), max(a.y1, b.y1))
                    del out[j]
                    merged = True
                    break
            if merged:
                break
    return out


class RoiTracker:
    """Wraps one :class:`MarkerDetector` with ROI-first search (state: the previous frame's detections).

    Each predicted marker gets its own ROI (overlapping ROIs are merged), so a
    dock whose markers are far apart costs a few small crops, not their
    bounding box.
    """

    def __init__(
        self, detector: MarkerDetector, *, margin_frac: float = 0.5, min_margin_px: float = 16.0
    ) -> None:
        self.detector = detector
        self.margin_frac = margin_frac
        self.min_margin_px = min_margin_px
        self._last: tuple[Detection, ...] = ()

    def reset(self) -> None:
        self._last = ()

    def detect(
        self,
        gray: GrayImage,
        *,
        predicted: Sequence[tuple[int, F64]] | None = None,
        wanted_ids: Collection[int] | None = None,
    ) -> TrackResult:
        """Detect in the predicted ROIs, falling back to the full frame.

        ``predicted``: ``(marker id, corner pixels (4, 2))`` of the markers
        expected in this frame (default: the previous frame's detections).
        ``wanted_ids``: ids that must be found in the ROIs for the search to
        succeed (default: the ids detected in the previous frame).
        """
        h, w = gray.shape[:2]
        if predicted is None:
            predicted = [(d.marker_id, d.corners_px) for d in self._last]
        want = set(wanted_ids) if wanted_ids is not None else {d.marker_id for d in self._last}
        rois = [
            r
            for _, c in predicted
            if (
                r := roi_around(
                    c, width=w, height=h, margin_frac=self.margin_frac, min_margin_px=self.min_margin_px
                )
            )
            is not None
        ]
        rois = _merge(rois)
        if rois and want:
            found: dict[int, Detection] = {}
            for r in rois:
                for d in self.detector.detect(gray, r):
                    found.setdefault(d.marker_id, d)
            if want <= set(found):
                dets = tuple(found.values())
                self._last = dets
                return TrackResult(dets, rois[0] if len(rois) == 1 else _bounding(rois), False)
        dets = self.detector.detect(gray)
        self._last = dets
        return TrackResult(dets, _bounding(rois) if rois else None, True)


def _bounding(rois: Sequence[Roi]) -> Roi:
    return Roi(
        min(r.x0 for r in rois), min(r.y0 for r in rois), max(r.x1 for r in rois), max(r.y1 for r in rois)
    )
