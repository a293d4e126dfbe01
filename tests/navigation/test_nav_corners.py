"""Rounded corners: arcs replace the plan's vertices only where they stay clear."""

from __future__ import annotations

import math

import numpy as np

from amrdock.geometry.se2 import SE2
from amrdock.maps.grid import OCCUPIED, OccupancyGrid
from amrdock.navigation import INSCRIBED_INFLATED_OBSTACLE, CostmapParams, GridPlanner, LayeredCostmap
from amrdock.navigation.corners import path_vertices, round_corners

FOOTPRINT = np.array([[0.5, 0.4], [-0.5, 0.4], [-0.5, -0.4], [0.5, -0.4]])


def _l_path(n: int = 60) -> np.ndarray:
    a = np.stack([np.linspace(0.0, 3.0, n), np.zeros(n)], axis=1)
    b = np.stack([np.full(n, 3.0), np.linspace(0.0, 3.0, n)], axis=1)[1:]
    xy = np.vstack([a, b])
    yaw = np.arctan2(np.gradient(xy[:, 1]), np.gradient(xy[:, 0]))
    return np.column_stack([xy, yaw])


def _room(rows: int = 100, cols: int = 100, res: float = 0.05) -> LayeredCostmap:
    data = np.zeros((rows, cols), dtype=np.int8)
    data[[0, -1], :] = OCCUPIED
    data[:, [0, -1]] = OCCUPIED
    grid = OccupancyGrid(data, res, (-0.5, -1.0))
    return LayeredCostmap(CostmapParams(track_unknown_space=True), FOOTPRINT, static_map=grid)


def test_vertices_of_a_sampled_polyline() -> None:
    v = path_vertices(_l_path())
    np.testing.assert_allclose(v, [[0.0, 0.0], [3.0, 0.0], [3.0, 3.0]], atol=1e-9)


def test_a_free_corner_becomes_a_tangent_arc_and_the_ends_stay() -> None:
    cm = _room().update()
    path = _l_path()
    out = round_corners(path, cm)
    np.testing.assert_allclose(out[0, :2], path[0, :2], atol=1e-9)
    np.testing.assert_allclose(out[-1], path[-1], atol=1e-9)
    step = np.linalg.norm(np.diff(out[:, :2], axis=0), axis=1)
    assert step.max() < 0.051  # continuous, resampled
    # the corner was cut: the path passes inside the vertex (3, 0), by an arc of radius r:
    # its distance to the vertex is r (1 / sin 45 deg - 1)
    d = np.min(np.hypot(out[:, 0] - 3.0, out[:, 1] - 0.0))
    assert d > 0.05
    # heading turns gradually: no 90-degree jump between samples
    dyaw = np.abs(np.angle(np.exp(1j * np.diff(out[:, 2]))))
    assert dyaw.max() < math.radians(10.0)


def test_no_arc_through_an_obstacle() -> None:
    data = np.zeros((100, 100), dtype=np.int8)
    data[[0, -1], :] = OCCUPIED
    data[:, [0, -1]] = OCCUPIED
    data[5:40, 5:95] = OCCUPIED  # a block right inside the corner of the L
    grid = OccupancyGrid(data, 0.05, (0.0, 0.0))
    lc = LayeredCostmap(CostmapParams(track_unknown_space=True), FOOTPRINT, static_map=grid)
    cm = lc.update()
    path = GridPlanner().create_plan(cm, SE2(0.6, 3.5, 0.0), SE2(4.4, 2.6, -math.pi / 2))
    out = round_corners(path, cm)
    assert int(cm.cost_at(out[:, :2]).max()) < INSCRIBED_INFLATED_OBSTACLE
    assert int(cm.cost_at(out[:, :2]).max()) <= max(200, int(cm.cost_at(path[:, :2]).max()))
