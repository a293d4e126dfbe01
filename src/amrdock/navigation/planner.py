"""Global planner: optimal 8-connected A* on a costmap, any-angle smoothing, poses every 5 cm.

All poses are in the costmap's frame (``map`` for the global costmap), x, y
in metres and yaw in radians. The graph and its costs are described in
:class:`~amrdock.navigation.params.PlannerParams`; the search is compiled
(numba), so a plan across the 800 x 500-cell warehouse takes a few tens of ms.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from types import MappingProxyType
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from amrdock.geometry.se2 import SE2
from amrdock.navigation._astar import STATUS_FOUND, STATUS_ITERATIONS, grid_astar
from amrdock.navigation._smooth import polyline_cost, shortcut
from amrdock.navigation.costmap import (
    INSCRIBED_INFLATED_OBSTACLE,
    MAX_NON_OBSTACLE,
    NO_INFORMATION,
    Costmap2D,
)
from amrdock.navigation.errors import PlannerResultCode, PlanningError
from amrdock.navigation.params import PlannerParams

__all__ = [
    "PLANNERS",
    "GlobalPlanner",
    "GridPlanner",
    "Path",
    "path_cost",
    "plan_path",
    "traversal_lut",
    "traversal_multiplier",
]

Path = NDArray[np.float64]  # (N, 3): x_m, y_m, yaw_rad in the costmap frame

_SQRT2 = math.sqrt(2.0)


class GlobalPlanner(Protocol):
    """A global planner plugin (nav2 ``GlobalPlanner``)."""

    def create_plan(self, costmap: Costmap2D, start: SE2, goal: SE2) -> Path:
        """Path ``(N, 3)`` from ``start`` to ``goal`` (both in the costmap frame).

        Raises:
            PlanningError: with the nav2 ``ComputePathToPose`` code.
        """
        ...


def traversal_lut(params: PlannerParams) -> NDArray[np.float64]:
    """Cost multiplier ``(256,)`` per cost value: ``1 + w * cost / 252``, ``inf`` where not traversable.

    Not traversable: INSCRIBED (253) and LETHAL (254); NO_INFORMATION (255)
    too unless ``allow_unknown`` (then it costs like 252).
    """
    cost = np.arange(256, dtype=np.float64)
    cost[NO_INFORMATION] = MAX_NON_OBSTACLE
    lut = 1.0 + (params.cost_travel_multiplier / MAX_NON_OBSTACLE) * cost
    lut[INSCRIBED_INFLATED_OBSTACLE:NO_INFORMATION] = np.inf
    if not params.allow_unknown:
        lut[NO_INFORMATION] = np.inf
    return lut


def traversal_multiplier(costmap: Costmap2D, params: PlannerParams) -> NDArray[np.float64]:
    """Per-cell multiplier ``(rows, cols)`` of :func:`traversal_lut` (the planner's edge weights)."""
    out: NDArray[np.float64] = traversal_lut(params)[costmap.costs]
    return out


def path_cost(costmap: Costmap2D, path_xy: NDArray[np.float64], params: PlannerParams) -> float:
    """Cost (m, weighted by :func:`traversal_multiplier`) of a polyline ``(N, 2+)`` (x, y, costmap frame).

    ``inf`` if the polyline touches a non-traversable cell or leaves the grid.
    """
    pts = _to_cell_units(costmap, np.asarray(path_xy, dtype=np.float64)[:, :2])
    return float(polyline_cost(costmap.costs, traversal_lut(params), pts)) * costmap.resolution_m


def _to_cell_units(costmap: Costmap2D, xy: NDArray[np.float64]) -> NDArray[np.float64]:
    out: NDArray[np.float64] = (xy - np.array(costmap.origin_xy)) / costmap.resolution_m
    return np.ascontiguousarray(out)


def _describe(costmap: Costmap2D, rc: NDArray[np.int64]) -> str:
    return f"cost {int(costmap.costs[rc[0], rc[1]])}"


class GridPlanner:
    """8-connected A* (or Dijkstra) on the costmap with optional any-angle smoothing.

    A plain class with no middleware, as nav2's planner plugins.
    """

    def __init__(self, params: PlannerParams | None = None) -> None:
        self.params = params or PlannerParams()

    def _traversable(self, costmap: Costmap2D, rc: NDArray[np.int64]) -> bool:
        c = int(costmap.costs[rc[0], rc[1]])
        if c == NO_INFORMATION:
            return self.params.allow_unknown
        return c < INSCRIBED_INFLATED_OBSTACLE

    def _goal_cell(self, costmap: Costmap2D, goal: SE2, rc: NDArray[np.int64]) -> NDArray[np.int64]:
        if self._traversable(costmap, rc):
            return rc
        tol = self.params.tolerance
        what = f"goal ({goal.x:.2f}, {goal.y:.2f}) is in an untraversable cell ({_describe(costmap, rc)})"
        if tol <= 0.0:
            raise PlanningError(PlannerResultCode.GOAL_OCCUPIED, what)
        n = math.ceil(tol / costmap.resolution_m)
        rows, cols = costmap.shape
        r0, r1 = max(0, rc[0] - n), min(rows, rc[0] + n + 1)
        c0, c1 = max(0, rc[1] - n), min(cols, rc[1] + n + 1)
        rr, cc = np.mgrid[r0:r1, c0:c1]
        cells = np.stack([rr.ravel(), cc.ravel()], axis=1)
        d = np.hypot(*(costmap.cell_to_world(cells) - np.array([goal.x, goal.y])).T)
        sub = costmap.costs[rr, cc].ravel()
        ok = sub < INSCRIBED_INFLATED_OBSTACLE
        if self.params.allow_unknown:
            ok |= sub == NO_INFORMATION
        ok &= d <= tol
        if not ok.any():
            raise PlanningError(
                PlannerResultCode.GOAL_OCCUPIED, f"{what} and no free cell within tolerance {tol:.2f} m"
            )
        out: NDArray[np.int64] = cells[int(np.argmin(np.where(ok, d, np.inf)))]
        return out

    def create_plan(self, costmap: Costmap2D, start: SE2, goal: SE2) -> Path:
        """Optimal path ``(N, 3)`` from ``start`` to ``goal`` (costmap frame), poses evenly spaced.

        The first pose is at ``start``'s position, the last at ``goal``'s (or
        the nearest free cell within ``tolerance``); yaw follows the path and
        the last pose takes ``goal.yaw``.

        Raises:
            PlanningError: START_OUTSIDE_MAP, GOAL_OUTSIDE_MAP, START_OCCUPIED,
                GOAL_OCCUPIED, NO_VALID_PATH or TIMEOUT (``max_iterations``).
        """
        p = self.params
        src, dst = costmap.world_to_cell(np.array([[start.x, start.y], [goal.x, goal.y]]))
        inside = costmap.in_bounds(np.stack([src, dst]))
        if not inside[0]:
            raise PlanningError(
                PlannerResultCode.START_OUTSIDE_MAP,
                f"start ({start.x:.2f}, {start.y:.2f}) is outside the costmap",
            )
        if not inside[1]:
            raise PlanningError(
                PlannerResultCode.GOAL_OUTSIDE_MAP,
                f"goal ({goal.x:.2f}, {goal.y:.2f}) is outside the costmap",
            )
        if not self._traversable(costmap, src):
            raise PlanningError(
                PlannerResultCode.START_OCCUPIED,
                f"start ({start.x:.2f}, {start.y:.2f}) is in an untraversable cell "
                f"({_describe(costmap, src)})",
            )
        end_rc = self._goal_cell(costmap, goal, dst)
        end_xy = (
            np.array([goal.x, goal.y])
            if np.array_equal(end_rc, dst)
            else costmap.cell_to_world(end_rc[None, :])[0]
        )
        lut = traversal_lut(p)
        status, cells, _, expansions = grid_astar(
            costmap.costs,
            lut,
            (int(src[0]), int(src[1])),
            (int(end_rc[0]), int(end_rc[1])),
            use_heuristic=p.use_astar,
            max_iterations=p.max_iterations,
        )
        if status == STATUS_ITERATIONS:
            raise PlanningError(
                PlannerResultCode.TIMEOUT,
                f"no path from ({start.x:.2f}, {start.y:.2f}) to ({goal.x:.2f}, {goal.y:.2f}) "
                f"within max_iterations {p.max_iterations}",
            )
        if status != STATUS_FOUND:
            raise PlanningError(
                PlannerResultCode.NO_VALID_PATH,
                f"no collision-free path from ({start.x:.2f}, {start.y:.2f}) to "
                f"({goal.x:.2f}, {goal.y:.2f}) ({expansions} cells searched)",
            )
        pts = cells[:, ::-1].astype(np.float64) + 0.5
        pts[0] = _to_cell_units(costmap, np.array([[start.x, start.y]]))[0]
        pts[-1] = _to_cell_units(costmap, end_xy[None, :])[0]
        return self._poses(costmap, lut, cells, pts, goal)

    def _poses(
        self,
        costmap: Costmap2D,
        lut: NDArray[np.float64],
        cells: NDArray[np.int64],
        pts: NDArray[np.float64],
        goal: SE2,
    ) -> Path:
        p = self.params
        raw = _resample(pts * costmap.resolution_m + np.array(costmap.origin_xy), p.path_resolution_m)
        if p.smooth_path and len(pts) > 2:
            m = lut[costmap.costs[cells[:, 0], cells[:, 1]]]
            step = np.where(np.all(np.diff(cells, axis=0) != 0, axis=1), _SQRT2, 1.0)
            prefix = np.concatenate([[0.0], np.cumsum(step * 0.5 * (m[:-1] + m[1:]))])
            keep = shortcut(costmap.costs, lut, np.ascontiguousarray(pts), prefix)
            smooth = _resample(
                pts[keep] * costmap.resolution_m + np.array(costmap.origin_xy), p.path_resolution_m
            )
            if self._clear(costmap, smooth):  # the exact segment test makes this hold; checked anyway
                raw = smooth
        if not p.use_final_approach_orientation:
            raw[-1, 2] = goal.yaw
        return raw

    def _clear(self, costmap: Costmap2D, poses: Path) -> bool:
        c = costmap.cost_at(poses[:, :2])
        ok = c < INSCRIBED_INFLATED_OBSTACLE
        if self.params.allow_unknown:
            ok |= c == NO_INFORMATION
        return bool(ok.all())


def _resample(xy: NDArray[np.float64], spacing_m: float) -> Path:
    """Poses ``(N, 3)`` along the polyline ``xy`` ``(K, 2)``, at most ``spacing_m`` apart, yaw along it."""
    seg = np.diff(xy, axis=0)
    length = np.hypot(seg[:, 0], seg[:, 1])
    nz = length > 1e-12
    seg, length = seg[nz], length[nz]
    starts = xy[:-1][nz]
    if len(seg) == 0:
        return np.array([[xy[-1, 0], xy[-1, 1], 0.0]])
    n = np.maximum(1, np.ceil(length / spacing_m - 1e-9).astype(np.int64))
    seg_id = np.repeat(np.arange(len(seg)), n)
    k = np.arange(int(n.sum())) - np.repeat(np.cumsum(n) - n, n)
    t = k / n[seg_id]
    pos = starts[seg_id] + seg[seg_id] * t[:, None]
    yaw = np.arctan2(seg[:, 1], seg[:, 0])
    out = np.empty((len(pos) + 1, 3))
    out[:-1, :2] = pos
    out[:-1, 2] = yaw[seg_id]
    out[-1, :2] = xy[-1]
    out[-1, 2] = yaw[-1]
    return out


def plan_path(costmap: Costmap2D, start: SE2, goal: SE2, params: PlannerParams | None = None) -> Path:
    """:meth:`GridPlanner.create_plan` with ``params`` (defaults when ``None``)."""
    return GridPlanner(params).create_plan(costmap, start, goal)


PLANNERS: Mapping[str, type[GridPlanner]] = MappingProxyType({"grid_astar": GridPlanner})
"""Registered global planners by name (each takes ``PlannerParams``)."""
