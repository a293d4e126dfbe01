"""The perception nodes' message side: ros2_aruco's outputs and the thesis's ``dock_poses``.

:class:`DockPerceptionNode` is a pure adapter (no middleware): give it an
``Image`` and the ``CameraInfo`` of the same camera plus ``base_footprint``
in the fixed frame at the image stamp, and it returns the messages that the
ros2_aruco node and the thesis's docking_node published:

* ``aruco_markers`` (``ros2_aruco_interfaces/ArucoMarkers``: header,
  marker_ids, poses) and ``aruco_poses`` (``PoseArray``), in the camera
  optical frame (``header.frame_id`` of the image);
* ``dock_poses`` (``PoseArray`` of the filtered dock contact, in the fixed
  frame) and ``dock_pose`` (``PoseWithCovarianceStamped``, fixed frame, the
  planar covariance on x, y, yaw; z, roll and pitch are fixed by the floor
  and get a tiny variance).

Only markers of the dock type are published (their sizes are known).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from amrdock.geometry.se2 import SE2
from amrdock.geometry.se3 import SE3
from amrdock.messages import (
    ArucoMarkers,
    CameraInfo,
    Header,
    Image,
    PoseArray,
    PoseWithCovariance,
    PoseWithCovarianceStamped,
    pose_from_se2,
    pose_from_se3,
)
from amrdock.perception.camera import PinholeCamera
from amrdock.perception.dock_pose import DockPoseEstimate
from amrdock.perception.docks import DockTypeEntry
from amrdock.perception.pipeline import DockPerception, FrameResult, MarkerDockPipeline, PipelineParams

__all__ = [
    "DockPerceptionNode",
    "NodeOutput",
    "aruco_markers_msg",
    "dock_pose_msg",
    "dock_poses_msg",
    "pose_array_msg",
]

FIXED_VARIANCE = 1e-9  # z, roll, pitch of a floor-constrained pose (m^2, rad^2)


def aruco_markers_msg(header: Header, marker_poses: Mapping[int, SE3]) -> ArucoMarkers:
    """``ArucoMarkers`` (ids ascending) with poses in ``header.frame_id`` (the optical frame)."""
    ids = sorted(marker_poses)
    return ArucoMarkers(header, tuple(ids), tuple(pose_from_se3(marker_poses[i]) for i in ids))


def pose_array_msg(header: Header, marker_poses: Mapping[int, SE3]) -> PoseArray:
    ids = sorted(marker_poses)
    return PoseArray(header, tuple(pose_from_se3(marker_poses[i]) for i in ids))


def dock_poses_msg(header: Header, estimates: tuple[DockPoseEstimate, ...]) -> PoseArray:
    """``dock_poses``: the filtered contact poses in the fixed frame ``header.frame_id``."""
    return PoseArray(header, tuple(pose_from_se2(e.contact_in_fixed) for e in estimates))


def dock_pose_msg(header: Header, estimate: DockPoseEstimate) -> PoseWithCovarianceStamped:
    """The filtered contact in the fixed frame with its covariance (row-major 6x6 over
    x, y, z, rot x, rot y, rot z)."""
    cov = np.zeros((6, 6))
    idx = np.array([0, 1, 5])
    cov[np.ix_(idx, idx)] = estimate.covariance
    cov[2, 2] = cov[3, 3] = cov[4, 4] = FIXED_VARIANCE
    return PoseWithCovarianceStamped(
        header, PoseWithCovariance(pose_from_se2(estimate.contact_in_fixed), cov.reshape(-1))
    )


@dataclass(frozen=True, slots=True)
class NodeOutput:
    """The messages of one image (``dock_pose`` is ``None`` without a dock estimate)."""

    aruco_markers: ArucoMarkers
    aruco_poses: PoseArray
    dock_poses: PoseArray
    dock_pose: PoseWithCovarianceStamped | None
    result: FrameResult


class DockPerceptionNode:
    """Marker detection + dock pose for one dock, as messages (``fixed_frame``: odom or map)."""

    def __init__(
        self,
        dock_type: DockTypeEntry,
        optical_in_base: SE3,
        *,
        fixed_frame: str = "odom",
        params: PipelineParams | None = None,
        method: DockPerception | None = None,
    ) -> None:
        self.dock_type = dock_type
        self.optical_in_base = optical_in_base
        self.fixed_frame = fixed_frame
        self.params = params
        self._method = method
        self._given = method is not None  # a caller's method is used as is
        self._camera: PinholeCamera | None = None

    def reset(self) -> None:
        """Forget the dock: the pose filter's hypotheses and the ROI tracker's last detections
        (the next image starts from the full frame and a fresh filter)."""
        if self._method is not None:
            self._method.reset()

    def on_image(self, image: Image, info: CameraInfo, base_in_fixed: SE2) -> NodeOutput:
        """Process one image; ``base_in_fixed`` is ``base_footprint`` in the fixed frame at its stamp."""
        cam = PinholeCamera.from_camera_info(info)
        same = (
            self._camera is not None
            and np.array_equal(cam.k, self._camera.k)
            and np.array_equal(cam.d, self._camera.d)
        )
        if self._method is None or not (self._given or same):
            self._camera = cam
            self._method = MarkerDockPipeline(self.dock_type, cam, self.optical_in_base, self.params)
        now_s = image.header.stamp.to_s()
        res = self._method.process(image.data, now_s=now_s, base_in_fixed=base_in_fixed)
        cam_header = Header(image.header.stamp, image.header.frame_id)
        fixed_header = Header(image.header.stamp, self.fixed_frame)
        est = res.estimate
        return NodeOutput(
            aruco_markers=aruco_markers_msg(cam_header, res.marker_poses),
            aruco_poses=pose_array_msg(cam_header, res.marker_poses),
            dock_poses=dock_poses_msg(fixed_header, (est,) if est is not None else ()),
            dock_pose=dock_pose_msg(fixed_header, est) if est is not None else None,
            result=res,
        )
