"""Typed parameters of the costmaps and the global planner, with nav2 names.

Each class is a frozen, keyword-only dataclass whose fields carry
``rule(...)`` metadata, so it loads from a ROS 2 parameter file with
:func:`amrdock.config.from_mapping` / :func:`amrdock.config.load_ros_params`:

* :class:`CostmapParams`: ``global_costmap`` / ``local_costmap``
  ``ros__parameters`` (nav2_costmap_2d), with one nested section per layer
  (:class:`StaticLayerParams`, :class:`ObstacleLayerParams`,
  :class:`InflationLayerParams`) named as in ``plugins``.
* :class:`PlannerParams`: the ``GridBased`` plugin section of
  ``planner_server`` (NavFn / Smac 2D names).

Units as in nav2: metres, seconds; ``width`` / ``height`` are whole metres.
Where amrdock's default differs from nav2's the field says so.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

from amrdock.config import rule

__all__ = [
    "LAYER_NAMES",
    "CombinationMethod",
    "CostmapParams",
    "InflationLayerParams",
    "ObstacleLayerParams",
    "PlannerParams",
    "StaticLayerParams",
    "local_costmap_params",
]

LAYER_NAMES = ("static_layer", "obstacle_layer", "inflation_layer")


class CombinationMethod(enum.IntEnum):
    """How the obstacle layer writes into the master grid (nav2 ``combination_method``)."""

    OVERWRITE = 0  # every known layer cell overwrites the master
    MAX = 1  # the larger cost wins; unknown master cells are overwritten
    MAX_WITHOUT_UNKNOWN_OVERWRITE = 2  # the larger cost wins; unknown master cells stay unknown


@dataclass(frozen=True, slots=True, kw_only=True)
class StaticLayerParams:
    """``static_layer``: the ``map`` OccupancyGrid as costs.

    With ``trinary_costmap`` a map value ``>= lethal_cost_threshold`` is
    LETHAL, ``unknown_cost_value`` is NO_INFORMATION (or FREE unless
    ``track_unknown_space``), the rest FREE; without, known values scale
    linearly to 0..LETHAL. ``use_maximum`` combines with max instead of
    overwriting.
    """

    enabled: bool = True
    lethal_cost_threshold: int = field(default=100, metadata=rule(ge=1, le=100))
    unknown_cost_value: int = field(default=-1, metadata=rule(ge=-1, le=100))
    trinary_costmap: bool = True
    use_maximum: bool = False


@dataclass(frozen=True, slots=True, kw_only=True)
class ObstacleLayerParams:
    """``obstacle_layer``: 2D points from the lidars, marked and cleared by ray tracing.

    Ranges are measured from the sensor origin (m). A point marks its cell
    when ``obstacle_min_range <= range < obstacle_max_range``; every ray
    clears the cells it crosses between ``raytrace_min_range`` and
    ``min(range, raytrace_max_range)`` (its end cell excluded when it is a
    return). Rays without a return (REP 117 ``+inf``) clear up to
    ``raytrace_max_range`` when ``inf_is_valid`` (amrdock default true; nav2
    false). ``footprint_clearing_enabled`` frees the cells under the robot.
    """

    enabled: bool = True
    footprint_clearing_enabled: bool = True
    combination_method: CombinationMethod = CombinationMethod.MAX
    obstacle_max_range: float = field(default=2.5, metadata=rule(gt=0.0))
    obstacle_min_range: float = field(default=0.0, metadata=rule(ge=0.0))
    raytrace_max_range: float = field(default=3.0, metadata=rule(gt=0.0))
    raytrace_min_range: float = field(default=0.0, metadata=rule(ge=0.0))
    inf_is_valid: bool = True

    def __post_init__(self) -> None:
        if self.obstacle_min_range >= self.obstacle_max_range:
            raise ValueError("obstacle_min_range: must be < obstacle_max_range")
        if self.raytrace_min_range >= self.raytrace_max_range:
            raise ValueError("raytrace_min_range: must be < raytrace_max_range")


@dataclass(frozen=True, slots=True, kw_only=True)
class InflationLayerParams:
    """``inflation_layer``: costs decaying with the distance ``d`` (m) to the nearest LETHAL cell.

    ``d == 0``: LETHAL; ``d <= inscribed radius``: INSCRIBED; ``d <=
    inflation_radius``: ``252 * exp(-cost_scaling_factor * (d - inscribed))``
    (truncated); beyond: FREE. The inscribed radius comes from the footprint.
    amrdock defaults (nav2: 0.55 m, 10.0) suit amr-v1, whose circumscribed
    radius is 0.64 m. ``inflate_unknown`` lets inflation overwrite unknown
    cells; ``inflate_around_unknown`` inflates around them too.
    """

    enabled: bool = True
    inflation_radius: float = field(default=0.8, metadata=rule(gt=0.0))
    cost_scaling_factor: float = field(default=5.0, metadata=rule(ge=0.0))
    inflate_unknown: bool = False
    inflate_around_unknown: bool = False


@dataclass(frozen=True, slots=True, kw_only=True)
class CostmapParams:
    """``global_costmap`` / ``local_costmap`` ``ros__parameters`` (nav2_costmap_2d).

    ``rolling_window`` keeps a ``width`` x ``height`` m window centred on the
    robot in ``global_frame``; otherwise the costmap covers the static map (or
    ``width`` x ``height`` at ``origin_x``, ``origin_y`` without one).
    ``footprint_padding`` (m) pads the robot's footprint polygon.
    ``plugins`` are applied in order; inflation must come last.
    """

    global_frame: str = "map"
    robot_base_frame: str = "base_footprint"
    update_frequency: float = field(default=5.0, metadata=rule(gt=0.0))
    publish_frequency: float = field(default=1.0, metadata=rule(gt=0.0))
    rolling_window: bool = False
    width: int = field(default=6, metadata=rule(ge=1))
    height: int = field(default=6, metadata=rule(ge=1))
    resolution: float = field(default=0.05, metadata=rule(gt=0.0))
    origin_x: float = 0.0
    origin_y: float = 0.0
    track_unknown_space: bool = False
    footprint_padding: float = field(default=0.01, metadata=rule(ge=0.0))
    plugins: tuple[str, ...] = LAYER_NAMES
    static_layer: StaticLayerParams = field(default_factory=StaticLayerParams)
    obstacle_layer: ObstacleLayerParams = field(default_factory=ObstacleLayerParams)
    inflation_layer: InflationLayerParams = field(default_factory=InflationLayerParams)

    def __post_init__(self) -> None:
        unknown = [p for p in self.plugins if p not in LAYER_NAMES]
        if unknown:
            raise ValueError(f"plugins: unknown layer {unknown[0]!r} (known: {', '.join(LAYER_NAMES)})")
        if len(set(self.plugins)) != len(self.plugins):
            raise ValueError("plugins: each layer may appear once")
        if "inflation_layer" in self.plugins and self.plugins[-1] != "inflation_layer":
            raise ValueError("plugins: inflation_layer must be the last layer")


def local_costmap_params() -> CostmapParams:
    """The amrdock local costmap: a 6 x 6 m rolling window in ``odom`` with obstacle + inflation."""
    return CostmapParams(
        global_frame="odom",
        update_frequency=10.0,
        publish_frequency=5.0,
        rolling_window=True,
        width=6,
        height=6,
        plugins=("obstacle_layer", "inflation_layer"),
    )


@dataclass(frozen=True, slots=True, kw_only=True)
class PlannerParams:
    """``planner_server`` ``GridBased`` plugin: 8-connected A* / Dijkstra on the costmap.

    Moving between neighbour cells ``a`` and ``b`` costs
    ``length_m * (1 + cost_travel_multiplier * (c_a + c_b) / (2 * 252))``
    (Smac 2D's weighting, made symmetric); cells at INSCRIBED or above, and
    unknown cells unless ``allow_unknown``, are never entered; diagonal moves
    never cut the corner of such a cell. ``use_astar`` false runs Dijkstra
    (same optimal cost). ``tolerance`` (m): a goal in an untraversable cell is
    replaced by the nearest traversable cell within it. ``smooth_path``:
    any-angle shortcuts that never cross an untraversable cell nor cost more
    than the grid path they replace. ``path_resolution_m``: pose spacing of
    the output. ``use_final_approach_orientation``: the last pose keeps the
    approach direction instead of the goal's yaw. ``max_iterations``: node
    expansions before giving up with TIMEOUT.
    """

    tolerance: float = field(default=0.0, metadata=rule(ge=0.0))
    use_astar: bool = True
    allow_unknown: bool = True
    cost_travel_multiplier: float = field(default=2.0, metadata=rule(ge=0.0))
    smooth_path: bool = True
    path_resolution_m: float = field(default=0.05, metadata=rule(gt=0.0))
    use_final_approach_orientation: bool = False
    max_iterations: int = field(default=2_000_000, metadata=rule(ge=1))
