"""``cmd_vel_mux``: the only path to the base (twist_mux semantics)."""

from __future__ import annotations

from dataclasses import dataclass, field

from amrdock.config import rule
from amrdock.messages import Twist
from amrdock.stack.node import NodeSpec, Outputs, Port

__all__ = ["DEFAULT_SOURCES", "CmdVelMux", "MuxParams", "MuxSource"]


@dataclass(frozen=True, slots=True, kw_only=True)
class MuxSource:
    """One command source: its ``topic`` (Twist in ``base_footprint``), ``priority`` (higher
    wins) and ``timeout_s`` after which a silent source stops counting."""

    name: str
    topic: str
    priority: int = field(metadata=rule(ge=0, le=255))
    timeout_s: float = field(default=0.5, metadata=rule(gt=0.0, le=10.0))


DEFAULT_SOURCES: tuple[MuxSource, ...] = (
    MuxSource(name="safety", topic="/cmd_vel/safety", priority=255, timeout_s=0.25),
    MuxSource(name="docking", topic="/cmd_vel/docking", priority=100, timeout_s=0.25),
    MuxSource(name="navigation", topic="/cmd_vel/navigation", priority=50, timeout_s=0.25),
    MuxSource(name="teleop", topic="/cmd_vel/teleop", priority=10, timeout_s=0.5),
)


@dataclass(frozen=True, slots=True, kw_only=True)
class MuxParams:
    """``cmd_vel_mux`` parameters: the sources, the output topic and the check rate."""

    sources: tuple[MuxSource, ...] = DEFAULT_SOURCES
    output_topic: str = "/cmd_vel"
    rate_hz: float = field(default=50.0, metadata=rule(gt=0.0, le=1000.0))

    def __post_init__(self) -> None:
        names = [s.name for s in self.sources]
        topics = [s.topic for s in self.sources]
        if len(set(names)) != len(names) or len(set(topics)) != len(topics):
            raise ValueError("sources: names and topics must be unique")
        if self.output_topic in topics:
            raise ValueError("output_topic: must differ from every source topic")


class CmdVelMux:
    """Forwards a source's Twist when no active source has a higher priority.

    A source is active while its last message is younger than its timeout. When the
    source that was last forwarded times out and no other is active, one zero Twist
    is published, so the base stops at once rather than on its own watchdog.
    ``selected`` names the source in control (``None``: none).
    """

    def __init__(self, params: MuxParams | None = None, *, name: str = "cmd_vel_mux") -> None:
        self.params = p = params or MuxParams()
        self._by_topic = {s.topic: s for s in p.sources}
        self._last_ns: dict[str, int] = {}
        self.selected: str | None = None
        self.forwarded: dict[str, int] = {s.name: 0 for s in p.sources}
        self.spec = NodeSpec(
            name,
            inputs=tuple(Port(s.topic, Twist) for s in p.sources),
            outputs=(Port(p.output_topic, Twist),),
            period_ns=round(1e9 / p.rate_hz),
        )

    def _active(self, now_ns: int) -> list[MuxSource]:
        return [
            s
            for s in self.params.sources
            if s.name in self._last_ns and now_ns - self._last_ns[s.name] <= round(s.timeout_s * 1e9)
        ]

    def on_message(self, topic: str, msg: object, now_ns: int) -> Outputs:
        src = self._by_topic.get(topic)
        if src is None or not isinstance(msg, Twist):
            return []
        self._last_ns[src.name] = now_ns
        top = max(self._active(now_ns), key=lambda s: s.priority)
        if top.name != src.name:
            return []
        self.selected = src.name
        self.forwarded[src.name] += 1
        return [(self.params.output_topic, msg)]

    def on_tick(self, now_ns: int) -> Outputs:
        if self.selected is None:
            return []
        if any(s.name == self.selected for s in self._active(now_ns)):
            return []
        self.selected = None
        if self._active(now_ns):  # a lower source takes over with its next message
            return []
        return [(self.params.output_topic, Twist())]
