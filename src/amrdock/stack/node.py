"""The node seam: a node declares its ports and rate and maps messages in to messages out.

A node is a pure adapter, the way Nav2 servers host plugins: no middleware,
no wall clock. A host (the sim-time bus host in :mod:`amrdock.runtime.host`,
rclpy in ``ros2/``) subscribes its inputs, calls :meth:`Node.on_message`
for each message and :meth:`Node.on_tick` at its period, and publishes what
they return. Poses between frames come from a :class:`~amrdock.stack.tf.TransformLookup`
given to the node when it is built, never from another node.

Adding a node::

    class MyNode:
        def __init__(self, tf: TransformLookup) -> None:
            self.spec = NodeSpec("my_node", inputs=(Port("/scan", LaserScan),),
                                 outputs=(Port("/my_out", PoseStamped),), period_ns=None)
        def on_message(self, topic, msg, now_ns): return [("/my_out", ...)]
        def on_tick(self, now_ns): return []

and add it to :func:`amrdock.stack.build.build_stack`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Generic, Protocol, TypeVar

from amrdock.errors import AmrdockError

__all__ = ["Node", "NodeSpec", "Outputs", "Port", "StampGate"]

Outputs = list[tuple[str, object]]  # (topic, message) pairs to publish, in order


@dataclass(frozen=True, slots=True)
class Port:
    """A topic a node reads or writes: absolute ``topic``, payload ``msgtype``, ``latched``
    (transient local) durability."""

    topic: str
    msgtype: type
    latched: bool = False


@dataclass(frozen=True, slots=True)
class NodeSpec:
    """What a host needs to run a node.

    Attributes:
        name: unique in the stack (the ROS node name).
        inputs: ports delivered to :meth:`Node.on_message`.
        outputs: ports the node may publish.
        period_ns: :meth:`Node.on_tick` period (``None``: event driven only).
        phase_ns: offset of the first tick from the host's start.
    """

    name: str
    inputs: tuple[Port, ...] = ()
    outputs: tuple[Port, ...] = ()
    period_ns: int | None = None
    phase_ns: int = 0

    def __post_init__(self) -> None:
        for p in self.inputs + self.outputs:
            if not p.topic.startswith("/"):
                raise AmrdockError(f"node {self.name}: topic {p.topic!r} must be absolute")
        if self.period_ns is not None and self.period_ns <= 0:
            raise AmrdockError(f"node {self.name}: period must be positive")
        if self.phase_ns < 0:
            raise AmrdockError(f"node {self.name}: phase must be >= 0")

    def output(self, topic: str) -> Port:
        for p in self.outputs:
            if p.topic == topic:
                return p
        raise AmrdockError(f"node {self.name}: no output {topic}")


class Node(Protocol):
    """A stack component hosted on a bus (see the module docstring)."""

    spec: NodeSpec

    def on_message(self, topic: str, msg: object, now_ns: int) -> Outputs:
        """Handle one message of an input port; return what to publish."""
        ...

    def on_tick(self, now_ns: int) -> Outputs:
        """Periodic work (only called when ``spec.period_ns`` is set)."""
        ...


T = TypeVar("T")


class StampGate(Generic[T]):
    """tf2's ``MessageFilter``: hold stamped items until TF can place them, then release
    them in stamp order.

    ``ready(now)`` is called whenever TF may have grown (on each ``/tf`` message);
    ``try_place(item)`` returns the item's placement (e.g. the base pose at its stamp) or
    ``None`` while TF cannot give it yet. Items older than ``timeout_ns`` are dropped
    (and counted) and at most ``depth`` are kept.
    """

    def __init__(self, *, timeout_ns: int, depth: int = 8) -> None:
        self.timeout_ns, self.depth = timeout_ns, depth
        self._items: list[tuple[int, T]] = []
        self.dropped = 0

    def push(self, stamp_ns: int, item: T) -> None:
        self._items.append((stamp_ns, item))
        self._items.sort(key=lambda e: e[0])
        if len(self._items) > self.depth:
            self._items.pop(0)
            self.dropped += 1

    def __len__(self) -> int:
        return len(self._items)

    def release(
        self, now_ns: int, try_place: Callable[[int, T], object | None]
    ) -> Sequence[tuple[T, object]]:
        """Items that can be placed now, with their placement, oldest first."""
        out: list[tuple[T, object]] = []
        keep: list[tuple[int, T]] = []
        for stamp, item in self._items:
            placed = try_place(stamp, item)
            if placed is not None:
                out.append((item, placed))
            elif now_ns - stamp > self.timeout_ns:
                self.dropped += 1
            else:
                keep.append((stamp, item))
        self._items = keep
        return out
