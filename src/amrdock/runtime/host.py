"""``BusHost``: runs stack nodes on the sim-time bus and scheduler (the rclpy host's twin).

For each node it subscribes the input ports, registers the node with the
scheduler under its name (periodic nodes tick at their period and phase;
event-driven ones are registered by name, so every node can be listed,
paused, resumed and removed), and publishes what the node returns, checking it
against the declared outputs. A stack's TF buffer is fed from its ``/tf``
topics before any node sees the same message. Wall time per node call is
kept in :attr:`BusHost.call_ms`, with the topics each call published in
:attr:`BusHost.call_out` (the ``compute`` figures; the nodes themselves read
no clock).
"""

from __future__ import annotations

import time
from collections.abc import Callable

from amrdock.errors import AmrdockError
from amrdock.messages import TFMessage
from amrdock.runtime.bus import Bus
from amrdock.runtime.scheduler import Scheduler
from amrdock.stack.build import Stack
from amrdock.stack.node import Node, Outputs
from amrdock.stack.tf import TfBuffer

__all__ = ["BusHost"]


def _same(topic: str) -> str:
    return topic


class _Ticker:
    """The scheduler component of a periodic node."""

    def __init__(self, host: BusHost, node: Node, remap: Callable[[str], str], name: str) -> None:
        self.name = name
        self._host, self._node, self._remap = host, node, remap

    def tick(self, now_ns: int) -> None:
        t0 = time.perf_counter()
        out = self._node.on_tick(now_ns)
        self._host._account(self.name, t0, out)
        self._host._publish(self._node, out, self._remap, self.name)


class BusHost:
    """Hosts nodes on ``bus`` under ``scheduler``."""

    def __init__(self, bus: Bus, scheduler: Scheduler) -> None:
        self.bus, self.scheduler = bus, scheduler
        self.call_ms: dict[str, list[float]] = {}
        self.call_out: dict[str, list[tuple[str, ...]]] = {}
        self._subs: dict[str, list[tuple[str, Callable[[object], None]]]] = {}
        self._nodes: dict[str, Node] = {}

    # ------------------------------------------------------------------ stacks
    def add_stack(self, stack: Stack) -> None:
        """Feed the stack's TF buffer and host its nodes in their start order."""
        for topic, static in stack.tf_sources():
            self.feed_tf(stack.tf, topic, static=static)
        for node in stack.nodes.values():
            self.add(node, remap=stack.remap, namespace=stack.namespace)

    def feed_tf(self, buffer: TfBuffer, topic: str, *, static: bool) -> None:
        """Add every TFMessage on ``topic`` to ``buffer`` (tf2's ``TransformListener``)."""

        def on_tf(msg: object) -> None:
            if isinstance(msg, TFMessage):
                buffer.add_message(msg, static=static)

        self.bus.advertise(topic, TFMessage, latched=static)
        self.bus.subscribe(topic, on_tf)

    # ------------------------------------------------------------------- nodes
    def add(self, node: Node, *, remap: Callable[[str], str] = _same, namespace: str = "") -> None:
        """Host ``node`` as ``<namespace>/<name>``; ``remap`` maps its port names to bus topics."""
        spec = node.spec
        name = f"{namespace}/{spec.name}" if namespace else spec.name
        if name in self._nodes:
            raise AmrdockError(f"node {name!r} is already hosted")
        for port in spec.outputs:
            self.bus.advertise(remap(port.topic), port.msgtype, latched=port.latched)
        if spec.period_ns is not None:
            self.scheduler.add(
                _Ticker(self, node, remap, name), period_ns=spec.period_ns, offset_ns=spec.phase_ns
            )
        else:
            self.scheduler.register(name, period_ns=None)
        self._nodes[name] = node
        self.call_ms[name] = []
        self.call_out[name] = []
        subs = self._subs.setdefault(name, [])
        for port in spec.inputs:
            cb = self._deliverer(node, name, port.topic, remap)
            self.bus.subscribe(remap(port.topic), cb)
            subs.append((remap(port.topic), cb))

    def remove(self, name: str) -> None:
        """Unsubscribe and unregister the node ``name``."""
        if name not in self._nodes:
            raise AmrdockError(f"no hosted node named {name!r}")
        for topic, cb in self._subs.pop(name, []):
            self.bus.unsubscribe(topic, cb)
        del self._nodes[name]
        self.scheduler.remove(name)

    def _deliverer(
        self, node: Node, name: str, topic: str, remap: Callable[[str], str]
    ) -> Callable[[object], None]:
        sched = self.scheduler

        def deliver(msg: object) -> None:
            if not sched.is_active(name):
                return
            t0 = time.perf_counter()
            out = node.on_message(topic, msg, self.bus.now_ns)
            self._account(name, t0, out)
            self._publish(node, out, remap, name)

        return deliver

    def _account(self, name: str, t0: float, out: Outputs) -> None:
        self.call_ms[name].append((time.perf_counter() - t0) * 1e3)
        self.call_out[name].append(tuple(t for t, _ in out))

    def update_ms(self, name: str, topic: str) -> list[float]:
        """Wall times (ms) of the calls of node ``name`` that published ``topic`` (its
        un-remapped port name), e.g. a localizer's filter updates."""
        return [ms for ms, out in zip(self.call_ms[name], self.call_out[name], strict=True) if topic in out]

    def _publish(self, node: Node, out: Outputs, remap: Callable[[str], str], name: str) -> None:
        spec = node.spec
        for topic, msg in out:
            spec.output(topic)  # raises for an undeclared output
            self.bus.publish(remap(topic), msg, publisher=name)
