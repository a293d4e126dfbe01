"""``amrdock ros sim --record DIR``: the simulator's bus written by amrdock's Recorder while it
serves ROS, and read back with the same tools as a ``amrdock demo --record`` bag."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

pytest.importorskip("rclpy", reason="ROS 2 venv absent: run `make ros`")

from amrdock.runtime.bag_read import bag_summary


def test_ros_sim_records_through_our_recorder(tmp_path: Path, ros_other_domain: Any, spawn: Any) -> None:
    bag = tmp_path / "sim_bag"
    domain = {"ROS_DOMAIN_ID": str(ros_other_domain.context.get_domain_id())}
    args = (
        "--scenario",
        "benchmark_room-v1",
        "--no-camera",
        "--fast",
        "--duration",
        "2",
        "--record",
        str(bag),
    )
    proc = spawn.cli("ros", "sim", *args, env=domain)
    assert proc.wait_for_line("[amrdock sim] ready", 60), proc.output()
    assert ros_other_domain.spin_until(lambda: proc.p.poll() is not None, 60), proc.output()
    assert proc.p.returncode == 0, proc.output()
    assert f"to {bag}" in proc.output()
    s = bag_summary(bag)
    assert s.storage == "mcap"
    topics = {t.name: t for t in s.topics}
    for name, msgtype in {
        "/clock": "rosgraph_msgs/msg/Clock",
        "/lidar_fl/scan": "sensor_msgs/msg/LaserScan",
        "/wheel/odom": "nav_msgs/msg/Odometry",
        "/imu/data": "sensor_msgs/msg/Imu",
        "/tf_static": "tf2_msgs/msg/TFMessage",
    }.items():
        assert name in topics, sorted(topics)
        assert topics[name].msgtype == msgtype
    assert topics["/clock"].count >= 190  # 2 s at 10 ms
    assert topics["/wheel/odom"].count >= 90  # 50 Hz
    assert "/camera/image_raw" not in topics  # --no-camera
    assert (s.end_ns - s.start_ns) * 1e-9 == pytest.approx(2.0, abs=0.05)
    assert s.start_ns > 1_700_000_000 * 10**9  # the recorder's epoch, not 1970


def test_ros_sim_refuses_to_overwrite_a_recording(tmp_path: Path, spawn: Any) -> None:
    bag = tmp_path / "exists"
    bag.mkdir()
    proc = spawn.cli("ros", "sim", "--scenario", "benchmark_room-v1", "--no-camera", "--record", str(bag))
    proc.p.wait(60)
    assert proc.wait_for_line("already exists", 5), proc.output()
    assert proc.stop() == 1, proc.output()
    spawn.started.remove(proc)  # exited 1 on purpose: not a teardown failure
