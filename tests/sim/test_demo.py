"""The demo: the stack drives itself to the staging pose, without collisions, and writes its outputs."""

from __future__ import annotations

from pathlib import Path

from rosbags.highlevel import AnyReader

from amrdock.config.scenario import Scenario
from amrdock.eval.demo import run_demo
from amrdock.runtime.recorder import bag_typestore


def test_the_demo_navigates_in_the_room_and_records_it(tmp_path: Path, room: Scenario) -> None:
    res = run_demo(room, start="room_east", out_dir=tmp_path / "out", record=tmp_path / "bag", camera=False)
    assert res.succeeded, res.error_msg
    assert res.collisions == 0
    assert res.final_pos_err_cm < 1.5 and res.final_yaw_err_deg < 0.5
    assert res.localization_err_cm["n"] > 10 and res.localization_err_cm["p95"] < 3.0
    assert res.nav_time_s < 1.5 * res.bound_s + 1.0
    assert res.overview_png.read_bytes().startswith(b"\x89PNG")
    with AnyReader([tmp_path / "bag"], default_typestore=bag_typestore()) as reader:
        topics = {c.topic for c in reader.connections}
    assert topics >= {
        "/cmd_vel",
        "/cmd_vel/navigation",
        "/plan",
        "/initialpose",
        "/lidar_fl/scan",
        "/wheel/odom",
        "/tf_static",
        "/scan",
        "/cloud",
        "/odom",
        "/tf",
        "/localization_pose",
    }


def test_the_warehouse_demo_sees_the_dock_from_the_staging_pose(tmp_path: Path, warehouse: Scenario) -> None:
    res = run_demo(warehouse, start="front_near", out_dir=tmp_path / "out")
    assert res.succeeded and res.collisions == 0
    assert res.dock_err_mm is not None and res.dock_err_deg is not None
    assert res.dock_err_mm < 15.0 and res.dock_err_deg < 0.5  # markers + the stack's own localization
    assert res.camera_png is not None and res.camera_png.is_file()
    assert (tmp_path / "out" / "trajectory.png").is_file() and (tmp_path / "out" / "trajectory.csv").is_file()
    d = res.docking
    assert d is not None and d.succeeded, d
    assert abs(d.err_x_mm) < 3.0 and abs(d.err_y_mm) < 3.0 and abs(d.err_yaw_deg) < 0.15
    assert d.charging and d.current_a > 0
