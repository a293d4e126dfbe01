"""Conversion between amrdock's message dataclasses and real rclpy messages.

Our dataclasses mirror ROS 2 messages field by field (``amrdock.messages``), so the
conversion is generic: the generated rclpy class says, through its ``SLOT_TYPES``
(rosidl_parser definitions), what each field must be. Fields our dataclass lacks
(``CameraInfo.roi``) keep their ROS defaults. Converters are compiled once per type.

The ROS type of a dataclass is its ``ROS_TYPE`` class attribute when ``amrdock.messages``
has one, else the name in :data:`FALLBACK_ROS_TYPES`.
"""

from __future__ import annotations

import array
import dataclasses
import functools
import importlib
import typing
from collections.abc import Callable
from typing import Any

import numpy as np
from rosidl_parser import definition as d

from amrdock import messages as m

__all__ = [
    "FALLBACK_ROS_TYPES",
    "from_ros",
    "ros_class",
    "ros_type_name",
    "to_ros",
]

# Used when amrdock.messages has no ROS_TYPE attribute on a class.
FALLBACK_ROS_TYPES: dict[str, str] = {
    "Time": "builtin_interfaces/msg/Time",
    "Header": "std_msgs/msg/Header",
    "Vector3": "geometry_msgs/msg/Vector3",
    "Point": "geometry_msgs/msg/Point",
    "Quaternion": "geometry_msgs/msg/Quaternion",
    "Pose": "geometry_msgs/msg/Pose",
    "PoseStamped": "geometry_msgs/msg/PoseStamped",
    "PoseArray": "geometry_msgs/msg/PoseArray",
    "PoseWithCovariance": "geometry_msgs/msg/PoseWithCovariance",
    "PoseWithCovarianceStamped": "geometry_msgs/msg/PoseWithCovarianceStamped",
    "Twist": "geometry_msgs/msg/Twist",
    "TwistWithCovariance": "geometry_msgs/msg/TwistWithCovariance",
    "Transform": "geometry_msgs/msg/Transform",
    "TransformStamped": "geometry_msgs/msg/TransformStamped",
    "TFMessage": "tf2_msgs/msg/TFMessage",
    "Odometry": "nav_msgs/msg/Odometry",
    "Imu": "sensor_msgs/msg/Imu",
    "LaserScan": "sensor_msgs/msg/LaserScan",
    "Image": "sensor_msgs/msg/Image",
    "CameraInfo": "sensor_msgs/msg/CameraInfo",
    "PointField": "sensor_msgs/msg/PointField",
    "PointCloud2": "sensor_msgs/msg/PointCloud2",
    "KeyValue": "diagnostic_msgs/msg/KeyValue",
    "DiagnosticStatus": "diagnostic_msgs/msg/DiagnosticStatus",
    "DiagnosticArray": "diagnostic_msgs/msg/DiagnosticArray",
    # the same type name the recorder writes into bags
    "ArucoMarkers": "ros2_aruco_interfaces/msg/ArucoMarkers",
}

# rosidl basic type -> (numpy dtype, array.array typecode)
_NUMERIC: dict[str, tuple[type[np.generic], str]] = {
    "float": (np.float32, "f"),
    "double": (np.float64, "d"),
    "int8": (np.int8, "b"),
    "uint8": (np.uint8, "B"),
    "int16": (np.int16, "h"),
    "uint16": (np.uint16, "H"),
    "int32": (np.int32, "i"),
    "uint32": (np.uint32, "I"),
    "int64": (np.int64, "q"),
    "uint64": (np.uint64, "Q"),
}
_FLOATS = {"float", "double", "long double"}
_INTS = {"int8", "uint8", "int16", "uint16", "int32", "uint32", "int64", "uint64"}
_TYPECODE_DTYPE = {code: dtype for dtype, code in _NUMERIC.values()}

Converter = Callable[[Any], Any]


def ros_type_name(cls: type) -> str:
    """``pkg/msg/Name`` of one of our dataclasses."""
    name = getattr(cls, "ROS_TYPE", None)
    if isinstance(name, str):
        return name
    try:
        return FALLBACK_ROS_TYPES[cls.__name__]
    except KeyError:
        raise TypeError(f"no ROS type known for {cls.__name__}") from None


@functools.cache
def ros_class(type_name: str) -> type:
    """The generated rclpy class of ``pkg/msg/Name`` (also ``pkg/Name``)."""
    parts = type_name.split("/")
    if len(parts) == 2:
        parts = [parts[0], "msg", parts[1]]
    if len(parts) != 3:
        raise TypeError(f"not a ROS type name: {type_name!r}")
    pkg, kind, name = parts
    try:
        module = importlib.import_module(f"{pkg}.{kind}")
        return typing.cast(type, getattr(module, name))
    except (ImportError, AttributeError) as exc:
        raise TypeError(f"ROS type {type_name} is not installed in this environment: {exc}") from exc


def _namespaced(t: d.NamespacedType) -> type:
    return ros_class("/".join([*t.namespaces, t.name]))


def _scalar_to_ros(t: d.AbstractType) -> Converter:
    if isinstance(t, d.BasicType):
        name = t.typename
        if name in _FLOATS:
            return float
        if name in _INTS:
            return int
        if name == "boolean":
            return bool
        if name == "octet":
            return lambda v: bytes([int(v)])
        return str  # char
    if isinstance(t, d.AbstractGenericString):
        return str
    if isinstance(t, d.NamespacedType):
        return _compile_to_ros(_namespaced(t))
    raise TypeError(f"unsupported rosidl type {t!r}")


def _field_to_ros(t: d.AbstractType) -> Converter:
    if isinstance(t, d.Array) and isinstance(t.value_type, d.BasicType) and t.value_type.typename in _NUMERIC:
        dtype = _NUMERIC[t.value_type.typename][0]
        return lambda v: np.ascontiguousarray(np.asarray(v).reshape(-1), dtype=dtype)
    vt = t.value_type if isinstance(t, d.AbstractSequence) else None
    if isinstance(vt, d.BasicType) and vt.typename in _NUMERIC:
        dtype, code = _NUMERIC[vt.typename]
        return lambda v: array.array(code, np.ascontiguousarray(v, dtype=dtype).tobytes())
    if isinstance(t, d.AbstractNestedType):
        item = _scalar_to_ros(t.value_type)
        return lambda v: [item(x) for x in v]
    return _scalar_to_ros(t)


@functools.cache
def _compile_to_ros(cls: type) -> Converter:
    fields = [
        (name, _field_to_ros(slot))
        for name, slot in zip(cls.get_fields_and_field_types(), cls.SLOT_TYPES, strict=True)  # type: ignore[attr-defined]
    ]

    def convert(obj: Any) -> Any:
        msg = cls()
        for name, conv in fields:
            value = getattr(obj, name, None)
            if value is not None:
                setattr(msg, name, conv(value))
        return msg

    return convert


def to_ros(msg: object, type_name: str | None = None) -> Any:
    """The rclpy message of one of our message dataclasses (``type_name`` overrides its ROS type)."""
    cls = ros_class(type_name or ros_type_name(type(msg)))
    return _compile_to_ros(cls)(msg)


# ---------------------------------------------------------------- ROS -> amrdock


def _value_from_ros(value: Any, hint: Any) -> Any:
    if dataclasses.is_dataclass(hint) and isinstance(hint, type):
        return from_ros(value, hint)
    origin = typing.get_origin(hint)
    if origin is tuple:
        args = typing.get_args(hint)
        return tuple(_value_from_ros(v, args[0]) for v in value)
    if origin is np.ndarray:
        if isinstance(value, array.array):
            return np.frombuffer(value.tobytes(), dtype=_TYPECODE_DTYPE[value.typecode]).copy()
        return np.array(value)
    if hint is float:
        return float(value)
    if hint is int:
        return int(value)
    if hint is bool:
        return bool(value)
    if hint is str:
        return str(value)
    return value


@functools.cache
def _hints(cls: type) -> dict[str, Any]:
    return typing.get_type_hints(cls)


def from_ros(ros_msg: Any, cls: type[Any]) -> Any:
    """One of our dataclasses from an rclpy message (fields we do not have are dropped)."""
    hints = _hints(cls)
    kwargs = {
        f.name: _value_from_ros(getattr(ros_msg, f.name), hints[f.name])
        for f in dataclasses.fields(cls)
        if hasattr(ros_msg, f.name)
    }
    if cls is m.Image:  # ROS carries the pixels flat; ours are (height, width, channels)
        kwargs["data"] = kwargs["data"].reshape(int(ros_msg.height), int(ros_msg.width), -1)
    return cls(**kwargs)
