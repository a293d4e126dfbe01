"""The live view: a real foxglove-sdk WebSocket server on a real stack run, read by a real
WebSocket client (subprotocol ``foxglove.sdk.v1``) that subscribes and decodes the CDR payloads
with rosbags' deserializer."""

from __future__ import annotations

import contextlib
import json
import math
import struct
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pytest
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import ClientConnection, connect

from amrdock.cli import _parser
from amrdock.config.scenario import Scenario
from amrdock.docking import DockRobotGoal
from amrdock.eval.stackrun import StackRun, publish_initial_pose, start_stack_run
from amrdock.eval.viz import add_recording_viz
from amrdock.live.attach import LiveOptions, LiveView, start_live
from amrdock.live.layout import build_layout, layout_path, layout_topics
from amrdock.live.overlay import OVERLAY_TOPIC
from amrdock.live.pacing import RealTimePacer
from amrdock.live.phase import PHASE_TOPIC
from amrdock.live.server import LiveError, LiveServer
from amrdock.messages import String
from amrdock.runtime.bus import Bus
from amrdock.runtime.recorder import DEFAULT_EPOCH_NS, bag_typestore
from amrdock.sim.simulator import SimOptions
from amrdock.stack.config import load_stack_config

SUBPROTOCOL = "foxglove.sdk.v1"
OP_MESSAGE_DATA = 0x01
OP_TIME = 0x02


@dataclass
class Client:
    """A minimal Foxglove WebSocket protocol client (JSON control, binary data frames)."""

    ws: ClientConnection
    server_info: dict[str, Any]
    channels: dict[str, dict[str, Any]]  # topic -> advertised channel
    subs: dict[int, str] = field(default_factory=dict)  # subscription id -> topic
    messages: dict[str, list[tuple[int, bytes]]] = field(default_factory=dict)  # topic -> (ns, payload)
    times: list[int] = field(default_factory=list)

    @classmethod
    @contextlib.contextmanager
    def open(cls, url: str) -> Iterator[Client]:
        with connect(url, subprotocols=[SUBPROTOCOL], open_timeout=5.0) as ws:
            assert ws.subprotocol == SUBPROTOCOL
            info = json.loads(ws.recv(timeout=5.0))
            assert info["op"] == "serverInfo"
            channels: dict[str, dict[str, Any]] = {}
            while True:  # the server advertises every channel right after serverInfo
                msg = ws.recv(timeout=5.0)
                assert isinstance(msg, str)
                doc = json.loads(msg)
                if doc["op"] == "advertise":
                    channels.update({c["topic"]: c for c in doc["channels"]})
                    break
            yield cls(ws, info, channels)

    def subscribe(self, *topics: str) -> None:
        subs = []
        for topic in topics:
            sid = len(self.subs) + 1
            self.subs[sid] = topic
            subs.append({"id": sid, "channelId": self.channels[topic]["id"]})
        self.ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))

    def drain(self, timeout_s: float = 0.5) -> None:
        """Read every frame that arrives within ``timeout_s`` of the previous one."""
        while True:
            try:
                msg = self.ws.recv(timeout=timeout_s)
            except TimeoutError:
                return
            if isinstance(msg, str):
                doc = json.loads(msg)
                if doc["op"] == "advertise":
                    self.channels.update({c["topic"]: c for c in doc["channels"]})
                continue
            if msg[0] == OP_MESSAGE_DATA:
                sid, log_ns = struct.unpack_from("<IQ", msg, 1)
                self.messages.setdefault(self.subs[sid], []).append((log_ns, msg[13:]))
            elif msg[0] == OP_TIME:
                self.times.append(struct.unpack_from("<Q", msg, 1)[0])

    def decoded(self, topic: str) -> list[Any]:
        typename = self.channels[topic]["schemaName"]
        return [bag_typestore().deserialize_cdr(p, typename) for _, p in self.messages.get(topic, [])]


@pytest.fixture(scope="module")
def live_run(room: Scenario) -> Iterator[tuple[StackRun, LiveView]]:
    """The amr-v1 stack with the camera at the room's dock staging pose, served live (unpaced)."""
    staging = room.staging_in_map(room.dock().id)
    run = start_stack_run(
        room, load_stack_config("amr-v1"), seed=5, options=SimOptions(camera=True, start_pose=staging)
    )
    bus, stack = run.session.bus, run.stack
    sizes = [m.size_m for m in room.dock_types[room.dock().type].markers]
    add_recording_viz(bus, stack, run.session.sim.robot.footprint(), marker_sizes_m=sizes)
    urls: list[str] = []
    view = start_live(run.session.scheduler, stack, LiveOptions(port=0, rate=None, on_ready=urls.append))
    assert urls == [view.server.url]
    publish_initial_pose(bus, stack, staging, std_xy_m=0.02, std_yaw_rad=0.01)
    try:
        yield run, view
    finally:
        view.close()
        run.close()


def test_live_client_subscribes_and_decodes(live_run: tuple[StackRun, LiveView], room: Scenario) -> None:
    run, view = live_run
    sched, stack = run.session.scheduler, run.stack
    with Client.open(view.server.url) as client:
        assert client.server_info["capabilities"] == ["time"]
        for topic in ("/scan", "/lidar_fl/scan", "/cloud", "/tf", "/tf_static", "/map", OVERLAY_TOPIC):
            assert topic in client.channels, topic
        assert "/ground_truth/odom" not in client.channels  # a real robot has no ground truth
        assert client.channels["/scan"]["schemaEncoding"] == "ros2msg"
        assert client.channels["/scan"]["encoding"] == "cdr"
        assert client.channels["/scan"]["schemaName"] == "sensor_msgs/msg/LaserScan"
        assert "float32[] ranges" in client.channels["/scan"]["schema"]
        sched.run_for(0.3)
        client.subscribe("/scan", "/lidar_fl/scan", "/tf", "/tf_static", OVERLAY_TOPIC, PHASE_TOPIC)
        client.subscribe("/aruco_markers", "/markers/footprint")
        client.drain(0.3)  # the subscriptions reach the server
        sched.run_for(0.7)
        stack.docking.send_goal(
            DockRobotGoal(use_dock_id=True, dock_id=room.dock().id, navigate_to_staging_pose=False),
            sched.now_ns,
        )
        sched.run_for(1.0)
        client.drain()

    scans = client.decoded("/scan")
    assert len(scans) >= 10  # 25 Hz for ~1.7 s
    assert {s.header.frame_id for s in scans} == {"base_footprint"}
    s = scans[-1]
    n = round((s.angle_max - s.angle_min) / s.angle_increment) + 1
    assert len(s.ranges) == n and np.isfinite(s.ranges).sum() > n // 4
    assert s.header.stamp.sec > DEFAULT_EPOCH_NS // 1_000_000_000  # sim time 0 = 2026-01-01, as in a bag
    fl = client.decoded("/lidar_fl/scan")
    assert fl and fl[-1].header.frame_id == "lidar_fl"

    static = {tf.child_frame_id for m in client.decoded("/tf_static") for tf in m.transforms}
    assert {"base_link", "dock_contact", "dock_marker", "lidar_fl", "camera_optical"} <= static
    moving = {(tf.header.frame_id, tf.child_frame_id) for m in client.decoded("/tf") for tf in m.transforms}
    assert ("odom", "base_footprint") in moving and ("map", "odom") in moving
    (footprint,) = client.decoded("/markers/footprint")[-1:]  # latched: replayed to the subscriber
    assert footprint.markers[0].header.frame_id == "base_footprint"

    # the camera with the detected markers drawn: a JPEG that decodes, with green outlines
    frames = client.decoded(OVERLAY_TOPIC)
    assert frames and frames[-1].format == "jpeg"
    bgr = cv2.imdecode(np.frombuffer(frames[-1].data, np.uint8), cv2.IMREAD_COLOR)
    assert bgr is not None and bgr.shape[2] == 3 and bgr.shape[0] > 100
    markers = client.decoded("/aruco_markers")
    assert markers and len(markers[-1].marker_ids) >= 1
    b, g, r = (bgr[..., i].astype(int) for i in range(3))
    assert int(((g > 200) & (r < 80) & (b < 80)).sum()) > 100  # the outlines (0, 255, 0)

    phases = [m.data for m in client.decoded(PHASE_TOPIC)]
    assert phases[0] == "idle"
    assert {"initial_perception", "controlling"} & set(phases), phases
    assert client.times and client.times[-1] == pytest.approx(
        DEFAULT_EPOCH_NS + sched.now_ns, abs=20_000_000
    )  # the app's clock is the simulation's

    # a channel nobody watches is never encoded
    assert "/camera/image_raw" not in view.server.counts


def test_layout_parses_and_refers_to_advertised_topics(live_run: tuple[StackRun, LiveView]) -> None:
    _run, view = live_run
    shipped = json.loads(layout_path().read_text(encoding="utf-8"))
    assert shipped == json.loads(json.dumps(build_layout()))  # regenerate: python -m amrdock.live.layout

    def leaves(node: Any) -> list[str]:
        return [node] if isinstance(node, str) else leaves(node["first"]) + leaves(node["second"])

    assert sorted(leaves(shipped["layout"])) == sorted(shipped["configById"])
    kinds = {pid.split("!")[0] for pid in shipped["configById"]}
    assert kinds == {"3D", "Image", "StateTransitions", "Plot"}
    topics = layout_topics(shipped)
    advertised = set(view.server.topics())
    assert topics <= advertised, sorted(topics - advertised)
    for needed in ("/scan", "/lidar_fl/scan", "/lidar_fr/scan", "/lidar_rear/scan", "/cloud", "/map"):
        assert needed in topics
    assert {"/markers/plan", "/markers/footprint", "/markers/protective_fields", "/markers/dock"} <= topics
    assert {OVERLAY_TOPIC, PHASE_TOPIC, "/cmd_vel", "/odom"} <= topics


def test_demo_live_serves_the_run_paced(room: Scenario, tmp_path: Path) -> None:
    """``run_demo(live=...)`` (what ``amrdock demo --live`` calls): a short slice (navigation
    cut off at 0.5 s) is served to a client that connected when the server came up, and the
    pacer holds the run to the wall clock."""
    from amrdock.eval.demo import run_demo

    clients: list[Client] = []
    with contextlib.ExitStack() as stack:

        def ready(url: str) -> None:
            client = stack.enter_context(Client.open(url))
            client.subscribe("/scan", "/tf_static", PHASE_TOPIC)
            clients.append(client)

        t0 = time.monotonic()
        res = run_demo(
            room, start="room_east", out_dir=tmp_path / "out", camera=False, timeout_s=0.5,
            live=LiveOptions(port=0, rate=1.0, on_ready=ready),
        )  # fmt: skip
        wall = time.monotonic() - t0
        (client,) = clients
        with contextlib.suppress(ConnectionClosed):
            client.drain(0.5)
    assert res.sim_time_s > 1.5
    assert wall >= 0.95 * res.sim_time_s  # never faster than real time
    scans = client.decoded("/scan")
    assert len(scans) >= 10 and scans[-1].header.frame_id == "base_footprint"
    assert "base_link" in {tf.child_frame_id for m in client.decoded("/tf_static") for tf in m.transforms}
    assert "navigating" in {m.data for m in client.decoded(PHASE_TOPIC)}


def test_bare_simulator_live_view(room: Scenario) -> None:
    """``amrdock ros sim --live``'s call: no stack, so the viewer gets the robot's own topics and
    ``odom -> base_footprint`` made from wheel odometry (paced by the caller, not here)."""
    from amrdock.sim.session import make_session

    session = make_session(room, seed=2, options=SimOptions(camera=False))
    try:
        with start_live(session.scheduler, None, LiveOptions(port=0, rate=None)) as view:
            assert view.phase is None and view.overlay is None and view.pacer is None
            with Client.open(view.server.url) as client:
                assert OVERLAY_TOPIC not in client.channels and PHASE_TOPIC not in client.channels
                client.subscribe("/tf", "/lidar_rear/scan", "/tf_static")
                client.drain(0.3)
                session.scheduler.run_for(0.5)
                client.drain()
    finally:
        session.close()
    tfs = [tf for m in client.decoded("/tf") for tf in m.transforms]
    assert len(tfs) >= 10
    assert {(tf.header.frame_id, tf.child_frame_id) for tf in tfs} == {("odom", "base_footprint")}
    assert client.decoded("/lidar_rear/scan")[-1].header.frame_id == "lidar_rear"
    assert "lidar_rear" in {tf.child_frame_id for m in client.decoded("/tf_static") for tf in m.transforms}


def _listen_address(port: int) -> str:
    """The local address of the TCP socket listening on ``port`` (from /proc/net/tcp)."""
    for line in Path("/proc/net/tcp").read_text().splitlines()[1:]:
        local, _remote, state = line.split()[1:4]
        addr, p = local.split(":")
        if int(p, 16) == port and state == "0A":  # LISTEN
            return ".".join(str(b) for b in reversed(bytes.fromhex(addr)))
    raise AssertionError(f"nothing listens on port {port}")


def test_server_binds_loopback_by_default() -> None:
    bus = Bus()
    bus.advertise("/chatter", String)
    with LiveServer(bus, port=0) as server:
        assert server.host == "127.0.0.1"
        assert _listen_address(server.port) == "127.0.0.1"
        with Client.open(server.url) as client:
            assert "/chatter" in client.channels
    args = _parser().parse_args(["demo", "--live"])
    assert (args.live, args.live_host, args.live_port) == (True, "127.0.0.1", 8765)
    assert LiveOptions().host == "127.0.0.1"
    assert _parser().parse_args(["demo"]).live is False


def test_server_reports_a_taken_port() -> None:
    bus = Bus()
    with LiveServer(bus, port=0) as first, pytest.raises(LiveError, match=f"127.0.0.1:{first.port}"):
        LiveServer(bus, port=first.port)
    with pytest.raises(LiveError, match="--live-port"):
        LiveServer(bus, port=70000)


def test_closed_server_closes_the_connection() -> None:
    bus = Bus()
    bus.advertise("/chatter", String)
    server = LiveServer(bus, port=0)
    with Client.open(server.url) as client:
        server.close()
        with pytest.raises(ConnectionClosed):
            client.ws.recv(timeout=5.0)


def test_pacer_holds_sim_time_to_the_wall_clock() -> None:
    wall = [100.0]
    slept: list[float] = []

    def sleep(dt: float) -> None:
        slept.append(dt)
        wall[0] += dt

    pacer = RealTimePacer(rate=2.0, clock=lambda: wall[0], sleep=sleep, max_lag_s=0.25)
    pacer.tick(0)  # anchors
    pacer.tick(20_000_000)  # 20 ms of sim at x2 = 10 ms of wall
    assert slept == [pytest.approx(0.01)]
    wall[0] += 1.0  # the simulation was slow: no burst, a new anchor
    pacer.tick(40_000_000)
    assert pacer.reanchors == 1 and len(slept) == 1
    pacer.tick(60_000_000)
    assert math.isclose(slept[-1], 0.01, rel_tol=1e-9)
    with pytest.raises(ValueError, match="rate"):
        RealTimePacer(rate=0.0)


def test_pacer_paces_a_real_run(room: Scenario) -> None:
    """0.4 s of sim with the pacer at x1 take at least 0.4 s of wall time."""
    run = start_stack_run(room, load_stack_config("amr-v1"), seed=1, options=SimOptions(camera=False))
    try:
        pacer = RealTimePacer(rate=1.0)
        run.session.scheduler.add(pacer, period_ns=pacer.period_ns)
        t0 = time.monotonic()
        run.session.scheduler.run_for(0.4)
        assert time.monotonic() - t0 >= 0.38
    finally:
        run.close()


def test_latched_topic_reaches_a_subscriber_while_the_run_goes_on() -> None:
    """A latched message published before the client came is replayed to it, even when the run
    never pauses (the replays wait for the subscription to take effect)."""
    bus = Bus()
    bus.advertise("/robot_description", String, latched=True)
    bus.advertise("/chatter", String)
    bus.publish("/robot_description", String("<robot name='amr'/>"), publisher="sim")
    with LiveServer(bus, port=0) as server, Client.open(server.url) as client:
        client.subscribe("/robot_description", "/chatter")
        t_end = time.monotonic() + 1.3
        while time.monotonic() < t_end:  # a run that publishes every 5 ms and never waits
            bus.now_ns += 5_000_000
            bus.publish("/chatter", String("tick"))
            time.sleep(0.005)
        client.drain(0.3)
        got = [m.data for m in client.decoded("/robot_description")]
        assert 1 <= len(got) <= 2 and set(got) == {"<robot name='amr'/>"}  # replays at 0.2 s, 1 s
        assert len(client.decoded("/chatter")) > 20
