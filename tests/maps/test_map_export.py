"""Map export: nav2 files round-trip, and the map agrees with what the lidar sees."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from amrdock.cli import main
from amrdock.config.scenario import Scenario
from amrdock.errors import ConfigError
from amrdock.geometry import SE2
from amrdock.maps import FREE, OCCUPIED, UNKNOWN, load_map, save_map
from amrdock.messages import LaserScan
from amrdock.sim.mapping import world_map
from amrdock.sim.session import make_session
from amrdock.sim.simulator import SimOptions
from amrdock.sim.world import build_world


def test_cli_export_round_trips(tmp_path: Path, warehouse: Scenario, robot) -> None:
    out = tmp_path / "maps" / "warehouse.yaml"
    assert main(["map", "export", "--scenario", "warehouse-v1", str(out)]) == 0
    meta = yaml.safe_load(out.read_text())
    assert meta["image"] == "warehouse.pgm" and meta["resolution"] == 0.05 and meta["mode"] == "trinary"
    assert (tmp_path / "maps" / "warehouse.pgm").read_bytes().startswith(b"P5\n")
    loaded = load_map(out)
    direct = world_map(build_world(warehouse, robot), warehouse.world.size, resolution_m=0.05)
    assert loaded.resolution_m == direct.resolution_m
    assert loaded.origin_xy == pytest.approx(direct.origin_xy)
    np.testing.assert_array_equal(loaded.data, direct.data)
    assert {FREE, OCCUPIED, UNKNOWN} == set(np.unique(loaded.data).tolist())
    # save/load of the loaded grid is the identity
    again = load_map(save_map(loaded, tmp_path / "again.yaml"))
    np.testing.assert_array_equal(again.data, loaded.data)


def test_map_rows_are_bottom_up(tmp_path: Path, room: Scenario, robot) -> None:
    grid = world_map(build_world(room, robot), room.world.size, resolution_m=0.05)
    # the north shelf (y 7.3..7.9) is occupied, the free middle is not
    assert grid.occupied_at(np.array([[3.5, 7.6]]))[0]
    assert not grid.occupied_at(np.array([[5.0, 4.0]]))[0]


def test_map_matches_what_the_lidar_sees(room: Scenario, robot) -> None:
    grid = world_map(build_world(room, robot), room.world.size, resolution_m=0.05)
    pose = SE2(4.0, 3.0, math.radians(20.0))
    session = make_session(room, options=SimOptions(camera=False, start_pose=pose))
    scans: list[LaserScan] = []
    session.bus.subscribe("/lidar_fl/scan", scans.append)
    session.scheduler.run_for(0.1)
    session.close()
    spec = robot.lidars[0]
    origin = pose * SE2(spec.xyz[0], spec.xyz[1], math.radians(spec.yaw_deg))
    scan = scans[0]
    measured = scan.ranges.astype(np.float64)
    predicted = grid.raycast((origin.x, origin.y), origin.yaw + scan.angles(), spec.range_max_m)
    ok = np.isfinite(measured) & np.isfinite(predicted)
    assert ok.mean() > 0.95
    err = np.abs(measured[ok] - predicted[ok])
    assert np.median(err) < 0.05  # a cell
    assert np.percentile(err, 90) < 0.1


def test_bad_map_files_name_file_and_key(tmp_path: Path) -> None:
    p = tmp_path / "m.yaml"
    p.write_text("image: m.pgm\nresolution: -1\norigin: [0, 0, 0]\n")
    with pytest.raises(ConfigError, match=r"m\.yaml: resolution: must be a positive number"):
        load_map(p)
    p.write_text("image: missing.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n")
    with pytest.raises(ConfigError, match=r"m\.yaml: image: .*missing\.pgm not found"):
        load_map(p)
