"""A synchronous, deterministic message bus in simulated time."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from amrdock.errors import AmrdockError

__all__ = ["GROUND_TRUTH_NS", "Bus", "TopicInfo"]

GROUND_TRUTH_NS = "/ground_truth/"

Callback = Callable[[object], None]
Tap = Callable[[str, object, int], None]


@dataclass(frozen=True, slots=True)
class TopicInfo:
    """A topic's name, payload type and durability (``latched`` = transient local)."""

    name: str
    msgtype: type
    latched: bool = False


class Bus:
    """Topics with typed payloads, delivered synchronously in subscription order.

    Ground-truth topics (under ``/ground_truth/``) can only be subscribed with
    ``privileged=True`` (benchmarks and the recorder), never by the stack.
    Taps (the recorder) see every message with the current sim time in ns.
    Latched topics keep the last message of each publisher (ROS transient local
    with depth 1 per publisher), so ``/tf_static`` from the robot and from a
    node's virtual frame both reach a late subscriber.
    """

    def __init__(self) -> None:
        self.now_ns = 0
        self._topics: dict[str, TopicInfo] = {}
        self._subs: dict[str, list[Callback]] = {}
        self._taps: list[Tap] = []
        self._latched: dict[str, dict[str, object]] = {}  # topic -> publisher -> last message

    @property
    def topics(self) -> dict[str, TopicInfo]:
        return dict(self._topics)

    def latched(self) -> dict[str, list[object]]:
        """The kept messages of every latched (transient local) topic, one per publisher."""
        return {t: list(by_pub.values()) for t, by_pub in self._latched.items()}

    def advertise(self, name: str, msgtype: type, *, latched: bool = False) -> None:
        """Declare a topic; re-advertising with the same type is a no-op."""
        if not name.startswith("/"):
            raise AmrdockError(f"topic {name!r}: names must be absolute (start with '/')")
        old = self._topics.get(name)
        if old is not None:
            if old.msgtype is not msgtype:
                raise AmrdockError(f"topic {name}: already advertised as {old.msgtype.__name__}")
            return
        self._topics[name] = TopicInfo(name, msgtype, latched)
        self._subs.setdefault(name, [])

    def subscribe(self, name: str, callback: Callback, *, privileged: bool = False) -> None:
        """Call ``callback(msg)`` for every message on ``name`` (latched topics replay the last one)."""
        if name.startswith(GROUND_TRUTH_NS) and not privileged:
            raise AmrdockError(f"topic {name}: ground truth is for benchmarks only, not for the stack")
        self._subs.setdefault(name, []).append(callback)
        for msg in list(self._latched.get(name, {}).values()):
            callback(msg)

    def unsubscribe(self, name: str, callback: Callback) -> None:
        """Stop calling ``callback`` for ``name`` (a removed node)."""
        subs = self._subs.get(name, [])
        if callback not in subs:
            raise AmrdockError(f"topic {name}: no such subscription")
        subs.remove(callback)

    def tap(self, tap: Tap) -> None:
        """See every published message as ``tap(topic, msg, now_ns)``."""
        self._taps.append(tap)

    def publish(self, name: str, msg: object, *, publisher: str = "") -> None:
        """Deliver ``msg`` to every tap and subscriber of ``name`` (``publisher`` names the
        sender, which keys what a latched topic keeps)."""
        info = self._topics.get(name)
        if info is None:
            raise AmrdockError(f"topic {name}: publish before advertise")
        if not isinstance(msg, info.msgtype):
            raise AmrdockError(f"topic {name}: expected {info.msgtype.__name__}, got {type(msg).__name__}")
        if info.latched:
            self._latched.setdefault(name, {})[publisher] = msg
        for tap in self._taps:
            tap(name, msg, self.now_ns)
        for cb in tuple(self._subs[name]):
            cb(msg)
