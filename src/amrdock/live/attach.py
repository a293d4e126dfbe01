"""``--live``: everything a live view of a simulated run needs, attached to its bus in one call.

:func:`start_live` serves the bus (:class:`~amrdock.live.server.LiveServer`), adds the
camera with the detected markers drawn and the docking phase, and paces the run to the wall
clock. The marker topics a bag carries too (footprint, plan, dock, protective fields) are the
caller's (``amrdock.eval.viz.RunViz``, put on the bus before this is called, as for a
recording). Nothing here changes what the stack computes: the pacer only sleeps.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from types import TracebackType

from amrdock.live.odom_tf import OdomTf
from amrdock.live.overlay import OVERLAY_TOPIC, MarkerOverlay
from amrdock.live.pacing import RealTimePacer
from amrdock.live.phase import PhasePublisher
from amrdock.live.server import DEFAULT_HOST, DEFAULT_PORT, LiveServer
from amrdock.runtime.bus import GROUND_TRUTH_NS
from amrdock.runtime.recorder import DEFAULT_EPOCH_NS
from amrdock.runtime.scheduler import Scheduler
from amrdock.stack.build import Stack

__all__ = ["LiveOptions", "LiveView", "start_live"]


@dataclass(frozen=True, slots=True)
class LiveOptions:
    """``--live-host`` / ``--live-port``, the real-time factor (``None``: not paced) and whether
    ground truth is served too. ``on_ready(url)`` is called once the server listens."""

    host: str = DEFAULT_HOST
    port: int = DEFAULT_PORT
    rate: float | None = 1.0
    ground_truth: bool = False
    on_ready: Callable[[str], None] | None = None


@dataclass
class LiveView:
    """A running live view: its server, pacer and publishers (close it, or use ``with``)."""

    server: LiveServer
    pacer: RealTimePacer | None
    phase: PhasePublisher | None
    overlay: MarkerOverlay | None

    def close(self) -> None:
        self.server.close()

    def __enter__(self) -> LiveView:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


def start_live(
    sched: Scheduler,
    stack: Stack | None,
    options: LiveOptions,
    *,
    epoch_ns: int = DEFAULT_EPOCH_NS,
) -> LiveView:
    """Serve the run on ``sched``'s bus live (see the module docstring).

    ``stack``: the stack in the loop (``None``: a bare simulator, as ``amrdock ros sim``: then
    there is no phase or drawn markers, only what is on the bus, plus ``odom -> base_footprint``
    on ``/tf`` from wheel odometry); stamps are sim time + ``epoch_ns``.
    """
    bus = sched.bus
    phase = None
    if stack is not None and ("docking_server" in stack.nodes or "navigation" in stack.nodes):
        phase = PhasePublisher(bus, stack)
        sched.add(phase, period_ns=phase.period_ns)
    drawn = stack is not None and stack.perception is not None and "/camera/image_raw" in bus.topics
    overlay_topic = stack.topic(OVERLAY_TOPIC) if stack is not None else OVERLAY_TOPIC
    extra = {overlay_topic: "sensor_msgs/msg/CompressedImage"} if drawn else {}
    odom_tf = stack is None and "/tf" not in bus.topics and "/wheel/odom" in bus.topics
    if odom_tf:  # a bare simulator: the viewer still gets odom -> base_footprint
        extra["/tf"] = "tf2_msgs/msg/TFMessage"
    server = LiveServer(
        bus,
        host=options.host,
        port=options.port,
        epoch_ns=epoch_ns,
        exclude=() if options.ground_truth else (GROUND_TRUTH_NS,),
        extra=extra,
    )
    if odom_tf:
        OdomTf(bus, server.logger("/tf"), lambda: server.watched("/tf"))
    overlay = None
    if drawn and stack is not None:
        overlay = MarkerOverlay(
            bus, stack, server.logger(overlay_topic), lambda: server.watched(overlay_topic)
        )
    pacer = None
    if options.rate is not None:
        pacer = RealTimePacer(rate=options.rate, on_tick=server.service)
        sched.add(pacer, period_ns=pacer.period_ns)
    if options.on_ready is not None:
        options.on_ready(server.url)
    return LiveView(server, pacer, phase, overlay)
