"""Key expected behaviours under faults, in short real runs of the whole stack."""

from __future__ import annotations

import pytest

from amrdock.config.faults import FaultEntry, FaultKind
from amrdock.config.scenario import Scenario
from amrdock.eval.bench_faults import run_fault_trial
from amrdock.eval.stackrun import publish_initial_pose, start_stack_run
from amrdock.messages import DiagnosticArray, LaserScan
from amrdock.sim.faults import faulted_world, install_faults
from amrdock.sim.simulator import SimOptions
from amrdock.stack.config import load_stack_config


@pytest.mark.parametrize(
    "fault",
    [
        FaultEntry(name=FaultKind.LIDAR_DEAD, at_s=0.3),
        FaultEntry(name=FaultKind.SCAN_NAN, at_s=0.3, params={"fraction": 0.5, "count": 3.0}),
    ],
)
def test_merged_scan_survives_a_dead_lidar_and_nan_bursts(room: Scenario, fault: FaultEntry) -> None:
    start = room.staging_in_map(room.dock().id)
    run = start_stack_run(
        room,
        load_stack_config("amr-v1"),
        seed=1,
        options=SimOptions(camera=False, start_pose=start),
        sim_scenario=faulted_world(room, [fault]),
    )
    try:
        bus, stack = run.session.bus, run.stack
        scans: list[tuple[int, LaserScan]] = []
        diags: list[DiagnosticArray] = []
        bus.subscribe(
            stack.topic("/scan"),
            lambda m: scans.append((bus.now_ns, m)) if isinstance(m, LaserScan) else None,
        )
        bus.subscribe(
            stack.topic("/diagnostics"), lambda m: diags.append(m) if isinstance(m, DiagnosticArray) else None
        )
        install_faults(run.session, [fault], seed=1)
        publish_initial_pose(bus, stack, start, std_xy_m=0.05, std_yaw_rad=0.02)
        run.session.scheduler.run_for(1.5)  # no exception escapes
        after = [m for t, m in scans if t > 0.6e9]
        assert len(after) >= 15  # still published at the merger's rate (25 Hz)
        assert all(m.ranges.size for m in after)
        if fault.name is FaultKind.LIDAR_DEAD:
            dead = run.session.lidars[0].name
            assert any(dead in st.message for d in diags for st in d.status if st.level >= 1)
            assert stack.localizer is not None
    finally:
        run.close()


def test_short_camera_blackout_while_controlling_still_docks(room: Scenario) -> None:
    r = run_fault_trial(room, "camera_blackout_short", seed=0)
    assert r["crash"] is None and r["fired"]
    assert r["safe"] and r["success"] and r["correct_code"]


def test_wrong_marker_id_in_view_is_ignored(room: Scenario) -> None:
    r = run_fault_trial(room, "wrong_marker_in_view", seed=2)
    assert r["crash"] is None and r["success"], r  # docked at the real dock (true error in tolerance)


def test_preempting_goal_runs_to_the_end(room: Scenario) -> None:
    # regression: the docking server used to end the new goal with the preempted one's result
    r = run_fault_trial(room, "preempt_controlling", seed=0)
    assert r["preempted_ok"] and r["status"] == "SUCCEEDED" and r["success"], r


def test_cancel_while_controlling_stops_the_robot(room: Scenario) -> None:
    r = run_fault_trial(room, "cancel_controlling", seed=0)
    assert r["status"] == "CANCELED" and r["stopped_after_cancel"] and "CONTROLLING" in r["error_msg"]
