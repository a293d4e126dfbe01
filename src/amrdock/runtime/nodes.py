"""Nodes: core algorithms wrapped as scheduler components on the bus.

A node subscribes to its inputs, keeps only the latest of each, and computes
at its own rate in sim time. The algorithms themselves stay pure (``scan``,
``localization`` ...); this module only moves messages.
"""

from __future__ import annotations

from collections.abc import Sequence

from amrdock.description.robot import RobotDescription
from amrdock.messages import (
    DiagnosticArray,
    Header,
    LaserScan,
    Odometry,
    PointCloud2,
    Time,
)
from amrdock.runtime.bus import Bus
from amrdock.scan.merge import MergedScan, MergerParams, ScanMerger

__all__ = ["ScanMergerNode"]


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
