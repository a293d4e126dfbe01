"""Deterministic scheduler in simulated time.

Components run at fixed periods (integer nanoseconds). Events due at the same
time run in registration order; before each event the plant (the simulator)
is advanced to the event time. No wall clock is read anywhere.

Names are unique. Event-driven components (nodes that only react to messages)
are registered without a period, so that every part of a run can be listed,
paused, resumed and removed by name. Adding or removing a component from
inside a tick is queued and applied between events: the component that is
running finishes its tick, a removed one never ticks again, an added one first
ticks at ``now + offset``.
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass, field
from typing import Protocol

from amrdock.errors import AmrdockError
from amrdock.runtime.bus import Bus

__all__ = ["Component", "Plant", "Scheduler", "SchedulerError"]


class SchedulerError(AmrdockError):
    """A duplicate, unknown or invalid component."""


class Component(Protocol):
    """Something that runs periodically in sim time."""

    name: str

    def tick(self, now_ns: int) -> None: ...


class Plant(Protocol):
    """A continuous-time process the scheduler advances between events."""

    def advance_to(self, t_ns: int) -> None: ...


@dataclass(eq=False)
class _Entry:
    component: Component | None  # None: event driven (registered by name only)
    name: str
    period_ns: int | None
    alive: bool = True
    paused: bool = False
    due_ns: int = 0
    order: int = 0
    ticks: int = field(default=0)


class Scheduler:
    """Runs components at their rates against one plant and one bus."""

    def __init__(self, bus: Bus, plant: Plant | None = None) -> None:
        self.bus = bus
        self.plant = plant
        self.now_ns = 0
        self._heap: list[tuple[int, int, _Entry]] = []
        self._entries: dict[str, _Entry] = {}
        self._order = 0
        self._in_event = False
        self._pending: list[tuple[str, _Entry]] = []

    # ------------------------------------------------------------ membership
    @property
    def ticks(self) -> dict[str, int]:
        """Ticks run so far per periodic component."""
        return {n: e.ticks for n, e in self._entries.items() if e.period_ns is not None}

    def names(self) -> tuple[str, ...]:
        """Every registered component, periodic or event driven, in registration order."""
        return tuple(self._entries)

    def add(self, component: Component, *, period_ns: int | None, offset_ns: int = 0) -> None:
        """Run ``component.tick`` every ``period_ns`` from ``now + offset_ns`` (``None``:
        register an event-driven component by name only)."""
        self.register(component.name, component, period_ns=period_ns, offset_ns=offset_ns)

    def register(
        self, name: str, component: Component | None = None, *, period_ns: int | None, offset_ns: int = 0
    ) -> None:
        """Register ``name``; with ``period_ns``, ``component`` ticks at that period."""
        if name in self._entries or any(op == "add" and e.name == name for op, e in self._pending):
            raise SchedulerError(f"component {name!r} is already registered")
        if period_ns is not None and period_ns <= 0:
            raise SchedulerError(f"{name}: period must be positive (got {period_ns} ns)")
        if offset_ns < 0:
            raise SchedulerError(f"{name}: offset must be >= 0 (got {offset_ns} ns)")
        if period_ns is not None and component is None:
            raise SchedulerError(f"{name}: a periodic component needs a tick")
        entry = _Entry(component, name, period_ns, due_ns=self.now_ns + offset_ns, order=self._order)
        self._order += 1
        if self._in_event:
            self._pending.append(("add", entry))
        else:
            self._insert(entry)

    def _insert(self, entry: _Entry) -> None:
        self._entries[entry.name] = entry
        if entry.period_ns is not None:
            entry.due_ns = max(entry.due_ns, self.now_ns)
            heapq.heappush(self._heap, (entry.due_ns, entry.order, entry))

    def _get(self, name: str) -> _Entry:
        entry = self._entries.get(name)
        if entry is None:
            raise SchedulerError(f"no component named {name!r} (known: {', '.join(self._entries)})")
        return entry

    def remove(self, name: str) -> None:
        """Stop and forget the component called ``name`` (a dead sensor, a finished task)."""
        entry = self._get(name)
        if self._in_event:
            self._pending.append(("remove", entry))
        else:
            self._drop(entry)

    def _drop(self, entry: _Entry) -> None:
        entry.alive = False
        self._entries.pop(entry.name, None)

    def pause(self, name: str) -> None:
        """Skip the component's ticks (and, for hosted nodes, its messages) until :meth:`resume`."""
        self._get(name).paused = True

    def resume(self, name: str) -> None:
        self._get(name).paused = False

    def is_active(self, name: str) -> bool:
        """Registered and not paused."""
        entry = self._entries.get(name)
        return entry is not None and entry.alive and not entry.paused

    # ------------------------------------------------------------------ time
    def _apply_pending(self) -> None:
        pending, self._pending = self._pending, []
        for op, entry in pending:
            if op == "add":
                self._insert(entry)
            else:
                self._drop(entry)

    def run_until(self, t_end_ns: int) -> None:
        """Run every event due at or before ``t_end_ns``, then advance the plant to it."""
        heap = self._heap
        while heap and heap[0][0] <= t_end_ns:
            due, _, entry = heapq.heappop(heap)
            if not entry.alive:
                continue
            if self.plant is not None:
                self.plant.advance_to(due)
            self.now_ns = due
            self.bus.now_ns = due
            if not entry.paused and entry.component is not None:
                self._in_event = True
                try:
                    entry.component.tick(due)
                finally:
                    self._in_event = False
                entry.ticks += 1
            self._apply_pending()
            if entry.alive and entry.period_ns is not None:
                entry.due_ns = due + entry.period_ns
                heapq.heappush(heap, (entry.due_ns, entry.order, entry))
        if self.plant is not None:
            self.plant.advance_to(t_end_ns)
        self.now_ns = t_end_ns
        self.bus.now_ns = t_end_ns

    def run_for(self, duration_s: float) -> None:
        self.run_until(self.now_ns + round(duration_s * 1e9))
