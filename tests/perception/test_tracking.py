"""ROI-first search: small crops where the markers are predicted, full frame only on failure."""

from __future__ import annotations

import numpy as np

from amrdock.eval.corner_study import CornerFrame
from amrdock.perception import Roi, RoiTracker, make_detector
from amrdock.perception.tracking import roi_around


class _Counting:
    """A real detector that records the ROIs it was asked to search."""

    def __init__(self) -> None:
        self.inner = make_detector("opencv_edge", "DICT_5X5_250")
        self.calls: list[Roi | None] = []

    @property
    def name(self) -> str:
        return "counting"

    @property
    def dictionary(self) -> str:
        return self.inner.dictionary

    def detect(self, gray, roi=None):  # type: ignore[no-untyped-def]
        self.calls.append(roi)
        return self.inner.detect(gray, roi)


def test_roi_around_grows_with_the_marker_and_clips_to_the_image() -> None:
    pts = np.array([[100.0, 100.0], [140.0, 100.0], [140.0, 140.0], [100.0, 140.0]])
    r = roi_around(pts, width=640, height=480, margin_frac=0.5, min_margin_px=16)
    assert r == Roi(80, 80, 161, 161)
    small = roi_around(pts * 0.1 + 5, width=640, height=480)
    assert small is not None and small.x0 == 0 and small.y0 == 0  # clipped, min margin 16 px
    assert roi_around(pts + 2000.0, width=640, height=480) is None
    assert roi_around(np.full((4, 2), np.nan), width=640, height=480) is None


def test_tracker_searches_the_previous_markers_then_falls_back(room_frames: list[CornerFrame]) -> None:
    det = _Counting()
    tr = RoiTracker(det)  # type: ignore[arg-type]
    a, b = room_frames[1], room_frames[2]
    first = tr.detect(a.gray)
    assert first.full_frame and {d.marker_id for d in first.detections} == {7, 8, 9}
    assert det.calls == [None]
    second = tr.detect(a.gray)  # the same view: found in the ROIs around the last detections
    assert not second.full_frame
    assert all(r is not None for r in det.calls[1:])
    rois = [r for r in det.calls[1:] if r is not None]
    assert sum(r.width * r.height for r in rois) < 0.5 * 640 * 480
    for d1, d2 in zip(
        sorted(first.detections, key=lambda d: d.marker_id),
        sorted(second.detections, key=lambda d: d.marker_id),
        strict=True,
    ):
        np.testing.assert_allclose(d1.corners_px, d2.corners_px, atol=0.02)
    # a wrong prediction (markers elsewhere) fails in the ROI and searches the full frame
    det.calls.clear()
    wrong = [(7, np.array([[600.0, 20.0], [630.0, 20.0], [630.0, 50.0], [600.0, 50.0]]))]
    third = tr.detect(b.gray, predicted=wrong, wanted_ids=[7])
    assert third.full_frame and det.calls[0] is not None and det.calls[-1] is None
    assert 7 in {d.marker_id for d in third.detections}
