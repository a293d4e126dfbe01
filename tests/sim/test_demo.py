"""The scripted demo drives a route without collisions and writes its outputs."""

from __future__ import annotations

from pathlib import Path

from rosbags.highlevel import AnyReader

from amrdock.config.scenario import Scenario
from amrdock.eval.demo import run_route_demo
from amrdock.runtime.recorder import bag_typestore


def test_route_demo_in_the_room(tmp_path: Path, room: Scenario) -> None:
    res = run_route_demo(room, route="loop", out_dir=tmp_path / "out", record=tmp_path / "bag", camera=False)
    assert res.reached
    assert res.collisions == 0
    assert res.path_m > 15.0
    # the stack ran on the sensors: the scan matcher kept the pose within centimetres
    assert res.localization_err_cm["n"] > 100
    assert res.localization_err_cm["p95"] < 3.0
    assert res.overview_png.read_bytes().startswith(b"\x89PNG")
    with AnyReader([tmp_path / "bag"], default_typestore=bag_typestore()) as reader:
        assert {c.topic for c in reader.connections} >= {
            "/cmd_vel",
            "/lidar_fl/scan",
            "/wheel/odom",
            "/tf_static",
            "/scan",
            "/cloud",
            "/odom",
            "/tf",
            "/amcl_pose",
        }


def test_warehouse_demo_route_sees_the_dock(tmp_path: Path, warehouse: Scenario) -> None:
    res = run_route_demo(warehouse, route="to_dock", out_dir=tmp_path / "out")
    assert res.reached and res.collisions == 0
    assert res.dock_err_mm is not None and res.dock_err_deg is not None
    assert res.dock_err_mm < 15.0 and res.dock_err_deg < 0.5  # markers + the stack's own localization
    assert res.camera_png is not None and res.camera_png.is_file()
