"""Deterministic scheduler in simulated time.

Components run at fixed periods (integer nanoseconds). Events due at the same
time run in registration order; before each event the plant (the simulator)
is advanced to the event time. No wall clock is read anywhere.
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass, field
from typing import Protocol

from amrdock.runtime.bus import Bus

__all__ = ["Component", "Plant", "Scheduler", "hz_to_period_ns"]


class Component(Protocol):
    """Something that runs periodically in sim time."""

    name: str

    def tick(self, now_ns: int) -> None: ...


class Plant(Protocol):
    """A continuous-time process the scheduler advances between events."""

    def advance_to(self, t_ns: int) -> None: ...


def hz_to_period_ns(rate_hz: float) -> int:
    return round(1e9 / rate_hz)


@dataclass(order=True)
class _Entry:
    due_ns: int
    order: int
    period_ns: int = field(compare=False)
    component: Component = field(compare=False)


class Scheduler:
    """Runs components at their rates against one plant and one bus."""

    def __init__(self, bus: Bus, plant: Plant | None = None) -> None:
        self.bus = bus
        self.plant = plant
        self.now_ns = 0
        self._heap: list[_Entry] = []
        self._order = 0
        self.ticks: dict[str, int] = {}

    def add(self, component: Component, *, period_ns: int, offset_ns: int = 0) -> None:
        """Run ``component.tick`` every ``period_ns`` starting at ``now + offset_ns``."""
        if period_ns <= 0:
            raise ValueError(f"{component.name}: period must be positive")
        heapq.heappush(self._heap, _Entry(self.now_ns + offset_ns, self._order, period_ns, component))
        self._order += 1
        self.ticks.setdefault(component.name, 0)

    def remove(self, name: str) -> None:
        """Stop running the component called ``name`` (a dead sensor, for fault tests)."""
        kept = [e for e in self._heap if e.component.name != name]
        if len(kept) == len(self._heap):
            raise ValueError(f"no component named {name!r}")
        self._heap = kept
        heapq.heapify(self._heap)

    def run_until(self, t_end_ns: int) -> None:
        """Run every event due at or before ``t_end_ns``, then advance the plant to it."""
        heap = self._heap
        while heap and heap[0].due_ns <= t_end_ns:
            entry = heapq.heappop(heap)
            if self.plant is not None:
                self.plant.advance_to(entry.due_ns)
            self.now_ns = entry.due_ns
            self.bus.now_ns = entry.due_ns
            entry.component.tick(entry.due_ns)
            self.ticks[entry.component.name] += 1
            entry.due_ns += entry.period_ns
            heapq.heappush(heap, entry)
        if self.plant is not None:
            self.plant.advance_to(t_end_ns)
        self.now_ns = t_end_ns
        self.bus.now_ns = t_end_ns

    def run_for(self, duration_s: float) -> None:
        self.run_until(self.now_ns + round(duration_s * 1e9))
