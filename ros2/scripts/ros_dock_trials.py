"""Measure docking over ROS 2: ``amrdock ros sim`` + ``amrdock ros stack`` in two processes, N
DockRobot / UndockRobot cycles from the staging pose, scored against ground truth.

Run with the ROS venv (a measurement, not a test; figures: BENCHMARKS.md, benchmarks/notes/ros.md)::

    .venv-ros/bin/python ros2/scripts/ros_dock_trials.py --trials 3 --rate 0.25

Prints one line per trial (status, error code, docking sim time, wall time, final error to
the true contact in mm / deg) and the stack's effective output rates in sim time (EKF
``/odom``, merger ``/scan``, ``/aruco_markers``, mux ``/cmd_vel``) against their configured rates.
"""

from __future__ import annotations

import argparse
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

os.environ.setdefault("ROS_DOMAIN_ID", str(150 + os.getpid() % 50))
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np
import rclpy
from geometry_msgs.msg import PoseWithCovarianceStamped, Twist
from nav2_msgs.action import DockRobot, UndockRobot
from nav_msgs.msg import Odometry
from rclpy.action import ActionClient
from rclpy.node import Node
from ros2_aruco_interfaces.msg import ArucoMarkers
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import LaserScan

from amrdock.config.scenario import load_scenario
from amrdock.geometry.se2 import SE2
from amrdock.geometry.se3 import quat_from_yaw, yaw_from_quat

AMRDOCK = str(Path(sys.executable).parent / "amrdock")


class Probe:
    """The measuring client: counts topics in sim time, keeps the last true pose."""

    def __init__(self) -> None:
        self.node = Node("ros_dock_trials")
        self.clock = 0.0
        self.truth: Any = None
        self.counts: dict[str, list[float]] = {"/odom": [], "/scan": [], "/aruco_markers": [], "/cmd_vel": []}
        n = self.node
        n.create_subscription(Clock, "/clock", self._on_clock, 10)
        n.create_subscription(Odometry, "/ground_truth/odom", lambda m: setattr(self, "truth", m), 10)
        for topic, cls in (("/odom", Odometry), ("/scan", LaserScan), ("/aruco_markers", ArucoMarkers)):
            n.create_subscription(cls, topic, lambda _m, t=topic: self.counts[t].append(self.clock), 50)
        n.create_subscription(Twist, "/cmd_vel", lambda _m: self.counts["/cmd_vel"].append(self.clock), 50)

    def _on_clock(self, c: Any) -> None:
        self.clock = c.clock.sec + c.clock.nanosec * 1e-9

    def spin(self, seconds: float, until: Any = None) -> bool:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            if until is not None and until():
                return True
            rclpy.spin_once(self.node, timeout_sec=0.02)
        return until is not None and bool(until())

    def rate(self, topic: str, t0: float, t1: float) -> float:
        n = sum(1 for t in self.counts[topic] if t0 <= t < t1)
        return n / max(t1 - t0, 1e-9)


def _goal(probe: Probe, client: ActionClient, goal: Any, timeout_s: float) -> tuple[int, Any, float, float]:
    t_wall, t_sim = time.monotonic(), probe.clock
    fut = client.send_goal_async(goal)
    probe.spin(30, fut.done)
    res = fut.result().get_result_async()
    probe.spin(timeout_s, res.done)
    if not res.done():
        return -1, None, probe.clock - t_sim, time.monotonic() - t_wall
    out = res.result()
    return out.status, out.result, probe.clock - t_sim, time.monotonic() - t_wall


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--trials", type=int, default=3)
    ap.add_argument("--rate", type=float, default=0.25)
    ap.add_argument("--scenario", default="warehouse-v1")
    ap.add_argument("--split-perception", action="store_true", help="dock_perception in a process of its own")
    a = ap.parse_args()
    sc = load_scenario(a.scenario)
    dock = sc.dock()
    staging, contact = sc.staging_in_map(dock.id), sc.contact_in_map(dock.id)
    sim_args = ["ros", "sim", "--scenario", a.scenario, "--start-pose", "staging", "--rate", str(a.rate)]
    stack_args = ["ros", "stack", "--scenario", a.scenario]
    runs = [sim_args, stack_args]
    if a.split_perception:
        names = "ekf_filter_node,scan_merger,localizer,localization_monitor,navigation,"
        names += "docking_server,safety,cmd_vel_mux"
        runs = [sim_args, [*stack_args, "--nodes", names], [*stack_args, "--nodes", "dock_perception"]]
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.STDOUT}
    procs = [subprocess.Popen([AMRDOCK, *args], **quiet) for args in runs]  # type: ignore[call-overload]
    rclpy.init()
    probe = Probe()
    try:
        pub = probe.node.create_publisher(PoseWithCovarianceStamped, "/initialpose", 10)
        assert probe.spin(180, lambda: pub.get_subscription_count() > 0), "no stack"
        msg = PoseWithCovarianceStamped()
        msg.header.frame_id = "map"
        msg.pose.pose.position.x, msg.pose.pose.position.y = staging.x, staging.y
        o = msg.pose.pose.orientation
        o.x, o.y, o.z, o.w = (float(v) for v in quat_from_yaw(staging.yaw))
        cov = np.zeros(36)
        cov[0] = cov[7] = 0.05**2
        cov[35] = math.radians(2.0) ** 2
        msg.pose.covariance = cov
        pub.publish(msg)
        probe.spin(8)
        dock_c = ActionClient(probe.node, DockRobot, "dock_robot")
        undock_c = ActionClient(probe.node, UndockRobot, "undock_robot")
        assert probe.spin(60, dock_c.server_is_ready)
        t_start = probe.clock
        split = ", perception in its own process" if a.split_perception else ""
        print(f"rate {a.rate}, scenario {a.scenario}, {a.trials} trials{split}", flush=True)
        for i in range(a.trials):
            goal = DockRobot.Goal(dock_id=dock.id, navigate_to_staging_pose=False)
            status, res, sim_s, wall_s = _goal(probe, dock_c, goal, 300)
            p = probe.truth.pose.pose
            q = p.orientation
            pose = SE2(p.position.x, p.position.y, yaw_from_quat(np.array([q.x, q.y, q.z, q.w])))
            e = contact.inverse() * pose
            code = res.error_code if res is not None else -1
            retries = res.num_retries if res is not None else -1
            print(
                f"trial {i}: dock status {status} code {code} retries {retries} sim {sim_s:.1f} s "
                f"wall {wall_s:.1f} s err x {1000 * e.x:.1f} mm y {1000 * e.y:.1f} mm "
                f"yaw {math.degrees(e.yaw):.2f} deg",
                flush=True,
            )
            ustatus, _ures, usim, uwall = _goal(probe, undock_c, UndockRobot.Goal(), 300)
            print(f"trial {i}: undock status {ustatus} sim {usim:.1f} s wall {uwall:.1f} s", flush=True)
        t_end = probe.clock
        for topic, want in (("/odom", 50.0), ("/scan", 25.0), ("/aruco_markers", 15.0), ("/cmd_vel", 50.0)):
            print(f"{topic}: {probe.rate(topic, t_start, t_end):.1f} Hz sim time (configured {want:g})")
    finally:
        probe.node.destroy_node()
        rclpy.try_shutdown()
        for p in reversed(procs):
            p.send_signal(signal.SIGINT)
        for p in procs:
            p.wait(30)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
