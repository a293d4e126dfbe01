"""The stack's configuration: one ROS 2 parameter file, one section per node.

Sections (``node: ros__parameters: {...}``), each validated into a frozen
dataclass; a missing section takes its defaults, an unknown section or key is
an error naming the file, the dotted key and the rule:

========================= ======================================================
``stack``                 :class:`StackParams`: which localizer, node rates/phases
``scan_merger``           :class:`~amrdock.scan.merge.MergerParams` (deskew on by default)
``ekf_filter_node``       :class:`~amrdock.localization.EkfParams`
``localizer``             :class:`~amrdock.stack.nodes.localizer.LocalizerNodeParams`
``amcl``                  :class:`~amrdock.localization.AmclParams` (nav2_amcl names)
``neo_localization2_node`` :class:`~amrdock.localization.NeoLocalizationParams`
``dock_perception``       :class:`~amrdock.perception.pipeline.PipelineParams`
``cmd_vel_mux``           :class:`~amrdock.stack.nodes.mux.MuxParams`
``navigator``             :class:`~amrdock.stack.nodes.navigation.NavigatorParams`: recoveries
``controller_server``     :class:`~amrdock.stack.nodes.navigation.ControllerServerParams`: follower
``planner_server``        :class:`~amrdock.navigation.PlannerParams`
``global_costmap``        :class:`~amrdock.navigation.CostmapParams` (whole map, ``map``)
``local_costmap``         :class:`~amrdock.navigation.CostmapParams` (rolling, ``odom``)
``safety``                :class:`~amrdock.control.ProtectiveFieldParams` (footprint: the robot's)
``docking_server``        :class:`~amrdock.stack.nodes.docking.DockingServerParams`: controller, behaviour
``localization_monitor``  :class:`~amrdock.localization.health.LocalizationMonitorParams`: health
========================= ======================================================

A present section starts from the stack's default of that section (e.g. the
local costmap's rolling window) and overrides the keys it names.

The built-in files ``thesis`` and ``amr-v1`` (``amrdock/data/params``) are
selectable by id wherever a file is accepted.
"""

from __future__ import annotations

import dataclasses
import enum
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from amrdock.config import read_builtin_or_file, ros_params_from_mapping, rule
from amrdock.control import ProtectiveFieldParams
from amrdock.errors import ConfigError
from amrdock.localization import AmclParams, EkfParams, NeoLocalizationParams
from amrdock.localization.health import LocalizationMonitorParams
from amrdock.navigation import CostmapParams, PlannerParams, local_costmap_params
from amrdock.perception.pipeline import PipelineParams
from amrdock.scan.merge import MergerParams
from amrdock.stack.nodes.docking import DockingServerParams
from amrdock.stack.nodes.localizer import LocalizerNodeParams
from amrdock.stack.nodes.mux import MuxParams
from amrdock.stack.nodes.navigation import ControllerServerParams, NavigatorParams, global_costmap_params

__all__ = ["LocalizerKind", "StackConfig", "StackParams", "load_stack_config"]


class LocalizerKind(enum.Enum):
    """The registered localizer the stack runs (``amrdock.localization.default_registry``)."""

    SCAN_MATCHER = "scan_matcher"
    AMCL = "amcl"


@dataclass(frozen=True, slots=True, kw_only=True)
class StackParams:
    """Which implementations run and when (rates in Hz, phases in s from the start).

    The merger runs half an EKF period after it, so that every cloud's stamp has an
    ``odom -> base_footprint`` of exactly that stamp in TF.
    """

    localizer: LocalizerKind = LocalizerKind.SCAN_MATCHER
    perception: bool = True
    navigation: bool = True
    docking: bool = True  # needs perception and navigation
    safety: bool = True
    dock_type: str = ""  # the dock type the perception looks for ("": the database's only type)
    merger_rate_hz: float = field(default=25.0, metadata=rule(gt=0.0, le=200.0))
    merger_phase_s: float = field(default=0.02, metadata=rule(ge=0.0, le=1.0))
    ekf_phase_s: float = field(default=0.0, metadata=rule(ge=0.0, le=1.0))


STACK_SCHEMA: dict[str, type[Any]] = {
    "stack": StackParams,
    "scan_merger": MergerParams,
    "ekf_filter_node": EkfParams,
    "localizer": LocalizerNodeParams,
    "amcl": AmclParams,
    "neo_localization2_node": NeoLocalizationParams,
    "dock_perception": PipelineParams,
    "cmd_vel_mux": MuxParams,
    "navigator": NavigatorParams,
    "controller_server": ControllerServerParams,
    "planner_server": PlannerParams,
    "global_costmap": CostmapParams,
    "local_costmap": CostmapParams,
    "safety": ProtectiveFieldParams,
    "docking_server": DockingServerParams,
    "localization_monitor": LocalizationMonitorParams,
}


def _section_defaults() -> dict[str, object]:
    """Where the stack's default of a section differs from its dataclass's own."""
    return {
        "scan_merger": MergerParams(deskew=True),  # deskewed with the EKF's twist
        "global_costmap": global_costmap_params(),
        "local_costmap": local_costmap_params(),
    }


@dataclass(frozen=True, slots=True, kw_only=True)
class StackConfig:
    """The whole robot software's parameters (one attribute per section, see the module)."""

    stack: StackParams = field(default_factory=StackParams)
    scan_merger: MergerParams = field(default_factory=lambda: MergerParams(deskew=True))
    ekf_filter_node: EkfParams = field(default_factory=EkfParams)
    localizer: LocalizerNodeParams = field(default_factory=LocalizerNodeParams)
    amcl: AmclParams = field(default_factory=AmclParams)
    neo_localization2_node: NeoLocalizationParams = field(default_factory=NeoLocalizationParams)
    dock_perception: PipelineParams = field(default_factory=PipelineParams)
    cmd_vel_mux: MuxParams = field(default_factory=MuxParams)
    navigator: NavigatorParams = field(default_factory=NavigatorParams)
    controller_server: ControllerServerParams = field(default_factory=ControllerServerParams)
    planner_server: PlannerParams = field(default_factory=PlannerParams)
    global_costmap: CostmapParams = field(default_factory=global_costmap_params)
    local_costmap: CostmapParams = field(default_factory=local_costmap_params)
    safety: ProtectiveFieldParams = field(default_factory=ProtectiveFieldParams)
    docking_server: DockingServerParams = field(default_factory=DockingServerParams)
    localization_monitor: LocalizationMonitorParams = field(default_factory=LocalizationMonitorParams)
    source: str = "<defaults>"  # the file it came from (for messages)

    def with_localizer(self, kind: LocalizerKind | str) -> StackConfig:
        """The same configuration running another localizer."""
        return replace(self, stack=replace(self.stack, localizer=LocalizerKind(kind)))


def load_stack_config(path: str | Path | None = None) -> StackConfig:
    """Load the stack configuration from a ROS 2 parameter file or a built-in id
    (``None``: every default). Unknown sections and keys are errors."""
    raw: dict[str, Any] = {}
    file = "<defaults>"
    if path is not None:
        data, file = read_builtin_or_file(path, "params", "parameter")
        if data is not None and not isinstance(data, dict):
            raise ConfigError(file, "", "top level must be a mapping of node names")
        raw = dict(data or {})
    defaults = _section_defaults()
    sections_raw = dict(raw)
    for node, default in defaults.items():
        section = raw.get(node)
        if isinstance(section, dict) and isinstance(section.get("ros__parameters"), dict):
            base = _plain(dataclasses.asdict(default))  # type: ignore[call-overload]
            assert isinstance(base, dict)
            sections_raw[node] = {"ros__parameters": _merge(base, section["ros__parameters"])}
    sections = ros_params_from_mapping(sections_raw, STACK_SCHEMA, file=file, allow_unknown_nodes=False)
    for node, default in defaults.items():
        if node not in raw:
            sections[node] = default
    return StackConfig(**sections, source=file)


def _plain(value: object) -> object:
    """``asdict`` output as YAML would give it (enums as their values, tuples as lists)."""
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if isinstance(value, enum.Enum):
        return value.value
    return value


def _merge(base: dict[str, Any], over: dict[str, Any]) -> dict[str, Any]:
    """``over`` on top of ``base``, nested mappings merged key by key."""
    out = dict(base)
    for k, v in over.items():
        out[k] = _merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out
