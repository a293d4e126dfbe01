"""ROS 2 parameter files (``node: ros__parameters: {...}``) into typed objects."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from amrdock.config._validate import from_mapping, read_builtin_or_file, read_yaml
from amrdock.errors import ConfigError

__all__ = ["load_ros_params", "ros_params_from_mapping"]


def load_ros_params(
    path: str | Path | None,
    schema: Mapping[str, type[Any]],
    *,
    allow_unknown_nodes: bool = False,
    builtin_folder: str | None = None,
) -> dict[str, Any]:
    """Load a ROS 2 parameter YAML into one frozen object per node.

    Args:
        path: the parameter file, or ``None`` for all defaults; with
            ``builtin_folder`` also the id of a file in ``amrdock/data/<builtin_folder>``
            (an existing file of that name wins).
        schema: node name -> dataclass of its ``ros__parameters``.
        allow_unknown_nodes: accept node sections not in ``schema`` (for files
            shared with other ROS nodes).

    Returns:
        node name -> instance; nodes absent from the file get their defaults.
    """
    raw: Any
    if path is None:
        raw, file = {}, "<defaults>"
    elif builtin_folder is not None:
        raw, file = read_builtin_or_file(path, builtin_folder, "parameter")
    else:
        raw, file = read_yaml(path), str(path)
    return ros_params_from_mapping(raw, schema, file=file, allow_unknown_nodes=allow_unknown_nodes)


def ros_params_from_mapping(
    raw: object, schema: Mapping[str, type[Any]], *, file: str, allow_unknown_nodes: bool = False
) -> dict[str, Any]:
    """:func:`load_ros_params` on an already parsed YAML document (``file`` names it in errors)."""
    if raw is None:
        raw = {}
    if not isinstance(raw, Mapping):
        raise ConfigError(file, "", "top level must be a mapping of node names")
    out: dict[str, Any] = {}
    for node, section in raw.items():
        if node not in schema:
            if allow_unknown_nodes:
                continue
            raise ConfigError(file, str(node), f"unknown node (known: {', '.join(sorted(schema))})")
        if not isinstance(section, Mapping) or set(section) != {"ros__parameters"}:
            raise ConfigError(file, str(node), "must contain exactly one key, ros__parameters")
        inner = section["ros__parameters"]
        if inner is not None and not isinstance(inner, Mapping):
            raise ConfigError(
                file, f"{node}.ros__parameters", f"must be a mapping (got {type(inner).__name__})"
            )
        params = dict(inner or {})
        params.pop("use_sim_time", None)  # a ROS-level parameter every node accepts
        out[node] = from_mapping(schema[node], params, file=file, prefix=f"{node}.ros__parameters")
    for node, cls in schema.items():
        if node not in out:
            out[node] = cls()
    return out
