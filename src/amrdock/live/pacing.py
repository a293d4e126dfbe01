"""Pacing a sim-time run to the wall clock, so that a person can watch it live."""

from __future__ import annotations

import time
from collections.abc import Callable

__all__ = ["RealTimePacer"]


class RealTimePacer:
    """A scheduler component that sleeps so that sim time advances at ``rate`` x the wall clock.

    Registered with a period (``period_ns`` of sim time, e.g. 20 ms), each tick waits until
    ``wall0 + (now - sim0) / rate``. When the simulation is slower than that by more than
    ``max_lag_s`` it re-anchors instead of bursting to catch up. ``on_tick(now_ns)`` is called
    after every wait (the live server's :meth:`~amrdock.live.server.LiveServer.service`).
    The only wall-clock reader in a run; the run's results do not depend on it.
    """

    def __init__(
        self,
        *,
        rate: float = 1.0,
        period_ns: int = 20_000_000,
        max_lag_s: float = 0.25,
        on_tick: Callable[[int], None] | None = None,
        clock: Callable[[], float] = time.monotonic,
        sleep: Callable[[float], None] = time.sleep,
        name: str = "live_pacer",
    ) -> None:
        if not rate > 0.0:
            raise ValueError(f"rate: must be > 0 (got {rate})")
        if period_ns <= 0:
            raise ValueError(f"period_ns: must be > 0 (got {period_ns})")
        self.name = name
        self.rate = rate
        self.period_ns = period_ns
        self.max_lag_s = max_lag_s
        self._on_tick = on_tick
        self._clock, self._sleep = clock, sleep
        self._anchor: tuple[float, int] | None = None  # (wall s, sim ns)
        self.slept_s = 0.0
        self.reanchors = 0

    def tick(self, now_ns: int) -> None:
        wall = self._clock()
        if self._anchor is None:
            self._anchor = (wall, now_ns)
        wall0, sim0 = self._anchor
        target = wall0 + (now_ns - sim0) * 1e-9 / self.rate
        dt = target - wall
        if dt > 0.0:
            self._sleep(dt)
            self.slept_s += dt
        elif -dt > self.max_lag_s:  # slower than real time: run on from here
            self._anchor = (wall, now_ns)
            self.reanchors += 1
        if self._on_tick is not None:
            self._on_tick(now_ns)
