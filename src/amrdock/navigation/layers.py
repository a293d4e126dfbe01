"""Costmap layers (nav2_costmap_2d): static map, lidar obstacles, inflation.

Every layer writes into a master :class:`Costmap2D` with
:meth:`CostmapLayer.update_costs`; :class:`~amrdock.navigation.layered.LayeredCostmap`
calls them in ``plugins`` order. Points and poses are in the master's frame
(``map`` for the global costmap, ``odom`` for a local one), metres.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from amrdock.geometry.se2 import SE2
from amrdock.maps.grid import OccupancyGrid
from amrdock.navigation._inflate import inflate_into
from amrdock.navigation._raytrace import bresenham_cells
from amrdock.navigation.costmap import (
    FREE_SPACE,
    INSCRIBED_INFLATED_OBSTACLE,
    LETHAL_OBSTACLE,
    MAX_NON_OBSTACLE,
    NO_INFORMATION,
    Costmap2D,
)
from amrdock.navigation.footprint import footprint_cells
from amrdock.navigation.params import (
    CombinationMethod,
    InflationLayerParams,
    ObstacleLayerParams,
    StaticLayerParams,
)

__all__ = [
    "CostmapLayer",
    "InflationLayer",
    "Observation",
    "ObstacleLayer",
    "StaticLayer",
    "inflation_cost",
    "static_costs",
]


class CostmapLayer(Protocol):
    """One costmap plugin: follows the master's geometry and writes its costs into it."""

    def match(self, master: Costmap2D) -> None:
        """Adopt the master's size, resolution and origin (called before every update)."""

    def update_costs(self, master: Costmap2D) -> None:
        """Combine this layer's costs into ``master`` in place."""


@dataclass(frozen=True, slots=True, eq=False)
class Observation:
    """One sensor sweep for the obstacle layer, in the costmap frame (m).

    ``points_xy`` ``(N, 2)``: beam end points; ``origin_xy``: the sensor
    origin the beams start from; ``no_return`` ``(N,)`` (optional): beams
    without a return (REP 117 ``+inf``), whose point only gives the direction
    (e.g. placed at the lidar's ``range_max``). Non-finite points are ignored.
    """

    points_xy: NDArray[np.float64]
    origin_xy: tuple[float, float]
    no_return: NDArray[np.bool_] | None = None


def static_costs(grid: OccupancyGrid, params: StaticLayerParams, *, track_unknown_space: bool) -> Costmap2D:
    """Costs of an occupancy grid as nav2's static layer reads them (same geometry as ``grid``)."""
    v = grid.data.astype(np.int16)
    unknown = v == params.unknown_cost_value
    if params.trinary_costmap:
        costs = np.where(v >= params.lethal_cost_threshold, LETHAL_OBSTACLE, FREE_SPACE).astype(np.uint8)
    else:
        scale = np.clip(v, 0, params.lethal_cost_threshold) / params.lethal_cost_threshold
        costs = np.where(
            scale >= 1.0, LETHAL_OBSTACLE, np.floor(scale * LETHAL_OBSTACLE).astype(np.int16)
        ).astype(np.uint8)
    costs[unknown] = NO_INFORMATION if track_unknown_space else FREE_SPACE
    default = NO_INFORMATION if track_unknown_space else FREE_SPACE
    return Costmap2D(costs, grid.resolution_m, grid.origin_xy, default_value=default)


def _combine_max(master: NDArray[np.uint8], layer: NDArray[np.uint8]) -> None:
    known = layer != NO_INFORMATION
    take = known & ((master == NO_INFORMATION) | (master < layer))
    master[take] = layer[take]


def _combine_max_keep_unknown(master: NDArray[np.uint8], layer: NDArray[np.uint8]) -> None:
    take = (layer != NO_INFORMATION) & (master != NO_INFORMATION) & (master < layer)
    master[take] = layer[take]


def _combine_overwrite(master: NDArray[np.uint8], layer: NDArray[np.uint8]) -> None:
    known = layer != NO_INFORMATION
    master[known] = layer[known]


class StaticLayer:
    """The ``map`` as costs; in a rolling window, the part of the map under the window."""

    def __init__(self, grid: OccupancyGrid, params: StaticLayerParams, *, track_unknown_space: bool) -> None:
        self.params = params
        self.track_unknown_space = track_unknown_space
        self.costmap = static_costs(grid, params, track_unknown_space=track_unknown_space)

    def match(self, master: Costmap2D) -> None:
        """Nothing to do: the static costs are looked up under the master at update time."""

    def window(self, master: Costmap2D) -> NDArray[np.uint8]:
        """Static costs ``master.shape`` under the master's cells (nearest cell centre)."""
        s = self.costmap
        if (
            s.shape == master.shape
            and s.resolution_m == master.resolution_m
            and s.origin_xy == master.origin_xy
        ):
            return s.costs
        rows, cols = master.shape
        xc = master.origin_xy[0] + (np.arange(cols) + 0.5) * master.resolution_m
        yc = master.origin_xy[1] + (np.arange(rows) + 0.5) * master.resolution_m
        ci = np.floor((xc - s.origin_xy[0]) / s.resolution_m).astype(np.int64)
        ri = np.floor((yc - s.origin_xy[1]) / s.resolution_m).astype(np.int64)
        cok = (ci >= 0) & (ci < s.shape[1])
        rok = (ri >= 0) & (ri < s.shape[0])
        out = np.full(master.shape, s.default_value, dtype=np.uint8)
        out[np.ix_(rok, cok)] = s.costs[np.ix_(ri[rok], ci[cok])]
        return out

    def update_costs(self, master: Costmap2D) -> None:
        layer = self.window(master)
        if self.params.use_maximum:
            _combine_max(master.costs, layer)
        else:
            master.costs[...] = layer


class ObstacleLayer:
    """Persistent obstacle grid marked by lidar returns and cleared by ray tracing.

    Clearing runs before marking for each observation (as nav2), so a cell
    that a walking person left is freed by the next beams that cross it.
    """

    def __init__(
        self,
        params: ObstacleLayerParams,
        *,
        track_unknown_space: bool,
        footprint: NDArray[np.float64] | None = None,
    ) -> None:
        self.params = params
        self.default_value = NO_INFORMATION if track_unknown_space else FREE_SPACE
        self.footprint = footprint
        self.costmap: Costmap2D | None = None

    def _grid(self) -> Costmap2D:
        if self.costmap is None:
            raise RuntimeError("ObstacleLayer.match(master) must be called before adding observations")
        return self.costmap

    def match(self, master: Costmap2D) -> None:
        c = self.costmap
        if c is None or c.shape != master.shape or c.resolution_m != master.resolution_m:
            self.costmap = Costmap2D.filled(
                master.shape, master.resolution_m, master.origin_xy, self.default_value
            )
        elif c.origin_xy != master.origin_xy:
            c.update_origin(master.origin_xy)
            c.origin_xy = master.origin_xy  # both snapped to the same cell lattice

    def reset(self) -> None:
        """Forget every obstacle (nav2 ``clear_entirely``)."""
        if self.costmap is not None:
            self.costmap.reset()

    def add_observation(self, obs: Observation) -> None:
        """Clear along every beam, then mark the returns in range (see :class:`ObstacleLayerParams`)."""
        grid = self._grid()
        p = self.params
        pts = np.asarray(obs.points_xy, dtype=np.float64).reshape(-1, 2)
        nr = (
            np.zeros(len(pts), dtype=bool)
            if obs.no_return is None
            else np.asarray(obs.no_return, dtype=bool).reshape(-1)
        )
        if nr.shape[0] != pts.shape[0]:
            raise ValueError(f"no_return has {nr.shape[0]} entries for {pts.shape[0]} points")
        ox, oy = float(obs.origin_xy[0]), float(obs.origin_xy[1])
        d = pts - np.array([ox, oy])
        rng = np.hypot(d[:, 0], d[:, 1])
        valid = np.all(np.isfinite(pts), axis=1) & (rng > 0.0)
        hit = valid & ~nr
        self._clear(grid, (ox, oy), d[valid], rng[valid], hit[valid])
        mark = hit & (rng >= p.obstacle_min_range) & (rng < p.obstacle_max_range)
        rc = grid.world_to_cell(pts[mark])
        rc = rc[grid.in_bounds(rc)]
        grid.costs[rc[:, 0], rc[:, 1]] = LETHAL_OBSTACLE

    def _clear(
        self,
        grid: Costmap2D,
        origin_xy: tuple[float, float],
        d: NDArray[np.float64],
        rng: NDArray[np.float64],
        hit: NDArray[np.bool_],
    ) -> None:
        p = self.params
        ox, oy = origin_xy
        use = hit | p.inf_is_valid
        d, rng, hit = d[use], rng[use], hit[use]
        origin_rc = grid.world_to_cell(np.array([[ox, oy]]))
        if d.shape[0] == 0 or not bool(grid.in_bounds(origin_rc)[0]):
            return  # nav2: sensor origin out of map bounds, no clearing
        u = d / rng[:, None]
        length = np.where(hit, np.minimum(rng, p.raytrace_max_range), p.raytrace_max_range)
        include_end = ~hit | (rng > p.raytrace_max_range)
        # Clip to the grid (slightly inside its far edges).
        w, h = grid.size_m
        eps = 1e-6 * grid.resolution_m
        lo = np.array(grid.origin_xy)
        hi = lo + np.array([w, h]) - eps
        o = np.array([ox, oy])
        with np.errstate(divide="ignore", invalid="ignore"):
            t_hi = np.where(u > 0, (hi - o) / u, np.where(u < 0, (lo - o) / u, np.inf))
        t_exit = np.min(t_hi, axis=1)
        clipped = t_exit < length
        length = np.where(clipped, t_exit, length)
        include_end = include_end | clipped
        ends = o + u * length[:, None]
        rows, cols, _ = bresenham_cells(
            np.repeat(origin_rc, len(ends), axis=0), grid.world_to_cell(ends), include_end=include_end
        )
        if p.raytrace_min_range > 0.0:
            cx = grid.origin_xy[0] + (cols + 0.5) * grid.resolution_m
            cy = grid.origin_xy[1] + (rows + 0.5) * grid.resolution_m
            far = np.hypot(cx - ox, cy - oy) >= p.raytrace_min_range
            rows, cols = rows[far], cols[far]
        ok = (rows >= 0) & (rows < grid.shape[0]) & (cols >= 0) & (cols < grid.shape[1])
        grid.costs[rows[ok], cols[ok]] = FREE_SPACE

    def clear_footprint(self, robot_pose: SE2) -> None:
        """Free the cells under the robot's footprint at ``robot_pose`` (costmap frame)."""
        if self.footprint is None:
            return
        grid = self._grid()
        cells = footprint_cells(grid, robot_pose, self.footprint)
        grid.costs[cells[:, 0], cells[:, 1]] = FREE_SPACE

    def update_costs(self, master: Costmap2D) -> None:
        layer = self._grid().costs
        method = self.params.combination_method
        if method is CombinationMethod.OVERWRITE:
            _combine_overwrite(master.costs, layer)
        elif method is CombinationMethod.MAX:
            _combine_max(master.costs, layer)
        else:
            _combine_max_keep_unknown(master.costs, layer)


def inflation_cost(
    distance_m: NDArray[np.float64], *, inscribed_radius_m: float, params: InflationLayerParams
) -> NDArray[np.uint8]:
    """nav2 inflation cost of cells at ``distance_m`` (any shape) from the nearest LETHAL cell."""
    d = np.asarray(distance_m, dtype=np.float64)
    decay = MAX_NON_OBSTACLE * np.exp(-params.cost_scaling_factor * (d - inscribed_radius_m))
    cost = np.where(d <= params.inflation_radius + 1e-9, np.floor(decay), FREE_SPACE)
    cost = np.where(d <= inscribed_radius_m + 1e-9, INSCRIBED_INFLATED_OBSTACLE, cost)
    cost = np.where(d == 0.0, LETHAL_OBSTACLE, cost)
    out: NDArray[np.uint8] = cost.astype(np.uint8)
    return out


class InflationLayer:
    """Inflates LETHAL cells of the master by the footprint's inscribed radius and an exponential decay.

    Distances are exact Euclidean cell-centre distances (a compiled
    Felzenszwalb transform, checked against
    ``scipy.ndimage.distance_transform_edt``, which takes ~25 ms on the
    warehouse map), mapped through a lookup table of :func:`inflation_cost`
    indexed by squared cell distance.
    """

    def __init__(self, params: InflationLayerParams, *, inscribed_radius_m: float) -> None:
        self.params = params
        self.inscribed_radius_m = float(inscribed_radius_m)
        self._lut: tuple[float, NDArray[np.uint8]] | None = None

    def match(self, master: Costmap2D) -> None:
        """Nothing to keep: inflation is recomputed from the master each update."""

    def _table(self, resolution_m: float) -> NDArray[np.uint8]:
        if self._lut is None or self._lut[0] != resolution_m:
            n = math.ceil(self.params.inflation_radius / resolution_m) + 1
            d2 = np.arange(n * n + 1, dtype=np.float64)
            table = inflation_cost(
                np.sqrt(d2) * resolution_m, inscribed_radius_m=self.inscribed_radius_m, params=self.params
            )
            self._lut = (resolution_m, table)
        return self._lut[1]

    def update_costs(self, master: Costmap2D) -> None:
        c = master.costs
        source = c == LETHAL_OBSTACLE
        if self.params.inflate_around_unknown:
            source |= c == NO_INFORMATION
        if not source.any():
            return
        table = self._table(master.resolution_m)
        threshold = 1 if self.params.inflate_unknown else INSCRIBED_INFLATED_OBSTACLE
        inflate_into(c, source, table, threshold)
