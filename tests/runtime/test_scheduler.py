"""The scheduler: order, unique names, pause/resume, and changes made from inside a tick."""

from __future__ import annotations

from collections.abc import Callable

import pytest

from amrdock.runtime.bus import Bus
from amrdock.runtime.scheduler import Scheduler, SchedulerError

MS = 1_000_000


class Rec:
    def __init__(
        self, name: str, log: list[tuple[str, int]], action: Callable[[int], None] | None = None
    ) -> None:
        self.name, self.log, self.action = name, log, action

    def tick(self, now_ns: int) -> None:
        self.log.append((self.name, now_ns))
        if self.action is not None:
            self.action(now_ns)


def test_equal_times_run_in_registration_order_and_names_are_unique() -> None:
    s, log = Scheduler(Bus()), []
    s.add(Rec("b", log), period_ns=10 * MS)
    s.add(Rec("a", log), period_ns=5 * MS)
    with pytest.raises(SchedulerError, match="already registered"):
        s.add(Rec("a", log), period_ns=5 * MS)
    with pytest.raises(SchedulerError, match="already registered"):
        s.register("b", period_ns=None)
    s.run_until(10 * MS)
    assert log == [("b", 0), ("a", 0), ("a", 5 * MS), ("b", 10 * MS), ("a", 10 * MS)]


def test_a_component_removing_itself_inside_its_tick_never_ticks_again() -> None:
    s, log = Scheduler(Bus()), []
    s.add(Rec("self", log, lambda t: s.remove("self") if t >= 20 * MS else None), period_ns=10 * MS)
    s.add(Rec("other", log), period_ns=10 * MS)
    s.run_until(50 * MS)
    assert [t for n, t in log if n == "self"] == [0, 10 * MS, 20 * MS]
    assert [t for n, t in log if n == "other"] == [0, 10 * MS, 20 * MS, 30 * MS, 40 * MS, 50 * MS]
    assert "self" not in s.names()


def test_removing_another_component_inside_a_tick_stops_it_before_its_next_event() -> None:
    s, log = Scheduler(Bus()), []
    s.add(Rec("killer", log, lambda t: s.remove("victim") if t == 10 * MS else None), period_ns=10 * MS)
    s.add(Rec("victim", log), period_ns=10 * MS)  # also due at 10 ms, after the killer
    s.run_until(30 * MS)
    assert [t for n, t in log if n == "victim"] == [0]
    with pytest.raises(SchedulerError, match="no component named 'victim'"):
        s.remove("victim")


def test_adding_inside_a_tick_starts_after_the_tick() -> None:
    s, log = Scheduler(Bus()), []

    def spawn(t: int) -> None:
        if t == 10 * MS:
            s.add(Rec("child", log), period_ns=10 * MS, offset_ns=5 * MS)

    s.add(Rec("parent", log, spawn), period_ns=10 * MS)
    s.run_until(40 * MS)
    assert [t for n, t in log if n == "child"] == [15 * MS, 25 * MS, 35 * MS]


def test_pause_and_resume() -> None:
    s, log = Scheduler(Bus()), []
    s.add(Rec("x", log), period_ns=10 * MS)
    s.run_until(10 * MS)
    s.pause("x")
    assert not s.is_active("x")
    s.run_until(40 * MS)
    s.resume("x")
    s.run_until(60 * MS)
    assert [t for _, t in log] == [0, 10 * MS, 50 * MS, 60 * MS]
    assert s.ticks["x"] == 4


def test_bad_periods_are_refused() -> None:
    s = Scheduler(Bus())
    with pytest.raises(SchedulerError, match="period must be positive"):
        s.add(Rec("x", []), period_ns=0)
    with pytest.raises(SchedulerError, match="needs a tick"):
        s.register("y", period_ns=10)
