"""The stack's parameters as ROS 2 parameters, with the core's names.

The core reads one ROS 2 parameter file (``node: ros__parameters: {...}``,
:func:`amrdock.stack.config.load_stack_config`); the same file is a ROS 2 params file.
:func:`node_parameters` turns the resolved :class:`StackConfig` into what each rclpy node
declares: a section whose name is the node's is declared as is (``ekf_filter_node``'s
``frequency``), the other sections a node runs are declared under their section name
(``navigation``'s ``planner_server.tolerance``, ``localizer``'s ``amcl.max_particles``),
nested keys joined with ``.`` as ROS 2 does. Values ROS 2 parameters cannot hold (lists of
lists, mixed lists, empty lists, ``None``) are declared as their JSON text (YAML flow style).
"""

from __future__ import annotations

import dataclasses
import enum
import json
from typing import Any

from amrdock.stack.config import LocalizerKind, StackConfig

__all__ = ["NODE_SECTIONS", "flatten", "node_parameters"]

# node name -> the parameter sections it runs with (its own first)
NODE_SECTIONS: dict[str, tuple[str, ...]] = {
    "ekf_filter_node": ("ekf_filter_node",),
    "scan_merger": ("scan_merger",),
    "localizer": ("localizer",),  # + the localizer kind's section (see node_parameters)
    "localization_monitor": ("localization_monitor",),
    "dock_perception": ("dock_perception",),
    "navigation": ("navigator", "controller_server", "planner_server", "global_costmap", "local_costmap"),
    "docking_server": ("docking_server",),
    "safety": ("safety",),
    "cmd_vel_mux": ("cmd_vel_mux",),
}


def _plain(value: object) -> object:
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: _plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if isinstance(value, enum.Enum):
        return value.value
    return value


def _ros_value(value: object) -> bool | int | float | str | list[Any]:
    if isinstance(value, bool | int | float | str):
        return value
    if isinstance(value, list) and value:
        for kind in (bool, int, float, str):
            if all(type(v) is kind for v in value):
                return list(value)
        if all(type(v) in (int, float) for v in value):
            return [float(v) for v in value]
    return json.dumps(value)


def flatten(section: object, prefix: str = "") -> dict[str, bool | int | float | str | list[Any]]:
    """``{"a.b": value}`` of a parameter dataclass (or mapping), values as ROS 2 parameters hold them."""
    out: dict[str, bool | int | float | str | list[Any]] = {}
    plain = _plain(section)
    if not isinstance(plain, dict):
        raise TypeError(f"not a parameter section: {section!r}")
    for key, value in plain.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict) and value:
            out.update(flatten(value, f"{name}."))
        else:
            out[name] = _ros_value(value)
    return out


def node_parameters(config: StackConfig, node_name: str) -> dict[str, bool | int | float | str | list[Any]]:
    """What the rclpy node ``node_name`` declares (empty for a node without a section)."""
    sections = list(NODE_SECTIONS.get(node_name, ()))
    if node_name == "localizer":
        kind = config.stack.localizer
        sections.append("amcl" if kind is LocalizerKind.AMCL else "neo_localization2_node")
    out: dict[str, bool | int | float | str | list[Any]] = {}
    for i, section in enumerate(sections):
        own = i == 0 and section == node_name
        out.update(flatten(getattr(config, section), "" if own else f"{section}."))
    return out
