"""The stack on the real simulator: the node path localizes, through TF, from /initialpose."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from rosbags.highlevel import AnyReader

from amrdock.config.scenario import Scenario
from amrdock.eval import stackrun
from amrdock.eval.bench_localization import run_localization_trial
from amrdock.eval.demo import run_demo
from amrdock.eval.localization_run import run_localization, variant_config
from amrdock.eval.stackrun import publish_initial_pose, start_stack_run
from amrdock.geometry import SE2
from amrdock.messages import DiagnosticArray, Twist, Vector3
from amrdock.runtime.recorder import Recorder, bag_typestore
from amrdock.sim.simulator import SimOptions
from amrdock.stack.build import Stack, build_stack
from amrdock.stack.config import StackConfig, load_stack_config

LOOP_START = SE2(5.0, 4.0, math.atan2(2.6 - 4.0, 7.3 - 5.0))


def p95(values: list[float]) -> float:
    return float(np.percentile(values, 95))


def test_a_virtual_laser_frame_localizes_as_well_as_the_base_frame(room: Scenario) -> None:
    base = variant_config("D_scan_matcher", StackConfig())
    offset = replace(
        base,
        scan_merger=replace(base.scan_merger, frame_id="virtual_laser", virtual_x_m=0.2, virtual_yaw_rad=0.3),
    )
    res = run_localization(
        room,
        {"base": base, "virtual": offset},
        start=LOOP_START,
        waypoints=[tuple(p) for p in room.routes["loop"][1:4]],
        seed=3,
        speed_mps=0.8,
    )
    b, v = res.samples["base"].pose, res.samples["virtual"].pose
    assert len(v.pos_err_cm) > 100 and len(v.nees) > 10
    assert p95(b.pos_err_cm) < 2.0
    assert p95(v.pos_err_cm) < 2.0
    assert p95(v.pos_err_cm) < p95(b.pos_err_cm) + 0.5
    assert res.run.stacks["virtual"].localizer.unplaced <= 1  # TF placed the clouds (not the first)


@pytest.mark.parametrize(("variant", "bound_cm"), [("D_scan_matcher", 3.0), ("A_amcl_scan", 15.0)])
def test_the_node_path_tracks_the_robot(room: Scenario, variant: str, bound_cm: float) -> None:
    res = run_localization(
        room,
        {variant: variant_config(variant, StackConfig())},
        start=LOOP_START,
        waypoints=[tuple(p) for p in room.routes["loop"][1:3]],
        seed=1,
        speed_mps=0.8,
    )
    s = res.samples[variant]
    assert max(s.pose.pos_err_cm) < bound_cm
    assert s.update_ms and sum(s.modes.values()) == len(s.update_ms)


def test_a_recorded_run_holds_the_stack_and_every_command(tmp_path: Path, room: Scenario) -> None:
    run = start_stack_run(
        room, StackConfig(), seed=0, options=SimOptions(camera=False, start_pose=LOOP_START)
    )
    bus, sched = run.session.bus, run.session.scheduler
    bus.advertise("/cmd_vel/teleop", Twist)
    tfs: set[tuple[str, str]] = set()
    bus.subscribe("/tf", lambda m: tfs.update((t.header.frame_id, t.child_frame_id) for t in m.transforms))  # type: ignore[attr-defined]
    with Recorder(tmp_path / "bag", bus):
        publish_initial_pose(bus, run.stack, LOOP_START, std_xy_m=0.05, std_yaw_rad=0.02)
        for _ in range(20):
            bus.publish("/cmd_vel/teleop", Twist(Vector3(0.2, 0.0, 0.0), Vector3()))
            sched.run_for(0.1)
    run.close()
    assert {("odom", "base_footprint"), ("map", "odom")} <= tfs
    with AnyReader([tmp_path / "bag"], default_typestore=bag_typestore()) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
    assert {"/scan", "/cloud", "/odom", "/tf", "/localization_pose", "/tf_static", "/initialpose"} <= set(
        counts
    )
    assert counts["/cmd_vel/teleop"] == 20 and counts["/cmd_vel"] == 20  # every command passed the mux


def test_the_ekf_node_reports_a_dead_wheel_odometry(room: Scenario) -> None:
    run = start_stack_run(room, StackConfig(), seed=0, options=SimOptions(camera=False))
    sched = run.session.scheduler
    diags: list[DiagnosticArray] = []
    run.session.bus.subscribe("/diagnostics", diags.append)
    sched.run_for(0.5)
    ekf = [d for d in diags if d.status[0].name == "ekf_filter_node"]
    assert not ekf or ekf[-1].status[0].level == 0
    sched.pause("wheel_odom")  # the wheel odometry dies
    sched.run_for(0.5)
    run.close()
    ekf = [d for d in diags if d.status[0].name == "ekf_filter_node"]
    assert ekf[-1].status[0].level == 1 and "timeout" in ekf[-1].status[0].message


def test_the_demo_and_the_localization_benchmark_build_the_same_graph(
    monkeypatch: pytest.MonkeyPatch, warehouse: Scenario, tmp_path: Path
) -> None:
    built: list[Stack] = []

    def recording_build(config: StackConfig, **kw: object) -> Stack:
        stack = build_stack(config, **kw)  # type: ignore[arg-type]
        built.append(stack)
        return stack

    monkeypatch.setattr(stackrun, "build_stack", recording_build)
    # the localization bench's variants start from the thesis's parameters (no health monitor)
    thesis = load_stack_config("thesis")
    run_demo(warehouse, start="front_near", out_dir=tmp_path, camera=False, timeout_s=0.5, config=thesis)
    demo = built[-1]
    run_localization_trial(warehouse, "static", seed=0, variants=("D_scan_matcher",), static_s=0.5)
    bench = built[-1]
    assert demo.graph() == bench.graph()
    assert [type(n) for n in demo.nodes.values()] == [type(n) for n in bench.nodes.values()]
    assert demo.config.neo_localization2_node == bench.config.neo_localization2_node


def test_the_stack_reads_no_ground_truth(room: Scenario) -> None:
    run = start_stack_run(room, StackConfig(), seed=0, options=SimOptions(camera=False))
    topics = {t for _, _, ins, _ in run.stack.graph() for t in ins}
    run.close()
    assert topics and not any(t.startswith("/ground_truth") for t in topics)
    assert {"/lidar_fl/scan", "/wheel/odom", "/imu/data", "/initialpose"} <= topics
