"""Visualization topics for a recorded or live run: markers and a compressed camera.

:class:`RunViz` turns what is on the bus (and the safety node's state) into
``visualization_msgs/MarkerArray`` topics that RViz and Foxglove draw without
configuration, under the stack's namespace:

* ``/markers/footprint`` (latched): the robot outline, ``base_footprint``;
* ``/markers/dock`` (latched): a box on each ``dock_marker*`` frame and an arrow on
  ``dock_contact`` (frames from ``/tf_static``, so they follow the dock database);
* ``/markers/plan``: each ``/plan`` as a line strip in the plan's frame;
* ``/markers/protective_fields``: the stop (red) and slow-down (amber) zones in
  ``base_footprint`` after each merged scan, at most ``fields_period_ns`` apart.

:class:`CameraCompressor` republishes ``/camera/image_raw`` as
``/camera/image_raw/compressed`` (image_transport's name), JPEG or PNG.
"""

from __future__ import annotations

import enum
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from amrdock.messages import (
    ColorRGBA,
    CompressedImage,
    Header,
    Image,
    LaserScan,
    Marker,
    MarkerArray,
    NavPath,
    Point,
    Pose,
    TFMessage,
    Time,
    Vector3,
)
from amrdock.perception.image_codec import ImageCodec, compress_image
from amrdock.runtime.bus import Bus
from amrdock.stack.build import Stack

__all__ = ["CameraCompressor", "CameraFormat", "RunViz", "add_recording_viz", "polygon_marker"]

RED = ColorRGBA(0.9, 0.1, 0.1, 0.8)
AMBER = ColorRGBA(1.0, 0.65, 0.0, 0.6)
BLUE = ColorRGBA(0.1, 0.4, 0.9, 0.9)
GREEN = ColorRGBA(0.1, 0.8, 0.3, 0.9)
GREY = ColorRGBA(0.3, 0.3, 0.3, 0.9)


class CameraFormat(enum.Enum):
    """How the camera goes into a bag: raw rgb8 ``Image`` or a ``CompressedImage``."""

    RAW = "raw"
    JPEG = "jpeg"
    PNG = "png"


def polygon_marker(
    header: Header,
    ns: str,
    polygon: NDArray[np.float64],
    color: ColorRGBA,
    *,
    width_m: float = 0.02,
    z_m: float = 0.0,
) -> Marker:
    """A closed LINE_STRIP through ``polygon`` ``(K, 2)`` (m, in ``header.frame_id``) at height ``z_m``."""
    pts = [Point(float(x), float(y), z_m) for x, y in np.asarray(polygon, dtype=np.float64).reshape(-1, 2)]
    return Marker(
        header,
        ns,
        0,
        Marker.LINE_STRIP,
        Marker.ADD,
        scale=Vector3(width_m, 0.0, 0.0),
        color=color,
        points=(*pts, pts[0]) if pts else (),
    )


class RunViz:
    """Publishes the marker topics of the module docstring for ``stack`` on ``bus``.

    ``footprint``: the robot outline ``(K, 2)`` in ``base_footprint`` (m);
    ``marker_sizes_m``: the side of each dock marker, in the order of the ``dock_marker``,
    ``dock_marker_1``, ... frames.
    """

    def __init__(
        self,
        bus: Bus,
        stack: Stack,
        footprint: NDArray[np.float64],
        *,
        marker_sizes_m: Sequence[float] = (),
        fields_period_ns: int = 100_000_000,
    ) -> None:
        self.bus, self.stack = bus, stack
        self._marker_sizes = tuple(marker_sizes_m)
        self._fields_period_ns = fields_period_ns
        self._last_fields_ns: int | None = None
        self._dock_frames: set[str] = set()
        t = stack.topic
        self.topics = {
            "footprint": t("/markers/footprint"),
            "dock": t("/markers/dock"),
            "plan": t("/markers/plan"),
            "fields": t("/markers/protective_fields"),
        }
        bus.advertise(self.topics["footprint"], MarkerArray, latched=True)
        bus.advertise(self.topics["dock"], MarkerArray, latched=True)
        bus.advertise(self.topics["plan"], MarkerArray)
        bus.advertise(self.topics["fields"], MarkerArray)
        header = Header(Time.from_ns(bus.now_ns), "base_footprint")
        outline = polygon_marker(header, "footprint", footprint, BLUE, width_m=0.03, z_m=0.01)
        bus.publish(self.topics["footprint"], MarkerArray((outline,)), publisher="viz")
        for topic, _static in stack.tf_sources():
            if _static:
                bus.subscribe(topic, self._on_tf_static)
        if "navigation" in stack.nodes:
            bus.subscribe(t("/plan"), self._on_plan)
        if stack.safety is not None:
            bus.subscribe(t("/scan"), self._on_scan)

    def _on_tf_static(self, msg: object) -> None:
        assert isinstance(msg, TFMessage)
        new = {
            tf.child_frame_id
            for tf in msg.transforms
            if tf.child_frame_id.rsplit("/", 1)[-1].startswith(("dock_marker", "dock_contact"))
        }
        if new <= self._dock_frames:
            return
        self._dock_frames |= new
        stamp = Time.from_ns(self.bus.now_ns)
        markers: list[Marker] = []
        for i, frame in enumerate(sorted(self._dock_frames)):
            h = Header(stamp, frame)
            if frame.rsplit("/", 1)[-1] == "dock_contact":
                markers.append(
                    Marker(h, "dock_contact", i, Marker.ARROW, scale=Vector3(0.4, 0.05, 0.05), color=GREEN)
                )
                markers.append(
                    Marker(
                        h,
                        "dock_label",
                        i,
                        Marker.TEXT_VIEW_FACING,
                        pose=Pose(Point(0.0, 0.0, 0.4)),
                        scale=Vector3(0.0, 0.0, 0.15),
                        color=GREEN,
                        text=frame,
                    )
                )
            else:
                suffix = frame.rsplit("_", 1)[-1]
                k = int(suffix) if suffix.isdigit() else 0
                side = self._marker_sizes[k] if k < len(self._marker_sizes) else 0.15
                markers.append(
                    Marker(h, "dock_marker", i, Marker.CUBE, scale=Vector3(side, side, 0.005), color=GREY)
                )
        self.bus.publish(self.topics["dock"], MarkerArray(tuple(markers)), publisher="viz")

    def _on_plan(self, msg: object) -> None:
        assert isinstance(msg, NavPath)
        pts = tuple(Point(p.pose.position.x, p.pose.position.y, 0.02) for p in msg.poses)
        strip = Marker(
            msg.header,
            "plan",
            0,
            Marker.LINE_STRIP,
            Marker.ADD if pts else Marker.DELETE,
            scale=Vector3(0.04, 0.0, 0.0),
            color=GREEN,
            points=pts,
        )
        self.bus.publish(self.topics["plan"], MarkerArray((strip,)), publisher="viz")

    def _on_scan(self, msg: object) -> None:
        assert isinstance(msg, LaserScan)
        now = self.bus.now_ns
        if self._last_fields_ns is not None and now - self._last_fields_ns < self._fields_period_ns:
            return
        safety = self.stack.safety
        res = safety.last if safety is not None else None
        if res is None:  # the safety node saw no scan yet (subscribed after us, or no TF)
            return
        self._last_fields_ns = now
        header = Header(Time.from_ns(now), "base_footprint")
        stop_color = ColorRGBA(RED.r, RED.g, RED.b, 1.0 if res.stop else 0.5)
        markers = (
            polygon_marker(header, "stop_field", res.stop_zone, stop_color, z_m=0.02),
            polygon_marker(header, "slow_field", res.slow_zone, AMBER, z_m=0.02),
        )
        self.bus.publish(self.topics["fields"], MarkerArray(markers), publisher="viz")


class CameraCompressor:
    """Republishes ``/camera/image_raw`` as ``/camera/image_raw/compressed`` (jpeg or png)."""

    def __init__(self, bus: Bus, codec: ImageCodec, *, jpeg_quality: int = 90) -> None:
        self.bus, self.codec, self.jpeg_quality = bus, codec, jpeg_quality
        self.topic = "/camera/image_raw/compressed"
        bus.advertise(self.topic, CompressedImage)
        bus.subscribe("/camera/image_raw", self._on_image)

    def _on_image(self, msg: object) -> None:
        assert isinstance(msg, Image)
        self.bus.publish(self.topic, compress_image(msg, self.codec, jpeg_quality=self.jpeg_quality))


def add_recording_viz(
    bus: Bus,
    stack: Stack,
    footprint: NDArray[np.float64],
    *,
    marker_sizes_m: Sequence[float] = (),
    camera_format: CameraFormat = CameraFormat.RAW,
    markers: bool = True,
) -> tuple[str, ...]:
    """Set up what a recording of a run carries besides the bus: the marker topics (when
    ``markers``) and the compressed camera (unless ``camera_format`` is raw). Returns the topics
    the recorder should leave out (the raw image when it is compressed)."""
    if markers:
        RunViz(bus, stack, footprint, marker_sizes_m=marker_sizes_m)
    if camera_format is CameraFormat.RAW or "/camera/image_raw" not in bus.topics:
        return ()
    CameraCompressor(bus, ImageCodec(camera_format.value))
    return ("/camera/image_raw",)
