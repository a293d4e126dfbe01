"""Dock database in the Nav2 docking layout: dock *types* (plugins) separate from dock *instances*.

File format (a ROS 2 parameter file of ``docking_server``, as Nav2's
``opennav_docking`` reads it; keys of Nav2 itself that do not concern the
database are accepted and ignored)::

    docking_server:
      ros__parameters:
        dock_plugins: [aruco_vee3_v1]
        aruco_vee3_v1:                        # a dock type
          plugin: amrdock::ArucoMarkerDock
          contact_in_dock: [0.90, 0.0, 3.14159]  # x_m, y_m, yaw_rad of dock_contact in the dock frame
          staging_offset_m: 1.0
          markers:                            # marker ids, sizes and marker-to-contact transforms
            - {id: 7, dictionary: DICT_5X5_250, size_m: 0.18,
               contact_in_marker_xyz: [0.0, -0.35, 0.9], contact_in_marker_rpy: [1.5708, 0.0, -1.5708]}
        docks: [dock_1]
        dock_1:                               # a dock instance
          type: aruco_vee3_v1
          frame: map
          pose: [0.3, 4.0, 0.0]               # x_m, y_m, theta_rad of the dock frame in ``frame``

Frames: the dock frame is on the floor at the dock's front face, x out of the
dock; ``dock_contact`` is where ``base_footprint`` must be when docked; a
marker frame has x right, y up, z out of the face. ``contact_in_marker_*``
is the pose of ``dock_contact`` in the marker frame (URDF ``rpy``: fixed-axis
roll, pitch, yaw, radians). Every error names the file and the dotted key.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import yaml

from amrdock.config._validate import from_mapping, read_yaml, rule
from amrdock.errors import ConfigError
from amrdock.geometry.se2 import SE2
from amrdock.geometry.se3 import SE3, matrix_to_rpy
from amrdock.perception.markers import aruco_dictionary
from amrdock.perception.pose import Rig, RigMarker

__all__ = [
    "DockDatabase",
    "DockInstance",
    "DockMarker",
    "DockTypeEntry",
    "ScenarioDocks",
    "dock_database_from_scenario",
    "dock_database_yaml",
    "load_dock_database",
    "parse_dock_database",
]

NODE = "docking_server"
PLUGIN = "amrdock::ArucoMarkerDock"
# opennav_docking's own docking_server parameters: accepted and ignored here.
NAV2_SERVER_KEYS = frozenset(
    {
        "use_sim_time",
        "controller_frequency",
        "initial_perception_timeout",
        "wait_charge_timeout",
        "dock_approach_timeout",
        "undock_linear_tolerance",
        "undock_angular_tolerance",
        "max_retries",
        "base_frame",
        "fixed_frame",
        "dock_backwards",
        "dock_prestaging_tolerance",
        "dock_database",
        "controller",
        "rotate_to_dock",
        "odom_topic",
        "odom_duration",
    }
)


@dataclass(frozen=True, slots=True, kw_only=True)
class DockMarker:
    """One marker of a dock type: id, dictionary, black-square side and the contact in its frame."""

    id: int = field(metadata=rule(ge=0))
    dictionary: str = "DICT_5X5_250"
    size_m: float = field(metadata=rule(gt=0.005, le=2.0))
    contact_in_marker_xyz: tuple[float, float, float]
    contact_in_marker_rpy: tuple[float, float, float]

    def __post_init__(self) -> None:
        try:
            d = aruco_dictionary(self.dictionary)
        except ConfigError as exc:
            raise ValueError(f"dictionary: {exc.rule}") from None
        if self.id >= int(d.bytesList.shape[0]):
            raise ValueError(f"id: {self.id} is not in {self.dictionary} ({d.bytesList.shape[0]} ids)")

    @property
    def contact_in_marker(self) -> SE3:
        """``dock_contact`` in this marker's frame."""
        return SE3.from_xyz_rpy(self.contact_in_marker_xyz, self.contact_in_marker_rpy)


@dataclass(frozen=True, slots=True, kw_only=True)
class DockTypeEntry:
    """A dock design (Nav2 dock plugin section)."""

    plugin: str = PLUGIN
    markers: tuple[DockMarker, ...]
    contact_in_dock: tuple[float, float, float] = (0.9, 0.0, math.pi)
    staging_offset_m: float = field(default=1.0, metadata=rule(gt=0.0))

    def __post_init__(self) -> None:
        if self.plugin != PLUGIN:
            raise ValueError(f"plugin: only {PLUGIN} is implemented (got {self.plugin!r})")
        if not self.markers:
            raise ValueError("markers: a dock type needs at least one marker")
        keys = [(m.dictionary, m.id) for m in self.markers]
        if len(set(keys)) != len(keys):
            raise ValueError("markers: marker ids must be unique per dictionary")

    @property
    def contact(self) -> SE2:
        """``dock_contact`` in the dock frame."""
        return SE2(*self.contact_in_dock)

    def rig(self) -> Rig:
        """The markers in the ``dock_contact`` frame (the estimator's rig frame)."""
        return Rig(
            tuple(
                RigMarker(m.id, m.dictionary, m.size_m, m.contact_in_marker.inverse()) for m in self.markers
            )
        )


@dataclass(frozen=True, slots=True, kw_only=True)
class DockInstance:
    """A dock instance: its type, the frame its pose is in and ``pose`` ``[x_m, y_m, theta_rad]``."""

    type: str
    frame: str = "map"
    pose: tuple[float, float, float] = (0.0, 0.0, 0.0)
    id: str = ""

    def __post_init__(self) -> None:
        if not self.frame:
            raise ValueError("frame: must not be empty")

    @property
    def pose_se2(self) -> SE2:
        return SE2(*self.pose)


@dataclass(frozen=True, slots=True)
class DockDatabase:
    """Dock types by name and dock instances by name."""

    types: Mapping[str, DockTypeEntry]
    docks: Mapping[str, DockInstance]

    def dock(self, name: str) -> tuple[DockInstance, DockTypeEntry]:
        """The instance ``name`` and its type; :class:`ConfigError` (key ``docks``) if unknown."""
        if name not in self.docks:
            raise ConfigError(
                "<dock database>", "docks", f"no dock named {name!r} (known: {', '.join(self.docks)})"
            )
        inst = self.docks[name]
        return inst, self.types[inst.type]

    def contact_in_frame(self, name: str) -> SE2:
        """Expected ``dock_contact`` of instance ``name`` in its ``frame``."""
        inst, dtype = self.dock(name)
        return inst.pose_se2 * dtype.contact


def _names(value: object, file: str, key: str) -> list[str]:
    if not isinstance(value, list) or not all(isinstance(v, str) and v for v in value):
        raise ConfigError(file, key, "must be a list of names")
    if len(set(value)) != len(value):
        raise ConfigError(file, key, "names must be unique")
    return list(value)


def parse_dock_database(data: object, *, file: str) -> DockDatabase:
    """Validate a parsed YAML document (see the module docstring) into a :class:`DockDatabase`."""
    if not isinstance(data, Mapping) or set(data) != {NODE}:
        raise ConfigError(file, "", f"top level must be exactly one key, {NODE}")
    node = data[NODE]
    if not isinstance(node, Mapping) or set(node) != {"ros__parameters"}:
        raise ConfigError(file, NODE, "must contain exactly one key, ros__parameters")
    params = node["ros__parameters"]
    prefix = f"{NODE}.ros__parameters"
    if not isinstance(params, Mapping):
        raise ConfigError(file, prefix, "must be a mapping")
    for required in ("dock_plugins", "docks"):
        if required not in params:
            raise ConfigError(file, f"{prefix}.{required}", "required key is missing")
    plugins = _names(params["dock_plugins"], file, f"{prefix}.dock_plugins")
    docks = _names(params["docks"], file, f"{prefix}.docks")
    if not plugins:
        raise ConfigError(file, f"{prefix}.dock_plugins", "at least one dock type is required")
    if not docks:
        raise ConfigError(file, f"{prefix}.docks", "at least one dock is required")
    clash = set(plugins) & set(docks)
    if clash:
        raise ConfigError(file, f"{prefix}.docks", f"names used both as dock type and dock: {sorted(clash)}")
    for k in params:
        if k not in (*plugins, *docks, "dock_plugins", "docks") and k not in NAV2_SERVER_KEYS:
            raise ConfigError(
                file, f"{prefix}.{k}", "unknown key (not a listed dock type, dock or Nav2 parameter)"
            )
    types: dict[str, DockTypeEntry] = {}
    for name in plugins:
        if name not in params:
            raise ConfigError(file, f"{prefix}.{name}", "dock type listed in dock_plugins has no section")
        types[name] = from_mapping(DockTypeEntry, params[name], file=file, prefix=f"{prefix}.{name}")
    instances: dict[str, DockInstance] = {}
    for name in docks:
        if name not in params:
            raise ConfigError(file, f"{prefix}.{name}", "dock listed in docks has no section")
        inst = from_mapping(DockInstance, params[name], file=file, prefix=f"{prefix}.{name}")
        if inst.type not in types:
            raise ConfigError(
                file, f"{prefix}.{name}.type", f"{inst.type!r} is not in dock_plugins ({', '.join(plugins)})"
            )
        instances[name] = inst
    return DockDatabase(types, instances)


def load_dock_database(path: str | Path) -> DockDatabase:
    """Load and validate a dock database file; errors name the file, the dotted key and the rule."""
    return parse_dock_database(read_yaml(path), file=str(path))


class _MarkerSource(Protocol):
    """A marker of a dock type (``amrdock.config.scenario.MarkerSpec``)."""

    @property
    def id(self) -> int: ...
    @property
    def dictionary(self) -> str: ...
    @property
    def size_m(self) -> float: ...
    @property
    def in_dock(self) -> SE3:
        """Marker pose in the dock frame."""
        ...


class _DockTypeSource(Protocol):
    """A dock type (``amrdock.config.scenario.DockType``)."""

    @property
    def markers(self) -> Sequence[_MarkerSource]: ...
    @property
    def contact(self) -> SE2:
        """``dock_contact`` in the dock frame."""
        ...

    @property
    def staging_offset_m(self) -> float: ...


class _DockSource(Protocol):
    """A dock instance (``amrdock.config.scenario.Dock``)."""

    @property
    def id(self) -> str: ...
    @property
    def type(self) -> str: ...
    @property
    def pose_se2(self) -> SE2:
        """Dock frame pose in ``map``."""
        ...


class ScenarioDocks(Protocol):
    """What :func:`dock_database_from_scenario` reads of a scenario.

    Structural, so that perception (a core layer) does not import
    ``amrdock.config.scenario``; :class:`~amrdock.config.scenario.Scenario` satisfies it.
    """

    @property
    def dock_types(self) -> Mapping[str, _DockTypeSource]: ...
    @property
    def docks(self) -> Sequence[_DockSource]: ...


def dock_database_from_scenario(sc: ScenarioDocks) -> DockDatabase:
    """The dock database of a scenario (types and instances; poses in ``map``)."""
    types: dict[str, DockTypeEntry] = {}
    for name, dt in sc.dock_types.items():
        c = dt.contact
        contact3 = SE3.from_xyz_rpy((c.x, c.y, 0.0), (0.0, 0.0, c.yaw))
        markers = []
        for mk in dt.markers:
            cm = mk.in_dock.inverse() * contact3
            rpy = matrix_to_rpy(cm.rotation)
            markers.append(
                DockMarker(
                    id=mk.id,
                    dictionary=mk.dictionary,
                    size_m=mk.size_m,
                    contact_in_marker_xyz=(
                        float(cm.translation[0]),
                        float(cm.translation[1]),
                        float(cm.translation[2]),
                    ),
                    contact_in_marker_rpy=rpy,
                )
            )
        types[name] = DockTypeEntry(
            markers=tuple(markers), contact_in_dock=(c.x, c.y, c.yaw), staging_offset_m=dt.staging_offset_m
        )
    docks = {
        d.id: DockInstance(type=d.type, frame="map", pose=(d.pose_se2.x, d.pose_se2.y, d.pose_se2.yaw))
        for d in sc.docks
    }
    return DockDatabase(types, docks)


def dock_database_yaml(db: DockDatabase) -> str:
    """The database as a ``docking_server`` parameter file (what :func:`load_dock_database` reads)."""
    params: dict[str, Any] = {"dock_plugins": list(db.types), "docks": list(db.docks)}
    for name, t in db.types.items():
        params[name] = {
            "plugin": t.plugin,
            "contact_in_dock": [float(v) for v in t.contact_in_dock],
            "staging_offset_m": float(t.staging_offset_m),
            "markers": [
                {
                    "id": m.id,
                    "dictionary": m.dictionary,
                    "size_m": float(m.size_m),
                    "contact_in_marker_xyz": [round(float(v), 9) for v in m.contact_in_marker_xyz],
                    "contact_in_marker_rpy": [round(float(v), 9) for v in m.contact_in_marker_rpy],
                }
                for m in t.markers
            ],
        }
    for name, d in db.docks.items():
        params[name] = {"type": d.type, "frame": d.frame, "pose": [float(v) for v in d.pose]}
        if d.id:
            params[name]["id"] = d.id
    return yaml.safe_dump({NODE: {"ros__parameters": params}}, sort_keys=False, default_flow_style=None)
