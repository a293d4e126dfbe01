"""``RclpyHost`` on real rclpy: two small NodeSpec nodes hosted in their own context, driven by a
test node (another context, same process) that publishes ``/clock``, ``/tf`` and an input topic.
Checks ports <-> topics with conversion, timers on sim time with the phase, in-process delivery of
a type the wheels lack, the TF buffer fed from ``/tf`` / ``/tf_static``, and read-only parameters.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from typing import Any

import pytest

pytest.importorskip("rclpy", reason="ROS 2 venv absent: run `make ros`")

import rclpy
from amrdock_ros.host import RclpyHost
from amrdock_ros.params import flatten, node_parameters
from geometry_msgs.msg import PoseStamped as RosPoseStamped
from geometry_msgs.msg import TransformStamped as RosTransformStamped
from rclpy.context import Context
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from tf2_msgs.msg import TFMessage as RosTFMessage

from amrdock import messages as m
from amrdock.stack.node import NodeSpec, Outputs, Port
from amrdock.stack.tf import TfBuffer

LATCHED = rclpy.qos.QoSProfile(
    depth=1,
    durability=rclpy.qos.DurabilityPolicy.TRANSIENT_LOCAL,
    reliability=rclpy.qos.ReliabilityPolicy.RELIABLE,
)


class Echo:
    """Moves every ``/in`` pose 1 m up onto ``/out``; ticks every 100 ms after a 50 ms phase and
    publishes a SpeedLimit (a type the wheels lack) on each tick."""

    def __init__(self) -> None:
        self.spec = NodeSpec(
            "echo",
            inputs=(Port("/in", m.PoseStamped),),
            outputs=(Port("/out", m.PoseStamped), Port("/speed", m.SpeedLimit)),
            period_ns=100_000_000,
            phase_ns=50_000_000,
        )
        self.ticks: list[int] = []
        self.seen_now: list[int] = []

    def on_message(self, topic: str, msg: object, now_ns: int) -> Outputs:
        assert topic == "/in" and isinstance(msg, m.PoseStamped)
        self.seen_now.append(now_ns)
        p = msg.pose.position
        moved = m.Pose(m.Point(p.x, p.y, p.z + 1.0), msg.pose.orientation)
        return [("/out", m.PoseStamped(msg.header, moved))]

    def on_tick(self, now_ns: int) -> Outputs:
        self.ticks.append(now_ns)
        return [("/speed", m.SpeedLimit(m.Header(m.Time.from_ns(now_ns), ""), False, 0.5))]


class SpeedReader:
    def __init__(self) -> None:
        self.spec = NodeSpec("speed_reader", inputs=(Port("/speed", m.SpeedLimit),))
        self.got: list[m.SpeedLimit] = []

    def on_message(self, topic: str, msg: object, now_ns: int) -> Outputs:
        assert isinstance(msg, m.SpeedLimit)
        self.got.append(msg)
        return []

    def on_tick(self, now_ns: int) -> Outputs:
        return []


@pytest.fixture
def host() -> Iterator[RclpyHost]:
    ctx = Context()
    rclpy.init(context=ctx)
    h = RclpyHost(ctx)
    yield h
    h.close()
    rclpy.try_shutdown(context=ctx)


def _spin(ros: Any, host: RclpyHost, pred: Callable[[], bool], timeout_s: float) -> bool:
    import time

    deadline = time.monotonic() + timeout_s
    while not pred() and time.monotonic() < deadline:
        ros.executor.spin_once(timeout_sec=0.005)
        host.spin_once(0.005)
    return pred()


def _clock(sec: float) -> Clock:
    c = Clock()
    c.clock.sec = int(sec)
    c.clock.nanosec = round((sec - int(sec)) * 1e9)
    return c


def test_ports_timers_local_delivery_tf_and_parameters(host: RclpyHost, ros: Any) -> None:
    echo, reader = Echo(), SpeedReader()
    hosted = host.add(echo, parameters={"gain.kp": 1.5, "mode": "x", "ids": [1, 2]})
    host.add(reader)
    buf = TfBuffer()
    host.feed_tf(buf, "/tf", static=False)
    host.feed_tf(buf, "/tf_static", static=True)
    assert "/speed" in hosted.local_only and host.warnings  # nav2_msgs/msg/SpeedLimit: no wheel

    clock_pub = ros.node.create_publisher(Clock, "/clock", 10)
    in_pub = ros.node.create_publisher(RosPoseStamped, "/in", 10)
    tf_pub = ros.node.create_publisher(RosTFMessage, "/tf", 10)
    static_pub = ros.node.create_publisher(RosTFMessage, "/tf_static", LATCHED)
    outs: list[Any] = []
    ros.node.create_subscription(RosPoseStamped, "/out", outs.append, 10)
    ready = lambda: clock_pub.get_subscription_count() > 0 and in_pub.get_subscription_count() > 0  # noqa: E731
    assert _spin(ros, host, ready, 20), "discovery"

    # no tick at clock 0 (no /clock yet), whatever the wall clock does
    _spin(ros, host, lambda: False, 0.3)
    assert echo.ticks == []

    # sim time from 1.00 s to 2.00 s in 10 ms steps
    t = 1.0
    clock_pub.publish(_clock(t))
    assert _spin(ros, host, lambda: hosted.now_ns() >= 1_000_000_000, 10), "the host follows /clock"
    while t < 2.0 - 1e-9:
        t += 0.01
        clock_pub.publish(_clock(t))
        _spin(ros, host, lambda t=t: hosted.now_ns() >= round(t * 1e9) - 1, 2)
    _spin(ros, host, lambda: False, 0.2)
    assert echo.ticks, "no tick on sim time"
    assert all(1e9 <= n <= 2.0e9 for n in echo.ticks), echo.ticks  # sim time, not the wall clock
    first = echo.ticks[0]
    assert first >= 1.05e9 - 1, f"phase: first tick at {first * 1e-9:.3f} s"
    gaps = [b - a for a, b in zip(echo.ticks, echo.ticks[1:], strict=False)]
    # rclpy timers keep their phase: a tick served late (clock steps of 10 ms) shortens the next gap
    assert gaps and all(50_000_000 <= g <= 150_000_000 for g in gaps), gaps
    assert sum(gaps) / len(gaps) == pytest.approx(100_000_000, rel=0.15)
    assert 5 <= len(echo.ticks) <= 10, echo.ticks
    assert len(reader.got) == len(echo.ticks), "SpeedLimit delivered in-process on every tick"
    assert reader.got[-1].speed_limit == pytest.approx(0.5) and reader.got[-1].percentage is False

    # an input port: converted in, the answer converted out, now_ns = sim time
    msg = RosPoseStamped()
    msg.header.frame_id = "map"
    msg.pose.position.x, msg.pose.position.z = 3.0, 0.25
    msg.pose.orientation.w = 1.0
    in_pub.publish(msg)
    assert _spin(ros, host, lambda: bool(outs), 10)
    assert outs[0].header.frame_id == "map"
    assert (outs[0].pose.position.x, outs[0].pose.position.z) == pytest.approx((3.0, 1.25))
    assert echo.seen_now[-1] == pytest.approx(2.0e9, abs=1e6)

    # TF: /tf_static (transient local) and /tf feed the buffer
    def tfm(parent: str, child: str, x: float, stamp_s: float) -> RosTFMessage:
        ts = RosTransformStamped()
        ts.header.frame_id, ts.child_frame_id = parent, child
        ts.header.stamp = _clock(stamp_s).clock
        ts.transform.translation.x = x
        ts.transform.rotation.w = 1.0
        out = RosTFMessage()
        out.transforms = [ts]
        return out

    static_pub.publish(tfm("base_footprint", "laser", 0.2, 0.0))
    tf_pub.publish(tfm("odom", "base_footprint", 1.0, 1.9))
    tf_pub.publish(tfm("odom", "base_footprint", 2.0, 2.0))
    assert _spin(ros, host, lambda: buf.can_transform("odom", "laser", 1_950_000_000), 10), buf.frames()
    assert buf.lookup_se2("odom", "laser", 1_950_000_000).x == pytest.approx(1.7)

    # parameters: declared with the given (core) names, read-only
    node = hosted.ros
    assert node.get_parameter("gain.kp").value == 1.5
    assert node.get_parameter("mode").value == "x"
    assert list(node.get_parameter("ids").value) == [1, 2]
    res = node.set_parameters([Parameter("gain.kp", Parameter.Type.DOUBLE, 2.0)])
    assert not res[0].successful
    assert node.get_parameter("gain.kp").value == 1.5


def test_node_parameters_use_the_core_names() -> None:
    from amrdock.stack.config import load_stack_config

    config = load_stack_config("amr-v1")
    ekf = node_parameters(config, "ekf_filter_node")
    assert ekf and not any(k.startswith("ekf_filter_node.") for k in ekf)  # its own section: bare names
    nav = node_parameters(config, "navigation")
    sections = ("navigator.", "controller_server.", "planner_server.", "global_costmap.", "local_costmap.")
    for section in sections:
        assert any(k.startswith(section) for k in nav), section
    loc = node_parameters(config, "localizer")
    assert any(k.startswith("neo_localization2_node.") for k in loc)  # amr-v1 runs the scan matcher
    amcl = node_parameters(config.with_localizer("amcl"), "localizer")
    assert any(k.startswith("amcl.") for k in amcl)
    assert node_parameters(config, "no_such_node") == {}
    for params in (ekf, nav, loc):
        for k, v in params.items():
            assert isinstance(v, bool | int | float | str | list), (k, v)
            if isinstance(v, list):
                assert v and len({type(x) for x in v}) == 1, (k, v)
    flat = flatten({"a": {"b": 1, "c": [[0.1, 0.2], [0.3, 0.4]]}, "d": [], "e": None, "f": [1, 2.5]})
    assert flat["a.b"] == 1
    assert flat["a.c"] == "[[0.1, 0.2], [0.3, 0.4]]"  # a ROS parameter cannot hold a list of lists
    assert flat["d"] == "[]" and flat["e"] == "null"
    assert flat["f"] == [1.0, 2.5] and all(isinstance(x, float) for x in flat["f"])
    assert not math.isnan(float(flat["a.b"]))


def test_stack_set_overrides_are_validated_by_the_core_loader() -> None:
    from amrdock_ros.stack_node import load_config

    from amrdock.errors import ConfigError
    from amrdock.stack.config import load_stack_config

    base = load_stack_config("amr-v1")
    cfg = load_config("amr-v1", ["navigator.transform_tolerance_s=1.0", "stack.merger_rate_hz=20"])
    assert cfg.navigator.transform_tolerance_s == 1.0
    assert cfg.stack.merger_rate_hz == 20.0
    assert cfg.ekf_filter_node == base.ekf_filter_node  # the rest is amr-v1's
    with pytest.raises(ConfigError, match=r"amr-v1\+set\.yaml: navigator.*transform_tolerance_s.*5"):
        load_config("amr-v1", ["navigator.transform_tolerance_s=50"])  # rule: <= 5
    with pytest.raises(ConfigError, match="no_such_key"):
        load_config("amr-v1", ["navigator.no_such_key=1"])
    with pytest.raises(ConfigError, match=r"NODE\.KEY=VALUE"):
        load_config("amr-v1", ["navigator=1"])
