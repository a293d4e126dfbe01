"""The master costmap: layers combined in ``plugins`` order (nav2 ``LayeredCostmap``)."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from amrdock.geometry.se2 import SE2
from amrdock.maps.grid import OccupancyGrid
from amrdock.navigation.costmap import FREE_SPACE, NO_INFORMATION, Costmap2D
from amrdock.navigation.footprint import footprint_radii, padded_footprint
from amrdock.navigation.layers import (
    CostmapLayer,
    InflationLayer,
    Observation,
    ObstacleLayer,
    StaticLayer,
)
from amrdock.navigation.params import CostmapParams

__all__ = ["LayeredCostmap"]


class LayeredCostmap:
    """A global or rolling-window costmap built from :class:`CostmapParams`.

    * Global (``rolling_window`` false): the master covers ``static_map``
      (its resolution and origin), or ``width`` x ``height`` m at
      ``origin_x``, ``origin_y`` without a map.
    * Rolling window: ``width`` x ``height`` m at ``resolution``, re-centred
      on the robot at every :meth:`update` (snapped to whole cells); the
      obstacle grid moves with it and keeps what overlaps.

    ``footprint`` ``(M, 2)`` (m, ``base_footprint``) is padded by
    ``footprint_padding``; its inscribed radius drives the inflation layer.
    Poses and points are in ``params.global_frame``.
    """

    def __init__(
        self,
        params: CostmapParams,
        footprint: NDArray[np.float64],
        *,
        static_map: OccupancyGrid | None = None,
    ) -> None:
        self.params = params
        self.footprint = padded_footprint(footprint, params.footprint_padding)
        self.inscribed_radius_m, self.circumscribed_radius_m = footprint_radii(self.footprint)
        default = NO_INFORMATION if params.track_unknown_space else FREE_SPACE
        if static_map is not None and not params.rolling_window:
            shape = static_map.shape
            res = static_map.resolution_m
            origin = static_map.origin_xy
        else:
            res = params.resolution
            shape = (round(params.height / res), round(params.width / res))
            origin = (params.origin_x, params.origin_y)
        self.costmap = Costmap2D.filled(shape, res, origin, default)
        self.static_layer: StaticLayer | None = None
        self.obstacle_layer: ObstacleLayer | None = None
        self.inflation_layer: InflationLayer | None = None
        self.layers: list[CostmapLayer] = []
        for name in params.plugins:
            if name == "static_layer" and params.static_layer.enabled and static_map is not None:
                self.static_layer = StaticLayer(
                    static_map, params.static_layer, track_unknown_space=params.track_unknown_space
                )
                self.layers.append(self.static_layer)
            elif name == "obstacle_layer" and params.obstacle_layer.enabled:
                self.obstacle_layer = ObstacleLayer(
                    params.obstacle_layer,
                    track_unknown_space=params.track_unknown_space,
                    footprint=self.footprint,
                )
                self.layers.append(self.obstacle_layer)
            elif name == "inflation_layer" and params.inflation_layer.enabled:
                self.inflation_layer = InflationLayer(
                    params.inflation_layer, inscribed_radius_m=self.inscribed_radius_m
                )
                self.layers.append(self.inflation_layer)
        for layer in self.layers:
            layer.match(self.costmap)

    def update(self, robot_pose: SE2 | None = None, observations: Sequence[Observation] = ()) -> Costmap2D:
        """One costmap cycle; returns the master (updated in place).

        ``robot_pose`` (``base_footprint`` in ``global_frame``) moves a rolling
        window and clears the footprint in the obstacle layer (when
        ``footprint_clearing_enabled``); ``observations`` are ray traced into
        the obstacle layer first. Then the master is reset and every layer
        writes into it in order.
        """
        master = self.costmap
        if self.params.rolling_window and robot_pose is not None:
            w, h = master.size_m
            master.update_origin((robot_pose.x - w / 2.0, robot_pose.y - h / 2.0))
        for layer in self.layers:
            layer.match(master)
        if self.obstacle_layer is not None:
            for obs in observations:
                self.obstacle_layer.add_observation(obs)
            if robot_pose is not None and self.params.obstacle_layer.footprint_clearing_enabled:
                self.obstacle_layer.clear_footprint(robot_pose)
        master.reset()
        for layer in self.layers:
            layer.update_costs(master)
        return master

    def is_current_window(self, robot_pose: SE2) -> bool:
        """Whether the rolling window is centred on ``robot_pose`` to within one cell."""
        w, h = self.costmap.size_m
        cx = self.costmap.origin_xy[0] + w / 2.0
        cy = self.costmap.origin_xy[1] + h / 2.0
        return math.hypot(cx - robot_pose.x, cy - robot_pose.y) <= math.sqrt(2) * self.costmap.resolution_m
