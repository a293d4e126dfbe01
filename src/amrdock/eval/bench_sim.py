"""``amrdock bench sim``: real-time factor and the cost of physics, lidars and rendering."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

from amrdock.config.scenario import Scenario
from amrdock.eval.stats import distribution
from amrdock.sim.driver import RouteDriver
from amrdock.sim.session import make_session
from amrdock.sim.simulator import SimOptions

__all__ = ["run_sim_bench"]

CONDITIONS = (("no_camera", False), ("camera", True))


def _route(sc: Scenario) -> list[tuple[float, float]]:
    if sc.routes:
        return list(next(iter(sc.routes.values())))
    s = sc.staging_in_map()
    return [(s.x, s.y)]


def run_sim_bench(
    scenario: Scenario,
    *,
    trials: int = 3,
    seed: int = 0,
    duration_s: float = 20.0,
    progress: Callable[[str], None] | None = None,
) -> list[dict[str, Any]]:
    """One row per condition; each trial drives a scripted route for ``duration_s``
    of sim time with only the simulator and its sensors running (stack idle)."""
    rows: list[dict[str, Any]] = []
    for condition, camera in CONDITIONS:
        rtf: list[float] = []
        render_ms: list[float] = []
        lidar_ms: list[float] = []
        step_us: list[float] = []
        for k in range(trials):
            session = make_session(scenario, seed=seed + k, options=SimOptions(camera=camera))
            try:
                driver = RouteDriver(session.sim, session.bus, _route(scenario))
                session.scheduler.add(driver, period_ns=driver.period_ns)
                session.scheduler.run_for(0.2)  # warm-up: first render allocates the context
                t0 = time.perf_counter()
                session.scheduler.run_for(duration_s)
                wall = time.perf_counter() - t0
            finally:
                session.close()
            rtf.append(duration_s / wall)
            tm = session.sim.timing
            render_ms.extend(1e3 * t for t in tm.render_s[1:])
            for lidar in session.lidars:
                lidar_ms.extend(1e3 * t for t in lidar.scan_wall_s)
            step_us.append(1e6 * tm.physics_s / max(1, tm.physics_steps))
            if progress is not None:
                progress(f"{condition} trial {k + 1}/{trials}: rtf {rtf[-1]:.1f}")
        row: dict[str, Any] = {
            "condition": condition,
            "trials": trials,
            "sim_s_per_trial": duration_s,
            "rtf": distribution(rtf),
            "lidar_ms": distribution(lidar_ms),
            "physics_step_us": distribution(step_us),
        }
        if camera:
            row["render_ms"] = distribution(render_ms)
        rows.append(row)
    return rows
