"""Navigation core: costmaps (nav2_costmap_2d semantics) and the global planner.

* :class:`Costmap2D`: uint8 nav2 costs on the OccupancyGrid geometry.
* Layers: :class:`StaticLayer`, :class:`ObstacleLayer` (ray-traced lidar
  points), :class:`InflationLayer`; combined by :class:`LayeredCostmap`
  (global or rolling window), configured by :class:`CostmapParams`.
* :class:`GridPlanner` / :func:`plan_path`: optimal 8-connected A* with
  any-angle smoothing, poses ``(N, 3)``; failures raise :class:`PlanningError`
  with nav2 ``ComputePathToPose`` codes.
* :func:`shortest_path_length`: clearance-based grid distance (benches).
"""

from __future__ import annotations

from amrdock.navigation.costmap import (
    FREE_SPACE,
    INSCRIBED_INFLATED_OBSTACLE,
    LETHAL_OBSTACLE,
    MAX_NON_OBSTACLE,
    NO_INFORMATION,
    Costmap2D,
)
from amrdock.navigation.errors import PlannerResultCode, PlanningError
from amrdock.navigation.footprint import footprint_cells, footprint_cost, footprint_radii, padded_footprint
from amrdock.navigation.gridpath import shortest_path_length
from amrdock.navigation.layered import LayeredCostmap
from amrdock.navigation.layers import (
    CostmapLayer,
    InflationLayer,
    Observation,
    ObstacleLayer,
    StaticLayer,
    inflation_cost,
    static_costs,
)
from amrdock.navigation.params import (
    CombinationMethod,
    CostmapParams,
    InflationLayerParams,
    ObstacleLayerParams,
    PlannerParams,
    StaticLayerParams,
    local_costmap_params,
)
from amrdock.navigation.planner import (
    PLANNERS,
    GlobalPlanner,
    GridPlanner,
    Path,
    path_cost,
    plan_path,
    traversal_lut,
    traversal_multiplier,
)

__all__ = [
    "FREE_SPACE",
    "INSCRIBED_INFLATED_OBSTACLE",
    "LETHAL_OBSTACLE",
    "MAX_NON_OBSTACLE",
    "NO_INFORMATION",
    "PLANNERS",
    "CombinationMethod",
    "Costmap2D",
    "CostmapLayer",
    "CostmapParams",
    "GlobalPlanner",
    "GridPlanner",
    "InflationLayer",
    "InflationLayerParams",
    "LayeredCostmap",
    "Observation",
    "ObstacleLayer",
    "ObstacleLayerParams",
    "Path",
    "PlannerParams",
    "PlannerResultCode",
    "PlanningError",
    "StaticLayer",
    "StaticLayerParams",
    "footprint_cells",
    "footprint_cost",
    "footprint_radii",
    "inflation_cost",
    "local_costmap_params",
    "padded_footprint",
    "path_cost",
    "plan_path",
    "shortest_path_length",
    "static_costs",
    "traversal_lut",
    "traversal_multiplier",
]
