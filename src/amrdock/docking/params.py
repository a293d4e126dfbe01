"""Parameters of the docking behaviours (s, m, rad, m/s, rad/s, A).

Names follow Nav2's ``docking_server`` where it has one
(``initial_perception_timeout`` -> ``initial_perception_timeout_s`` ...), and
Nav2's defaults; the docked tolerances are the thesis's (±1 cm, ±0.3 deg).
Each class checks its own ranges (the ``rule`` metadata, also used when a
``docking_server`` section is read from YAML).
"""

from __future__ import annotations

import math
import operator
from dataclasses import dataclass, field, fields

from amrdock.config import rule

__all__ = ["DockingParams", "StraightMoveParams", "UndockParams"]


_CHECKS = (
    ("ge", operator.ge, ">="),
    ("gt", operator.gt, ">"),
    ("le", operator.le, "<="),
    ("lt", operator.lt, "<"),
)


def _check_rules(obj: object) -> None:
    for f in fields(obj):  # type: ignore[arg-type]
        meta = f.metadata
        if not meta:
            continue
        v = getattr(obj, f.name)
        for key, ok, op in _CHECKS:
            bound = meta.get(key)
            if bound is not None and not ok(v, bound):
                raise ValueError(f"{f.name}: must be {op} {bound} (got {v})")


@dataclass(frozen=True, slots=True, kw_only=True)
class StraightMoveParams:
    """A straight, acceleration-limited move to a pose (backing off, undocking).

    Speed ``min(max_speed_mps, v_prev + accel_mps2 * dt, sqrt(2 * accel_mps2 * d))`` along the
    line to the target (omnidirectional: any direction in ``base_footprint``), never below
    ``min_speed_mps`` until within ``linear_tolerance_m``; heading by a clipped proportional
    term. Done within ``linear_tolerance_m`` and ``angular_tolerance_rad`` (Nav2's undock
    tolerances).
    """

    max_speed_mps: float = field(default=0.15, metadata=rule(gt=0.0, le=1.0))
    accel_mps2: float = field(default=0.3, metadata=rule(gt=0.0))
    min_speed_mps: float = field(default=0.01, metadata=rule(ge=0.0))
    yaw_gain_per_s: float = field(default=1.5, metadata=rule(gt=0.0))
    max_yaw_rate_rps: float = field(default=0.3, metadata=rule(gt=0.0))
    linear_tolerance_m: float = field(default=0.05, metadata=rule(gt=0.0))
    angular_tolerance_rad: float = field(default=0.05, metadata=rule(gt=0.0))

    def __post_init__(self) -> None:
        _check_rules(self)


@dataclass(frozen=True, slots=True, kw_only=True)
class DockingParams:
    """:class:`~amrdock.docking.ApproachAndDock` parameters.

    Perception: a dock estimate is *seen* when stamped within ``estimate_max_age_s`` of now (and,
    in INITIAL_PERCEPTION, after the phase began); the marker-visibility check passes once it has
    been seen continuously for ``visibility_confirm_s``; without that in
    ``initial_perception_timeout_s`` the robot searches (yaw sweep ``±search_amplitude_rad`` at
    ``search_yaw_rate_rps``). During the approach the dock is *lost* when the newest estimate is
    older than ``dock_lost_timeout_s``.

    Docked: ``dock_contact`` within ``docked_linear_tolerance_m`` and
    ``docked_angular_tolerance_rad`` of ``base_footprint``, the robot settled (below
    ``settle_linear_mps`` and ``settle_angular_rps``) for ``settle_s``. Charging: current of at
    least ``charging_current_min_a`` within ``wait_charge_timeout_s`` (skipped when
    ``require_charging`` is false).

    Limits: ``dock_approach_timeout_s`` per approach (and per back-off), ``max_retries``
    retries, ``docking_timeout_s`` for the whole goal (-> TIMEOUT), navigation skipped on the
    first attempt within ``dock_prestaging_tolerance_m`` of the staging pose.
    """

    initial_perception_timeout_s: float = field(default=5.0, metadata=rule(gt=0.0))
    estimate_max_age_s: float = field(default=0.3, metadata=rule(gt=0.0))
    visibility_confirm_s: float = field(default=0.3, metadata=rule(ge=0.0))
    dock_lost_timeout_s: float = field(default=1.0, metadata=rule(gt=0.0))
    search_amplitude_rad: float = field(default=math.radians(10.0), metadata=rule(gt=0.0, le=math.pi / 2))
    search_yaw_rate_rps: float = field(default=0.2, metadata=rule(gt=0.0, le=1.0))
    dock_approach_timeout_s: float = field(default=30.0, metadata=rule(gt=0.0))
    docked_linear_tolerance_m: float = field(default=0.01, metadata=rule(gt=0.0))
    docked_angular_tolerance_rad: float = field(default=math.radians(0.3), metadata=rule(gt=0.0))
    settle_s: float = field(default=0.5, metadata=rule(ge=0.0))
    settle_linear_mps: float = field(default=0.002, metadata=rule(gt=0.0))
    settle_angular_rps: float = field(default=0.005, metadata=rule(gt=0.0))
    require_charging: bool = True
    wait_charge_timeout_s: float = field(default=5.0, metadata=rule(gt=0.0))
    charging_current_min_a: float = field(default=0.05, metadata=rule(ge=0.0))
    max_retries: int = field(default=3, metadata=rule(ge=0, le=100))
    docking_timeout_s: float = field(default=300.0, metadata=rule(gt=0.0))
    dock_prestaging_tolerance_m: float = field(default=0.5, metadata=rule(ge=0.0))
    back_off: StraightMoveParams = field(default_factory=StraightMoveParams)

    def __post_init__(self) -> None:
        _check_rules(self)


@dataclass(frozen=True, slots=True, kw_only=True)
class UndockParams:
    """:class:`~amrdock.docking.UndockBehavior` parameters: the straight move out of the dock, and
    whether the robot must have stopped charging at the staging pose."""

    move: StraightMoveParams = field(default_factory=StraightMoveParams)
    require_charging_stopped: bool = True
