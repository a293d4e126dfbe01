"""DockRobot / UndockRobot with the stack in the loop, on the real simulator (camera, markers, battery)."""

from __future__ import annotations

import math

import numpy as np

from amrdock.config.scenario import Scenario
from amrdock.docking import DockingState, DockRobotGoal, UndockRobotGoal
from amrdock.eval.bench_docking import run_docking_trial
from amrdock.eval.probes import TruthTrack
from amrdock.eval.stackrun import publish_initial_pose, start_stack_run
from amrdock.geometry.se2 import SE2
from amrdock.sim.simulator import SimOptions
from amrdock.stack.action import GoalStatus
from amrdock.stack.config import load_stack_config


def test_amrdock_docks_to_a_millimetre_and_charges(room: Scenario) -> None:
    r = run_docking_trial(room, method="amrdock", condition="default_noise", seed=3)
    assert r["success"] and r["status"] == "SUCCEEDED" and r["error_code"] == 0 and r["retries"] == 0
    assert abs(r["err_x_mm"]) < 2.0 and abs(r["err_y_mm"]) < 2.0 and abs(r["err_yaw_deg"]) < 0.1
    assert r["charging"] and r["collisions"] == 0
    assert r["bound_s"] < r["time_s"] < 2.5 * r["bound_s"]


def test_cancel_while_controlling_stops_and_undock_backs_out_to_staging(room: Scenario) -> None:
    staging = room.staging_in_map(room.dock().id)
    run = start_stack_run(
        room, load_stack_config("amr-v1"), seed=1, options=SimOptions(camera=True, start_pose=staging)
    )
    bus, sched, stack = run.session.bus, run.session.scheduler, run.stack
    truth = TruthTrack(bus)
    publish_initial_pose(bus, stack, staging, std_xy_m=0.05, std_yaw_rad=0.02)
    sched.run_for(1.5)
    goal = DockRobotGoal(use_dock_id=True, dock_id=room.dock().id, navigate_to_staging_pose=False)
    h = stack.docking.send_goal(goal, sched.now_ns, keep_feedback=True)
    while (
        not (h.feedback is not None and h.feedback.state is DockingState.CONTROLLING) and sched.now_ns < 10e9
    ):
        sched.run_for(0.05)
    sched.run_for(0.8)  # driving towards the dock
    h.cancel()
    sched.run_for(2.0)
    assert h.status is GoalStatus.CANCELED
    assert float(np.hypot(*run.session.sim.true_twist()[:2])) < 0.01
    # dock for real, then undock: the robot backs straight out to the staging pose
    h = stack.docking.send_goal(goal, sched.now_ns)
    while not h.done and sched.now_ns < 40e9:
        sched.run_for(0.1)
    assert h.status is GoalStatus.SUCCEEDED, h.result
    u = stack.docking.send_undock(UndockRobotGoal(), sched.now_ns)
    while not u.done and sched.now_ns < 60e9:
        sched.run_for(0.1)
    final = truth.latest
    collisions = run.session.sim.collisions
    run.close()
    assert u.status is GoalStatus.SUCCEEDED, u.result
    assert final is not None
    e = staging.inverse() * final
    assert math.hypot(e.x, e.y) < 0.06 and abs(e.yaw) < math.radians(3.0)
    assert collisions == 0
    assert isinstance(staging, SE2)
