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
    assert res.overview_png.read_bytes().startswith(b"\x89PNG")
    with AnyReader([tmp_path / "bag"], default_typestore=bag_typestore()) as reader:
        assert {c.topic for c in reader.connections} >= {
            "/cmd_vel",
            "/lidar_fl/scan",
            "/wheel/odom",
            "/tf_static",
        }
