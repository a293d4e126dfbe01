"""Camera mount error, dock filter reset and teach-in on the real simulator with the stack in the loop."""

from __future__ import annotations

import math
from importlib import resources
from pathlib import Path

import numpy as np
import pytest
import yaml

from amrdock.config.scenario import Scenario, load_scenario
from amrdock.description.robot import load_robot
from amrdock.docking import DockingState, DockRobotGoal
from amrdock.docking.teach import TaughtDocks, taught_docks_yaml
from amrdock.errors import ConfigError
from amrdock.eval.bench_docking import CONDITIONS, run_docking_trial
from amrdock.eval.stackrun import publish_initial_pose, start_stack_run
from amrdock.eval.teach import teach_dock
from amrdock.geometry.se3 import SE3
from amrdock.sim.simulator import SimOptions, Simulator
from amrdock.stack.config import load_stack_config


@pytest.fixture(scope="module")
def mount_room() -> Scenario:
    return load_scenario(CONDITIONS["mount_error"])


def test_the_camera_renders_from_the_perturbed_mount_and_the_stack_keeps_the_nominal_one(
    mount_room: Scenario,
) -> None:
    me = mount_room.noise.camera.mount_error
    assert me.xyz_m == (0.0, 0.003, 0.0) and me.rpy_deg == (0.0, 0.0, 0.3)
    sim = Simulator(mount_room, load_robot(mount_room.robot), SimOptions(camera=False))
    base = sim.true_pose()
    base3 = SE3.from_xyz_rpy((base.x, base.y, 0.0), (0.0, 0.0, base.yaw))
    cam = sim.robot.camera
    nominal = base3 * cam.optical_in_base
    true = sim.camera_optical_in_map()
    expected = (
        base3 * cam.link_in_base * me.true_in_nominal * cam.link_in_base.inverse() * cam.optical_in_base
    )
    assert np.allclose(true.translation, expected.translation, atol=1e-9)
    assert np.allclose(true.rotation, expected.rotation, atol=1e-9)
    shift = nominal.inverse() * true  # 3 mm left = -x in the optical frame (x right)
    assert np.allclose(shift.translation, [-0.003, 0.0, 0.0], atol=1e-9)
    sim.close()
    # the stack's TF (from the URDF) has the nominal mount
    run = start_stack_run(mount_room, load_stack_config("amr-v1"), seed=0, options=SimOptions(camera=False))
    run.session.scheduler.run_for(0.2)
    in_tf = run.stack.tf.lookup("base_footprint", "camera_optical")
    run.close()
    assert np.allclose(in_tf.translation, cam.optical_in_base.translation, atol=1e-9)
    assert np.allclose(in_tf.rotation, cam.optical_in_base.rotation, atol=1e-9)


@pytest.mark.parametrize(
    ("value", "key", "rule"),
    [
        ("{xyz_m: [0.0, 0.3, 0.0]}", "noise.camera.mount_error.xyz_m[1]", "must be <= 0.05"),
        ("{rpy_deg: [0.0, 0.0, -9.0]}", "noise.camera.mount_error.rpy_deg[2]", "must be >= -5.0"),
        ("{rpy_deg: [0.0, 0.3]}", "noise.camera.mount_error.rpy_deg", "must have 3 elements"),
        ("{yaw_deg: 0.3}", "noise.camera.mount_error.yaw_deg", "unknown key"),
    ],
)
def test_bad_mount_errors_name_file_key_and_rule(tmp_path: Path, value: str, key: str, rule: str) -> None:
    text = (resources.files("amrdock") / "data" / "scenarios" / "benchmark_room_mount-v1.yaml").read_text()
    good = "mount_error: {xyz_m: [0.0, 0.003, 0.0], rpy_deg: [0.0, 0.0, 0.3]}"
    assert good in text
    p = tmp_path / "bad.yaml"
    p.write_text(text.replace(good, f"mount_error: {value}"))
    with pytest.raises(ConfigError) as exc:
        load_scenario(p)
    assert (exc.value.file, exc.value.key) == (str(p), key)
    assert rule in exc.value.rule


def test_the_dock_filter_is_reset_on_entering_initial_perception(room: Scenario) -> None:
    staging = room.staging_in_map(room.dock().id)
    run = start_stack_run(
        room, load_stack_config("amr-v1"), seed=2, options=SimOptions(camera=True, start_pose=staging)
    )
    bus, sched, stack = run.session.bus, run.session.scheduler, run.stack
    perception = stack.perception
    assert perception is not None
    publish_initial_pose(bus, stack, staging, std_xy_m=0.02, std_yaw_rad=0.01)
    sched.run_for(2.0)  # the filter has fused some 30 frames
    before = perception.last
    assert before is not None and perception.resets == 0
    h = stack.docking.send_goal(
        DockRobotGoal(use_dock_id=True, dock_id=room.dock().id, navigate_to_staging_pose=False),
        sched.now_ns,
        keep_feedback=True,
    )
    sched.run_for(0.05)
    assert h.feedback is not None and h.feedback.state is DockingState.INITIAL_PERCEPTION
    assert perception.resets == 1
    while perception.last is None or perception.last is before:
        sched.run_for(0.02)
    first = perception.last
    run.close()
    # a fresh filter: one frame's uncertainty, not thirty frames'
    assert float(np.trace(first.covariance)) > 5.0 * float(np.trace(before.covariance))


def test_teach_in_cancels_a_camera_mount_error(mount_room: Scenario, tmp_path: Path) -> None:
    # commissioning (short holds): the robot placed at the true contact, undocked, frames replayed
    res = teach_dock(mount_room, seed=11, settle_s=1.0, hold_s=0.5)
    t = res.taught
    assert res.undock_status == "SUCCEEDED" and t.frames > 50
    assert abs(math.degrees(t.contact_in_base[2]) + 0.3) < 0.08  # it sees the mount's yaw
    taught_file = tmp_path / "docks.taught.yaml"
    taught_file.write_text(taught_docks_yaml(TaughtDocks({mount_room.dock().id: t})))
    # the stack's parameters: amr-v1 with docking_server.taught_file
    amr = yaml.safe_load((resources.files("amrdock") / "data" / "params" / "amr-v1.yaml").read_text())
    amr.setdefault("docking_server", {}).setdefault("ros__parameters", {})["taught_file"] = str(taught_file)
    params = tmp_path / "params.yaml"
    params.write_text(yaml.safe_dump(amr))
    untaught = run_docking_trial(mount_room, method="amrdock", condition="mount_error", seed=3)
    taught = run_docking_trial(
        mount_room, method="amrdock", condition="mount_error", seed=3, params=str(params)
    )
    assert untaught["status"] == "SUCCEEDED" and taught["status"] == "SUCCEEDED"
    # untaught: the docked pose is off by roughly the mount's 0.3 deg (the stack cannot know)
    assert 0.2 < abs(untaught["err_yaw_deg"]) < 0.4
    # taught: within what the docking reaches without a mount error
    assert abs(taught["err_yaw_deg"]) < 0.1
    assert math.hypot(taught["err_x_mm"], taught["err_y_mm"]) < 2.0
    assert taught["success"] and taught["charging"]
