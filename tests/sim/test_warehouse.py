"""warehouse-v1 keeps the thesis's geometry: start distances and route lengths."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from scipy import ndimage

from amrdock.config.scenario import Scenario
from amrdock.maps import FREE
from amrdock.navigation import shortest_path_length
from amrdock.sim.mapping import world_map
from amrdock.sim.world import build_world

# thesis table 1: path length from each start to the staging pose (m)
THESIS_PATH_M = {
    "front_right": 1.0,
    "front_near": 3.0,
    "far_right": 9.0,
    "building_center": 12.5,
    "building_far_left": 25.0,
}
CLEARANCE_M = 0.45  # the robot's half width plus a margin


@pytest.fixture(scope="module")
def grid(warehouse: Scenario, robot):
    return world_map(build_world(warehouse, robot), warehouse.world.size, resolution_m=0.05)


@pytest.mark.parametrize("start", sorted(THESIS_PATH_M))
def test_start_poses_are_at_the_thesis_path_lengths(warehouse: Scenario, grid, start: str) -> None:
    s = warehouse.start_pose(start)
    g = warehouse.staging_in_map()
    length = shortest_path_length(grid, (s.x, s.y), (g.x, g.y), clearance_m=CLEARANCE_M)
    # 8-connected grid paths run up to ~8 % longer than the smooth path
    assert THESIS_PATH_M[start] * 0.97 <= length <= THESIS_PATH_M[start] * 1.10


@pytest.mark.parametrize("route", ["aisle", "wall", "building"])
def test_localization_routes_are_long_and_drivable(warehouse: Scenario, grid, route: str) -> None:
    pts = np.asarray(warehouse.routes[route])
    assert np.linalg.norm(np.diff(pts, axis=0), axis=1).sum() >= 20.0
    _assert_drivable(grid, pts)


def test_demo_route_is_drivable(warehouse: Scenario, grid) -> None:
    _assert_drivable(grid, np.asarray(warehouse.routes["to_dock"]))


def test_room_loop_is_drivable(room: Scenario, robot) -> None:
    grid = world_map(build_world(room, robot), room.world.size, resolution_m=0.05)
    _assert_drivable(grid, np.asarray(room.routes["loop"]))


def _assert_drivable(grid, pts: np.ndarray) -> None:
    clearance = ndimage.distance_transform_edt(grid.data == FREE) * grid.resolution_m

    def clear(p: np.ndarray) -> np.ndarray:
        rc = grid.world_to_cell(p)
        return clearance[rc[:, 0], rc[:, 1]]

    half_diag = float(np.hypot(0.5, 0.4))
    # driving forward along a leg needs the half width plus margin; turning at a waypoint the half diagonal
    for a, b in itertools.pairwise(pts):
        leg = a + np.linspace(0.0, 1.0, 200)[:, None] * (b - a)
        assert clear(leg).min() > 0.6, f"leg {a} -> {b} passes too close to an obstacle"
    assert clear(pts).min() > half_diag + 0.1
