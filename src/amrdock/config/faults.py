"""The ``faults:`` block of a scenario: which faults the simulator injects, when, for how long.

Each entry names a fault kind, a trigger and a duration::

    faults:
      - name: camera_blackout
        phase: controlling        # fires when the DockRobot goal is in this phase ...
        at_s: 0.5                 # ... and at least this long after the goal was sent (s)
        duration_s: 1.5           # then lasts this long (s; omitted: until the run ends)
        params: {}                # the kind's parameters (see FAULT_PARAMS), defaults otherwise
      - name: dock_moved
        params: {dx_m: 0.05, dyaw_deg: 3.0}

Triggers combine: the fault fires at the first moment every given condition holds
(``at_s`` since the goal, ``phase`` of the DockRobot goal, ``distance_m``: the robot's true
``base_footprint`` within this distance of the dock contact). World faults (``dock_moved``,
``wrong_marker``, ``second_dock``, ``pallet``) shape the simulated world from the start
and take no trigger. This module is the schema only (no simulator): the injection is
:mod:`amrdock.sim.faults`.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field
from types import MappingProxyType

from amrdock.config._validate import rule

__all__ = ["FAULT_PARAMS", "WORLD_FAULTS", "FaultEntry", "FaultKind", "FaultPhase"]


class FaultKind(enum.Enum):
    """The injectable faults, by family (sensors, markers/docks, obstacles, motion, control)."""

    LIDAR_DEAD = "lidar_dead"
    LIDAR_STALE = "lidar_stale"
    SCAN_NAN = "scan_nan"
    CAMERA_BLACKOUT = "camera_blackout"
    CAMERA_OVEREXPOSURE = "camera_overexposure"
    CAMERA_BLUR = "camera_blur"
    MARKER_OCCLUSION = "marker_occlusion"
    WRONG_MARKER = "wrong_marker"
    SECOND_DOCK = "second_dock"
    DOCK_MOVED = "dock_moved"
    MANNEQUIN = "mannequin"
    PALLET = "pallet"
    KIDNAP = "kidnap"
    WHEEL_SLIP = "wheel_slip"
    CMD_LATENCY = "cmd_latency"
    CANCEL = "cancel"
    PREEMPT = "preempt"


class FaultPhase(enum.Enum):
    """DockRobot phases a fault can be triggered in (Nav2's feedback states, lower case)."""

    NAV_TO_STAGING_POSE = "nav_to_staging_pose"
    INITIAL_PERCEPTION = "initial_perception"
    CONTROLLING = "controlling"
    WAIT_FOR_CHARGE = "wait_for_charge"
    RETRY = "retry"


# kind -> parameter -> (default, min, max); units in the names
FAULT_PARAMS: MappingProxyType[FaultKind, dict[str, tuple[float, float, float]]] = MappingProxyType(
    {
        FaultKind.LIDAR_DEAD: {"count": (1.0, 1.0, 3.0)},  # the first `count` lidars of the robot
        FaultKind.LIDAR_STALE: {"count": (1.0, 1.0, 3.0)},
        FaultKind.SCAN_NAN: {"fraction": (0.3, 0.0, 1.0), "count": (3.0, 1.0, 3.0)},
        FaultKind.CAMERA_BLACKOUT: {"level": (0.0, 0.0, 255.0)},
        FaultKind.CAMERA_OVEREXPOSURE: {"gain": (4.0, 1.0, 50.0)},
        FaultKind.CAMERA_BLUR: {"length_px": (15.0, 2.0, 80.0)},
        FaultKind.MARKER_OCCLUSION: {"fraction": (0.5, 0.0, 1.0)},  # of each marker's width, from its left
        FaultKind.WRONG_MARKER: {"marker_id": (42.0, 0.0, 999.0), "lateral_m": (0.75, -5.0, 5.0)},
        FaultKind.SECOND_DOCK: {"lateral_m": (1.3, -5.0, 5.0)},
        FaultKind.DOCK_MOVED: {
            "dx_m": (0.05, -0.5, 0.5),
            "dy_m": (0.0, -0.5, 0.5),
            "dyaw_deg": (3.0, -30.0, 30.0),
        },
        FaultKind.MANNEQUIN: {"ahead_m": (0.5, 0.1, 5.0), "radius_m": (0.2, 0.05, 1.0)},
        FaultKind.PALLET: {
            "x_m": (0.0, -1e4, 1e4),
            "y_m": (0.0, -1e4, 1e4),
            "yaw_deg": (0.0, -180.0, 180.0),
            "length_m": (1.2, 0.1, 10.0),
            "width_m": (0.8, 0.1, 10.0),
        },
        FaultKind.KIDNAP: {
            "dx_m": (0.5, -20.0, 20.0),
            "dy_m": (0.3, -20.0, 20.0),
            "dyaw_deg": (20.0, -180.0, 180.0),
        },
        FaultKind.WHEEL_SLIP: {"dx_m": (0.15, -2.0, 2.0), "dyaw_deg": (5.0, -90.0, 90.0)},
        FaultKind.CMD_LATENCY: {"latency_s": (0.15, 0.0, 2.0)},
        FaultKind.CANCEL: {},
        FaultKind.PREEMPT: {},
    }
)

WORLD_FAULTS = frozenset(
    {FaultKind.DOCK_MOVED, FaultKind.WRONG_MARKER, FaultKind.SECOND_DOCK, FaultKind.PALLET}
)


@dataclass(frozen=True, slots=True, kw_only=True)
class FaultEntry:
    """One fault of a scenario's ``faults:`` list (see the module docstring)."""

    name: FaultKind
    at_s: float = field(default=0.0, metadata=rule(ge=0.0, le=3600.0))
    phase: FaultPhase | None = None
    distance_m: float | None = field(default=None, metadata=rule(gt=0.0, le=100.0))
    duration_s: float | None = field(default=None, metadata=rule(gt=0.0, le=3600.0))
    params: dict[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        table = FAULT_PARAMS[self.name]
        for key, value in self.params.items():
            if key not in table:
                known = ", ".join(table) or "none"
                raise ValueError(f"params: {key} is not a parameter of {self.name.value} (known: {known})")
            _, lo, hi = table[key]
            if not (math.isfinite(value) and lo <= value <= hi):
                raise ValueError(f"params: {key} must be within [{lo:g}, {hi:g}] (got {value})")
        if self.name in WORLD_FAULTS and (
            self.phase is not None or self.distance_m is not None or self.duration_s is not None or self.at_s
        ):
            raise ValueError(f"name: {self.name.value} shapes the world from the start; it takes no trigger")

    def param(self, key: str) -> float:
        """A parameter's value (the kind's default when the entry does not set it)."""
        return float(self.params.get(key, FAULT_PARAMS[self.name][key][0]))
