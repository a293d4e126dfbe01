"""The merger node on the real simulator: one virtual scan from three lidars."""

from __future__ import annotations

import math

import numpy as np

from amrdock.config.scenario import Scenario
from amrdock.eval.stackrun import start_stack_run
from amrdock.geometry import SE2
from amrdock.messages import DiagnosticArray, LaserScan, PointCloud2
from amrdock.sim.mapping import world_map
from amrdock.sim.simulator import SimOptions
from amrdock.stack.config import StackConfig


def test_merged_scan_matches_the_map_all_around(room: Scenario, robot) -> None:
    pose = SE2(5.0, 3.0, math.radians(30.0))
    run = start_stack_run(room, StackConfig(), seed=0, options=SimOptions(camera=False, start_pose=pose))
    session = run.session
    scans: list[LaserScan] = []
    clouds: list[PointCloud2] = []
    diags: list[DiagnosticArray] = []
    session.bus.subscribe("/scan", scans.append)
    session.bus.subscribe("/cloud", clouds.append)
    session.bus.subscribe("/diagnostics", diags.append)
    session.scheduler.run_for(0.5)
    grid = world_map(session.sim.world, room.world.size)
    session.close()
    scan = scans[-1]
    assert scan.header.frame_id == "base_footprint"
    r = scan.ranges.astype(np.float64)
    assert not np.isnan(r).any()
    assert np.isfinite(r).mean() > 0.97  # 360 degrees covered by the three 270-degree lidars
    predicted = grid.raycast((pose.x, pose.y), pose.yaw + scan.angles(), 30.0)
    ok = np.isfinite(r) & np.isfinite(predicted)
    # the virtual scan sits at the base centre: compare with a ray cast of the map from there
    err = np.abs(r[ok] - predicted[ok])
    assert np.median(err) < 0.05
    assert clouds[-1].width > 1500
    assert diags[-1].status[0].level == 0  # all lidars fresh once each has published
