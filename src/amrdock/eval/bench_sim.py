"""``amrdock bench sim``: real-time factor and the cost of physics, lidars and rendering."""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any

from amrdock.config.scenario import Scenario
from amrdock.eval.stats import distribution
from amrdock.sim.driver import RouteDriver
from amrdock.sim.session import make_session
from amrdock.sim.simulator import SimOptions

__all__ = ["run_sim_bench", "run_sim_trial", "sim_rows", "sim_units"]

CONDITIONS = (("no_camera", False), ("camera", True))


def _route(sc: Scenario) -> list[tuple[float, float]]:
    if sc.routes:
        return list(next(iter(sc.routes.values())))
    s = sc.staging_in_map()
    return [(s.x, s.y)]


def sim_units(trials: int) -> list[tuple[str, int]]:
    """The trials of a run, in order: ``(condition, k)`` for every condition, ``k < trials``."""
    return [(condition, k) for condition, _ in CONDITIONS for k in range(trials)]


def run_sim_trial(
    scenario: Scenario, condition: str, *, seed: int, duration_s: float = 20.0
) -> dict[str, Any]:
    """One run of ``condition`` (a scripted route for ``duration_s`` of sim time, stack idle);
    returns ``{"rtf", "render_ms", "lidar_ms", "physics_step_us"}`` (JSON-ready)."""
    camera = dict(CONDITIONS)[condition]
    session = make_session(scenario, seed=seed, options=SimOptions(camera=camera))
    try:
        driver = RouteDriver(session.sim, session.bus, _route(scenario))
        session.scheduler.add(driver, period_ns=driver.period_ns)
        session.scheduler.run_for(0.2)  # warm-up: first render allocates the context
        t0 = time.perf_counter()
        session.scheduler.run_for(duration_s)
        wall = time.perf_counter() - t0
    finally:
        session.close()
    tm = session.sim.timing
    return {
        "rtf": duration_s / wall,
        "render_ms": [1e3 * t for t in tm.render_s[1:]],
        "lidar_ms": [1e3 * t for lidar in session.lidars for t in lidar.scan_wall_s],
        "physics_step_us": 1e6 * tm.physics_s / max(1, tm.physics_steps),
    }


def sim_rows(
    units: Sequence[tuple[str, int]],
    results: Sequence[Mapping[str, Any]],
    *,
    trials: int,
    duration_s: float = 20.0,
) -> list[dict[str, Any]]:
    """One row per condition from the :func:`run_sim_trial` results of ``units``."""
    rows: list[dict[str, Any]] = []
    for condition, camera in CONDITIONS:
        mine = [r for (c, _), r in zip(units, results, strict=True) if c == condition]
        row: dict[str, Any] = {
            "condition": condition,
            "trials": trials,
            "sim_s_per_trial": duration_s,
            "rtf": distribution(float(r["rtf"]) for r in mine),
            "lidar_ms": distribution(t for r in mine for t in r["lidar_ms"]),
            "physics_step_us": distribution(float(r["physics_step_us"]) for r in mine),
        }
        if camera:
            row["render_ms"] = distribution(t for r in mine for t in r["render_ms"])
        rows.append(row)
    return rows


def run_sim_bench(
    scenario: Scenario,
    *,
    trials: int = 3,
    seed: int = 0,
    duration_s: float = 20.0,
    progress: Callable[[str], None] | None = None,
) -> list[dict[str, Any]]:
    """One row per condition; each trial drives a scripted route for ``duration_s``
    of sim time with only the simulator and its sensors running (stack idle).
    Trial ``(condition, k)`` is :func:`run_sim_trial` with seed ``seed + k``."""
    units = sim_units(trials)
    results: list[dict[str, Any]] = []
    for condition, k in units:
        results.append(run_sim_trial(scenario, condition, seed=seed + k, duration_s=duration_s))
        if progress is not None:
            progress(f"{condition} trial {k + 1}/{trials}: rtf {results[-1]['rtf']:.1f}")
    return sim_rows(units, results, trials=trials, duration_s=duration_s)
