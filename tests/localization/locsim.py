"""Test helper: drive a scenario route in the real MuJoCo sim with localizers attached."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence

from amrdock.config.scenario import Scenario
from amrdock.eval.bench_localization import LocalizationHarness, lidar_plane_map
from amrdock.geometry.se2 import SE2
from amrdock.localization import EkfParams, Localizer
from amrdock.maps.grid import OccupancyGrid
from amrdock.sim.driver import RouteDriver
from amrdock.sim.session import make_session
from amrdock.sim.simulator import SimOptions


def route_start(points: Sequence[Sequence[float]]) -> SE2:
    (x0, y0), (x1, y1) = points[0], points[1]
    return SE2(float(x0), float(y0), math.atan2(y1 - y0, x1 - x0))


def scenario_map(scenario: Scenario, seed: int = 0) -> OccupancyGrid:
    session = make_session(scenario, seed=seed, options=SimOptions(camera=False))
    try:
        return lidar_plane_map(session.sim)
    finally:
        session.close()


def run(
    scenario: Scenario,
    waypoints: Sequence[Sequence[float]],
    localizers: Mapping[str, Localizer],
    *,
    start: SE2,
    seed: int = 0,
    speed_mps: float = 0.8,
    max_time_s: float = 60.0,
    warmup_s: float = 0.0,
    on_tick: Callable[[LocalizationHarness, float], None] | None = None,
) -> LocalizationHarness:
    """Drive ``waypoints`` from ``start`` with the scripted follower; every localizer gets the
    merged cloud (``B``/``D`` style) or scan per its harness source key (name prefix)."""
    session = make_session(scenario, seed=seed, options=SimOptions(camera=False, start_pose=start))
    try:
        h = LocalizationHarness(
            session.sim, session.bus, localizers, ekf_params=EkfParams(), score_from_s=warmup_s
        )
        session.scheduler.add(h, period_ns=h.period_ns, offset_ns=h.period_ns)
        driver = RouteDriver(session.sim, session.bus, [tuple(p) for p in waypoints], speed_mps=speed_mps)
        session.scheduler.add(driver, period_ns=driver.period_ns)
        while not driver.done and session.scheduler.now_ns * 1e-9 < max_time_s:
            session.scheduler.run_for(0.2)
            if on_tick is not None:
                on_tick(h, session.scheduler.now_ns * 1e-9)
        return h
    finally:
        session.close()
