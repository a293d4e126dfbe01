"""The cmd_vel mux: a higher priority wins, a silent source times out, the base stops."""

from __future__ import annotations

import pytest

from amrdock.messages import Twist, Vector3
from amrdock.runtime.bus import Bus
from amrdock.runtime.host import BusHost
from amrdock.runtime.scheduler import Scheduler
from amrdock.stack.nodes.mux import CmdVelMux, MuxParams, MuxSource

MS = 1_000_000


def tw(vx: float) -> Twist:
    return Twist(Vector3(vx, 0.0, 0.0), Vector3())


def test_higher_priority_wins_and_a_silent_source_times_out() -> None:
    mux = CmdVelMux()
    assert mux.on_message("/cmd_vel/navigation", tw(1.0), 0) == [("/cmd_vel", tw(1.0))]
    assert mux.on_message("/cmd_vel/docking", tw(0.2), 10 * MS) == [("/cmd_vel", tw(0.2))]
    assert mux.on_message("/cmd_vel/navigation", tw(1.0), 20 * MS) == []  # docking holds it
    assert mux.on_message("/cmd_vel/teleop", tw(0.5), 30 * MS) == []
    assert mux.selected == "docking"
    # docking goes silent: after its 0.25 s timeout navigation takes over with its next message
    assert mux.on_tick(200 * MS) == []
    assert mux.on_tick(300 * MS) == []  # teleop (0.5 s timeout) is still active: no stop
    assert mux.on_message("/cmd_vel/navigation", tw(0.9), 310 * MS) == [("/cmd_vel", tw(0.9))]
    assert mux.selected == "navigation"


def test_the_base_gets_one_stop_when_the_last_source_goes_silent() -> None:
    mux = CmdVelMux()
    mux.on_message("/cmd_vel/navigation", tw(1.0), 0)
    assert mux.on_tick(100 * MS) == []
    assert mux.on_tick(260 * MS) == [("/cmd_vel", Twist())]
    assert mux.selected is None
    assert mux.on_tick(300 * MS) == []  # once


def test_safety_overrides_everything() -> None:
    mux = CmdVelMux()
    mux.on_message("/cmd_vel/docking", tw(0.2), 0)
    assert mux.on_message("/cmd_vel/safety", Twist(), 5 * MS) == [("/cmd_vel", Twist())]
    assert mux.on_message("/cmd_vel/docking", tw(0.2), 10 * MS) == []


def test_sources_are_validated() -> None:
    with pytest.raises(ValueError, match="unique"):
        MuxParams(
            sources=(MuxSource(name="a", topic="/x", priority=1), MuxSource(name="a", topic="/y", priority=2))
        )
    with pytest.raises(ValueError, match="output_topic"):
        MuxParams(sources=(MuxSource(name="a", topic="/cmd_vel", priority=1),))


def test_on_the_bus_every_command_reaches_cmd_vel_through_the_mux() -> None:
    bus = Bus()
    sched = Scheduler(bus)
    host = BusHost(bus, sched)
    host.add(CmdVelMux())
    out: list[Twist] = []
    bus.subscribe("/cmd_vel", out.append)
    for topic in ("/cmd_vel/navigation", "/cmd_vel/docking"):
        bus.advertise(topic, Twist)
    bus.publish("/cmd_vel/navigation", tw(1.0))
    sched.run_until(20 * MS)
    bus.publish("/cmd_vel/docking", tw(0.1))
    bus.publish("/cmd_vel/navigation", tw(1.0))
    sched.run_until(400 * MS)
    assert out == [tw(1.0), tw(0.1), Twist()]
    assert "cmd_vel_mux" in sched.names()
