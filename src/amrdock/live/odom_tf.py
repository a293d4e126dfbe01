"""``odom -> base_footprint`` on ``/tf`` for the live view of a bare simulator.

Without a stack nothing on the bus publishes ``/tf`` (``amrdock ros sim`` makes that transform
for ROS only, from wheel odometry), so a 3D view could not place the robot in ``odom``.
:class:`OdomTf` turns each ``/wheel/odom`` into the same ``tf2_msgs/TFMessage`` for the viewer
(``log``), only when ``wanted()``.
"""

from __future__ import annotations

from collections.abc import Callable

from amrdock.messages import Odometry, TFMessage, Transform, TransformStamped, Vector3
from amrdock.runtime.bus import Bus

__all__ = ["OdomTf", "odom_transform"]


def odom_transform(odom: Odometry) -> TFMessage:
    """``header.frame_id -> child_frame_id`` of ``odom`` (its pose) as one transform, same stamp."""
    p = odom.pose.pose
    t = Transform(Vector3(p.position.x, p.position.y, p.position.z), p.orientation)
    return TFMessage((TransformStamped(odom.header, odom.child_frame_id, t),))


class OdomTf:
    """Feeds ``log(TFMessage, now_ns)`` from ``odom_topic`` while ``wanted()``."""

    def __init__(
        self,
        bus: Bus,
        log: Callable[[object, int], None],
        wanted: Callable[[], bool],
        *,
        odom_topic: str = "/wheel/odom",
    ) -> None:
        self.bus, self._log, self._wanted = bus, log, wanted
        bus.subscribe(odom_topic, self._on_odom)

    def _on_odom(self, msg: object) -> None:
        assert isinstance(msg, Odometry)
        if self._wanted():
            self._log(odom_transform(msg), self.bus.now_ns)
