"""Nodes: core algorithms wrapped as scheduler components on the bus.

A node subscribes to its inputs, keeps only the latest of each, and computes
at its own rate in sim time. The algorithms themselves stay pure (``scan``,
``localization`` ...); this module only moves messages.
"""

from __future__ import annotations

import enum
from collections.abc import Sequence

from amrdock.description.robot import RobotDescription
from amrdock.geometry.se2 import SE2
from amrdock.localization import (
    EkfParams,
    Localizer,
    Observation,
    OdomEkf,
    PoseEstimate,
    beams_from_cloud,
    beams_from_scan,
    pose_message,
    transform_message,
)
from amrdock.messages import (
    ArucoMarkers,
    CameraInfo,
    DiagnosticArray,
    DiagnosticStatus,
    Header,
    Image,
    Imu,
    LaserScan,
    Odometry,
    PointCloud2,
    PoseArray,
    PoseWithCovarianceStamped,
    TFMessage,
    Time,
)
from amrdock.perception.dock_pose import DockPoseEstimate
from amrdock.perception.docks import DockTypeEntry
from amrdock.perception.node import DockPerceptionNode
from amrdock.runtime.bus import Bus
from amrdock.scan.merge import MergedScan, MergerParams, ScanMerger

__all__ = [
    "DockPerceptionBusNode",
    "EkfNode",
    "LocalizerNode",
    "ObservationSource",
    "ScanMergerNode",
    "feed_ekf",
]


class ScanMergerNode:
    """Publishes ``/cloud`` (PointCloud2) and ``/scan`` (virtual LaserScan) from the
    robot's lidars, plus ``/diagnostics`` when the set of usable lidars changes.

    With ``params.deskew`` the base twist from ``odom_topic`` is used to undo
    the motion during each sweep.
    """

    def __init__(
        self,
        bus: Bus,
        robot: RobotDescription,
        params: MergerParams | None = None,
        *,
        lidar_topics: Sequence[str] | None = None,
        odom_topic: str = "/wheel/odom",
        rate_hz: float = 25.0,
    ) -> None:
        self.name = "scan_merger"
        self.bus = bus
        self.params = params or MergerParams()
        mounts = {lidar.name: lidar.mount for lidar in robot.lidars}
        self.merger = ScanMerger(self.params, mounts, footprint=robot.footprint())
        self.period_ns = round(1e9 / rate_hz)
        self._latest: dict[str, LaserScan] = {}
        self._twist: tuple[float, float, float] | None = None
        self._last_level: int | None = None
        self.last: MergedScan | None = None
        topics = lidar_topics or [f"/{lidar.name}/scan" for lidar in robot.lidars]
        for topic in topics:
            bus.subscribe(topic, self._on_scan)
        bus.subscribe(odom_topic, self._on_odom)
        bus.advertise("/cloud", PointCloud2)
        bus.advertise("/scan", LaserScan)
        bus.advertise("/diagnostics", DiagnosticArray)

    def _on_scan(self, msg: object) -> None:
        assert isinstance(msg, LaserScan)
        self._latest[msg.header.frame_id] = msg

    def _on_odom(self, msg: object) -> None:
        assert isinstance(msg, Odometry)
        t = msg.twist.twist
        self._twist = (t.linear.x, t.linear.y, t.angular.z)

    def tick(self, now_ns: int) -> None:
        now_s = now_ns * 1e-9
        motion = self._twist if self.params.deskew else None
        merged = self.merger.merge(list(self._latest.values()), now_s=now_s, motion=motion)
        self.last = merged
        self.bus.publish("/cloud", merged.cloud)
        self.bus.publish("/scan", merged.scan)
        level = merged.diagnostics.level
        if level != self._last_level:
            self._last_level = level
            self.bus.publish(
                "/diagnostics", DiagnosticArray(Header(Time.from_ns(now_ns), ""), (merged.diagnostics,))
            )


def feed_ekf(bus: Bus, ekf: OdomEkf, params: EkfParams) -> None:
    """Subscribe ``ekf`` to its two inputs on ``bus``: ``params.odom0`` (Odometry, wheel
    twist) and ``params.imu0`` (Imu, yaw rate)."""

    def on_odom(msg: object) -> None:
        assert isinstance(msg, Odometry)
        ekf.update_odometry(msg)

    def on_imu(msg: object) -> None:
        assert isinstance(msg, Imu)
        ekf.update_imu(msg)

    bus.subscribe(params.odom0, on_odom)
    bus.subscribe(params.imu0, on_imu)


class EkfNode:
    """robot_localization-style ``ekf_filter_node``: fuses ``/wheel/odom`` and ``/imu/data``;
    publishes ``/odom`` (Odometry) and ``/tf`` (``odom -> base_footprint``) at
    ``params.frequency``, and ``/diagnostics`` when the set of timed-out sensors changes."""

    def __init__(self, bus: Bus, params: EkfParams | None = None, *, start_s: float = 0.0) -> None:
        self.name = "ekf_filter_node"
        self.bus = bus
        self.params = params or EkfParams()
        self.ekf = OdomEkf(self.params, start_s=start_s)
        self.period_ns = round(1e9 / self.params.frequency)
        self._timed_out: tuple[str, ...] = ()
        feed_ekf(bus, self.ekf, self.params)
        bus.advertise("/odom", Odometry)
        bus.advertise("/tf", TFMessage)
        bus.advertise("/diagnostics", DiagnosticArray)

    def tick(self, now_ns: int) -> None:
        now_s = now_ns * 1e-9
        self.ekf.predict(now_s)
        self.bus.publish("/odom", self.ekf.odometry_message())
        if self.params.publish_tf:
            self.bus.publish("/tf", TFMessage((self.ekf.transform_message(),)))
        late = self.ekf.timed_out(now_s)
        if late != self._timed_out:
            self._timed_out = late
            status = DiagnosticStatus(
                level=1 if late else 0,
                name=self.name,
                message=f"sensor timeout: {', '.join(late)}" if late else "all sensors fresh",
            )
            self.bus.publish("/diagnostics", DiagnosticArray(Header(Time.from_ns(now_ns), ""), (status,)))


class ObservationSource(enum.Enum):
    """What a localizer node feeds its localizer (the thesis's variants A, B, C)."""

    SCAN = "scan"  # the merged virtual LaserScan /scan
    CLOUD = "cloud"  # the merged PointCloud2 /cloud
    BOTH = "both"  # both in one update


class LocalizerNode:
    """Runs a :class:`~amrdock.localization.Localizer` on the merged scan and/or cloud
    (frames ``base_footprint``) with the EKF's odometry; publishes ``/amcl_pose``
    (PoseWithCovarianceStamped in ``map``) after each filter update and ``/tf``
    (``map -> odom``) at every observation, as nav2 does."""

    def __init__(
        self,
        bus: Bus,
        localizer: Localizer,
        ekf: OdomEkf,
        *,
        source: ObservationSource = ObservationSource.CLOUD,
        range_min_m: float = 0.05,
        range_max_m: float = 30.0,
        transform_tolerance_s: float = 0.1,
    ) -> None:
        self.name = f"localizer_{localizer.name}"
        self.bus, self.localizer, self.ekf, self.source = bus, localizer, ekf, source
        self.range_min_m, self.range_max_m = range_min_m, range_max_m
        self.tolerance_s = transform_tolerance_s
        self.last: PoseEstimate | None = None
        self.updates = 0
        self._scan: LaserScan | None = None
        bus.advertise("/amcl_pose", PoseWithCovarianceStamped)
        bus.advertise("/tf", TFMessage)
        if source is ObservationSource.SCAN:
            bus.subscribe("/scan", self._on_scan)
        else:
            if source is ObservationSource.BOTH:
                bus.subscribe("/scan", self._keep_scan)
            bus.subscribe("/cloud", self._on_cloud)

    def set_initial_pose(self, pose: SE2) -> None:
        """``initialpose``: ``base_footprint`` in ``map``."""
        self.localizer.set_initial_pose(pose)

    def _keep_scan(self, msg: object) -> None:
        assert isinstance(msg, LaserScan)
        self._scan = msg

    def _on_scan(self, msg: object) -> None:
        assert isinstance(msg, LaserScan)
        t = msg.header.stamp.to_s()
        self._update(Observation(t, (beams_from_scan(msg),)), t)

    def _on_cloud(self, msg: object) -> None:
        assert isinstance(msg, PointCloud2)
        t = msg.header.stamp.to_s()
        cloud = beams_from_cloud(msg, range_min=self.range_min_m, range_max=self.range_max_m)
        beams = (cloud,) if self._scan is None else (beams_from_scan(self._scan), cloud)
        self._update(Observation(t, beams), t)

    def _update(self, obs: Observation, stamp_s: float) -> None:
        est = self.localizer.update(obs, self.ekf.pose_at(stamp_s))
        if est is not None:
            self.last = est
            self.updates += 1
            self.bus.publish("/amcl_pose", pose_message(est))
        current = self.localizer.last_estimate
        if current is not None:
            tf = transform_message(current, tolerance_s=self.tolerance_s)
            self.bus.publish("/tf", TFMessage((tf,)))


class DockPerceptionBusNode:
    """The thesis's ros2_aruco + docking_node on the bus: ``/camera/image_raw`` and
    ``/camera/camera_info`` in; ``/aruco_markers`` and ``/aruco_poses`` (optical frame),
    ``/dock_poses`` and ``/dock_pose`` (filtered contact in ``odom``) out. The base pose
    in ``odom`` at each image stamp comes from the EKF."""

    def __init__(self, bus: Bus, dock_type: DockTypeEntry, robot: RobotDescription, ekf: OdomEkf) -> None:
        self.bus, self.ekf = bus, ekf
        self.node = DockPerceptionNode(dock_type, robot.camera.optical_in_base, fixed_frame="odom")
        self._info: CameraInfo | None = None
        self.last: DockPoseEstimate | None = None
        for topic, t in (
            ("/aruco_markers", ArucoMarkers),
            ("/aruco_poses", PoseArray),
            ("/dock_poses", PoseArray),
        ):
            bus.advertise(topic, t)
        bus.advertise("/dock_pose", PoseWithCovarianceStamped)
        bus.subscribe("/camera/camera_info", self._on_info)
        bus.subscribe("/camera/image_raw", self._on_image)

    def _on_info(self, msg: object) -> None:
        assert isinstance(msg, CameraInfo)
        self._info = msg

    def _on_image(self, msg: object) -> None:
        assert isinstance(msg, Image)
        if self._info is None:
            return
        out = self.node.on_image(msg, self._info, self.ekf.pose_at(msg.header.stamp.to_s()))
        self.last = out.result.estimate
        self.bus.publish("/aruco_markers", out.aruco_markers)
        self.bus.publish("/aruco_poses", out.aruco_poses)
        self.bus.publish("/dock_poses", out.dock_poses)
        if out.dock_pose is not None:
            self.bus.publish("/dock_pose", out.dock_pose)
