"""Costmap2D geometry, footprint radii, static and inflation layers."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from nav_oracle import inflation_oracle
from scipy import ndimage

from amrdock.geometry.se2 import SE2
from amrdock.maps.grid import OCCUPIED, UNKNOWN, OccupancyGrid
from amrdock.navigation import (
    FREE_SPACE,
    INSCRIBED_INFLATED_OBSTACLE,
    LETHAL_OBSTACLE,
    NO_INFORMATION,
    Costmap2D,
    CostmapParams,
    InflationLayer,
    InflationLayerParams,
    LayeredCostmap,
    StaticLayerParams,
    footprint_cells,
    footprint_cost,
    footprint_radii,
    inflation_cost,
    static_costs,
)
from amrdock.navigation._inflate import squared_edt

FOOTPRINT = np.array([[0.5, 0.4], [-0.5, 0.4], [-0.5, -0.4], [0.5, -0.4]])


def test_world_cell_round_trip_and_lookup():
    cm = Costmap2D.filled((4, 6), 0.5, (-1.0, 2.0), FREE_SPACE)
    cm.costs[1, 2] = 77
    rc = cm.world_to_cell(np.array([[0.1, 2.6], [-1.2, 2.0]]))
    assert rc.tolist() == [[1, 2], [0, -1]]
    assert cm.cell_to_world(np.array([[1, 2]])).tolist() == [[0.25, 2.75]]
    assert cm.cost_at(np.array([[0.1, 2.6], [-5.0, 0.0]])).tolist() == [77, NO_INFORMATION]
    assert cm.size_m == (3.0, 2.0)


def test_update_origin_keeps_overlap_and_fills_new_cells():
    cm = Costmap2D.filled((4, 4), 1.0, (0.0, 0.0), NO_INFORMATION)
    cm.costs[:] = np.arange(16, dtype=np.uint8).reshape(4, 4)
    cm.update_origin((1.3, -0.7))  # snapped to +1 col, -1 row
    assert cm.origin_xy == (1.0, -1.0)
    assert cm.costs[1:, :3].tolist() == (np.arange(16).reshape(4, 4)[:3, 1:]).tolist()
    assert (cm.costs[0] == NO_INFORMATION).all() and (cm.costs[:, 3] == NO_INFORMATION).all()


def test_footprint_radii_of_the_amr():
    inscribed, circumscribed = footprint_radii(FOOTPRINT)
    assert inscribed == pytest.approx(0.4)
    assert circumscribed == pytest.approx(math.hypot(0.5, 0.4))


def test_footprint_radii_off_centre_and_rejects_bad_shape():
    fp = np.array([[1.0, 0.5], [-0.2, 0.5], [-0.2, -0.5], [1.0, -0.5]])
    assert footprint_radii(fp) == pytest.approx((0.2, math.hypot(1.0, 0.5)))
    with pytest.raises(ValueError, match=r"footprint must be a polygon \(M >= 3, 2\)"):
        footprint_radii(np.zeros((2, 2)))


def test_footprint_cells_cover_the_rotated_box():
    cm = Costmap2D.filled((100, 100), 0.05, (0.0, 0.0), FREE_SPACE)
    cells = footprint_cells(cm, SE2(2.5, 2.5, math.pi / 2), FOOTPRINT)
    xy = cm.cell_to_world(cells)
    # rotated by 90 deg: 0.8 m along x, 1.0 m along y
    assert xy[:, 0].min() == pytest.approx(2.1, abs=0.06) and xy[:, 0].max() == pytest.approx(2.9, abs=0.06)
    assert xy[:, 1].min() == pytest.approx(2.0, abs=0.06) and xy[:, 1].max() == pytest.approx(3.0, abs=0.06)
    assert len(cells) == pytest.approx(16 * 20, rel=0.15)
    cm.costs[50, 50] = LETHAL_OBSTACLE
    assert footprint_cost(cm, SE2(2.5, 2.5, 0.3), FOOTPRINT) == LETHAL_OBSTACLE
    assert footprint_cost(cm, SE2(1.0, 1.0, 0.3), FOOTPRINT) == FREE_SPACE
    assert footprint_cost(cm, SE2(0.1, 1.0, 0.0), FOOTPRINT) == NO_INFORMATION  # sticks out of the map


def test_static_layer_trinary_and_unknown():
    data = np.array([[0, 50, 65], [100, UNKNOWN, 99]], dtype=np.int8)
    grid = OccupancyGrid(data, 0.1, (0.0, 0.0))
    cm = static_costs(grid, StaticLayerParams(lethal_cost_threshold=65), track_unknown_space=True)
    assert cm.costs.tolist() == [[0, 0, 254], [254, 255, 254]]
    cm = static_costs(grid, StaticLayerParams(), track_unknown_space=False)
    assert cm.costs.tolist() == [[0, 0, 0], [254, 0, 0]]
    cm = static_costs(grid, StaticLayerParams(trinary_costmap=False), track_unknown_space=True)
    assert cm.costs.tolist() == [[0, 127, 165], [254, 255, 251]]


@pytest.mark.parametrize(
    ("d", "expected"),
    [
        (0.0, 254),
        (0.05, 253),
        (0.4, 253),
        (0.45, math.floor(252 * math.exp(-5.0 * 0.05))),
        (0.6, math.floor(252 * math.exp(-5.0 * 0.2))),
        (0.8, math.floor(252 * math.exp(-5.0 * 0.4))),
        (0.85, 0),
    ],
)
def test_inflation_cost_matches_nav2_formula(d, expected):
    params = InflationLayerParams(inflation_radius=0.8, cost_scaling_factor=5.0)
    got = inflation_cost(np.array([d]), inscribed_radius_m=0.4, params=params)
    assert int(got[0]) == expected


def test_inflation_layer_matches_brute_force_and_keeps_lethal():
    rng = np.random.default_rng(4)
    costs = np.zeros((40, 50), dtype=np.uint8)
    costs[rng.random(costs.shape) < 0.02] = LETHAL_OBSTACLE
    cm = Costmap2D(costs.copy(), 0.05, (0.0, 0.0), default_value=FREE_SPACE)
    params = InflationLayerParams(inflation_radius=0.5, cost_scaling_factor=3.0)
    InflationLayer(params, inscribed_radius_m=0.2).update_costs(cm)
    want = inflation_oracle(costs == LETHAL_OBSTACLE, 0.05, 0.2, 0.5, 3.0)
    assert np.array_equal(cm.costs.astype(np.int64), want)


def test_inflation_leaves_unknown_unless_inscribed_or_inflate_unknown():
    costs = np.full((1, 30), NO_INFORMATION, dtype=np.uint8)
    costs[0, 0] = LETHAL_OBSTACLE
    cm = Costmap2D(costs.copy(), 0.1, (0.0, 0.0))
    InflationLayer(InflationLayerParams(inflation_radius=1.0), inscribed_radius_m=0.3).update_costs(cm)
    assert cm.costs[0, :5].tolist() == [254, 253, 253, 253, 255]
    cm = Costmap2D(costs.copy(), 0.1, (0.0, 0.0))
    InflationLayer(
        InflationLayerParams(inflation_radius=1.0, inflate_unknown=True), inscribed_radius_m=0.3
    ).update_costs(cm)
    assert cm.costs[0, 4] == math.floor(252 * math.exp(-5.0 * 0.1))
    assert cm.costs[0, 11] == NO_INFORMATION  # beyond the radius


@settings(max_examples=60, deadline=None)
@given(
    st.integers(1, 25),
    st.integers(1, 25),
    st.floats(0.0, 0.3),
    st.integers(0, 2**32 - 1),
)
def test_compiled_edt_matches_scipy(rows, cols, density, seed):
    m = np.random.default_rng(seed).random((rows, cols)) < density
    if not m.any():
        m[rows // 2, cols // 2] = True
    ref = np.rint(ndimage.distance_transform_edt(~m) ** 2).astype(np.int64)
    got = squared_edt(m, 8)
    exact = ref < 64
    assert np.array_equal(got[exact], ref[exact])
    assert (got[~exact] >= 64).all()


def test_global_costmap_covers_the_map_and_inflates_walls():
    data = np.zeros((60, 80), dtype=np.int8)
    data[:, 40] = OCCUPIED
    grid = OccupancyGrid(data, 0.05, (1.0, 2.0))
    lc = LayeredCostmap(CostmapParams(), FOOTPRINT, static_map=grid)
    cm = lc.update()
    assert cm.shape == (60, 80) and cm.origin_xy == (1.0, 2.0)
    assert lc.inscribed_radius_m == pytest.approx(0.41)  # footprint_padding 0.01
    row = cm.costs[30]
    assert row[40] == LETHAL_OBSTACLE
    assert (row[32:40] == INSCRIBED_INFLATED_OBSTACLE).all()  # 0.40 m = 8 cells
    assert row[31] == math.floor(252 * math.exp(-5.0 * (0.45 - 0.41)))
    assert row[23] == 0 and row[24] > 0  # 0.80 m = 16 cells
