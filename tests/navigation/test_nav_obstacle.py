"""Obstacle layer marking and ray-traced clearing, combination methods, rolling window."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from amrdock.geometry.se2 import SE2
from amrdock.maps.grid import OCCUPIED, OccupancyGrid
from amrdock.navigation import (
    FREE_SPACE,
    LETHAL_OBSTACLE,
    NO_INFORMATION,
    CombinationMethod,
    Costmap2D,
    CostmapParams,
    LayeredCostmap,
    Observation,
    ObstacleLayer,
    ObstacleLayerParams,
    local_costmap_params,
)

FOOTPRINT = np.array([[0.5, 0.4], [-0.5, 0.4], [-0.5, -0.4], [0.5, -0.4]])


def _layer(track_unknown: bool = True, **kw: float) -> ObstacleLayer:
    layer = ObstacleLayer(ObstacleLayerParams(**kw), track_unknown_space=track_unknown)
    layer.match(Costmap2D.filled((100, 100), 0.05, (0.0, 0.0), NO_INFORMATION))
    return layer


def _scan(origin: tuple[float, float], wall_x: float, blob: tuple[float, float] | None, n: int = 721):
    """Beams from ``origin`` over +-60 deg hitting a wall at ``wall_x`` or a 0.3 m disc at ``blob``."""
    ang = np.linspace(-math.pi / 3, math.pi / 3, n)
    u = np.stack([np.cos(ang), np.sin(ang)], axis=1)
    rng = (wall_x - origin[0]) / u[:, 0]
    if blob is not None:
        c = np.array(blob) - np.array(origin)
        proj = u @ c
        perp2 = c @ c - proj**2
        hit = (perp2 < 0.15**2) & (proj > 0)
        rng = np.where(hit, np.minimum(rng, proj - np.sqrt(np.maximum(0.15**2 - perp2, 0))), rng)
    return Observation(np.asarray(origin) + u * rng[:, None], origin)


def test_marks_returns_in_range_and_clears_along_the_beam():
    layer = _layer(obstacle_max_range=2.5, raytrace_max_range=3.0)
    layer.add_observation(Observation(np.array([[2.0, 1.0], [4.0, 1.0]]), (0.5, 1.0)))
    c = layer.costmap.costs
    assert c[20, 40] == LETHAL_OBSTACLE  # 1.5 m: marked
    assert c[20, 80] != LETHAL_OBSTACLE  # 3.5 m: beyond obstacle_max_range
    assert (c[20, 10:40] == FREE_SPACE).all()  # cleared up to the hit, end cell excluded
    assert (c[20, 41:70] == FREE_SPACE).all()  # second beam clears up to raytrace_max_range (3.0 m)
    assert c[20, 71] == NO_INFORMATION
    assert c[30, 30] == NO_INFORMATION  # untouched


def test_raytrace_and_obstacle_min_range():
    layer = _layer(raytrace_min_range=0.5, obstacle_min_range=0.3)
    layer.add_observation(Observation(np.array([[2.0, 1.0], [0.7, 1.0]]), (0.5, 1.0)))
    c = layer.costmap.costs
    assert (c[20, 10:19] == NO_INFORMATION).all()  # inside raytrace_min_range
    assert (c[20, 20:40] == FREE_SPACE).all()
    assert c[20, 14] == NO_INFORMATION  # the 0.2 m return is below obstacle_min_range


def test_no_return_beams_clear_the_full_raytrace_range_only_if_inf_is_valid():
    beam = Observation(np.array([[4.5, 1.0]]), (0.5, 1.0), no_return=np.array([True]))
    layer = _layer(raytrace_max_range=3.0)
    layer.costmap.costs[20, 50] = LETHAL_OBSTACLE
    layer.add_observation(beam)
    c = layer.costmap.costs
    assert (c[20, 10:71] == FREE_SPACE).all() and c[20, 72] == NO_INFORMATION
    layer = _layer(inf_is_valid=False)
    layer.add_observation(beam)
    assert (layer.costmap.costs == NO_INFORMATION).all()


def test_non_finite_points_are_ignored_and_shapes_checked():
    layer = _layer()
    layer.add_observation(Observation(np.array([[np.inf, 1.0], [np.nan, 0.0]]), (0.5, 1.0)))
    assert (layer.costmap.costs == NO_INFORMATION).all()
    with pytest.raises(ValueError, match="no_return has 1 entries for 2 points"):
        layer.add_observation(Observation(np.zeros((2, 2)), (0.5, 1.0), no_return=np.array([True])))


def test_walking_person_leaves_no_ghost():
    layer = _layer(track_unknown=False, obstacle_max_range=5.0, raytrace_max_range=5.0)
    grid = layer.costmap
    origin = (0.3, 2.5)
    for k in range(15):  # the person walks across the beams, 10 cm per scan
        layer.add_observation(_scan(origin, 4.5, (2.0, 1.8 + 0.1 * k)))
    lethal = np.argwhere(grid.costs == LETHAL_OBSTACLE)
    xy = grid.cell_to_world(lethal)
    person = np.hypot(xy[:, 0] - 2.0, xy[:, 1] - 3.2) < 0.25
    wall = np.abs(xy[:, 0] - 4.5) < 0.06
    assert person.any() and wall.any()
    assert (person | wall).all(), f"ghost cells at {xy[~(person | wall)]}"


def test_combination_methods():
    master_vals = np.array([[NO_INFORMATION, 0, 100]], dtype=np.uint8)
    layer_vals = np.array([[LETHAL_OBSTACLE, LETHAL_OBSTACLE, 0]], dtype=np.uint8)
    out = {}
    for method in CombinationMethod:
        layer = ObstacleLayer(ObstacleLayerParams(combination_method=method), track_unknown_space=True)
        master = Costmap2D(master_vals.copy(), 1.0, (0.0, 0.0))
        layer.match(master)
        layer.costmap.costs[:] = layer_vals
        layer.update_costs(master)
        out[method] = master.costs.tolist()[0]
    assert out[CombinationMethod.OVERWRITE] == [254, 254, 0]
    assert out[CombinationMethod.MAX] == [254, 254, 100]
    assert out[CombinationMethod.MAX_WITHOUT_UNKNOWN_OVERWRITE] == [255, 254, 100]


def test_footprint_clearing_frees_the_cells_under_the_robot():
    params = CostmapParams(width=4, height=4, plugins=("obstacle_layer",))
    lc = LayeredCostmap(params, FOOTPRINT)
    lc.obstacle_layer.costmap.costs[40, 40] = LETHAL_OBSTACLE
    lc.obstacle_layer.costmap.costs[40, 60] = LETHAL_OBSTACLE
    cm = lc.update(SE2(2.0, 2.0, 0.0))
    assert cm.costs[40, 40] == FREE_SPACE and cm.costs[40, 60] == LETHAL_OBSTACLE


def test_rolling_window_follows_the_robot_and_keeps_obstacles():
    data = np.zeros((200, 300), dtype=np.int8)
    data[:, 250] = OCCUPIED  # a wall at x = 12.5 m
    grid = OccupancyGrid(data, 0.05, (0.0, 0.0))
    params = replace(local_costmap_params(), plugins=("static_layer", "obstacle_layer", "inflation_layer"))
    lc = LayeredCostmap(params, FOOTPRINT, static_map=grid)
    assert lc.costmap.shape == (120, 120)
    obs = Observation(np.array([[6.5, 5.0]]), (5.0, 5.0))
    cm = lc.update(SE2(5.0, 5.0, 0.0), [obs])
    assert lc.is_current_window(SE2(5.0, 5.0, 0.0))
    assert cm.origin_xy == pytest.approx((2.0, 2.0))
    assert cm.cost_at(np.array([[6.5, 5.0]]))[0] == LETHAL_OBSTACLE
    cm = lc.update(SE2(8.03, 5.52, 0.0))
    assert lc.is_current_window(SE2(8.03, 5.52, 0.0))
    assert cm.origin_xy == pytest.approx((5.0, 2.5))
    assert cm.cost_at(np.array([[6.5, 5.0]]))[0] == LETHAL_OBSTACLE  # remembered while in the window
    assert cm.cost_at(np.array([[10.9, 5.0]]))[0] == FREE_SPACE  # map wall at 12.5 is still out of the window
    cm = lc.update(SE2(11.0, 5.0, 0.0))
    assert cm.cost_at(np.array([[12.52, 5.0]]))[0] == LETHAL_OBSTACLE  # static wall now in the window
    assert cm.cost_at(np.array([[12.2, 5.0]]))[0] == 253  # 6 cells: inscribed
    cm = lc.update(SE2(20.0, 5.0, 0.0))
    lc.update(SE2(5.0, 5.0, 0.0))
    assert lc.costmap.cost_at(np.array([[6.5, 5.0]]))[0] != LETHAL_OBSTACLE  # left the window: forgotten
