"""rosbag2 MCAP recording of every bus message (ROS 2 Jazzy types, via ``rosbags``).

Our message dataclasses mirror ROS messages field by field and name their ROS
type (``ROS_TYPE``, :func:`amrdock.messages.ros_type_name`), so conversion is
generic: :func:`amrdock.messages.to_ros_dict` gives the fields as plain data,
the rosbags type store says what each field must be, and missing fields
(``CameraInfo.roi``) get their ROS defaults. Only the rosbags-specific part
lives here. Latched topics
(``/tf_static``) are offered as transient local. The bag is finalized when the
recorder is closed, including on ``KeyboardInterrupt`` through ``with``.

Time: sim time 0 is written as ``epoch_ns`` (default 2026-01-01T00:00:00Z), in
the bag's log times *and* in every ``builtin_interfaces/Time`` of the messages
(header stamps, ``map_load_time``, ``/clock``), so that a viewer shows a date and
stamps agree with log times; durations are not shifted. The recorder writes
``/clock`` (``rosgraph_msgs/Clock``) at the first message of every
``clock_period_ns`` of sim time, unless the bus has its own ``/clock``. MCAP
chunks are zstd-compressed (the one chunk compression ``rosbags`` writes).
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Mapping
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
from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer
from rosbags.rosbag2.errors import WriterError
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from amrdock.errors import RecordingError
from amrdock.messages import Clock, Time, ros_type_name, to_ros_dict
from amrdock.runtime._signals import signals_deferred
from amrdock.runtime.bus import Bus

__all__ = ["DEFAULT_EPOCH_NS", "Recorder", "bag_typestore", "to_ros"]

DEFAULT_EPOCH_NS = 1_767_225_600 * 1_000_000_000  # 2026-01-01T00:00:00Z: sim time 0 in a bag
CLOCK_TOPIC = "/clock"
_TIME = "builtin_interfaces/msg/Time"

# Custom interfaces that are not in the Jazzy store, as their .msg text.
CUSTOM_MSGS = {
    "ros2_aruco_interfaces/msg/ArucoMarkers": (
        "std_msgs/Header header\nint64[] marker_ids\ngeometry_msgs/Pose[] poses\n"
    ),
    "nav2_msgs/msg/SpeedLimit": "std_msgs/Header header\nbool percentage\nfloat64 speed_limit\n",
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


def _convert(ts: Any, value: Any, desc: tuple[Any, Any], offset_ns: int) -> Any:
    kind, arg = desc
    if kind == Nodetype.BASE:
        name = arg[0]
        if name in PYTHON_CASTS:
            return PYTHON_CASTS[name](value)
        return int(value)
    if kind == Nodetype.NAME:
        if arg == _TIME and offset_ns:
            t = Time.from_ns(int(value["sec"]) * 1_000_000_000 + int(value["nanosec"]) + offset_ns)
            value = {"sec": t.sec, "nanosec": t.nanosec}
        return _message(ts, value, arg, offset_ns)
    sub, _n = arg
    if sub[0] == Nodetype.BASE and sub[1][0] in NUMPY_DTYPES:
        return np.ascontiguousarray(np.asarray(value).reshape(-1), dtype=NUMPY_DTYPES[sub[1][0]])
    return [_convert(ts, v, sub, offset_ns) for v in value]


def _message(ts: Any, values: Mapping[str, Any], typename: str, offset_ns: int = 0) -> Any:
    """The rosbags ``typename`` message of ``values`` (:func:`to_ros_dict` data), every
    nested ``builtin_interfaces/Time`` moved by ``offset_ns``."""
    cls = ts.types[typename]
    _, fields = ts.fielddefs[typename]
    kwargs = {}
    for fname, fdesc in fields:
        if fname in values:
            kwargs[fname] = _convert(ts, values[fname], fdesc, offset_ns)
        else:
            kwargs[fname] = _default(ts, fdesc)
    return cls(**kwargs)


def to_ros(msg: object, *, epoch_ns: int = 0) -> tuple[str, Any]:
    """``(ros_type_name, rosbags message)`` of one of our message dataclasses, its stamps
    (every ``builtin_interfaces/Time``) moved by ``epoch_ns``."""
    try:
        typename = ros_type_name(msg)
        values = to_ros_dict(msg)
    except TypeError as exc:
        raise RecordingError(str(exc)) from exc
    return typename, _message(bag_typestore(), values, typename, epoch_ns)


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

    Args:
        epoch_ns: the wall-clock time (ns since 1970, UTC) that sim time 0 is written as,
            in log times and message stamps alike (``0``: raw sim time).
        clock_period_ns: write ``/clock`` at most this often in sim time (``None``: never).
        exclude: topics not to record: an entry ending in ``/`` is a prefix
            (``"/ground_truth/"``: a bag as a real robot would record), else one topic.
        compress: zstd-compress the MCAP chunks.
    """

    def __init__(
        self,
        path: str | Path,
        bus: Bus,
        *,
        epoch_ns: int = DEFAULT_EPOCH_NS,
        clock_period_ns: int | None = 10_000_000,
        exclude: tuple[str, ...] = (),
        compress: bool = True,
    ) -> None:
        if epoch_ns < 0:
            raise RecordingError(f"epoch_ns: must be >= 0 (got {epoch_ns})")
        if clock_period_ns is not None and clock_period_ns <= 0:
            raise RecordingError(f"clock_period_ns: must be > 0 or None (got {clock_period_ns})")
        self.path = Path(path)
        self.epoch_ns = epoch_ns
        self.exclude = exclude
        self._clock_period_ns = None if CLOCK_TOPIC in bus.topics else clock_period_ns
        self._next_clock_ns = 0
        if self.path.exists():
            raise RecordingError(f"{self.path}: already exists; refusing to overwrite a recording")
        self._ts = bag_typestore()
        try:
            self._writer = Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
            if compress:
                self._writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
            self._writer.open()
        except WriterError as exc:
            raise RecordingError(f"{self.path}: cannot create bag: {exc}") from exc
        self._connections: dict[str, Any] = {}
        self.counts: dict[str, int] = {}
        self._bus = bus
        self._closed = False
        # transient local: a late-joining recorder still gets the latched messages
        for topic, msgs in bus.latched().items():
            for msg in msgs:
                self._on_message(topic, msg, bus.now_ns)
        bus.tap(self._on_message)

    def excluded(self, topic: str) -> bool:
        """Whether ``topic`` is not recorded (see ``exclude``)."""
        return any(topic == e or (e.endswith("/") and topic.startswith(e)) for e in self.exclude)

    def _on_message(self, topic: str, msg: object, now_ns: int) -> None:
        if self._closed:
            return
        if self._clock_period_ns is not None and now_ns >= self._next_clock_ns:
            self._next_clock_ns = now_ns - now_ns % self._clock_period_ns + self._clock_period_ns
            self._write(CLOCK_TOPIC, Clock(Time.from_ns(now_ns)), now_ns, latched=False)
        if self.excluded(topic):
            return
        self._write(topic, msg, now_ns, latched=self._bus.topics[topic].latched)

    def _write(self, topic: str, msg: object, now_ns: int, *, latched: bool) -> None:
        typename, ros = to_ros(msg, epoch_ns=self.epoch_ns)
        data = self._ts.serialize_cdr(ros, typename)
        with signals_deferred():  # SIGINT/SIGTERM never leave half a record in the chunk
            conn = self._connections.get(topic)
            if conn is None:
                conn = self._writer.add_connection(
                    topic, typename, typestore=self._ts, offered_qos_profiles=[_qos(latched)]
                )
                self._connections[topic] = conn
                self.counts[topic] = 0
            self._writer.write(conn, now_ns + self.epoch_ns, data)
            self.counts[topic] += 1

    def close(self) -> None:
        """Finalize the bag (idempotent)."""
        if not self._closed:
            self._closed = True
            with signals_deferred():  # a second Ctrl-C must not cut the footer short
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
