"""bench approach: its staging of conditions and one real trial with the stack in the loop."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from amrdock.config.scenario import Scenario
from amrdock.description import load_robot
from amrdock.eval.bench_approach import (
    approach_rows,
    approach_units,
    condition_scenario,
    run_approach_trial,
    thesis_time_s,
)
from amrdock.maps.grid import OccupancyGrid
from amrdock.sim.mapping import world_map
from amrdock.sim.world import build_world


@pytest.fixture(scope="module")
def grid(warehouse: Scenario) -> OccupancyGrid:
    return world_map(build_world(warehouse, load_robot(warehouse.robot)), warehouse.world.size)


def test_thesis_table_is_interpolated() -> None:
    assert thesis_time_s(3.0) == 20.0 and thesis_time_s(25.0) == 55.0
    assert thesis_time_s(2.0) == pytest.approx(17.5)
    assert thesis_time_s(30.0) == pytest.approx(55.0 + 5.0 * 15.0 / 12.5)


def test_both_methods_share_every_world() -> None:
    units = approach_units(2)
    assert len(units) == 5 * 3 * 2 * 2
    assert units[0][:3] == ("front_right", "neo_thesis", "static") and units[1][1] == "amrdock"


def test_conditions_put_a_person_and_a_pallet_on_the_plan(warehouse: Scenario, grid: OccupancyGrid) -> None:
    start, goal = warehouse.start_pose("far_right"), warehouse.staging_in_map(warehouse.dock().id)
    people, added = condition_scenario(warehouse, grid, start, goal, "people")
    crosser = people.world.mannequins[-1]
    assert crosser.name == "crosser" and crosser.speed_mps > 0
    a, b = np.array(added["crosser"][0]), np.array(added["crosser"][1])
    assert np.linalg.norm(a - b) > 1.5  # it walks across the aisle
    blocked, added = condition_scenario(warehouse, grid, start, goal, "blocked")
    pallet = blocked.world.boxes[-1]
    assert pallet.name == "blocking_pallet"
    assert min(math.hypot(pallet.center[0] - q.x, pallet.center[1] - q.y) for q in (start, goal)) >= 1.4
    static, none = condition_scenario(warehouse, grid, start, goal, "static")
    assert static is warehouse and none == {}


def test_one_trial_with_the_stack_in_the_loop(warehouse: Scenario, grid: OccupancyGrid) -> None:
    r = run_approach_trial(warehouse, grid, start="front_near", method="amrdock", condition="static", seed=5)
    json.dumps(r)  # a trials-file line
    assert r["success"] and r["error_code"] == 0 and r["collisions"] == 0
    assert r["final_pos_err_cm"] < 1.0 and r["final_yaw_err_deg"] < 0.3
    assert 1.0 <= r["ratio"] < 1.3
    assert r["min_clearance_m"] > 0.3 and r["planner_ms"]
    rows = approach_rows(
        [r, {"start": "front_right", "method": "amrdock", "condition": "blocked", "skipped": "x"}]
    )
    assert {row["condition"] for row in rows} == {"static", "blocked"}
    static = next(row for row in rows if row["condition"] == "static")
    assert static["trials"] == 1 and static["success_rate"] == 1.0 and static["time_s"]["n"] == 1
