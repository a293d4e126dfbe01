"""Global planner: optimality vs a brute-force oracle, collision freedom, result codes."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from nav_oracle import dijkstra_oracle

from amrdock.geometry.se2 import SE2
from amrdock.maps.grid import OCCUPIED, OccupancyGrid
from amrdock.navigation import (
    INSCRIBED_INFLATED_OBSTACLE,
    NO_INFORMATION,
    PLANNERS,
    Costmap2D,
    CostmapParams,
    GridPlanner,
    LayeredCostmap,
    PlannerParams,
    PlannerResultCode,
    PlanningError,
    path_cost,
    plan_path,
    traversal_multiplier,
)
from amrdock.navigation._astar import STATUS_FOUND, grid_astar
from amrdock.navigation.planner import traversal_lut

FOOTPRINT = np.array([[0.5, 0.4], [-0.5, 0.4], [-0.5, -0.4], [0.5, -0.4]])


def _warehouse() -> Costmap2D:
    data = np.zeros((120, 200), dtype=np.int8)
    data[[0, -1], :] = OCCUPIED
    data[:, [0, -1]] = OCCUPIED
    data[30:90, 60:64] = OCCUPIED  # a rack
    data[0:70, 130:134] = OCCUPIED  # a wall open at the top
    grid = OccupancyGrid(data, 0.05, (0.0, 0.0))
    return LayeredCostmap(CostmapParams(), FOOTPRINT, static_map=grid).update()


@pytest.fixture(scope="module")
def warehouse() -> Costmap2D:
    return _warehouse()


@settings(max_examples=80, deadline=None)
@given(st.integers(3, 14), st.integers(3, 14), st.floats(0.0, 0.35), st.integers(0, 2**32 - 1), st.booleans())
def test_astar_cost_equals_brute_force_dijkstra(rows, cols, density, seed, use_astar):
    rng = np.random.default_rng(seed)
    costs = rng.integers(0, 253, size=(rows, cols)).astype(np.uint8)
    costs[rng.random((rows, cols)) < density] = 254
    costs[rng.random((rows, cols)) < density / 3] = NO_INFORMATION
    cm = Costmap2D(costs, 0.1, (0.0, 0.0))
    params = PlannerParams(allow_unknown=bool(seed % 2), use_astar=use_astar)
    mult = traversal_multiplier(cm, params)
    s = (int(rng.integers(rows)), int(rng.integers(cols)))
    g = (int(rng.integers(rows)), int(rng.integers(cols)))
    want = dijkstra_oracle(mult, s, g)
    status, cells, cost, _ = grid_astar(costs, traversal_lut(params), s, g, use_heuristic=use_astar)
    if math.isinf(want) or not (np.isfinite(mult[s]) and np.isfinite(mult[g])):
        assert status != STATUS_FOUND or not np.isfinite(mult[s])
        return
    assert status == STATUS_FOUND
    assert cost == pytest.approx(want, rel=1e-6)
    assert tuple(cells[0]) == s and tuple(cells[-1]) == g
    steps = np.abs(np.diff(cells, axis=0))
    assert (steps.max(axis=1) == 1).all()
    assert np.isfinite(mult[cells[:, 0], cells[:, 1]]).all()


@pytest.mark.parametrize("smooth", [True, False])
def test_path_is_collision_free_spaced_and_ends_at_goal_yaw(warehouse, smooth):
    start, goal = SE2(1.0, 1.0, 0.0), SE2(8.5, 1.0, 1.2)
    path = plan_path(warehouse, start, goal, PlannerParams(smooth_path=smooth))
    assert path.shape[1] == 3
    assert path[0, :2] == pytest.approx([1.0, 1.0]) and path[-1, :2] == pytest.approx([8.5, 1.0])
    assert path[-1, 2] == pytest.approx(1.2)
    step = np.hypot(*np.diff(path[:, :2], axis=0).T)
    assert step.max() <= 0.05 + 1e-9 and step.min() > 0.0
    # never in an inscribed or lethal cell, also between the poses
    dense = np.concatenate([np.linspace(a, b, 10) for a, b in zip(path[:-1, :2], path[1:, :2], strict=True)])
    assert (warehouse.cost_at(dense) < INSCRIBED_INFLATED_OBSTACLE).all()
    # it went over the top of the wall at x 6.5..6.7 (y < 3.5)
    assert path[:, 1].max() > 3.5
    # yaw follows the path
    seg = np.diff(path[:, :2], axis=0)
    assert np.allclose(np.cos(path[:-1, 2]), seg[:, 0] / step) and np.allclose(
        np.sin(path[:-1, 2]), seg[:, 1] / step
    )


def test_smoothing_shortens_but_never_costs_more(warehouse):
    start, goal = SE2(1.0, 1.0, 0.0), SE2(8.5, 5.0, 0.0)
    raw = plan_path(warehouse, start, goal, PlannerParams(smooth_path=False))
    smooth = plan_path(warehouse, start, goal, PlannerParams(smooth_path=True))
    length = lambda p: float(np.hypot(*np.diff(p[:, :2], axis=0).T).sum())  # noqa: E731
    assert length(smooth) < length(raw)
    assert path_cost(warehouse, smooth, PlannerParams()) <= path_cost(warehouse, raw, PlannerParams()) * (
        1 + 1e-6
    )


def test_smoothed_path_never_cuts_an_inflated_corner():
    costs = np.zeros((60, 60), dtype=np.uint8)
    costs[20:40, 20:40] = INSCRIBED_INFLATED_OBSTACLE  # an inflated block in the way
    cm = Costmap2D(costs, 0.05, (0.0, 0.0))
    path = plan_path(cm, SE2(0.3, 0.3, 0.0), SE2(2.7, 2.7, 0.0), PlannerParams(cost_travel_multiplier=0.0))
    dense = np.concatenate([np.linspace(a, b, 20) for a, b in zip(path[:-1, :2], path[1:, :2], strict=True)])
    assert (cm.cost_at(dense) < INSCRIBED_INFLATED_OBSTACLE).all()
    length = float(np.hypot(*np.diff(path[:, :2], axis=0).T).sum())
    # any-angle optimum around the block corner: two straight legs via (1.0, 2.0) or (2.0, 1.0)
    assert length == pytest.approx(2 * math.hypot(0.7, 1.7), rel=0.02)


def _code(cm: Costmap2D, start: SE2, goal: SE2, **kw: object) -> PlanningError:
    with pytest.raises(PlanningError) as info:
        plan_path(cm, start, goal, PlannerParams(**kw))  # type: ignore[arg-type]
    return info.value


def test_error_codes_and_messages(warehouse):
    e = _code(warehouse, SE2(-1.0, 1.0), SE2(8.5, 1.0))
    assert e.code is PlannerResultCode.START_OUTSIDE_MAP
    assert str(e) == "START_OUTSIDE_MAP (203): start (-1.00, 1.00) is outside the costmap"
    e = _code(warehouse, SE2(1.0, 1.0), SE2(10.5, 1.0))
    assert e.code is PlannerResultCode.GOAL_OUTSIDE_MAP
    assert str(e) == "GOAL_OUTSIDE_MAP (204): goal (10.50, 1.00) is outside the costmap"
    e = _code(warehouse, SE2(3.1, 3.0), SE2(8.5, 1.0))
    assert e.code is PlannerResultCode.START_OCCUPIED
    assert str(e) == "START_OCCUPIED (205): start (3.10, 3.00) is in an untraversable cell (cost 254)"
    e = _code(warehouse, SE2(1.0, 1.0), SE2(6.4, 1.0))
    assert e.code is PlannerResultCode.GOAL_OCCUPIED
    assert str(e) == "GOAL_OCCUPIED (206): goal (6.40, 1.00) is in an untraversable cell (cost 253)"
    e = _code(warehouse, SE2(1.0, 1.0), SE2(8.5, 1.0), max_iterations=50)
    assert e.code is PlannerResultCode.TIMEOUT
    assert "within max_iterations 50" in str(e)
    assert isinstance(e, PlanningError) and int(e.code) == 207


def test_no_valid_path_when_walled_in():
    costs = np.zeros((40, 40), dtype=np.uint8)
    costs[:, 20] = 254
    cm = Costmap2D(costs, 0.05, (0.0, 0.0))
    e = _code(cm, SE2(0.3, 1.0), SE2(1.7, 1.0))
    assert e.code is PlannerResultCode.NO_VALID_PATH
    assert str(e).startswith("NO_VALID_PATH (208): no collision-free path from (0.30, 1.00) to (1.70, 1.00)")


def test_unknown_space_and_goal_tolerance():
    costs = np.zeros((20, 40), dtype=np.uint8)
    costs[:, 18:22] = NO_INFORMATION
    cm = Costmap2D(costs, 0.05, (0.0, 0.0))
    assert plan_path(cm, SE2(0.3, 0.5), SE2(1.7, 0.5), PlannerParams(allow_unknown=True)).shape[0] > 20
    assert (
        _code(cm, SE2(0.3, 0.5), SE2(1.7, 0.5), allow_unknown=False).code is PlannerResultCode.NO_VALID_PATH
    )
    costs = np.zeros((20, 40), dtype=np.uint8)
    costs[5:15, 30:34] = 254
    cm = Costmap2D(costs, 0.05, (0.0, 0.0))
    path = plan_path(cm, SE2(0.3, 0.5), SE2(1.6, 0.5, 0.7), PlannerParams(tolerance=0.2))
    assert path[-1, 0] == pytest.approx(1.475) and path[-1, 2] == pytest.approx(0.7)
    e = _code(cm, SE2(0.3, 0.5), SE2(1.6, 0.5), tolerance=0.05)
    assert "no free cell within tolerance 0.05 m" in str(e)


def test_start_equals_goal_and_registry():
    cm = Costmap2D(np.zeros((10, 10), dtype=np.uint8), 0.1, (0.0, 0.0))
    path = PLANNERS["grid_astar"](PlannerParams()).create_plan(cm, SE2(0.5, 0.5, 0.0), SE2(0.5, 0.5, 2.0))
    assert path.shape == (1, 3) and path[0].tolist() == [0.5, 0.5, 2.0]
    assert isinstance(PLANNERS["grid_astar"](), GridPlanner)
