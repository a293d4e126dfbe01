"""Each fault's injection does what it says, on the real simulator (MuJoCo, real sensors)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from amrdock.config.faults import FaultEntry, FaultKind
from amrdock.config.scenario import Scenario
from amrdock.messages import Image, LaserScan, Odometry
from amrdock.perception.docks import dock_database_from_scenario
from amrdock.sim.faults import CameraFaults, faulted_world, install_faults, motion_blur
from amrdock.sim.session import SimSession, make_session
from amrdock.sim.simulator import SimOptions


def _session(room: Scenario, faults: list[FaultEntry], *, camera: bool = False) -> SimSession:
    start = room.staging_in_map(room.dock().id)
    return make_session(
        faulted_world(room, faults), seed=3, options=SimOptions(camera=camera, start_pose=start)
    )


def _collect(session: SimSession, topic: str) -> list[object]:
    got: list[object] = []
    session.bus.subscribe(topic, got.append)
    return got


def test_lidar_dead_publishes_nothing_the_others_do(room: Scenario) -> None:
    s = _session(room, [FaultEntry(name=FaultKind.LIDAR_DEAD)])
    names = [lidar.name for lidar in s.lidars]
    got = {n: _collect(s, f"/{n}/scan") for n in names}
    install_faults(s, [FaultEntry(name=FaultKind.LIDAR_DEAD)], seed=0)
    s.scheduler.run_for(0.3)
    assert got[names[0]] == []
    assert all(len(got[n]) >= 3 for n in names[1:])
    s.close()


def test_lidar_stale_repeats_the_old_scan(room: Scenario) -> None:
    f = FaultEntry(name=FaultKind.LIDAR_STALE, at_s=0.2)
    s = _session(room, [f])
    got = _collect(s, f"/{s.lidars[0].name}/scan")
    install_faults(s, [f], seed=0)
    s.scheduler.run_for(0.6)
    stamps = [m.header.stamp.to_ns() for m in got if isinstance(m, LaserScan)]
    assert len(stamps) >= 8
    assert len(set(stamps[-4:])) == 1  # frozen: the same stamp again and again
    assert len(set(stamps[:3])) == 3  # before the fault: fresh scans


def test_scan_nan_burst_puts_nan_and_inf_in_the_ranges(room: Scenario) -> None:
    f = FaultEntry(name=FaultKind.SCAN_NAN, duration_s=0.2, params={"fraction": 0.3, "count": 1.0})
    s = _session(room, [f])
    got = _collect(s, f"/{s.lidars[0].name}/scan")
    clean = _collect(s, f"/{s.lidars[1].name}/scan")
    install_faults(s, [f], seed=0)
    s.scheduler.run_for(0.15)
    r = np.concatenate([m.ranges for m in got if isinstance(m, LaserScan)])
    assert np.isnan(r).mean() > 0.05 and np.isposinf(r).any() and np.isneginf(r).any()
    assert not any(np.isnan(m.ranges).any() for m in clean if isinstance(m, LaserScan))
    n_before = len(got)
    s.scheduler.run_for(0.4)  # the burst is over
    assert not any(np.isnan(m.ranges).any() for m in got[n_before + 2 :] if isinstance(m, LaserScan))


@pytest.mark.parametrize(
    "kind", [FaultKind.CAMERA_BLACKOUT, FaultKind.CAMERA_OVEREXPOSURE, FaultKind.CAMERA_BLUR]
)
def test_camera_faults_change_the_image(room: Scenario, kind: FaultKind) -> None:
    f = FaultEntry(name=kind, at_s=0.1)
    s = _session(room, [f], camera=True)
    got = _collect(s, "/camera/image_raw")
    install_faults(s, [f], seed=0)
    s.scheduler.run_for(0.35)
    imgs = [m.data for m in got if isinstance(m, Image)]
    before, after = imgs[0].astype(int), imgs[-1].astype(int)
    if kind is FaultKind.CAMERA_BLACKOUT:
        assert before.std() > 10 and after.max() == 0
    elif kind is FaultKind.CAMERA_OVEREXPOSURE:
        assert (after >= 250).mean() > (before >= 250).mean() + 0.3
    else:  # blurred: the horizontal gradient energy drops
        assert np.abs(np.diff(after, axis=1)).mean() < 0.6 * np.abs(np.diff(before, axis=1)).mean()
    s.close()


def test_motion_blur_is_a_box_filter_along_rows() -> None:
    img = np.zeros((4, 20, 3), dtype=np.uint8)
    img[:, 10] = 200
    out = motion_blur(img, 5)
    assert out.shape == img.shape
    assert np.allclose(out[0, 8:13, 0], 40) and out[0, 5, 0] == 0 and out[0, 15, 0] == 0


def test_marker_occlusion_masks_part_of_each_marker(room: Scenario) -> None:
    f = FaultEntry(name=FaultKind.MARKER_OCCLUSION, params={"fraction": 0.5})
    s = _session(room, [f], camera=True)
    cam = CameraFaults(s, [])
    boxes = cam.marker_boxes_px()
    h, w = room_image_size(s)
    visible = [b for b in boxes if np.isfinite(b).all() and 0 <= b[0] < b[2] <= w and 0 <= b[1] < b[3] <= h]
    assert visible, "the staging pose sees the dock's markers"
    img = s.sim.render_camera()
    out = cam.occlude(img, 0.5)
    for u0, v0, u1, v1 in visible:
        left = out[int(v0) + 2 : int(v1) - 1, int(u0) + 1 : int(u0 + 0.45 * (u1 - u0))]
        right = out[int(v0) + 2 : int(v1) - 1, int(u0 + 0.6 * (u1 - u0)) : int(u1) - 1]
        assert (left == 128).all()  # covered
        assert not (right == 128).all()  # the rest of the marker is still there
    s.close()


def room_image_size(s: SimSession) -> tuple[int, int]:
    return s.sim.robot.camera.height, s.sim.robot.camera.width


def test_world_faults_change_the_world_not_the_database(room: Scenario) -> None:
    faults = [
        FaultEntry(name=FaultKind.DOCK_MOVED, params={"dx_m": 0.05, "dyaw_deg": 3.0}),
        FaultEntry(name=FaultKind.WRONG_MARKER),
        FaultEntry(name=FaultKind.SECOND_DOCK),
    ]
    world = faulted_world(room, faults)
    real, moved = room.dock().pose_se2, world.dock().pose_se2
    assert math.hypot(moved.x - real.x, moved.y - real.y) == pytest.approx(0.05, abs=1e-9)
    assert math.degrees(moved.yaw - real.yaw) == pytest.approx(3.0)
    ids = {m.id for m in world.dock_types["fault_wrong_marker"].markers}
    assert not ids & {m.id for m in room.dock_types[room.dock().type].markers}
    assert [d.id for d in world.docks][1:] == ["fault_wrong_marker", "fault_second_dock"]
    db = dock_database_from_scenario(room)  # what the stack is given
    assert list(db.docks) == [room.dock().id]


def test_mannequin_steps_in_front_of_the_robot_and_out_again(room: Scenario) -> None:
    f = FaultEntry(name=FaultKind.MANNEQUIN, at_s=0.1, duration_s=0.3, params={"ahead_m": 0.3})
    s = _session(room, [f])
    install_faults(s, [f], seed=0)
    far = s.sim.mannequin_positions()[-1]
    s.scheduler.run_for(0.2)
    here = s.sim.mannequin_positions()[-1]
    robot, contact = s.sim.true_pose(), room.contact_in_map()
    to_dock = np.array([contact.x - robot.x, contact.y - robot.y])
    rel = here - np.array([robot.x, robot.y])
    assert np.linalg.norm(far) > 50
    assert 0.4 < float(np.linalg.norm(rel)) < 1.5 and float(rel @ to_dock) > 0  # ahead, towards the dock
    s.scheduler.run_for(0.4)
    assert np.linalg.norm(s.sim.mannequin_positions()[-1]) > 50  # stepped out
    s.close()


def test_kidnap_teleports_the_robot_and_the_odometry_does_not_notice(room: Scenario) -> None:
    f = FaultEntry(name=FaultKind.KIDNAP, at_s=0.2, params={"dx_m": 0.0, "dy_m": 0.4, "dyaw_deg": 10.0})
    s = _session(room, [f])
    odom = _collect(s, "/wheel/odom")
    install_faults(s, [f], seed=0)
    p0 = s.sim.true_pose()
    s.scheduler.run_for(0.5)
    p1 = s.sim.true_pose()
    assert math.hypot(p1.x - p0.x, p1.y - p0.y) == pytest.approx(0.4, abs=0.01)
    pos = [(m.pose.pose.position.x, m.pose.pose.position.y) for m in odom if isinstance(m, Odometry)]
    assert max(math.hypot(x - pos[0][0], y - pos[0][1]) for x, y in pos) < 0.01
    s.close()


def test_wheel_slip_moves_the_odometry_not_the_robot(room: Scenario) -> None:
    f = FaultEntry(
        name=FaultKind.WHEEL_SLIP, at_s=0.1, duration_s=0.2, params={"dx_m": 0.15, "dyaw_deg": 5.0}
    )
    s = _session(room, [f])
    odom = _collect(s, "/wheel/odom")
    install_faults(s, [f], seed=0)
    p0 = s.sim.true_pose()
    s.scheduler.run_for(0.6)
    assert math.hypot(s.sim.true_pose().x - p0.x, s.sim.true_pose().y - p0.y) < 0.005
    last = [m for m in odom if isinstance(m, Odometry)][-1].pose.pose.position
    assert math.hypot(last.x, last.y) == pytest.approx(0.15, abs=0.02)
    s.close()


def test_cmd_vel_latency_delays_the_drive(room: Scenario) -> None:
    f = FaultEntry(name=FaultKind.CMD_LATENCY, params={"latency_s": 0.2})
    s = _session(room, [f])
    install_faults(s, [f], seed=0)
    s.scheduler.run_for(0.05)
    s.sim.set_cmd_vel(0.3, 0.0, 0.0)  # what the /cmd_vel sink calls
    s.scheduler.run_for(0.15)
    assert abs(float(s.sim.true_twist()[0])) < 0.01  # not yet
    s.scheduler.run_for(0.25)
    assert float(s.sim.true_twist()[0]) > 0.05
    s.close()
