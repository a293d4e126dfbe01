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
========================= ======================================================

The built-in files ``thesis`` and ``amr-v1`` (``amrdock/data/params``) are
selectable by id wherever a file is accepted.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from amrdock.config import read_builtin_or_file, ros_params_from_mapping, rule
from amrdock.errors import ConfigError
from amrdock.localization import AmclParams, EkfParams, NeoLocalizationParams
from amrdock.perception.pipeline import PipelineParams
from amrdock.scan.merge import MergerParams
from amrdock.stack.nodes.localizer import LocalizerNodeParams
from amrdock.stack.nodes.mux import MuxParams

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
}

# where the stack's defaults differ from a component's own: the merger deskews with the EKF's twist
_STACK_DEFAULTS: dict[str, dict[str, Any]] = {"scan_merger": {"deskew": True}}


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
    for node, extra in _STACK_DEFAULTS.items():
        section = raw.get(node)
        if isinstance(section, dict) and isinstance(section.get("ros__parameters"), dict):
            raw[node] = {"ros__parameters": extra | section["ros__parameters"]}
        elif node not in raw:
            raw[node] = {"ros__parameters": dict(extra)}
    sections = ros_params_from_mapping(raw, STACK_SCHEMA, file=file, allow_unknown_nodes=False)
    return StackConfig(**sections, source=file)
