"""rosbag2 MCAP recording of every bus message (ROS 2 Jazzy types, via ``rosbags``).

Our message dataclasses mirror ROS messages field by field, so conversion is
generic: the rosbags type store says what each field must be, and missing
fields (``CameraInfo.roi``) get their ROS defaults. Latched topics
(``/tf_static``) are offered as transient local. The bag is finalized when the
recorder is closed, including on ``KeyboardInterrupt`` through ``with``.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np
from rosbags.interfaces import (
    Nodetype,
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.errors import WriterError
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from amrdock import messages as m
from amrdock.errors import RecordingError
from amrdock.runtime.bus import Bus

__all__ = ["ROS_TYPES", "Recorder", "bag_typestore", "to_ros"]

ROS_TYPES: dict[type, str] = {
    m.LaserScan: "sensor_msgs/msg/LaserScan",
    m.Image: "sensor_msgs/msg/Image",
    m.CameraInfo: "sensor_msgs/msg/CameraInfo",
    m.Imu: "sensor_msgs/msg/Imu",
    m.PointCloud2: "sensor_msgs/msg/PointCloud2",
    m.Odometry: "nav_msgs/msg/Odometry",
    m.TFMessage: "tf2_msgs/msg/TFMessage",
    m.Twist: "geometry_msgs/msg/Twist",
    m.PoseStamped: "geometry_msgs/msg/PoseStamped",
    m.DiagnosticArray: "diagnostic_msgs/msg/DiagnosticArray",
    m.PoseArray: "geometry_msgs/msg/PoseArray",
    m.PoseWithCovarianceStamped: "geometry_msgs/msg/PoseWithCovarianceStamped",
    m.ArucoMarkers: "ros2_aruco_interfaces/msg/ArucoMarkers",
}

# Custom interfaces that are not in the Jazzy store, as their .msg text.
CUSTOM_MSGS = {
    "ros2_aruco_interfaces/msg/ArucoMarkers": (
        "std_msgs/Header header\nint64[] marker_ids\ngeometry_msgs/Pose[] poses\n"
    ),
}

NUMPY_DTYPES = {
    "float64": np.float64,
    "float32": np.float32,
    "uint8": np.uint8,
    "int8": np.int8,
    "uint16": np.uint16,
    "int16": np.int16,
    "uint32": np.uint32,
    "int32": np.int32,
    "uint64": np.uint64,
    "int64": np.int64,
    "byte": np.uint8,
    "char": np.uint8,
}
PYTHON_CASTS: dict[str, Callable[[Any], Any]] = {
    "bool": bool,
    "string": str,
    "float64": float,
    "float32": float,
}


@functools.cache
def bag_typestore() -> Any:
    """The ROS 2 Jazzy type store with our custom interfaces (built once, never mutated)."""
    ts = get_typestore(Stores.ROS2_JAZZY)
    for name, text in CUSTOM_MSGS.items():
        ts.register(get_types_from_msg(text, name))
    return ts


def _default(ts: Any, desc: tuple[Any, Any]) -> Any:
    kind, arg = desc
    if kind == Nodetype.BASE:
        name = arg[0]
        if name in NUMPY_DTYPES and name not in PYTHON_CASTS:
            return 0
        return {"bool": False, "string": ""}.get(name, 0.0)
    if kind == Nodetype.NAME:
        cls = ts.types[arg]
        _, fields = ts.fielddefs[arg]
        return cls(**{fname: _default(ts, fdesc) for fname, fdesc in fields})
    if kind == Nodetype.ARRAY:
        sub, n = arg
        if sub[0] == Nodetype.BASE and sub[1][0] in NUMPY_DTYPES:
            return np.zeros(n, dtype=NUMPY_DTYPES[sub[1][0]])
        return [_default(ts, sub) for _ in range(n)]
    sub, _ = arg
    if sub[0] == Nodetype.BASE and sub[1][0] in NUMPY_DTYPES:
        return np.zeros(0, dtype=NUMPY_DTYPES[sub[1][0]])
    return []


def _convert(ts: Any, value: Any, desc: tuple[Any, Any]) -> Any:
    kind, arg = desc
    if kind == Nodetype.BASE:
        name = arg[0]
        if name in PYTHON_CASTS:
            return PYTHON_CASTS[name](value)
        return int(value)
    if kind == Nodetype.NAME:
        return _message(ts, value, arg)
    sub, _n = arg
    if sub[0] == Nodetype.BASE and sub[1][0] in NUMPY_DTYPES:
        return np.ascontiguousarray(np.asarray(value).reshape(-1), dtype=NUMPY_DTYPES[sub[1][0]])
    return [_convert(ts, v, sub) for v in value]


def _message(ts: Any, obj: Any, typename: str) -> Any:
    cls = ts.types[typename]
    _, fields = ts.fielddefs[typename]
    kwargs = {}
    for fname, fdesc in fields:
        if hasattr(obj, fname):
            kwargs[fname] = _convert(ts, getattr(obj, fname), fdesc)
        else:
            kwargs[fname] = _default(ts, fdesc)
    return cls(**kwargs)


def to_ros(msg: object) -> tuple[str, Any]:
    """``(ros_type_name, rosbags message)`` of one of our message dataclasses."""
    typename = ROS_TYPES.get(type(msg))
    if typename is None:
        raise RecordingError(f"no ROS type for {type(msg).__name__}")
    return typename, _message(bag_typestore(), msg, typename)


def _qos(latched: bool) -> Qos:
    zero = QosTime(0, 0)
    return Qos(
        QosHistory.KEEP_LAST,
        1 if latched else 10,
        QosReliability.RELIABLE,
        QosDurability.TRANSIENT_LOCAL if latched else QosDurability.VOLATILE,
        zero,
        zero,
        QosLiveliness.AUTOMATIC,
        zero,
        False,
    )


class Recorder:
    """Writes every message on ``bus`` to a new MCAP bag directory at ``path``.

    Use as a context manager (or call :meth:`close`); the bag is complete and
    readable even if the run is interrupted.
    """

    def __init__(self, path: str | Path, bus: Bus) -> None:
        self.path = Path(path)
        if self.path.exists():
            raise RecordingError(f"{self.path}: already exists; refusing to overwrite a recording")
        self._ts = bag_typestore()
        try:
            self._writer = Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
            self._writer.open()
        except WriterError as exc:
            raise RecordingError(f"{self.path}: cannot create bag: {exc}") from exc
        self._connections: dict[str, Any] = {}
        self.counts: dict[str, int] = {}
        self._bus = bus
        self._closed = False
        # transient local: a late-joining recorder still gets the latched messages
        for topic, msg in bus.latched().items():
            self._on_message(topic, msg, bus.now_ns)
        bus.tap(self._on_message)

    def _on_message(self, topic: str, msg: object, now_ns: int) -> None:
        if self._closed:
            return
        typename, ros = to_ros(msg)
        conn = self._connections.get(topic)
        if conn is None:
            latched = self._bus.topics[topic].latched
            conn = self._writer.add_connection(
                topic, typename, typestore=self._ts, offered_qos_profiles=[_qos(latched)]
            )
            self._connections[topic] = conn
            self.counts[topic] = 0
        self._writer.write(conn, now_ns, self._ts.serialize_cdr(ros, typename))
        self.counts[topic] += 1

    def close(self) -> None:
        """Finalize the bag (idempotent)."""
        if not self._closed:
            self._closed = True
            self._writer.close()

    def __enter__(self) -> Recorder:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()
