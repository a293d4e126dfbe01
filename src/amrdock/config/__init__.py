"""Typed configuration at the edge: YAML in, frozen dataclasses out.

* :func:`from_mapping` turns a mapping into a frozen dataclass, checking types,
  ranges (``field(metadata=rule(ge=0))``), closed choices (Enums) and unknown
  keys, and raises :class:`~amrdock.errors.ConfigError` naming file, dotted key
  and rule.
* :func:`load_ros_params` reads a ROS 2 parameter file
  (``node: ros__parameters: {...}``) into one typed object per node.
* :mod:`amrdock.config.scenario` holds the scenario schema and its loader.
"""

from __future__ import annotations

from amrdock.config._validate import from_mapping, read_builtin_or_file, read_yaml, rule
from amrdock.config.params import load_ros_params, ros_params_from_mapping

__all__ = [
    "from_mapping",
    "load_ros_params",
    "read_builtin_or_file",
    "read_yaml",
    "ros_params_from_mapping",
    "rule",
]
