"""Scenario files: world, docks, start poses, routes, sensor noise and seed.

A scenario is a YAML document with a named, versioned ``id`` (``warehouse-v1``).
Built-ins live in ``amrdock/data/scenarios`` and are selected by id; any other
file is selected by path. Poses are in the ``map`` frame (which is the
simulator's world frame): ``[x_m, y_m, yaw_deg]``.
"""

from __future__ import annotations

import enum
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

from amrdock.config._validate import builtin_ids, from_mapping, read_builtin_or_file, rule
from amrdock.config.faults import FaultEntry
from amrdock.description.robot import load_robot
from amrdock.errors import ConfigError, ScenarioError
from amrdock.geometry.se2 import SE2
from amrdock.geometry.se3 import SE3

__all__ = [
    "BUILTIN_SCENARIOS",
    "BaseNoise",
    "Box",
    "CameraNoise",
    "Dock",
    "DockType",
    "ImuNoise",
    "LidarNoise",
    "Mannequin",
    "MarkerSpec",
    "MountError",
    "Noise",
    "ObstacleKind",
    "OdomNoise",
    "RackRow",
    "Scenario",
    "World",
    "load_scenario",
]

ID_PATTERN = re.compile(r"^[a-z][a-z0-9_]*-v[0-9]+$")
BUILTIN_SCENARIOS = builtin_ids("scenarios")  # every YAML in amrdock/data/scenarios


class ObstacleKind(enum.Enum):
    """What a box is; decides its colour and whether it is part of the static map."""

    WALL = "wall"
    RACK = "rack"
    PALLET = "pallet"
    BUILDING = "building"
    CLUTTER = "clutter"


@dataclass(frozen=True, slots=True, kw_only=True)
class Box:
    """A static box; ``center`` (m, map) of its footprint, ``size`` full extents (m)."""

    name: str
    center: tuple[float, float]
    size: tuple[float, float, float]
    yaw_deg: float = 0.0
    z_m: float = field(default=0.0, metadata=rule(ge=0.0))
    kind: ObstacleKind = ObstacleKind.CLUTTER

    def __post_init__(self) -> None:
        if min(self.size) <= 0.0:
            raise ValueError("size: every extent must be > 0")

    @property
    def pose(self) -> SE2:
        return SE2(self.center[0], self.center[1], math.radians(self.yaw_deg))


@dataclass(frozen=True, slots=True, kw_only=True)
class RackRow:
    """A row of pallet racks along +x from ``start``: uprights every ``bay_m`` and,
    with ``pallets``, a loaded pallet on the floor of every bay."""

    name: str
    start: tuple[float, float]
    bays: int = field(metadata=rule(ge=1))
    bay_m: float = field(default=2.7, metadata=rule(gt=0.5))
    depth_m: float = field(default=1.1, metadata=rule(gt=0.2))
    height_m: float = field(default=4.0, metadata=rule(gt=0.5))
    pallets: bool = True


@dataclass(frozen=True, slots=True, kw_only=True)
class Mannequin:
    """A person-sized cylinder; walks along ``waypoints`` (looped) at ``speed_mps`` if given."""

    name: str
    center: tuple[float, float]
    radius_m: float = field(default=0.25, metadata=rule(gt=0.05, le=1.0))
    height_m: float = field(default=1.75, metadata=rule(gt=0.2))
    waypoints: tuple[tuple[float, float], ...] = ()
    speed_mps: float = field(default=0.0, metadata=rule(ge=0.0, le=3.0))


@dataclass(frozen=True, slots=True, kw_only=True)
class World:
    """Room extents (``size``: x, y in m, from the map origin) with outer walls."""

    size: tuple[float, float]
    wall_height_m: float = field(default=3.0, metadata=rule(gt=0.0))
    wall_thickness_m: float = field(default=0.2, metadata=rule(gt=0.0))
    boxes: tuple[Box, ...] = ()
    rack_rows: tuple[RackRow, ...] = ()
    mannequins: tuple[Mannequin, ...] = ()

    def __post_init__(self) -> None:
        if not all(math.isfinite(v) and v > 0.0 for v in self.size):
            raise ValueError(f"size: both extents must be finite and > 0 m (got {list(self.size)})")


@dataclass(frozen=True, slots=True, kw_only=True)
class MarkerSpec:
    """A square fiducial on the dock.

    ``xyz`` (m) and ``rpy_deg`` place ``dock_marker`` (marker centre, z out of
    the face, x to the marker's right as seen by a viewer, y up) in the dock
    frame. ``size_m`` is the black square's side; ``quiet_zone_m`` the white
    margin around it.
    """

    id: int = field(metadata=rule(ge=0))
    dictionary: str = "DICT_5X5_250"
    size_m: float = field(default=0.15, metadata=rule(gt=0.01, le=2.0))
    quiet_zone_m: float = field(default=0.03, metadata=rule(ge=0.0))
    xyz: tuple[float, float, float] = (-0.10, 0.0, 0.35)
    rpy_deg: tuple[float, float, float] = (90.0, 0.0, 90.0)

    @property
    def in_dock(self) -> SE3:
        r, p, y = (math.radians(v) for v in self.rpy_deg)
        return SE3.from_xyz_rpy(self.xyz, (r, p, y))


@dataclass(frozen=True, slots=True, kw_only=True)
class DockType:
    """A dock design (Nav2 docking: types are separate from instances).

    The dock frame sits on the floor at the centre of the dock's front face, x
    pointing out of the dock toward an approaching robot. ``contact_in_dock``
    ``[x, y, yaw_deg]`` is where ``base_footprint`` must be when docked;
    ``staging_offset_m`` puts the staging pose that far out along the dock's x.
    """

    markers: tuple[MarkerSpec, ...]
    contact_in_dock: tuple[float, float, float] = (0.85, 0.0, 180.0)
    staging_offset_m: float = field(default=1.0, metadata=rule(gt=0.0))
    width_m: float = field(default=0.9, metadata=rule(gt=0.1))
    backboard_height_m: float = field(default=0.7, metadata=rule(gt=0.1))
    lip_length_m: float = field(default=0.3, metadata=rule(ge=0.0))
    lip_height_m: float = field(default=0.03, metadata=rule(ge=0.0))

    def __post_init__(self) -> None:
        if not self.markers:
            raise ValueError("markers: a dock type needs at least one marker")
        ids = [m.id for m in self.markers]
        if len(set(ids)) != len(ids):
            raise ValueError("markers: marker ids must be unique")

    @property
    def contact(self) -> SE2:
        """``dock_contact`` in the dock frame."""
        x, y, yaw = self.contact_in_dock
        return SE2(x, y, math.radians(yaw))

    def contact_in_marker(self, index: int = 0) -> SE3:
        """``dock_contact`` (on the floor) in the frame of marker ``index``."""
        c = self.contact
        contact3 = SE3.from_xyz_rpy((c.x, c.y, 0.0), (0.0, 0.0, c.yaw))
        return self.markers[index].in_dock.inverse() * contact3


@dataclass(frozen=True, slots=True, kw_only=True)
class Dock:
    """A dock instance: ``pose`` ``[x, y, yaw_deg]`` of its dock frame in ``map``."""

    id: str
    type: str
    pose: tuple[float, float, float]

    @property
    def pose_se2(self) -> SE2:
        return SE2(self.pose[0], self.pose[1], math.radians(self.pose[2]))


@dataclass(frozen=True, slots=True, kw_only=True)
class LidarNoise:
    range_std_m: float = field(default=0.01, metadata=rule(ge=0.0))
    dropout_prob: float = field(default=0.002, metadata=rule(ge=0.0, le=1.0))
    sweep_chunks: int = field(default=2, metadata=rule(ge=1, le=64))


@dataclass(frozen=True, slots=True, kw_only=True)
class MountError:
    """The camera's true mount off its nominal (URDF) pose: ``camera_link`` true in nominal.

    ``xyz_m`` (m) and ``rpy_deg`` (deg, fixed-axis roll, pitch, yaw) in the nominal
    ``camera_link`` frame (x forward, y left, z up). Only the simulator renders from the
    perturbed pose; the stack keeps the nominal extrinsic (URDF, TF, CameraInfo).
    """

    xyz_m: tuple[float, float, float] = field(default=(0.0, 0.0, 0.0), metadata=rule(ge=-0.05, le=0.05))
    rpy_deg: tuple[float, float, float] = field(default=(0.0, 0.0, 0.0), metadata=rule(ge=-5.0, le=5.0))

    @property
    def true_in_nominal(self) -> SE3:
        """The true ``camera_link`` in the nominal one."""
        r, p, y = (math.radians(v) for v in self.rpy_deg)
        return SE3.from_xyz_rpy(self.xyz_m, (r, p, y))


@dataclass(frozen=True, slots=True, kw_only=True)
class CameraNoise:
    """The onboard camera's errors (``amrdock.sim.camera_model``, ``amrdock.sim.image_formation``).

    Sensor: ``pixel_std`` Gaussian read noise (DN, 0-255 scale), ``shot_noise``
    signal-dependent noise (variance in DN per DN of signal), ``blur_sigma_px``
    the lens's blur (Gaussian PSF, px), ``exposure`` a gain on linear intensity,
    ``gamma`` the camera's transfer curve (``out = linear ** (1 / gamma)``; 2.2 =
    the render's own), ``jpeg_quality`` (1-100; 0 = raw); with any of
    ``shot_noise``, ``exposure``, ``gamma``, ``jpeg_quality`` set, blur and noise act in
    linear light (``amrdock.sim.image_formation``), else on the render. A rolling shutter
    (``rolling_shutter_line_s`` s per row, 0 = global; the approximation uses the
    true twist and objects at ``rolling_shutter_depth_m``).
    Lens: ``distortion`` the true plumb_bob (k1, k2, p1, p2, k3) of the rendered image.
    Calibration (what ``/camera/camera_info`` publishes; rendering uses the truth):
    fx, fy off by ``calibration_focal_error`` (relative), cx, cy off by
    ``calibration_principal_error_px``, distortion coefficients scaled by
    ``1 + calibration_distortion_residual``. ``mount_error``: the true mount off its
    nominal pose (:class:`MountError`). All off by default.
    """

    pixel_std: float = field(default=2.0, metadata=rule(ge=0.0, le=50.0))
    blur_sigma_px: float = field(default=0.0, metadata=rule(ge=0.0, le=10.0))
    shadows: bool = False
    mount_error: MountError = field(default_factory=MountError)
    shot_noise: float = field(default=0.0, metadata=rule(ge=0.0, le=10.0))
    exposure: float = field(default=1.0, metadata=rule(gt=0.0, le=8.0))
    gamma: float = field(default=2.2, metadata=rule(ge=0.5, le=5.0))
    jpeg_quality: int = field(default=0, metadata=rule(ge=0, le=100))
    rolling_shutter_line_s: float = field(default=0.0, metadata=rule(ge=0.0, le=1e-3))
    rolling_shutter_depth_m: float = field(default=1.5, metadata=rule(gt=0.05, le=100.0))
    distortion: tuple[float, float, float, float, float] = field(
        default=(0.0, 0.0, 0.0, 0.0, 0.0), metadata=rule(ge=-5.0, le=5.0)
    )
    calibration_focal_error: float = field(default=0.0, metadata=rule(ge=-0.1, le=0.1))
    calibration_principal_error_px: tuple[float, float] = field(
        default=(0.0, 0.0), metadata=rule(ge=-50.0, le=50.0)
    )
    calibration_distortion_residual: float = field(default=0.0, metadata=rule(ge=-1.0, le=1.0))

    def __post_init__(self) -> None:
        k1, k2, _p1, _p2, k3 = self.distortion
        for i in range(301):  # normalized radius up to 1.5 (56 deg off axis)
            r2 = (1.5 * i / 300) ** 2
            if 1.0 + 3.0 * k1 * r2 + 5.0 * k2 * r2**2 + 7.0 * k3 * r2**3 <= 0.05:  # d(r radial)/dr
                raise ValueError(
                    "distortion: the radial model r (1 + k1 r^2 + k2 r^4 + k3 r^6) must increase out to"
                    f" r = 1.5 for the image to be invertible (it folds at r = {math.sqrt(r2):.2f})"
                )


@dataclass(frozen=True, slots=True, kw_only=True)
class OdomNoise:
    """AMCL-style odometry noise (nav2 omni model): alpha1 rot<-rot, alpha2 rot<-trans,
    alpha3 trans<-trans, alpha4 trans<-rot, alpha5 strafe<-trans."""

    alpha1: float = field(default=0.02, metadata=rule(ge=0.0))
    alpha2: float = field(default=0.01, metadata=rule(ge=0.0))
    alpha3: float = field(default=0.02, metadata=rule(ge=0.0))
    alpha4: float = field(default=0.01, metadata=rule(ge=0.0))
    alpha5: float = field(default=0.01, metadata=rule(ge=0.0))


@dataclass(frozen=True, slots=True, kw_only=True)
class ImuNoise:
    gyro_std_rps: float = field(default=0.002, metadata=rule(ge=0.0))
    gyro_bias_std_rps: float = field(default=0.002, metadata=rule(ge=0.0))
    gyro_bias_walk_rps: float = field(default=1e-5, metadata=rule(ge=0.0))
    accel_std_mps2: float = field(default=0.02, metadata=rule(ge=0.0))


@dataclass(frozen=True, slots=True, kw_only=True)
class BaseNoise:
    """The drive as real ones are (``amrdock.sim.plant``); all zeros is the ideal base.

    ``latency_s``: command latency (s). Per wheel (rim speed, m/s, of the robot's mecanum
    wheels): setpoints below ``wheel_deadband_mps`` do not turn the wheel, setpoints are
    quantized to ``wheel_quantum_mps``, and each wheel's effective rolling radius is off
    by a seeded gain error of std ``wheel_gain_std`` (fraction; 0.01: about 2 % at 2 sigma,
    clipped at 3 sigma). A wheel on a dock's lip
    edge (within ``lip_zone_m`` of it) loses a seeded fraction of its traction, drawn
    uniformly up to ``lip_slip_max`` on each crossing.
    """

    latency_s: float = field(default=0.03, metadata=rule(ge=0.0, le=0.5))
    wheel_deadband_mps: float = field(default=0.003, metadata=rule(ge=0.0, le=0.05))
    wheel_quantum_mps: float = field(default=0.0005, metadata=rule(ge=0.0, le=0.01))
    wheel_gain_std: float = field(default=0.01, metadata=rule(ge=0.0, le=0.2))
    lip_slip_max: float = field(default=0.3, metadata=rule(ge=0.0, lt=1.0))
    lip_zone_m: float = field(default=0.06, metadata=rule(gt=0.0, le=1.0))


@dataclass(frozen=True, slots=True, kw_only=True)
class Noise:
    lidar: LidarNoise = field(default_factory=LidarNoise)
    camera: CameraNoise = field(default_factory=CameraNoise)
    odom: OdomNoise = field(default_factory=OdomNoise)
    imu: ImuNoise = field(default_factory=ImuNoise)
    base: BaseNoise = field(default_factory=BaseNoise)


@dataclass(frozen=True, slots=True, kw_only=True)
class Scenario:
    """A complete, validated scenario."""

    id: str
    version: int = field(metadata=rule(ge=1))
    description: str = ""
    seed: int = field(default=0, metadata=rule(ge=0))
    robot: str = "amr-v1"
    world: World
    dock_types: dict[str, DockType]
    docks: tuple[Dock, ...]
    starts: dict[str, tuple[float, float, float]]
    routes: dict[str, tuple[tuple[float, float], ...]] = field(default_factory=dict)
    noise: Noise = field(default_factory=Noise)
    faults: tuple[FaultEntry, ...] = ()  # injected by the simulator (amrdock.config.faults)

    def __post_init__(self) -> None:
        if not ID_PATTERN.match(self.id):
            raise ValueError("id: must look like name-vN (lowercase, versioned)")
        if not self.id.endswith(f"-v{self.version}"):
            raise ValueError(f"version: must match the id's -vN suffix ({self.id})")
        for i, dock in enumerate(self.docks):
            if dock.type not in self.dock_types:
                raise ValueError(f"docks: docks[{i}].type {dock.type!r} is not in dock_types")
        if not self.docks:
            raise ValueError("docks: at least one dock is required")
        if not self.starts:
            raise ValueError("starts: at least one start pose is required")

    def start_pose(self, name: str) -> SE2:
        if name not in self.starts:
            raise ConfigError(self.id, f"starts.{name}", f"no such start (known: {', '.join(self.starts)})")
        x, y, yaw = self.starts[name]
        return SE2(x, y, math.radians(yaw))

    def dock(self, dock_id: str | None = None) -> Dock:
        if dock_id is None:
            return self.docks[0]
        for d in self.docks:
            if d.id == dock_id:
                return d
        raise ConfigError(self.id, "docks", f"no dock with id {dock_id!r}")

    def contact_in_map(self, dock_id: str | None = None) -> SE2:
        """``dock_contact`` of a dock in ``map``."""
        d = self.dock(dock_id)
        return d.pose_se2 * self.dock_types[d.type].contact

    def staging_in_map(self, dock_id: str | None = None) -> SE2:
        """Staging pose: the contact pose moved ``staging_offset_m`` out along the dock's x."""
        d = self.dock(dock_id)
        dt = self.dock_types[d.type]
        c = dt.contact
        return d.pose_se2 * SE2(c.x + dt.staging_offset_m, c.y, c.yaw)


def _check_world(sc: Scenario, file: str) -> None:
    sx, sy = sc.world.size
    for name, (x, y, _yaw) in sc.starts.items():
        if not (0.0 < x < sx and 0.0 < y < sy):
            raise ScenarioError(
                file, f"starts.{name}", f"pose ({x}, {y}) is outside the world 0..{sx} x 0..{sy}"
            )
    for i, dock in enumerate(sc.docks):
        x, y, _ = dock.pose
        if not (0.0 <= x <= sx and 0.0 <= y <= sy):
            raise ScenarioError(file, f"docks[{i}].pose", "dock is outside the world")


def _check_references(sc: Scenario, file: str) -> None:
    """The robot and every marker dictionary and id exist (checked here, not when a run needs them)."""
    from amrdock.perception.markers import aruco_dictionary  # noqa: PLC0415 (OpenCV only once a file is loaded)

    try:
        load_robot(sc.robot)
    except ConfigError as exc:
        raise ScenarioError(file, "robot", f"unknown robot {sc.robot!r} ({exc.rule})") from None
    for name, dock_type in sc.dock_types.items():
        for i, marker in enumerate(dock_type.markers):
            key = f"dock_types.{name}.markers[{i}]"
            try:
                ids = int(aruco_dictionary(marker.dictionary).bytesList.shape[0])
            except ConfigError as exc:
                raise ScenarioError(file, f"{key}.dictionary", exc.rule) from None
            if marker.id >= ids:
                raise ScenarioError(
                    file, f"{key}.id", f"must be < {ids}, the size of {marker.dictionary} (got {marker.id})"
                )


def load_scenario(id_or_path: str | Path) -> Scenario:
    """Load a built-in scenario by id or any scenario YAML by path.

    Raises:
        ConfigError: naming the file, the dotted key and the rule broken.
    """
    data, file = read_builtin_or_file(id_or_path, "scenarios", "scenario")
    sc = from_mapping(Scenario, data, file=file)
    _check_world(sc, file)
    _check_references(sc, file)
    return sc
