"""``amrdock ros sim`` as a ROS 2 robot, checked by a real rclpy client in this process."""

from __future__ import annotations

import math
import time
from collections.abc import Iterator
from itertools import pairwise
from typing import Any

import pytest

pytest.importorskip("rclpy", reason="ROS 2 venv absent: run `make ros`")

from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import CameraInfo, Image, Imu, LaserScan
from tf2_msgs.msg import TFMessage

SCENARIO = "benchmark_room-v1"
LIDARS = ("lidar_fl", "lidar_fr", "lidar_rear")
LATCHED = QoSProfile(
    depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE
)


def _t(stamp: Any) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


@pytest.fixture(scope="module")
def sim(spawn_module: Any) -> Iterator[Any]:
    proc = spawn_module.cli("ros", "sim", "--scenario", SCENARIO)
    assert proc.wait_for_line("[amrdock sim] ready", 90), proc.output()
    yield proc
    assert proc.stop() == 0, proc.output()
    assert "stopped at sim time" in proc.output()


class Inbox:
    """Every message of the subscribed topics, by topic."""

    def __init__(self, ros: Any, topics: dict[str, Any], qos: dict[str, Any] | None = None) -> None:
        self.msgs: dict[str, list[Any]] = {t: [] for t in topics}
        for topic, cls in topics.items():
            ros.node.create_subscription(cls, topic, self.msgs[topic].append, (qos or {}).get(topic, 50))

    def have(self, n: int, latched: tuple[str, ...] = ()) -> bool:
        """``n`` messages of every topic (one of each ``latched`` topic)."""
        return all(len(v) >= (1 if t in latched else n) for t, v in self.msgs.items())


def test_sim_publishes_clock_sensors_and_tf(sim: Any, ros: Any) -> None:
    topics = {
        "/clock": Clock,
        "/wheel/odom": Odometry,
        "/imu/data": Imu,
        "/camera/camera_info": CameraInfo,
        "/camera/image_raw": Image,
        "/tf": TFMessage,
        "/tf_static": TFMessage,
        **{f"/{name}/scan": LaserScan for name in LIDARS},
    }
    inbox = Inbox(ros, topics, {"/tf_static": LATCHED})
    ready = lambda: inbox.have(3, latched=("/tf_static",)) and len(inbox.msgs["/clock"]) >= 30  # noqa: E731
    assert ros.spin_until(ready, 45), {k: len(v) for k, v in inbox.msgs.items()}
    got = inbox.msgs
    for topic, cls in topics.items():
        assert all(type(msg) is cls for msg in got[topic]), topic

    clock = [_t(c.clock) for c in got["/clock"]]
    assert all(b > a for a, b in pairwise(clock)), "sim time must increase"
    steps = [round(b - a, 6) for a, b in pairwise(clock)]
    assert min(steps) == pytest.approx(0.01), "one /clock per 10 ms chunk"

    for name in LIDARS:
        scans = got[f"/{name}/scan"]
        stamps = [_t(s.header.stamp) for s in scans]
        assert all(b > a for a, b in pairwise(stamps))
        for s in scans:
            assert s.header.frame_id == name
            n = round((s.angle_max - s.angle_min) / s.angle_increment) + 1
            assert len(s.ranges) == n > 100
            finite = [r for r in s.ranges if math.isfinite(r)]
            assert len(finite) > n // 4, "a room has walls"
            assert all(s.range_min <= r <= s.range_max for r in finite)
            assert 0 < s.scan_time < 1 and s.time_increment > 0
            assert _t(s.header.stamp) <= clock[-1] + 0.5  # sim stamps, not wall time

    odom = got["/wheel/odom"][-1]
    assert (odom.header.frame_id, odom.child_frame_id) == ("odom", "base_footprint")
    assert len(odom.pose.covariance) == 36
    q = odom.pose.pose.orientation
    assert q.x**2 + q.y**2 + q.z**2 + q.w**2 == pytest.approx(1.0)
    imu = got["/imu/data"][-1]
    assert imu.linear_acceleration.z == pytest.approx(9.81, abs=0.5)  # gravity reaction, at rest

    info = got["/camera/camera_info"][-1]
    assert info.header.frame_id == "camera_optical"
    assert info.width > 0 and info.height > 0
    assert info.k[0] > 0 and info.k[0] == pytest.approx(info.k[4])
    assert info.k[2] == pytest.approx((info.width - 1) / 2)
    assert info.distortion_model == "plumb_bob"
    img = got["/camera/image_raw"][-1]
    assert (img.width, img.height, img.encoding) == (info.width, info.height, "rgb8")
    assert len(img.data) == img.step * img.height == 3 * img.width * img.height

    tf = [t for m in got["/tf"] for t in m.transforms]
    assert {(t.header.frame_id, t.child_frame_id) for t in tf} == {("odom", "base_footprint")}
    static = {t.child_frame_id: t.header.frame_id for m in got["/tf_static"] for t in m.transforms}
    for frame in (*LIDARS, "camera_optical"):
        assert frame in static, f"{frame} missing from /tf_static (late joiner, transient local)"
    types = dict(ros.node.get_topic_names_and_types())
    assert types["/clock"] == ["rosgraph_msgs/msg/Clock"]
    assert types["/tf_static"] == ["tf2_msgs/msg/TFMessage"]
    assert types["/cmd_vel"] == ["geometry_msgs/msg/Twist"]  # the sim subscribes it


def test_cmd_vel_moves_the_robot(sim: Any, ros: Any) -> None:
    inbox = Inbox(ros, {"/wheel/odom": Odometry})
    pub = ros.node.create_publisher(Twist, "/cmd_vel", 10)
    assert ros.spin_until(lambda: inbox.have(1) and pub.get_subscription_count() > 0, 30)
    start = inbox.msgs["/wheel/odom"][-1]
    cmd = Twist()
    cmd.linear.x, cmd.angular.z = 0.2, 0.4
    t_end = time.monotonic() + 2.0
    while time.monotonic() < t_end:
        pub.publish(cmd)
        ros.spin_for(0.05)
    moved = inbox.msgs["/wheel/odom"][-1]
    pub.publish(Twist())  # stop
    ros.spin_for(0.1)
    dt = _t(moved.header.stamp) - _t(start.header.stamp)
    assert dt > 0.5, "sim time went on"
    dx = moved.pose.pose.position.x - start.pose.pose.position.x
    dy = moved.pose.pose.position.y - start.pose.pose.position.y
    dyaw = 2 * (math.atan2(moved.pose.pose.orientation.z, moved.pose.pose.orientation.w)) - 2 * (
        math.atan2(start.pose.pose.orientation.z, start.pose.pose.orientation.w)
    )
    assert math.hypot(dx, dy) > 0.05, (dx, dy, dt)
    assert dyaw > 0.1, (dyaw, dt)
    assert moved.twist.twist.linear.x > 0.05


def test_sim_paces_sim_time_to_the_wall_clock(sim: Any, ros: Any) -> None:
    arrivals: list[tuple[float, float]] = []
    ros.node.create_subscription(
        Clock, "/clock", lambda c: arrivals.append((time.monotonic(), _t(c.clock))), 50
    )
    assert ros.spin_until(lambda: len(arrivals) >= 2 and arrivals[-1][0] - arrivals[0][0] > 2.0, 20)
    (w0, s0), (w1, s1) = arrivals[0], arrivals[-1]
    factor = (s1 - s0) / (w1 - w0)
    assert 0.3 < factor < 1.3, f"real-time factor {factor:.2f} at --rate 1"


def test_fast_run_with_duration_ends_by_itself(ros_other_domain: Any, spawn: Any) -> None:
    ros = ros_other_domain  # the module's simulator publishes /clock in the default test domain
    clock: list[float] = []
    ros.node.create_subscription(Clock, "/clock", lambda c: clock.append(_t(c.clock)), 100)
    domain = {"ROS_DOMAIN_ID": str(ros.context.get_domain_id())}
    args = ("--scenario", SCENARIO, "--no-camera", "--fast", "--duration", "5")
    args += ("--wait-for-subscriber", "/clock")  # else it may finish before discovery
    proc = spawn.cli("ros", "sim", *args, env=domain)
    assert proc.wait_for_line("[amrdock sim] ready", 60), proc.output()
    assert ros.spin_until(lambda: proc.p.poll() is not None, 60), proc.output()
    ros.spin_for(0.3)
    assert proc.p.returncode == 0, proc.output()
    assert "stopped at sim time 5.00 s" in proc.output()
    assert clock, "no /clock received"
    assert max(clock) == pytest.approx(5.0)
    assert len(clock) > 250, "a --fast run publishes every chunk too"


def test_use_sim_time_nodes_follow_the_clock(sim: Any, ros: Any) -> None:
    from rclpy.parameter import Parameter

    ros.node.set_parameters([Parameter("use_sim_time", Parameter.Type.BOOL, True)])
    clock: list[float] = []
    ros.node.create_subscription(Clock, "/clock", lambda c: clock.append(_t(c.clock)), 50)
    # the node's time source has its own /clock subscription: wait until it has heard one too
    assert ros.spin_until(lambda: len(clock) >= 5 and ros.node.get_clock().now().nanoseconds > 0, 20)
    now = ros.node.get_clock().now().nanoseconds * 1e-9
    assert abs(now - clock[-1]) < 0.5, "the node's ROS clock is the simulator's sim time"
    assert now < 1e6, "sim time, not 1970+ wall time"
