"""``dock_perception``: ArUco detection and the filtered dock contact, placed through TF."""

from __future__ import annotations

from amrdock.geometry.se2 import SE2
from amrdock.messages import (
    ArucoMarkers,
    CameraInfo,
    Image,
    PoseArray,
    PoseWithCovarianceStamped,
    String,
    TFMessage,
)
from amrdock.perception.detector import Detection
from amrdock.perception.dock_pose import DockPoseEstimate
from amrdock.perception.docks import DockTypeEntry
from amrdock.perception.node import DockPerceptionNode
from amrdock.perception.pipeline import PipelineParams
from amrdock.stack.node import NodeSpec, Outputs, Port, StampGate
from amrdock.stack.tf import TfError, TransformLookup

__all__ = ["RESET_TOPIC", "DockPerceptionStackNode"]

RESET_TOPIC = "/dock_perception/reset"  # std_msgs/String (data: why); the dock filter starts afresh


class DockPerceptionStackNode:
    """The thesis's ros2_aruco + docking_node for one dock type.

    Inputs: ``/camera/image_raw`` (Image), ``/camera/camera_info`` (CameraInfo) and
    ``/tf`` (to learn when the base pose at an image's stamp is known). Each image
    waits (tf2 ``MessageFilter`` style, at most ``timeout_s``) until TF can give
    ``base_footprint`` in ``fixed_frame`` at its stamp by interpolation, so a moving
    robot's image is never paired with the wrong pose. Outputs: ``/aruco_markers``
    and ``/aruco_poses`` (optical frame), ``/dock_poses`` and ``/dock_pose`` (filtered
    contact in ``fixed_frame``). A message on ``/dock_perception/reset`` (``RESET_TOPIC``; the
    docking server sends one when its behaviour enters INITIAL_PERCEPTION) makes the dock pose
    filter and the ROI tracker start afresh, so far-away estimates of a long approach do not
    linger in the final docking.
    """

    def __init__(
        self,
        dock_type: DockTypeEntry,
        tf: TransformLookup,
        params: PipelineParams | None = None,
        *,
        fixed_frame: str = "odom",
        base_frame: str = "base_footprint",
        timeout_s: float = 0.2,
        name: str = "dock_perception",
    ) -> None:
        self.dock_type, self.tf, self.params = dock_type, tf, params
        self.fixed_frame, self.base_frame = fixed_frame, base_frame
        self.spec = NodeSpec(
            name,
            inputs=(
                Port("/camera/image_raw", Image),
                Port("/camera/camera_info", CameraInfo),
                Port("/tf", TFMessage),
                Port(RESET_TOPIC, String),
            ),
            outputs=(
                Port("/aruco_markers", ArucoMarkers),
                Port("/aruco_poses", PoseArray),
                Port("/dock_poses", PoseArray),
                Port("/dock_pose", PoseWithCovarianceStamped),
            ),
        )
        self._gate: StampGate[Image] = StampGate(timeout_ns=round(timeout_s * 1e9), depth=3)
        self._info: CameraInfo | None = None
        self._node: DockPerceptionNode | None = None
        self.last: DockPoseEstimate | None = None
        self.last_detections: tuple[int, tuple[Detection, ...]] | None = None  # (image stamp ns, markers)
        self.images = 0
        self.resets = 0  # filter resets asked for on RESET_TOPIC

    def _place(self, stamp_ns: int, _image: Image) -> SE2 | None:
        try:
            return self.tf.lookup_se2(self.fixed_frame, self.base_frame, stamp_ns)
        except TfError:
            return None

    def on_message(self, topic: str, msg: object, now_ns: int) -> Outputs:
        if topic == RESET_TOPIC and isinstance(msg, String):
            self.reset()
            return []
        if isinstance(msg, CameraInfo):
            self._info = msg
            return []
        if isinstance(msg, Image):
            if self._info is None:
                return []
            self._gate.push(msg.header.stamp.to_ns(), msg)
        if not len(self._gate):
            return []
        out: Outputs = []
        for image, base in self._gate.release(now_ns, self._place):
            assert isinstance(base, SE2)
            out += self._process(image, base)
        return out

    @property
    def camera_info(self) -> CameraInfo | None:
        """The last ``CameraInfo`` received (``None`` before the first)."""
        return self._info

    def reset(self) -> None:
        """Start the dock pose filter afresh (images already queued are processed by the new one)."""
        self.resets += 1
        self.last = None
        if self._node is not None:
            self._node.reset()

    def _process(self, image: Image, base_in_fixed: SE2) -> Outputs:
        assert self._info is not None
        if self._node is None:
            optical_in_base = self.tf.lookup(self.base_frame, image.header.frame_id)
            self._node = DockPerceptionNode(
                self.dock_type, optical_in_base, fixed_frame=self.fixed_frame, params=self.params
            )
        res = self._node.on_image(image, self._info, base_in_fixed)
        self.images += 1
        self.last = res.result.estimate
        self.last_detections = (image.header.stamp.to_ns(), res.result.detections)
        out: Outputs = [
            ("/aruco_markers", res.aruco_markers),
            ("/aruco_poses", res.aruco_poses),
            ("/dock_poses", res.dock_poses),
        ]
        if res.dock_pose is not None:
            out.append(("/dock_pose", res.dock_pose))
        return out

    def on_tick(self, now_ns: int) -> Outputs:
        return []
