"""The localization monitor in the loop (real MuJoCo): LOST after a kidnap, the stack stops,
relocalizes and only then moves on; OK while well localized."""

from __future__ import annotations

import math

import numpy as np

from amrdock.config.scenario import Scenario
from amrdock.eval.bench_relocalization import variant_stack_config
from amrdock.eval.stackrun import publish_initial_pose, start_stack_run
from amrdock.geometry.se2 import SE2
from amrdock.localization.health import HealthLevel
from amrdock.messages import DiagnosticArray, Twist
from amrdock.sim.driver import RouteDriver
from amrdock.sim.simulator import SimOptions
from amrdock.stack.config import load_stack_config


def test_kidnap_is_detected_the_robot_stops_relocalizes_and_resumes(room: Scenario) -> None:
    pts = room.routes["loop"]
    start = SE2(pts[0][0], pts[0][1], math.atan2(pts[1][1] - pts[0][1], pts[1][0] - pts[0][0]))
    cfg = variant_stack_config(load_stack_config("amr-v1"), "scan_matcher")
    run = start_stack_run(room, cfg, seed=3, options=SimOptions(camera=False, start_pose=start))
    try:
        bus, sched, sim = run.session.bus, run.session.scheduler, run.session.sim
        stack = run.stack
        monitor = stack.monitor
        assert monitor is not None
        cmds: list[tuple[float, bool]] = []
        diags: list[tuple[float, int]] = []

        def on_cmd(msg: object) -> None:
            assert isinstance(msg, Twist)
            moving = abs(msg.linear.x) + abs(msg.linear.y) + abs(msg.angular.z) > 1e-9
            cmds.append((sched.now_ns * 1e-9, moving))

        def on_diag(msg: object) -> None:
            assert isinstance(msg, DiagnosticArray)
            for st in msg.status:
                if st.name == "localization_monitor":
                    diags.append((sched.now_ns * 1e-9, st.level))

        bus.subscribe("/cmd_vel", on_cmd)
        bus.subscribe("/diagnostics", on_diag)
        publish_initial_pose(bus, stack, start, std_xy_m=0.05, std_yaw_rad=math.radians(2.0))
        driver = RouteDriver(sim, bus, [tuple(p) for p in pts[1:]], speed_mps=0.5, topic="/cmd_vel/teleop")
        sched.add(driver, period_ns=driver.period_ns)
        sched.run_for(3.0)
        assert monitor.state is HealthLevel.OK  # well localized
        truth = sim.true_pose()
        sim.set_pose(SE2(truth.x + 0.5, truth.y - 0.4, truth.yaw + math.radians(25.0)))  # kidnapped
        t_kidnap = sched.now_ns * 1e-9
        states: list[tuple[float, HealthLevel]] = []
        while sched.now_ns * 1e-9 < t_kidnap + 10.0:
            sched.run_for(0.05)
            states.append((sched.now_ns * 1e-9, monitor.state))
        lost_at = [t for t, s in states if s is HealthLevel.LOST]
        assert lost_at and lost_at[0] - t_kidnap < 2.0  # noticed within 2 s
        ok_again = [t for t, s in states if s is HealthLevel.OK and t > lost_at[0]]
        assert ok_again, "never recovered"
        t_ok = ok_again[0]
        # while LOST nothing moved the robot; after recovery the route went on
        assert not any(m for t, m in cmds if lost_at[0] <= t < t_ok - 0.06)
        assert any(m for t, m in cmds if t > t_ok)
        assert stack.localizer.relocalizations  # it asked for a search
        assert any(lv == 2 for _, lv in diags) and diags[-1][1] == 0  # on /diagnostics too
        est = stack.tf.lookup_se2("map", "base_footprint", sched.now_ns, tolerance_ns=round(0.2e9))
        now = sim.true_pose()
        assert math.hypot(est.x - now.x, est.y - now.y) < 0.05
        assert np.isfinite(est.yaw)
    finally:
        run.close()
