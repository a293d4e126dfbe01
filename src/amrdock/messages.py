"""Typed message payloads mirroring ROS 2 messages field by field.

Field names, units and frames follow ``std_msgs``, ``geometry_msgs``,
``sensor_msgs``, ``nav_msgs`` and ``tf2_msgs`` so that the recorder and the
``ros2/`` adapters convert them 1:1. Arrays are numpy arrays (``ranges`` is
float32 as in ROS). Messages are frozen; do not mutate their arrays.

Every message class names its ROS type in ``ROS_TYPE`` (``pkg/msg/Name``;
:func:`ros_type_name`, :data:`ROS_MESSAGE_TYPES`), and :func:`to_ros_dict` turns
any message into plain nested dicts, lists and arrays keyed by the ROS field
names, which is all a middleware adapter needs (the rosbags recorder in
:mod:`amrdock.runtime.recorder`, an rclpy node). :func:`pose_from_se2` and
friends build the pose messages from :mod:`amrdock.geometry` poses.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields, is_dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from amrdock.geometry.se2 import SE2
from amrdock.geometry.se3 import SE3, quat_from_yaw

__all__ = [
    "MESSAGE_TYPES",
    "ROS_MESSAGE_TYPES",
    "ArucoMarkers",
    "BatteryState",
    "CameraInfo",
    "Clock",
    "ColorRGBA",
    "CompressedImage",
    "DiagnosticArray",
    "DiagnosticStatus",
    "Duration",
    "Header",
    "Image",
    "Imu",
    "KeyValue",
    "LaserScan",
    "MapMetaData",
    "Marker",
    "MarkerArray",
    "NavPath",
    "OccupancyGridMsg",
    "Odometry",
    "Point",
    "PointCloud2",
    "PointField",
    "Pose",
    "PoseArray",
    "PoseStamped",
    "PoseWithCovariance",
    "PoseWithCovarianceStamped",
    "Quaternion",
    "SpeedLimit",
    "String",
    "TFMessage",
    "Time",
    "Transform",
    "TransformStamped",
    "Twist",
    "TwistWithCovariance",
    "Vector3",
    "pose_from_se2",
    "pose_from_se3",
    "ros_type_name",
    "to_ros_dict",
    "transform_from_se2",
    "transform_from_se3",
    "xyz_cloud",
]


@dataclass(frozen=True, slots=True)
class Time:
    """``builtin_interfaces/Time``."""

    ROS_TYPE: ClassVar[str] = "builtin_interfaces/msg/Time"

    sec: int = 0
    nanosec: int = 0

    @staticmethod
    def from_ns(t_ns: int) -> Time:
        return Time(t_ns // 1_000_000_000, t_ns % 1_000_000_000)

    def to_ns(self) -> int:
        return self.sec * 1_000_000_000 + self.nanosec

    def to_s(self) -> float:
        return self.sec + self.nanosec * 1e-9


@dataclass(frozen=True, slots=True)
class Header:
    """``std_msgs/Header``."""

    ROS_TYPE: ClassVar[str] = "std_msgs/msg/Header"

    stamp: Time = field(default_factory=Time)
    frame_id: str = ""


@dataclass(frozen=True, slots=True)
class Vector3:
    ROS_TYPE: ClassVar[str] = "geometry_msgs/msg/Vector3"

    x: float = 0.0
    y: float = 0.0
    z: float = 0.0


@dataclass(frozen=True, slots=True)
class Point:
    ROS_TYPE: ClassVar[str] = "geometry_msgs/msg/Point"

    x: float = 0.0
    y: float = 0.0
    z: float = 0.0


@dataclass(frozen=True, slots=True)
class Quaternion:
    """``geometry_msgs/Quaternion`` (x, y, z, w)."""

    ROS_TYPE: ClassVar[str] = "geometry_msgs/msg/Quaternion"

    x: float = 0.0
    y: float = 0.0
    z: float = 0.0
    w: float = 1.0

    @staticmethod
    def from_array(q: NDArray[np.float64]) -> Quaternion:
        return Quaternion(float(q[0]), float(q[1]), float(q[2]), float(q[3]))

    def as_array(self) -> NDArray[np.float64]:
        return np.array([self.x, self.y, self.z, self.w])


@dataclass(frozen=True, slots=True)
class Pose:
    ROS_TYPE: ClassVar[str] = "geometry_msgs/msg/Pose"

    position: Point = field(default_factory=Point)
    orientation: Quaternion = field(default_factory=Quaternion)


@dataclass(frozen=True, slots=True)
class PoseStamped:
    ROS_TYPE: ClassVar[str] = "geometry_msgs/msg/PoseStamped"

    header: Header = field(default_factory=Header)
    pose: Pose = field(default_factory=Pose)


def _zeros36() -> NDArray[np.float64]:
    return np.zeros(36)


def _zeros9() -> NDArray[np.float64]:
    return np.zeros(9)


@dataclass(frozen=True, slots=True)
class PoseWithCovariance:
    """Pose with row-major 6x6 covariance over (x, y, z, rot x, rot y, rot z)."""

    ROS_TYPE: ClassVar[str] = "geometry_msgs/msg/PoseWithCovariance"

    pose: Pose = field(default_factory=Pose)
    covariance: NDArray[np.float64] = field(default_factory=_zeros36)


@dataclass(frozen=True, slots=True)
class Twist:
    """``geometry_msgs/Twist``: linear (m/s) and angular (rad/s) velocity."""

    ROS_TYPE: ClassVar[str] = "geometry_msgs/msg/Twist"

    linear: Vector3 = field(default_factory=Vector3)
    angular: Vector3 = field(default_factory=Vector3)


@dataclass(frozen=True, slots=True)
class TwistWithCovariance:
    ROS_TYPE: ClassVar[str] = "geometry_msgs/msg/TwistWithCovariance"

    twist: Twist = field(default_factory=Twist)
    covariance: NDArray[np.float64] = field(default_factory=_zeros36)


@dataclass(frozen=True, slots=True)
class Transform:
    ROS_TYPE: ClassVar[str] = "geometry_msgs/msg/Transform"

    translation: Vector3 = field(default_factory=Vector3)
    rotation: Quaternion = field(default_factory=Quaternion)


@dataclass(frozen=True, slots=True)
class TransformStamped:
    """Transform of ``child_frame_id`` expressed in ``header.frame_id``."""

    ROS_TYPE: ClassVar[str] = "geometry_msgs/msg/TransformStamped"

    header: Header = field(default_factory=Header)
    child_frame_id: str = ""
    transform: Transform = field(default_factory=Transform)


@dataclass(frozen=True, slots=True)
class TFMessage:
    ROS_TYPE: ClassVar[str] = "tf2_msgs/msg/TFMessage"

    transforms: tuple[TransformStamped, ...] = ()


@dataclass(frozen=True, slots=True)
class Odometry:
    """``nav_msgs/Odometry``: pose in ``header.frame_id``, twist in ``child_frame_id``."""

    ROS_TYPE: ClassVar[str] = "nav_msgs/msg/Odometry"

    header: Header = field(default_factory=Header)
    child_frame_id: str = ""
    pose: PoseWithCovariance = field(default_factory=PoseWithCovariance)
    twist: TwistWithCovariance = field(default_factory=TwistWithCovariance)


@dataclass(frozen=True, slots=True)
class Imu:
    """``sensor_msgs/Imu``; ``orientation_covariance[0] == -1`` means no orientation."""

    ROS_TYPE: ClassVar[str] = "sensor_msgs/msg/Imu"

    header: Header = field(default_factory=Header)
    orientation: Quaternion = field(default_factory=Quaternion)
    orientation_covariance: NDArray[np.float64] = field(default_factory=_zeros9)
    angular_velocity: Vector3 = field(default_factory=Vector3)
    angular_velocity_covariance: NDArray[np.float64] = field(default_factory=_zeros9)
    linear_acceleration: Vector3 = field(default_factory=Vector3)
    linear_acceleration_covariance: NDArray[np.float64] = field(default_factory=_zeros9)


@dataclass(frozen=True, slots=True)
class LaserScan:
    """``sensor_msgs/LaserScan`` (REP 117: +inf no return, NaN invalid).

    Beam ``i`` points at ``angle_min + i * angle_increment`` (rad, CCW, sensor
    frame); ``ranges`` is float32 of shape ``(N,)`` with
    ``N = round((angle_max - angle_min) / angle_increment) + 1``.
    """

    ROS_TYPE: ClassVar[str] = "sensor_msgs/msg/LaserScan"

    header: Header
    angle_min: float
    angle_max: float
    angle_increment: float
    time_increment: float
    scan_time: float
    range_min: float
    range_max: float
    ranges: NDArray[np.float32]
    intensities: NDArray[np.float32] = field(default_factory=lambda: np.zeros(0, dtype=np.float32))

    def angles(self) -> NDArray[np.float64]:
        """Beam angles (rad), shape ``(N,)``."""
        return self.angle_min + self.angle_increment * np.arange(self.ranges.shape[0], dtype=np.float64)


@dataclass(frozen=True, slots=True)
class Image:
    """``sensor_msgs/Image``; ``data`` is ``(height, width, 3)`` uint8 for ``rgb8``."""

    ROS_TYPE: ClassVar[str] = "sensor_msgs/msg/Image"

    header: Header
    height: int
    width: int
    encoding: str
    is_bigendian: int
    step: int
    data: NDArray[np.uint8]


@dataclass(frozen=True, slots=True)
class CameraInfo:
    """``sensor_msgs/CameraInfo`` (plumb_bob); ``k`` (9,), ``p`` (12,) row-major."""

    ROS_TYPE: ClassVar[str] = "sensor_msgs/msg/CameraInfo"

    header: Header
    height: int
    width: int
    distortion_model: str
    d: NDArray[np.float64]
    k: NDArray[np.float64]
    r: NDArray[np.float64]
    p: NDArray[np.float64]
    binning_x: int = 0
    binning_y: int = 0


@dataclass(frozen=True, slots=True)
class PointField:
    """``sensor_msgs/PointField``; datatype 7 is FLOAT32."""

    ROS_TYPE: ClassVar[str] = "sensor_msgs/msg/PointField"

    name: str
    offset: int
    datatype: int
    count: int = 1


FLOAT32 = 7


@dataclass(frozen=True, slots=True)
class PointCloud2:
    """``sensor_msgs/PointCloud2``, unorganized (``height == 1``).

    ``data`` is the packed little-endian byte buffer as uint8 ``(row_step,)``;
    use :func:`xyz_cloud` to build one and :meth:`xyz` to read x, y, z back.
    """

    ROS_TYPE: ClassVar[str] = "sensor_msgs/msg/PointCloud2"

    header: Header
    height: int
    width: int
    fields: tuple[PointField, ...]
    is_bigendian: bool
    point_step: int
    row_step: int
    data: NDArray[np.uint8]
    is_dense: bool

    def xyz(self) -> NDArray[np.float32]:
        """Points ``(N, 3)`` float32 (requires float32 x, y, z fields)."""
        offsets = {f.name: f.offset for f in self.fields}
        raw = self.data.view(np.uint8).reshape(self.width * self.height, self.point_step)
        out = np.empty((raw.shape[0], 3), dtype=np.float32)
        for i, name in enumerate(("x", "y", "z")):
            o = offsets[name]
            out[:, i] = raw[:, o : o + 4].copy().view("<f4").reshape(-1)
        return out


def xyz_cloud(header: Header, points: NDArray[np.floating]) -> PointCloud2:
    """Pack points ``(N, 3)`` (metres, in ``header.frame_id``) as a float32 x, y, z cloud."""
    pts = np.ascontiguousarray(points, dtype="<f4").reshape(-1, 3)
    n = pts.shape[0]
    return PointCloud2(
        header=header,
        height=1,
        width=n,
        fields=(
            PointField("x", 0, FLOAT32),
            PointField("y", 4, FLOAT32),
            PointField("z", 8, FLOAT32),
        ),
        is_bigendian=False,
        point_step=12,
        row_step=12 * n,
        data=pts.view(np.uint8).reshape(-1),
        is_dense=bool(np.isfinite(pts).all()),
    )


@dataclass(frozen=True, slots=True)
class KeyValue:
    ROS_TYPE: ClassVar[str] = "diagnostic_msgs/msg/KeyValue"

    key: str
    value: str


@dataclass(frozen=True, slots=True)
class DiagnosticStatus:
    """``diagnostic_msgs/DiagnosticStatus``; level 0 OK, 1 WARN, 2 ERROR, 3 STALE."""

    ROS_TYPE: ClassVar[str] = "diagnostic_msgs/msg/DiagnosticStatus"

    level: int
    name: str
    message: str
    hardware_id: str = ""
    values: tuple[KeyValue, ...] = ()


@dataclass(frozen=True, slots=True)
class DiagnosticArray:
    ROS_TYPE: ClassVar[str] = "diagnostic_msgs/msg/DiagnosticArray"

    header: Header
    status: tuple[DiagnosticStatus, ...]


@dataclass(frozen=True, slots=True)
class PoseArray:
    """``geometry_msgs/PoseArray``: poses in ``header.frame_id``."""

    ROS_TYPE: ClassVar[str] = "geometry_msgs/msg/PoseArray"

    header: Header
    poses: tuple[Pose, ...] = ()


@dataclass(frozen=True, slots=True)
class PoseWithCovarianceStamped:
    """``geometry_msgs/PoseWithCovarianceStamped`` (``amcl_pose``)."""

    ROS_TYPE: ClassVar[str] = "geometry_msgs/msg/PoseWithCovarianceStamped"

    header: Header
    pose: PoseWithCovariance = field(default_factory=PoseWithCovariance)


@dataclass(frozen=True, slots=True)
class ArucoMarkers:
    """``ros2_aruco_interfaces/ArucoMarkers``: one pose per id, in ``header.frame_id``
    (the camera optical frame)."""

    ROS_TYPE: ClassVar[str] = "ros2_aruco_interfaces/msg/ArucoMarkers"

    header: Header
    marker_ids: tuple[int, ...] = ()
    poses: tuple[Pose, ...] = ()


@dataclass(frozen=True, slots=True)
class NavPath:
    """``nav_msgs/Path``: a plan, poses in ``header.frame_id`` (named ``NavPath`` so it is not
    mistaken for a file path)."""

    ROS_TYPE: ClassVar[str] = "nav_msgs/msg/Path"

    header: Header
    poses: tuple[PoseStamped, ...] = ()


@dataclass(frozen=True, slots=True)
class SpeedLimit:
    """``nav2_msgs/SpeedLimit``: ``speed_limit`` in percent of the maximum (``percentage``)
    or in m/s."""

    ROS_TYPE: ClassVar[str] = "nav2_msgs/msg/SpeedLimit"

    header: Header
    percentage: bool = True
    speed_limit: float = 100.0


@dataclass(frozen=True, slots=True)
class String:
    """``std_msgs/String`` (``/robot_description``: the URDF text)."""

    ROS_TYPE: ClassVar[str] = "std_msgs/msg/String"

    data: str = ""


@dataclass(frozen=True, slots=True)
class Clock:
    """``rosgraph_msgs/Clock``: the current (simulated) time on ``/clock``."""

    ROS_TYPE: ClassVar[str] = "rosgraph_msgs/msg/Clock"

    clock: Time = field(default_factory=Time)


@dataclass(frozen=True, slots=True)
class Duration:
    """``builtin_interfaces/Duration`` (``Marker.lifetime``; zero: forever)."""

    ROS_TYPE: ClassVar[str] = "builtin_interfaces/msg/Duration"

    sec: int = 0
    nanosec: int = 0


@dataclass(frozen=True, slots=True)
class MapMetaData:
    """``nav_msgs/MapMetaData``: ``resolution`` m/cell, ``width`` columns, ``height`` rows,
    ``origin`` the pose of cell (0, 0)'s lower-left corner in the map's frame."""

    ROS_TYPE: ClassVar[str] = "nav_msgs/msg/MapMetaData"

    map_load_time: Time = field(default_factory=Time)
    resolution: float = 0.05
    width: int = 0
    height: int = 0
    origin: Pose = field(default_factory=Pose)


@dataclass(frozen=True, slots=True)
class OccupancyGridMsg:
    """``nav_msgs/OccupancyGrid`` (``/map``): ``data`` int8 ``(height * width,)`` row-major
    from the lowest y, 0 free, 100 occupied, -1 unknown (named ``...Msg`` so it is not
    mistaken for :class:`amrdock.maps.grid.OccupancyGrid`)."""

    ROS_TYPE: ClassVar[str] = "nav_msgs/msg/OccupancyGrid"

    header: Header
    info: MapMetaData
    data: NDArray[np.int8]


@dataclass(frozen=True, slots=True)
class CompressedImage:
    """``sensor_msgs/CompressedImage``: ``format`` ``"jpeg"`` or ``"png"``, ``data`` the
    encoded bytes as uint8 ``(N,)``."""

    ROS_TYPE: ClassVar[str] = "sensor_msgs/msg/CompressedImage"

    header: Header
    format: str
    data: NDArray[np.uint8]


@dataclass(frozen=True, slots=True)
class ColorRGBA:
    """``std_msgs/ColorRGBA``, each channel in ``[0, 1]``."""

    ROS_TYPE: ClassVar[str] = "std_msgs/msg/ColorRGBA"

    r: float = 0.0
    g: float = 0.0
    b: float = 0.0
    a: float = 1.0


@dataclass(frozen=True, slots=True)
class Marker:
    """``visualization_msgs/Marker`` (RViz / Foxglove). ``type``: 0 ARROW, 1 CUBE, 2 SPHERE,
    3 CYLINDER, 4 LINE_STRIP, 5 LINE_LIST, 9 TEXT_VIEW_FACING; ``action`` 0 ADD, 2 DELETE,
    3 DELETEALL. ``pose`` and ``points`` (m) are in ``header.frame_id``; ``scale`` (m) is the
    size (line width in ``scale.x`` for lines)."""

    ROS_TYPE: ClassVar[str] = "visualization_msgs/msg/Marker"

    ARROW: ClassVar[int] = 0
    CUBE: ClassVar[int] = 1
    SPHERE: ClassVar[int] = 2
    CYLINDER: ClassVar[int] = 3
    LINE_STRIP: ClassVar[int] = 4
    LINE_LIST: ClassVar[int] = 5
    TEXT_VIEW_FACING: ClassVar[int] = 9
    ADD: ClassVar[int] = 0
    DELETE: ClassVar[int] = 2
    DELETEALL: ClassVar[int] = 3

    header: Header
    ns: str = ""
    id: int = 0
    type: int = 0
    action: int = 0
    pose: Pose = field(default_factory=Pose)
    scale: Vector3 = field(default_factory=lambda: Vector3(1.0, 1.0, 1.0))
    color: ColorRGBA = field(default_factory=ColorRGBA)
    lifetime: Duration = field(default_factory=Duration)
    frame_locked: bool = False
    points: tuple[Point, ...] = ()
    text: str = ""


@dataclass(frozen=True, slots=True)
class MarkerArray:
    """``visualization_msgs/MarkerArray``."""

    ROS_TYPE: ClassVar[str] = "visualization_msgs/msg/MarkerArray"

    markers: tuple[Marker, ...] = ()


@dataclass(frozen=True, slots=True)
class BatteryState:
    """``sensor_msgs/BatteryState`` (the fields docking reads): volts, amps (positive into the
    battery while charging), ``percentage`` in ``[0, 1]``, ``power_supply_status`` one of the
    ``POWER_SUPPLY_STATUS_*`` constants."""

    ROS_TYPE: ClassVar[str] = "sensor_msgs/msg/BatteryState"
    POWER_SUPPLY_STATUS_UNKNOWN: ClassVar[int] = 0
    POWER_SUPPLY_STATUS_CHARGING: ClassVar[int] = 1
    POWER_SUPPLY_STATUS_DISCHARGING: ClassVar[int] = 2
    POWER_SUPPLY_STATUS_NOT_CHARGING: ClassVar[int] = 3
    POWER_SUPPLY_STATUS_FULL: ClassVar[int] = 4

    header: Header
    voltage: float = 0.0
    current: float = 0.0
    charge: float = 0.0
    capacity: float = 0.0
    percentage: float = 0.0
    power_supply_status: int = 0
    present: bool = True


# ------------------------------------------------------------------ ROS names and conversion
MESSAGE_TYPES: tuple[type, ...] = (
    Time,
    Header,
    Vector3,
    Point,
    Quaternion,
    Pose,
    PoseStamped,
    PoseWithCovariance,
    Twist,
    TwistWithCovariance,
    Transform,
    TransformStamped,
    TFMessage,
    Odometry,
    Imu,
    LaserScan,
    Image,
    CameraInfo,
    PointField,
    PointCloud2,
    KeyValue,
    DiagnosticStatus,
    DiagnosticArray,
    PoseArray,
    PoseWithCovarianceStamped,
    ArucoMarkers,
    NavPath,
    SpeedLimit,
    String,
    Clock,
    Duration,
    MapMetaData,
    OccupancyGridMsg,
    CompressedImage,
    ColorRGBA,
    Marker,
    MarkerArray,
    BatteryState,
)
"""Every message dataclass of this module (each has a ``ROS_TYPE``)."""


def ros_type_name(msg: object) -> str:
    """The ROS type name (``pkg/msg/Name``) of a message dataclass or of an instance of one.

    Raises:
        TypeError: ``msg`` is not one of this module's message types.
    """
    cls = msg if isinstance(msg, type) else type(msg)
    name = getattr(cls, "ROS_TYPE", None)
    if not isinstance(name, str) or not is_dataclass(cls):
        raise TypeError(f"no ROS type for {cls.__name__}")
    return name


ROS_MESSAGE_TYPES: dict[str, type] = {ros_type_name(cls): cls for cls in MESSAGE_TYPES}
"""ROS type name (``pkg/msg/Name``) -> our dataclass."""

_FIELD_NAMES: dict[type, tuple[str, ...]] = {}


def _field_names(cls: type) -> tuple[str, ...]:
    """Dataclass field names of ``cls`` (``ROS_TYPE`` is a class variable, not a field)."""
    names = _FIELD_NAMES.get(cls)
    if names is None:
        names = _FIELD_NAMES[cls] = tuple(f.name for f in fields(cls))
    return names


def _ros_value(value: object) -> object:
    if isinstance(value, np.ndarray):
        return value
    if isinstance(value, tuple | list):
        return [_ros_value(v) for v in value]
    if is_dataclass(value) and not isinstance(value, type):
        return to_ros_dict(value)
    return value


def to_ros_dict(msg: object) -> dict[str, Any]:
    """The fields of a message as plain nested data, named as in its ROS type.

    Nested messages become dicts, tuples become lists, numpy arrays are passed
    through as they are (not copied; do not mutate them), scalars and strings
    are unchanged. Fields the ROS type has and we lack (``CameraInfo.roi``) are
    absent: consumers fill in the ROS defaults. The recorder builds rosbags
    messages from this, the ``ros2/`` adapter can build rclpy ones.

    Raises:
        TypeError: ``msg`` is not an instance of one of this module's message types.
    """
    ros_type_name(msg)
    if isinstance(msg, type):
        raise TypeError(f"expected a message instance, got the class {msg.__name__}")
    return {name: _ros_value(getattr(msg, name)) for name in _field_names(type(msg))}


# ------------------------------------------------------------------ poses from geometry
def pose_from_se2(p: SE2) -> Pose:
    """``geometry_msgs/Pose`` of a planar pose (``z = 0``, rotation about z by ``p.yaw``);
    the frame is that of ``p``'s parent."""
    return Pose(Point(p.x, p.y, 0.0), Quaternion.from_array(quat_from_yaw(p.yaw)))


def pose_from_se3(p: SE3) -> Pose:
    """``geometry_msgs/Pose`` of a 3D pose (frame: ``p``'s parent)."""
    t = p.translation
    return Pose(Point(float(t[0]), float(t[1]), float(t[2])), Quaternion.from_array(p.quat))


def transform_from_se2(p: SE2) -> Transform:
    """``geometry_msgs/Transform`` of a planar pose (child in parent, ``z = 0``)."""
    return Transform(Vector3(p.x, p.y, 0.0), Quaternion.from_array(quat_from_yaw(p.yaw)))


def transform_from_se3(p: SE3) -> Transform:
    """``geometry_msgs/Transform`` of a 3D pose (child in parent)."""
    t = p.translation
    return Transform(Vector3(float(t[0]), float(t[1]), float(t[2])), Quaternion.from_array(p.quat))
