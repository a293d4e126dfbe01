"""The localization stack as nodes on the bus: merger -> EKF -> localizer, on the real sim."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from rosbags.highlevel import AnyReader

from amrdock.config.scenario import Scenario
from amrdock.geometry import SE2, yaw_from_quat
from amrdock.localization import default_registry
from amrdock.messages import Odometry, PoseWithCovarianceStamped
from amrdock.runtime.nodes import EkfNode, LocalizerNode, ObservationSource, ScanMergerNode
from amrdock.runtime.recorder import Recorder, bag_typestore
from amrdock.sim.driver import RouteDriver
from amrdock.sim.mapping import world_map
from amrdock.sim.session import make_session
from amrdock.sim.simulator import SimOptions


# bounds from `amrdock bench localization`: the scan matcher p95 is < 2 cm; AMCL with the
# thesis's alphas (0.2) wanders 5-12 cm
@pytest.mark.parametrize(
    ("name", "source", "bound_m"),
    [("scan_matcher", ObservationSource.CLOUD, 0.03), ("amcl", ObservationSource.SCAN, 0.15)],
)
def test_localizer_node_tracks_the_robot(
    tmp_path: Path, room: Scenario, robot, name: str, source: ObservationSource, bound_m: float
) -> None:
    start = SE2(5.0, 4.0, 0.0)
    session = make_session(room, seed=1, options=SimOptions(camera=False, start_pose=start))
    bus, sched = session.bus, session.scheduler
    merger = ScanMergerNode(bus, robot)
    ekf = EkfNode(bus)
    grid = world_map(session.sim.world, room.world.size)
    loc = default_registry().create(name, grid, None, np.random.default_rng(1))
    node = LocalizerNode(bus, loc, ekf.ekf, source=source)
    node.set_initial_pose(start)
    driver = RouteDriver(session.sim, bus, room.routes["loop"][1:3], speed_mps=0.8)
    sched.add(ekf, period_ns=ekf.period_ns)
    sched.add(merger, period_ns=merger.period_ns, offset_ns=merger.period_ns // 2)
    sched.add(driver, period_ns=driver.period_ns)
    poses: list[PoseWithCovarianceStamped] = []
    tfs: set[tuple[str, str]] = set()
    odoms: list[Odometry] = []
    bus.subscribe("/amcl_pose", poses.append)
    bus.subscribe("/odom", odoms.append)
    bus.subscribe("/tf", lambda m: tfs.update((t.header.frame_id, t.child_frame_id) for t in m.transforms))  # type: ignore[attr-defined]
    errors = []
    with Recorder(tmp_path / "bag", bus):
        for _ in range(16):
            sched.run_for(0.5)
            if node.last is not None:
                odom = ekf.ekf.pose
                est = node.localizer.map_to_odom * odom
                truth = session.sim.true_pose()
                errors.append(math.hypot(est.x - truth.x, est.y - truth.y))
    session.close()
    assert {("odom", "base_footprint"), ("map", "odom")} <= tfs
    assert len(poses) >= 5 and poses[-1].header.frame_id == "map"
    assert len(odoms) >= 300
    cov = poses[-1].pose.covariance.reshape(6, 6)
    assert cov[0, 0] > 0 and cov[5, 5] > 0
    q = poses[-1].pose.pose.orientation
    assert math.isfinite(yaw_from_quat(np.array([q.x, q.y, q.z, q.w])))
    assert max(errors) < bound_m, errors
    with AnyReader([tmp_path / "bag"], default_typestore=bag_typestore()) as reader:
        topics = {c.topic for c in reader.connections}
    assert {"/scan", "/cloud", "/odom", "/tf", "/amcl_pose", "/tf_static"} <= topics


def test_ekf_node_reports_a_dead_wheel_odometry(room: Scenario) -> None:
    from amrdock.messages import DiagnosticArray

    session = make_session(room, options=SimOptions(camera=False))
    ekf = EkfNode(session.bus)
    session.scheduler.add(ekf, period_ns=ekf.period_ns)
    diags: list[DiagnosticArray] = []
    session.bus.subscribe("/diagnostics", diags.append)
    session.scheduler.run_for(0.5)
    assert not diags or diags[-1].status[0].level == 0
    session.scheduler.remove("wheel_odom")  # the wheel odometry dies
    session.scheduler.run_for(0.5)
    session.close()
    assert diags[-1].status[0].level == 1 and "timeout" in diags[-1].status[0].message
