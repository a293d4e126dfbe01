"""The bus served live over the Foxglove WebSocket protocol (foxglove-sdk).

:class:`LiveServer` is a sink on the bus beside the recorder: a tap that
re-encodes every message exactly as the recorder writes it into a bag — ROS 2
CDR of the Jazzy type (:func:`amrdock.runtime.recorder.to_ros`), on a channel
whose schema is the ROS 2 ``.msg`` definition (``ros2msg``, dependencies
concatenated as in MCAP). Foxglove renders these ROS types
(``sensor_msgs/LaserScan``, ``PointCloud2``, ``CompressedImage``,
``tf2_msgs/TFMessage``, ``visualization_msgs/MarkerArray``, ``nav_msgs/OccupancyGrid``,
...) without configuration, and a live view and a recorded bag then share topic
names, types, stamps and one layout.

* Every bus topic is advertised (a channel) as soon as it exists, so a client
  sees all topics at once; a message is encoded only while some client
  subscribes to its channel (the raw camera costs nothing unwatched).
* Latched topics (``/tf_static``, ``/map``, ``/robot_description``, the dock and
  footprint markers): the WebSocket protocol has no transient local durability,
  so what the bus keeps of them (one message per publisher) is sent again 0.2 s,
  1 s and 3 s (wall time) after a client subscribes, at a message tap or
  :meth:`LiveServer.service` (a subscription takes effect some time after the
  server reports it, longer under load).
* Time: stamps and log times are sim time + ``epoch_ns`` (as in a bag), and the
  server announces that time (``Capability.Time``) so that the app's clock is
  the simulation's, not the wall clock.
* Ground truth (``/ground_truth/``) is left out by default, as a real robot
  would have it.

The server binds ``127.0.0.1`` unless told otherwise. Channels belong to a
``foxglove.Context`` of the server's own, so two servers in one process do not
mix.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from types import TracebackType

import foxglove
from foxglove.websocket import Capability, ChannelView, Client, ServerListener, WebSocketServer

from amrdock.errors import AmrdockError
from amrdock.messages import ros_type_name
from amrdock.runtime.bus import GROUND_TRUTH_NS, Bus
from amrdock.runtime.recorder import DEFAULT_EPOCH_NS, bag_typestore, to_ros

__all__ = ["DEFAULT_HOST", "DEFAULT_PORT", "LiveError", "LiveServer", "ros2_schema"]

DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 8765
TIME_PERIOD_NS = 10_000_000  # announce the server time at most every 10 ms of sim time
REPLAY_AFTER_S = (0.2, 1.0, 3.0)  # wall time from a subscription to each replay of a latched topic


class LiveError(AmrdockError):
    """The live server cannot start (port taken, bad host) or a message cannot be encoded."""


def ros2_schema(typename: str) -> foxglove.Schema:
    """The ``ros2msg`` schema of ROS type ``typename`` (``pkg/msg/Name``): its ``.msg`` text
    followed by every nested type's, separated as MCAP's ros2msg profile (and rosbag2) write it."""
    text, _ = bag_typestore().generate_msgdef(typename, ros_version=2)
    return foxglove.Schema(name=typename, encoding="ros2msg", data=text.encode("utf-8"))


@dataclass(frozen=True, slots=True)
class _Topic:
    name: str
    channel: foxglove.Channel
    latched: bool


class _Listener(ServerListener):
    """Server callbacks (on the server's threads): remember when channels gained a subscriber.

    The server calls ``on_subscribe`` before the new subscription is guaranteed to receive
    messages (under load a message logged at once can be lost to it, and the protocol has no
    acknowledgement), so a channel is handed out at each of ``REPLAY_AFTER_S`` of wall time
    after its subscription: a latched message then arrives, possibly more than once (which a
    latched topic tolerates: the same transforms, map or markers again).
    """

    def __init__(self, after_s: tuple[float, ...] = REPLAY_AFTER_S) -> None:
        self.lock = threading.Lock()
        self.after_s = after_s
        self.pending: list[tuple[float, int]] = []  # (wall time due, monotonic s; channel id)

    def on_subscribe(self, client: Client, channel: ChannelView) -> None:
        now = time.monotonic()
        with self.lock:
            self.pending += [(now + dt, channel.id) for dt in self.after_s]

    def take_due(self) -> set[int]:
        """The channels with a replay due now (each due time is handed out once)."""
        now = time.monotonic()
        with self.lock:
            due = {cid for t, cid in self.pending if t <= now}
            if due:
                self.pending = [(t, cid) for t, cid in self.pending if t > now]
        return due


class LiveServer:
    """Serves every message on ``bus`` to Foxglove over WebSocket (see the module docstring).

    Args:
        host: the address to bind (default ``127.0.0.1``: this machine only).
        port: the TCP port (``0``: any free one; :attr:`port` tells which).
        epoch_ns: the wall-clock time (ns since 1970, UTC) that sim time 0 is shown as.
        exclude: topics not to serve: an entry ending in ``/`` is a prefix, else one topic.
        extra: topics that are not on the bus and their ROS types (the annotated camera), fed
            through :meth:`logger`.
        name: the server name the app shows.

    Use as a context manager or call :meth:`close`.
    """

    def __init__(
        self,
        bus: Bus,
        *,
        host: str = DEFAULT_HOST,
        port: int = DEFAULT_PORT,
        epoch_ns: int = DEFAULT_EPOCH_NS,
        exclude: tuple[str, ...] = (GROUND_TRUTH_NS,),
        extra: Mapping[str, str] | None = None,
        name: str = "amrdock",
    ) -> None:
        if not 0 <= port <= 65535:
            raise LiveError(f"--live-port: must be in 0..65535 (got {port})")
        if epoch_ns < 0:
            raise LiveError(f"epoch_ns: must be >= 0 (got {epoch_ns})")
        self.bus = bus
        self.host = host
        self.epoch_ns = epoch_ns
        self.exclude = exclude
        extra = dict(extra or {})
        self._ctx = foxglove.Context()
        self._listener = _Listener()
        self._topics: dict[str, _Topic] = {}
        self._by_channel: dict[int, _Topic] = {}
        self._next_time_ns = 0
        self._closed = False
        self.counts: dict[str, int] = {}  # messages sent per topic (encoded for at least one client)
        # every channel exists before the server does: a client that connects while channels are
        # being added can be told of one that the server does not know yet ("unknown channel")
        for topic, info in bus.topics.items():
            if not self.excluded(topic):
                self._channel(topic, ros_type_name(info.msgtype), latched=info.latched)
        for topic, typename in extra.items():
            self._channel(topic, typename, latched=False)
        try:
            self._server: WebSocketServer = foxglove.start_server(
                name=name,
                host=host,
                port=port,
                capabilities=[Capability.Time],
                server_listener=self._listener,
                context=self._ctx,
            )
        except Exception as exc:  # the SDK raises its own RuntimeError types (address in use, ...)
            for t in self._topics.values():
                t.channel.close()
            raise LiveError(f"cannot serve the live view on {host}:{port}: {exc}") from exc
        bus.tap(self._on_message)

    @property
    def port(self) -> int:
        """The TCP port the server listens on."""
        return int(self._server.port)

    @property
    def url(self) -> str:
        """``ws://host:port``, what the Foxglove app's "Open connection" takes."""
        return f"ws://{self.host}:{self.port}"

    def topics(self) -> dict[str, str]:
        """Every advertised topic and its ROS type."""
        return {t: str(v.channel.schema_name()) for t, v in self._topics.items()}

    def excluded(self, topic: str) -> bool:
        """Whether ``topic`` is not served (see ``exclude``)."""
        return any(topic == e or (e.endswith("/") and topic.startswith(e)) for e in self.exclude)

    def logger(self, topic: str) -> Callable[[object, int], None]:
        """``log(msg, now_ns)`` for one of the ``extra`` topics (or any served topic), which
        encodes and sends ``msg`` only while a client watches."""
        t = self._topics[topic]

        def log(msg: object, now_ns: int) -> None:
            if not self._closed and t.channel.has_sinks():
                self._send(topic, t, msg, now_ns)

        return log

    def watched(self, topic: str) -> bool:
        """Whether a client subscribes to ``topic`` now."""
        t = self._topics.get(topic)
        return t is not None and t.channel.has_sinks()

    def _channel(self, topic: str, typename: str, *, latched: bool) -> _Topic:
        t = self._topics.get(topic)
        if t is None:
            schema = ros2_schema(typename)
            ch = foxglove.Channel(topic, schema=schema, message_encoding="cdr", context=self._ctx)
            t = _Topic(topic, ch, latched)
            self._topics[topic] = t
            self._by_channel[ch.id()] = t
        return t

    def _send(self, topic: str, t: _Topic, msg: object, now_ns: int) -> None:
        try:
            typename, ros = to_ros(msg, epoch_ns=self.epoch_ns)
        except AmrdockError as exc:
            raise LiveError(f"{topic}: cannot encode {type(msg).__name__}: {exc}") from exc
        data = bytes(bag_typestore().serialize_cdr(ros, typename))
        t.channel.log(data, log_time=now_ns + self.epoch_ns)
        self.counts[topic] = self.counts.get(topic, 0) + 1

    def _on_message(self, topic: str, msg: object, now_ns: int) -> None:
        if self._closed:
            return
        self.service(now_ns)
        if self.excluded(topic):
            return
        t = self._topics.get(topic)
        if t is None:  # advertised on the bus after we started
            info = self.bus.topics[topic]
            t = self._channel(topic, ros_type_name(info.msgtype), latched=info.latched)
        if t.channel.has_sinks():
            self._send(topic, t, msg, now_ns)

    def service(self, now_ns: int) -> None:
        """Announce the server time (every ``TIME_PERIOD_NS`` of sim time) and send the latched
        messages of channels that gained a subscriber. The tap calls it on every message; call it
        from the sim loop too when the bus may be quiet."""
        if self._closed:
            return
        if now_ns >= self._next_time_ns:
            self._next_time_ns = now_ns - now_ns % TIME_PERIOD_NS + TIME_PERIOD_NS
            self._server.broadcast_time(now_ns + self.epoch_ns)
        new = self._listener.take_due()
        if new:
            kept = self.bus.latched()
            for cid in new:
                t = self._by_channel.get(cid)
                if t is not None and t.latched:
                    for msg in kept.get(t.name, ()):
                        self._send(t.name, t, msg, now_ns)

    def close(self) -> None:
        """Stop the server (idempotent); clients see the connection close."""
        if not self._closed:
            self._closed = True
            self._server.stop()
            for t in self._topics.values():
                t.channel.close()

    def __enter__(self) -> LiveServer:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()
