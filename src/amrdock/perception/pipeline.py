"""Image in, marker poses and dock pose out: amrdock's pipeline and the ros2_aruco baseline.

Both implement :class:`DockPerception` (``process(image, now_s=, base_in_fixed=)``)
so benchmarks and nodes can swap them; :class:`~amrdock.perception.node.DockPerceptionNode`
(:mod:`amrdock.perception.node`) turns a :class:`FrameResult` into the ROS 2 messages.

* :class:`MarkerDockPipeline` (``amrdock``): ROI-tracked detection with the
  configured detector (default ``opencv_edge``), joint planar fit of all the
  dock's markers, flip-resolving hypotheses and the Kalman filter of
  :mod:`amrdock.perception.dock_pose`.
* :class:`Ros2ArucoBaseline` (``ros2_aruco_baseline``): what the thesis ran,
  ros2_aruco + docking_node: every frame on its own, full-frame detection
  without corner refinement, ``SOLVEPNP_ITERATIVE`` per marker (one solution,
  no flip handling), the contact from the first of the dock's markers that is
  seen through its marker-to-contact transform, no filter.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from amrdock.geometry.se2 import SE2
from amrdock.geometry.se3 import SE3
from amrdock.perception.camera import PinholeCamera
from amrdock.perception.detector import (
    Detection,
    DetectorFactory,
    MarkerDetector,
    for_camera,
    make_detector,
    to_gray,
)
from amrdock.perception.dock_pose import DockPoseEstimate, DockPoseEstimator, DockPoseParams
from amrdock.perception.docks import DockTypeEntry
from amrdock.perception.pose import pnp_iterative, se2_of
from amrdock.perception.tracking import RoiTracker

__all__ = ["DockPerception", "FrameResult", "MarkerDockPipeline", "PipelineParams", "Ros2ArucoBaseline"]


@dataclass(frozen=True, slots=True)
class FrameResult:
    """Everything one image gave.

    ``marker_poses``: marker id -> marker pose in the camera optical frame
    (for amrdock the markers of the joint fit, for the baseline each marker
    on its own); ``estimate``: the dock contact (``None`` if no dock pose);
    ``full_frame``: whether the whole image was searched (``False`` when the
    ROI search succeeded).
    """

    stamp_s: float
    detections: tuple[Detection, ...]
    marker_poses: Mapping[int, SE3]
    estimate: DockPoseEstimate | None
    full_frame: bool


class DockPerception(Protocol):
    """One dock's perception: image (and the base pose at its stamp) in, :class:`FrameResult` out."""

    def process(self, image: NDArray[np.uint8], *, now_s: float, base_in_fixed: SE2) -> FrameResult: ...

    def reset(self) -> None: ...


@dataclass(frozen=True, slots=True, kw_only=True)
class PipelineParams:
    """``detector``: a registered detector name; ``tracking``: ROI-first search."""

    detector: str = "opencv_edge"
    tracking: bool = True
    roi_margin_frac: float = 0.5
    dock: DockPoseParams = field(default_factory=DockPoseParams)


class MarkerDockPipeline:
    """amrdock's marker pipeline for one dock type (one detector per dictionary it uses)."""

    def __init__(
        self,
        dock_type: DockTypeEntry,
        camera: PinholeCamera,
        optical_in_base: SE3,
        params: PipelineParams | None = None,
        *,
        registry: Mapping[str, DetectorFactory] | None = None,
    ) -> None:
        self.params = params or PipelineParams()
        self.dock_type = dock_type
        self.rig = dock_type.rig()
        self.camera = camera
        self.optical_in_base = optical_in_base
        dictionaries = sorted({m.dictionary for m in dock_type.markers})
        self.detectors: dict[str, MarkerDetector] = {
            d: for_camera(make_detector(self.params.detector, d, registry=registry), camera)
            for d in dictionaries
        }
        self.trackers = {
            d: RoiTracker(det, margin_frac=self.params.roi_margin_frac) for d, det in self.detectors.items()
        }
        self.estimator = DockPoseEstimator(self.rig, camera, optical_in_base, self.params.dock)
        self._dictionary_of = {m.marker_id: m.dictionary for m in self.rig.markers}

    def reset(self) -> None:
        self.estimator.reset()
        for t in self.trackers.values():
            t.reset()

    def process(self, image: NDArray[np.uint8], *, now_s: float, base_in_fixed: SE2) -> FrameResult:
        """``image`` ``(H, W, 3)`` RGB or ``(H, W)`` grey; ``base_in_fixed`` at the image stamp."""
        gray = to_gray(image)
        dets: list[Detection] = []
        full = False
        pred = self.estimator.predicted_corners(base_in_fixed) if self.params.tracking else None
        for dictionary, tracker in self.trackers.items():
            if not self.params.tracking:
                dets.extend(tracker.detector.detect(gray))
                full = True
                continue
            if pred is not None:
                mine = [(i, c) for i, c in pred if self._dictionary_of.get(i) == dictionary]
                res = tracker.detect(gray, predicted=mine, wanted_ids=[i for i, _ in mine])
            else:
                res = tracker.detect(gray)
            dets.extend(res.detections)
            full = full or res.full_frame
        est = self.estimator.update(dets, now_s=now_s, base_in_fixed=base_in_fixed)
        poses: dict[int, SE3] = {}
        m = est.measurement if est is not None else None
        if m is not None:
            seen = {(d.dictionary, d.marker_id) for d in dets}
            for mk in self.rig.markers:
                if (mk.dictionary, mk.marker_id) in seen:
                    poses[mk.marker_id] = m.rig_in_camera * mk.in_rig
        return FrameResult(now_s, tuple(dets), poses, est, full)


class Ros2ArucoBaseline:
    """The thesis's ros2_aruco + docking_node, per frame (see the module docstring)."""

    def __init__(self, dock_type: DockTypeEntry, camera: PinholeCamera, optical_in_base: SE3) -> None:
        self.dock_type = dock_type
        self.camera = camera
        self.optical_in_base = optical_in_base
        self.detectors = {
            d: make_detector("ros2_aruco_baseline", d)
            for d in sorted({m.dictionary for m in dock_type.markers})
        }

    def reset(self) -> None:
        """Stateless."""

    def process(self, image: NDArray[np.uint8], *, now_s: float, base_in_fixed: SE2) -> FrameResult:
        gray = to_gray(image)
        dets = [d for det in self.detectors.values() for d in det.detect(gray)]
        poses: dict[int, SE3] = {}
        contact: SE3 | None = None
        for mk in self.dock_type.markers:
            found = [d for d in dets if d.marker_id == mk.id and d.dictionary == mk.dictionary]
            if not found:
                continue
            cand = pnp_iterative(found[0].corners_px, mk.size_m, self.camera)
            if cand is None:
                continue
            poses[mk.id] = cand.marker_in_camera
            if contact is None:
                contact = cand.marker_in_camera * mk.contact_in_marker
        est = None
        if contact is not None:
            in_base = se2_of(self.optical_in_base * contact)
            est = DockPoseEstimate(
                stamp_s=now_s,
                contact_in_fixed=base_in_fixed * in_base,
                covariance=np.zeros((3, 3)),
                contact_in_base=in_base,
                contact_in_camera=contact,
                measurement=None,
                ambiguous=False,
                hypotheses=1,
                age_s=0.0,
            )
        return FrameResult(now_s, tuple(dets), poses, est, True)
