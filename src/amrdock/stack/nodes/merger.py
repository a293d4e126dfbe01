"""``scan_merger``: the robot's lidars into ``/cloud`` and ``/scan`` (ros2_laser_scan_merger's role)."""

from __future__ import annotations

from collections.abc import Sequence

from amrdock.description.robot import RobotDescription
from amrdock.geometry.se3 import quat_from_yaw
from amrdock.messages import (
    DiagnosticArray,
    Header,
    LaserScan,
    Odometry,
    PointCloud2,
    Quaternion,
    TFMessage,
    Time,
    Transform,
    TransformStamped,
    Vector3,
)
from amrdock.scan.merge import MergedScan, MergerParams, ScanMerger
from amrdock.stack.node import NodeSpec, Outputs, Port

__all__ = ["ScanMergerNode"]

BASE_FRAME = "base_footprint"


class ScanMergerNode:
    """Merges the latest scan of every lidar at ``rate_hz``.

    Inputs: ``/<lidar>/scan`` (LaserScan, lidar frames) and ``odom_topic``
    (Odometry: the base twist used to deskew each sweep when ``params.deskew``).
    Outputs: ``/cloud`` (PointCloud2) and ``/scan`` (virtual LaserScan), both in
    ``params.frame_id``; ``/diagnostics`` when the set of usable lidars changes;
    ``/tf_static`` ``base_footprint -> params.frame_id`` once, when the virtual
    frame is not the base (so that consumers place the cloud through TF).
    """

    def __init__(
        self,
        robot: RobotDescription,
        params: MergerParams,
        *,
        rate_hz: float = 25.0,
        phase_s: float = 0.02,
        odom_topic: str = "/odom",
        lidar_topics: Sequence[str] | None = None,
        name: str = "scan_merger",
    ) -> None:
        self.params = params
        mounts = {lidar.name: lidar.mount for lidar in robot.lidars}
        self.merger = ScanMerger(params, mounts, footprint=robot.footprint())
        topics = tuple(lidar_topics or [f"/{lidar.name}/scan" for lidar in robot.lidars])
        self._odom_topic = odom_topic
        self.spec = NodeSpec(
            name,
            inputs=(*(Port(t, LaserScan) for t in topics), Port(odom_topic, Odometry)),
            outputs=(
                Port("/cloud", PointCloud2),
                Port("/scan", LaserScan),
                Port("/diagnostics", DiagnosticArray),
                Port("/tf_static", TFMessage, latched=True),
            ),
            period_ns=round(1e9 / rate_hz),
            phase_ns=round(phase_s * 1e9),
        )
        self._latest: dict[str, LaserScan] = {}
        self._twist: tuple[float, float, float] | None = None
        self._last_level: int | None = None
        self._static_sent = params.frame_id == BASE_FRAME
        self.last: MergedScan | None = None

    def on_message(self, topic: str, msg: object, now_ns: int) -> Outputs:
        if isinstance(msg, LaserScan):
            self._latest[msg.header.frame_id] = msg
        elif isinstance(msg, Odometry):
            t = msg.twist.twist
            self._twist = (t.linear.x, t.linear.y, t.angular.z)
        return []

    def _virtual_frame(self, now_ns: int) -> TransformStamped:
        p = self.params
        q = Quaternion.from_array(quat_from_yaw(p.virtual_yaw_rad))
        return TransformStamped(
            Header(Time.from_ns(now_ns), BASE_FRAME),
            p.frame_id,
            Transform(Vector3(p.virtual_x_m, p.virtual_y_m, 0.0), q),
        )

    def on_tick(self, now_ns: int) -> Outputs:
        out: Outputs = []
        if not self._static_sent:
            out.append(("/tf_static", TFMessage((self._virtual_frame(now_ns),))))
            self._static_sent = True
        motion = self._twist if self.params.deskew else None
        merged = self.merger.merge(list(self._latest.values()), now_s=now_ns * 1e-9, motion=motion)
        self.last = merged
        # the scan first: a node that takes both (a localizer fed both) pairs them on the cloud
        out += [("/scan", merged.scan), ("/cloud", merged.cloud)]
        level = merged.diagnostics.level
        if level != self._last_level:
            self._last_level = level
            diag = DiagnosticArray(Header(Time.from_ns(now_ns), ""), (merged.diagnostics,))
            out.append(("/diagnostics", diag))
        return out
