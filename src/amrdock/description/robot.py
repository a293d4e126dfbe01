"""Typed robot description (geometry, sensors, limits) in the ``base_footprint`` frame."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from amrdock.config._validate import builtin_ids, from_mapping, read_builtin_or_file, rule
from amrdock.geometry.se3 import SE3, rpy_to_matrix

__all__ = [
    "CameraSpec",
    "ChargingPads",
    "ImuSpec",
    "LidarSpec",
    "Limits",
    "MecanumWheels",
    "RobotDescription",
    "load_robot",
]

# REP 103 optical frame: z forward, x right, y down, relative to a body frame x forward, z up.
OPTICAL_IN_CAMERA_LINK = SE3(rpy_to_matrix(-math.pi / 2, 0.0, -math.pi / 2), np.zeros(3))


@dataclass(frozen=True, slots=True, kw_only=True)
class LidarSpec:
    """A planar safety lidar mounted on the base.

    ``xyz`` (m) and ``yaw_deg`` place the lidar frame in ``base_footprint``;
    beams sweep counter-clockwise from ``angle_min_deg`` to ``angle_max_deg``
    (inclusive) in the lidar frame.
    """

    name: str
    xyz: tuple[float, float, float]
    yaw_deg: float
    angle_min_deg: float = field(default=-135.0, metadata=rule(ge=-180.0, le=180.0))
    angle_max_deg: float = field(default=135.0, metadata=rule(ge=-180.0, le=180.0))
    beams: int = field(default=541, metadata=rule(ge=2))
    range_min_m: float = field(default=0.05, metadata=rule(ge=0.0))
    range_max_m: float = field(default=30.0, metadata=rule(gt=0.0))
    rate_hz: float = field(default=25.0, metadata=rule(gt=0.0, le=500.0))

    def __post_init__(self) -> None:
        if self.angle_max_deg <= self.angle_min_deg:
            raise ValueError("angle_max_deg: must be greater than angle_min_deg")
        if self.range_max_m <= self.range_min_m:
            raise ValueError("range_max_m: must be greater than range_min_m")

    @property
    def angle_increment_rad(self) -> float:
        return math.radians(self.angle_max_deg - self.angle_min_deg) / (self.beams - 1)

    @property
    def mount(self) -> SE3:
        """Lidar frame in ``base_footprint``."""
        return SE3.from_xyz_rpy(self.xyz, (0.0, 0.0, math.radians(self.yaw_deg)))


@dataclass(frozen=True, slots=True, kw_only=True)
class CameraSpec:
    """A forward RGB pinhole camera; ``xyz``/``rpy_deg`` place ``camera_link`` in ``base_footprint``."""

    name: str = "camera"
    xyz: tuple[float, float, float] = (0.5, 0.0, 0.35)
    rpy_deg: tuple[float, float, float] = (0.0, 0.0, 0.0)
    width: int = field(default=640, metadata=rule(ge=16, le=4096))
    height: int = field(default=480, metadata=rule(ge=16, le=4096))
    fovy_deg: float = field(default=60.0, metadata=rule(gt=1.0, lt=170.0))
    rate_hz: float = field(default=15.0, metadata=rule(gt=0.0, le=120.0))

    @property
    def link_in_base(self) -> SE3:
        r, p, y = (math.radians(v) for v in self.rpy_deg)
        return SE3.from_xyz_rpy(self.xyz, (r, p, y))

    @property
    def optical_in_base(self) -> SE3:
        """``camera_optical`` (z forward, x right, y down) in ``base_footprint``."""
        return self.link_in_base * OPTICAL_IN_CAMERA_LINK

    @property
    def fy_px(self) -> float:
        return self.height / (2.0 * math.tan(math.radians(self.fovy_deg) / 2.0))

    def camera_matrix(self) -> np.ndarray:
        """3x3 intrinsics K for the rendered image, OpenCV pixel-centre convention."""
        f = self.fy_px
        return np.array(
            [[f, 0.0, (self.width - 1) / 2.0], [0.0, f, (self.height - 1) / 2.0], [0.0, 0.0, 1.0]]
        )


@dataclass(frozen=True, slots=True, kw_only=True)
class ImuSpec:
    """IMU mount in ``base_footprint`` (axes aligned with the base)."""

    xyz: tuple[float, float, float] = (0.0, 0.0, 0.2)
    rate_hz: float = field(default=100.0, metadata=rule(gt=0.0, le=500.0))


@dataclass(frozen=True, slots=True, kw_only=True)
class Limits:
    """Velocity (m/s, rad/s) and acceleration (m/s^2, rad/s^2) limits, thesis names."""

    max_vel_x: float = field(default=1.2, metadata=rule(gt=0.0))
    max_vel_y: float = field(default=0.5, metadata=rule(gt=0.0))
    max_vel_theta: float = field(default=1.0, metadata=rule(gt=0.0))
    acc_lim_x: float = field(default=0.5, metadata=rule(gt=0.0))
    acc_lim_y: float = field(default=0.5, metadata=rule(gt=0.0))
    acc_lim_theta: float = field(default=0.8, metadata=rule(gt=0.0))
    actuator_lag_s: float = field(default=0.05, metadata=rule(ge=0.0, le=2.0))


@dataclass(frozen=True, slots=True, kw_only=True)
class MecanumWheels:
    """Four mecanum wheels (rollers at 45 deg, "X" seen from above) at ``(+-x_m, +-y_m)``
    in ``base_footprint``; ``radius_m`` is the nominal rolling radius.

    Wheel order: front-left, front-right, rear-left, rear-right. A wheel's speed is its
    rim (surface) speed in m/s, ``radius_m`` times its angular speed.
    """

    x_m: float = field(default=0.35, metadata=rule(gt=0.0))
    y_m: float = field(default=0.30, metadata=rule(gt=0.0))
    radius_m: float = field(default=0.1, metadata=rule(gt=0.0, le=1.0))

    def positions(self) -> np.ndarray:
        """Wheel contact points ``(4, 2)`` (m) in ``base_footprint``, fl, fr, rl, rr."""
        x, y = self.x_m, self.y_m
        return np.array([[x, y], [x, -y], [-x, y], [-x, -y]])

    def jacobian(self) -> np.ndarray:
        """``(4, 3)``: wheel rim speeds (m/s) of a body twist ``(vx, vy, wz)`` (m/s, m/s, rad/s)."""
        k = self.x_m + self.y_m
        return np.array([[1.0, -1.0, -k], [1.0, 1.0, k], [1.0, 1.0, -k], [1.0, -1.0, k]])


@dataclass(frozen=True, slots=True, kw_only=True)
class ChargingPads:
    """The robot's charging contact plates on its front face (``x = length_m / 2``), at
    ``y = +-y_m`` and height ``z_m`` (m, ``base_footprint``); ``width_m`` x ``height_m`` each.
    A dock's spring-loaded contacts land on them (``amrdock.sim.world``)."""

    y_m: float = field(default=0.30, metadata=rule(gt=0.0))
    z_m: float = field(default=0.11, metadata=rule(gt=0.0))
    width_m: float = field(default=0.02, metadata=rule(gt=0.0))
    height_m: float = field(default=0.04, metadata=rule(gt=0.0))


@dataclass(frozen=True, slots=True, kw_only=True)
class RobotDescription:
    """An omnidirectional AMR: box body, lidars, camera, IMU and limits.

    All poses are in ``base_footprint`` (on the floor, at the body centre).
    """

    name: str
    length_m: float = field(default=1.0, metadata=rule(gt=0.0))
    width_m: float = field(default=0.8, metadata=rule(gt=0.0))
    height_m: float = field(default=0.4, metadata=rule(gt=0.0))
    ground_clearance_m: float = field(default=0.06, metadata=rule(ge=0.0))
    mass_kg: float = field(default=250.0, metadata=rule(gt=0.0))
    lidars: tuple[LidarSpec, ...]
    camera: CameraSpec = field(default_factory=CameraSpec)
    imu: ImuSpec = field(default_factory=ImuSpec)
    limits: Limits = field(default_factory=Limits)
    wheels: MecanumWheels = field(default_factory=MecanumWheels)
    charging_pads: ChargingPads = field(default_factory=ChargingPads)
    odom_rate_hz: float = field(default=50.0, metadata=rule(gt=0.0, le=500.0))

    def __post_init__(self) -> None:
        names = [lidar.name for lidar in self.lidars]
        if len(set(names)) != len(names):
            raise ValueError("lidars: lidar names must be unique")
        if not self.lidars:
            raise ValueError("lidars: at least one lidar is required")
        if self.wheels.x_m > self.length_m / 2 or self.wheels.y_m > self.width_m / 2:
            raise ValueError("wheels: the wheels must be within the footprint")
        if self.charging_pads.y_m + self.charging_pads.width_m / 2 > self.width_m / 2:
            raise ValueError("charging_pads: y_m: the plates must be within the robot's width")
        if not (self.ground_clearance_m < self.charging_pads.z_m < self.height_m):
            raise ValueError("charging_pads: z_m: must be between the ground clearance and the height")

    def footprint(self) -> np.ndarray:
        """Footprint polygon ``(4, 2)`` in ``base_footprint``, counter-clockwise."""
        hx, hy = self.length_m / 2.0, self.width_m / 2.0
        return np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]])


BUILTIN_ROBOTS = builtin_ids("robots")


def load_robot(id_or_path: str | Path) -> RobotDescription:
    """Load a built-in robot by id (``amr-v1``) or any robot YAML by path."""
    data, file = read_builtin_or_file(id_or_path, "robots", "robot")
    return from_mapping(RobotDescription, data, file=file)
