"""The amrdock MuJoCo simulator as a ROS 2 robot (what Gazebo is to a Nav2 user).

Builds ``make_session(load_scenario(id))`` and runs its sim-time scheduler in chunks
(10 ms of sim time by default), paced to the wall clock by a real-time factor
(``--rate``, default 1.0; ``--fast``: as fast as possible). After every chunk it
publishes ``/clock`` (rosgraph_msgs/Clock) and then every bus message of that chunk,
converted to the real rclpy message with its sim stamp: the three raw scans, ``/imu/data``,
``/wheel/odom``, ``/camera/image_raw`` + ``/camera/camera_info``, ``/tf_static`` (transient
local), ground truth under ``/ground_truth/`` (for scoring probes; ``--no-ground-truth``
drops it) and ``/tf`` ``odom -> base_footprint`` from the wheel odometry (as Gazebo's drive
plugins do; ``--no-odom-tf`` when your own EKF publishes it). ``/cmd_vel``
(geometry_msgs/Twist) is subscribed and put on the bus's ``/cmd_vel``; the drive stops
``cmd_timeout_s`` (0.5 s) after the last command.

Run it as ``amrdock ros sim --scenario ID`` (or ``python -m amrdock_ros.sim_node``). The
executor is a SingleThreadedExecutor spun in the main thread (see ../shared/ros2/README.md,
pitfall 7); SIGINT/SIGTERM end the run cleanly.
"""

from __future__ import annotations

import argparse
import math
import os
import signal
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from types import FrameType
from typing import TYPE_CHECKING, Any

os.environ.setdefault("MUJOCO_GL", "egl")

import rclpy
from geometry_msgs.msg import Twist as RosTwist
from rclpy.event_handler import PublisherEventCallbacks
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rclpy.utilities import remove_ros_args
from rosgraph_msgs.msg import Clock

from amrdock import messages as m
from amrdock.config.scenario import Scenario, load_scenario
from amrdock.errors import AmrdockError
from amrdock.geometry.se2 import SE2
from amrdock.runtime.bus import GROUND_TRUTH_NS
from amrdock.runtime.recorder import Recorder
from amrdock.sim.session import SimSession, make_session
from amrdock.sim.simulator import SimOptions
from amrdock_ros.convert import from_ros, ros_class, ros_type_name, to_ros

if TYPE_CHECKING:
    from amrdock.live.attach import LiveView

__all__ = ["SimNode", "main"]

INBOUND = ("/cmd_vel",)  # topics this node feeds onto the bus: never echoed back to ROS
REANCHOR_LAG_S = 0.25  # behind the wall clock by more than this: stop trying to catch up
MIN_SPIN_S = 0.02  # serve ROS callbacks at least this often (wall time) when running behind

# No QoS event handlers on the publishers: each is a waitable that every spin_once iterates
# (with 15 publishers an idle spin_once cost 1.5 ms instead of 0.3 ms).
NO_EVENTS = PublisherEventCallbacks(use_default_callbacks=False)
SENSOR_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
    reliability=ReliabilityPolicy.RELIABLE,  # a reliable writer also serves best-effort readers
    durability=DurabilityPolicy.VOLATILE,
)
LATCHED_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)


class SimNode:
    """Bridges one :class:`SimSession`'s bus to ROS 2 topics (host of the sim, not a stack node)."""

    def __init__(
        self,
        node: Node,
        session: SimSession,
        *,
        odom_tf: bool = True,
        ground_truth: bool = True,
    ) -> None:
        self.node = node
        self.session = session
        self.bus = session.bus
        self.odom_tf = odom_tf
        self.ground_truth = ground_truth
        self._pending: list[tuple[str, object]] = []
        self._pubs: dict[str, Any] = {}
        self._skipped: set[str] = set()
        self.published: dict[str, int] = {}
        self.cmd_vel_received = 0
        self._clock_pub = node.create_publisher(Clock, "/clock", SENSOR_QOS, event_callbacks=NO_EVENTS)
        tf_cls = ros_class(ros_type_name(m.TFMessage))
        self._tf_pub = node.create_publisher(tf_cls, "/tf", SENSOR_QOS, event_callbacks=NO_EVENTS)
        node.create_subscription(RosTwist, "/cmd_vel", self._on_cmd_vel, 10)
        self._static: dict[str, m.TransformStamped] = {}  # /tf_static so far, by child frame
        # latched messages published while the session was built (/tf_static, dock contacts);
        # the bus keeps one per publisher (a list) or, in older versions, just the last one
        for topic, kept in self.bus.latched().items():
            for msg in kept if isinstance(kept, list) else [kept]:
                self._on_bus(topic, msg, self.bus.now_ns)
        self.bus.tap(self._on_bus)

    # ------------------------------------------------------------ bus -> ROS
    def _on_bus(self, topic: str, msg: object, _now_ns: int) -> None:
        if topic in INBOUND:
            return
        if topic == "/tf_static" and isinstance(msg, m.TFMessage):
            # one latched message holds every static transform (as tf2_ros's static broadcaster
            # does): a late joiner gets them all although the bus had several publishers
            self._static.update((t.child_frame_id, t) for t in msg.transforms)
            msg = m.TFMessage(tuple(self._static.values()))
        self._pending.append((topic, msg))

    def _publisher(self, topic: str, ros_cls: type) -> Any:
        pub = self._pubs.get(topic)
        if pub is None:
            info = self.bus.topics.get(topic)
            qos = LATCHED_QOS if info is not None and info.latched else SENSOR_QOS
            pub = self.node.create_publisher(ros_cls, topic, qos, event_callbacks=NO_EVENTS)
            self._pubs[topic] = pub
        return pub

    def _skip(self, topic: str, why: str) -> None:
        if topic not in self._skipped:
            self._skipped.add(topic)
            self.node.get_logger().warning(f"not publishing {topic}: {why}")

    def flush(self) -> None:
        """Publish ``/clock`` at the bus's time, then every message collected since the last flush."""
        clock = Clock()
        clock.clock = to_ros(m.Time.from_ns(self.bus.now_ns))
        self._clock_pub.publish(clock)
        pending, self._pending = self._pending, []
        for topic, msg in pending:
            if topic in self._skipped:
                continue
            if topic.startswith(GROUND_TRUTH_NS) and not self.ground_truth:
                continue
            try:
                ros_msg = to_ros(msg)
                pub = self._publisher(topic, type(ros_msg))
            except (TypeError, ValueError) as exc:  # type not installed, or a name ROS refuses
                self._skip(topic, str(exc))
                continue
            pub.publish(ros_msg)
            self.published[topic] = self.published.get(topic, 0) + 1
            if self.odom_tf and topic == "/wheel/odom" and isinstance(msg, m.Odometry):
                self._publish_odom_tf(msg)

    def _publish_odom_tf(self, odom: m.Odometry) -> None:
        p = odom.pose.pose
        tf = m.TransformStamped(
            odom.header,
            odom.child_frame_id,
            m.Transform(m.Vector3(p.position.x, p.position.y, p.position.z), p.orientation),
        )
        self._tf_pub.publish(to_ros(m.TFMessage((tf,))))
        self.published["/tf"] = self.published.get("/tf", 0) + 1

    # ------------------------------------------------------------ ROS -> bus
    def _on_cmd_vel(self, msg: RosTwist) -> None:
        self.cmd_vel_received += 1
        self.bus.publish("/cmd_vel", from_ros(msg, m.Twist))


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="amrdock ros sim", description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", default="warehouse-v1", help="built-in id or scenario YAML path")
    ap.add_argument("--seed", type=int, default=None)
    ap.add_argument("--start", default=None, help="a start name of the scenario (default: its first)")
    ap.add_argument(
        "--start-pose",
        default=None,
        metavar="X,Y,YAW_DEG",
        help="start base_footprint here in map (m, m, deg), or 'staging' (the first dock's staging pose)",
    )
    ap.add_argument(
        "--record",
        default=None,
        metavar="DIR",
        help="also write what the simulator publishes and receives to a rosbag2 MCAP (amrdock's recorder)",
    )
    ap.add_argument("--rate", type=float, default=1.0, help="real-time factor (default 1.0)")
    ap.add_argument("--fast", action="store_true", help="run as fast as possible (ignores --rate)")
    ap.add_argument("--no-camera", action="store_true", help="no camera image or camera_info")
    ap.add_argument("--duration", type=float, default=0.0, help="stop after this much sim time (s)")
    ap.add_argument("--chunk-ms", type=float, default=10.0, help="sim time per step and /clock (ms)")
    ap.add_argument("--no-odom-tf", action="store_true", help="no /tf odom -> base_footprint")
    ap.add_argument("--no-ground-truth", action="store_true", help="no /ground_truth/* topics")
    ap.add_argument(
        "--wait-for-subscriber",
        metavar="TOPIC",
        default=None,
        help="start the clock only once TOPIC has a subscriber (a recorder of a --fast run)",
    )
    ap.add_argument("--live", action="store_true", help="also serve the bus live to Foxglove (WebSocket)")
    ap.add_argument("--live-host", default="127.0.0.1", help="address to bind (default 127.0.0.1)")
    ap.add_argument("--live-port", type=int, default=8765, help="port (default 8765; 0: any free)")
    return ap


def _start_live(session: SimSession, a: argparse.Namespace) -> LiveView:
    """``--live``: the Foxglove live view of the simulator's bus (amrdock.live; already paced
    here, so no pacer; no stack in this process, so no plan, fields or docking phase)."""
    from amrdock.live.attach import LiveOptions, start_live  # noqa: PLC0415  (foxglove-sdk only when asked)

    live = start_live(
        session.scheduler,
        None,
        LiveOptions(host=a.live_host, port=a.live_port, rate=None, ground_truth=not a.no_ground_truth),
    )
    print(f"[amrdock sim] live view at {live.server.url} (Foxglove WebSocket)", flush=True)
    return live


def _start_pose(text: str | None, scenario: Scenario) -> SE2 | None:
    """``--start-pose``: ``x,y,yaw_deg`` in map, or ``staging`` (the first dock's staging pose)."""
    if text is None:
        return None
    if text == "staging":
        return scenario.staging_in_map(scenario.dock().id)
    parts = text.split(",")
    try:
        x, y, yaw_deg = (float(v) for v in parts)
    except ValueError:
        raise AmrdockError(f"--start-pose: expected X,Y,YAW_DEG or 'staging' (got {text!r})") from None
    return SE2(x, y, math.radians(yaw_deg))


def run(a: argparse.Namespace) -> int:
    if not a.rate > 0 or not a.chunk_ms > 0:
        print("amrdock ros sim: error: --rate and --chunk-ms must be > 0", file=sys.stderr)
        return 2
    try:
        scenario = load_scenario(a.scenario)
        start_pose = _start_pose(a.start_pose, scenario)
        if a.record is not None and Path(a.record).exists():
            raise AmrdockError(f"--record: {a.record} already exists; refusing to overwrite a recording")
        session = make_session(
            scenario,
            seed=a.seed,
            options=SimOptions(camera=not a.no_camera, start=a.start, start_pose=start_pose),
        )
        recorder = Recorder(a.record, session.bus) if a.record is not None else None
    except AmrdockError as exc:
        print(f"amrdock ros sim: error: {exc}", file=sys.stderr)
        return 1
    stop = {"flag": False}

    def on_signal(_signum: int, _frame: FrameType | None) -> None:
        stop["flag"] = True

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    rclpy.init(args=sys.argv, signal_handler_options=SignalHandlerOptions.NO)  # --ros-args, if any
    node = Node("amrdock_sim")
    bridge = SimNode(node, session, odom_tf=not a.no_odom_tf, ground_truth=not a.no_ground_truth)
    live = _start_live(session, a) if a.live else None
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    sched = session.scheduler
    chunk_ns = round(a.chunk_ms * 1e6)
    end_ns = sched.now_ns + round(a.duration * 1e9) if a.duration > 0 else None
    bridge.flush()  # /clock at t0 and the latched topics
    pace = "as fast as possible" if a.fast else f"real-time factor {a.rate:g}"
    print(
        f"[amrdock sim] ready: scenario {scenario.id}, seed {session.seed}, {pace}, "
        f"camera {'on' if session.camera else 'off'}, domain {os.environ.get('ROS_DOMAIN_ID', '0')}",
        flush=True,
    )
    if a.wait_for_subscriber:
        print(f"[amrdock sim] waiting for a subscriber on {a.wait_for_subscriber}", flush=True)
        while not stop["flag"] and node.count_subscribers(a.wait_for_subscriber) == 0:
            ex.spin_once(timeout_sec=0.05)
    wall0, sim0 = time.monotonic(), sched.now_ns
    wall_start = last_spin = wall0
    report_at = wall0 + 10.0
    try:
        while not stop["flag"] and rclpy.ok() and (end_ns is None or sched.now_ns < end_ns):
            spun = False
            if not a.fast:
                target = wall0 + (sched.now_ns - sim0) * 1e-9 / a.rate
                while not stop["flag"] and (dt := target - time.monotonic()) > 0:
                    ex.spin_once(timeout_sec=min(dt, 0.05))
                    spun = True
                lag = time.monotonic() - target
                if lag > REANCHOR_LAG_S:  # slower than asked: run on, do not burst to catch up
                    wall0 += lag
            # an idle spin_once costs milliseconds (rclpy rebuilds its wait set): when there was
            # no time to wait in, serve /cmd_vel every MIN_SPIN_S of wall time only
            if spun:
                last_spin = time.monotonic()
            elif time.monotonic() - last_spin > MIN_SPIN_S:
                ex.spin_once(timeout_sec=0.0)
                last_spin = time.monotonic()
            step = chunk_ns if end_ns is None else min(chunk_ns, end_ns - sched.now_ns)
            sched.run_until(sched.now_ns + step)
            bridge.flush()
            if time.monotonic() > report_at:
                report_at += 10.0
                print(f"[amrdock sim] sim time {sched.now_ns * 1e-9:.1f} s", flush=True)
    finally:
        sim_s = (sched.now_ns - sim0) * 1e-9
        wall_s = time.monotonic() - wall_start
        print(
            f"[amrdock sim] stopped at sim time {sched.now_ns * 1e-9:.2f} s "
            f"({sim_s / max(wall_s, 1e-9):.2f}x real time); cmd_vel received: {bridge.cmd_vel_received}",
            flush=True,
        )
        if live is not None:
            live.close()
        ex.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
        if recorder is not None:
            recorder.close()
            print(
                f"[amrdock sim] recorded {sum(recorder.counts.values())} messages to {a.record}", flush=True
            )
        session.close()
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; ``--ros-args ...`` (what ``ros2 run`` / ``ros2 launch`` append) is left to rclpy."""
    args = list(sys.argv[1:] if argv is None else argv)
    return run(_parser().parse_args(remove_ros_args(args=["prog", *args])[1:]))


if __name__ == "__main__":
    raise SystemExit(main())
