"""Test helper: drive a scenario route in the real MuJoCo sim with whole stacks attached."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence

import numpy as np

from amrdock.config.scenario import Scenario
from amrdock.eval.bench_localization import lidar_plane_map
from amrdock.eval.localization_run import LocalizationResult, run_localization, variant_config
from amrdock.eval.stackrun import StackRun
from amrdock.geometry.se2 import SE2
from amrdock.localization import AmclParams, NeoLocalizationParams
from amrdock.maps.grid import OccupancyGrid
from amrdock.sim.session import make_session
from amrdock.sim.simulator import SimOptions
from amrdock.stack.config import StackConfig


def route_start(points: Sequence[Sequence[float]]) -> SE2:
    (x0, y0), (x1, y1) = points[0], points[1]
    return SE2(float(x0), float(y0), math.atan2(y1 - y0, x1 - x0))


def scenario_map(scenario: Scenario, seed: int = 0) -> OccupancyGrid:
    session = make_session(scenario, seed=seed, options=SimOptions(camera=False))
    try:
        return lidar_plane_map(session.sim)
    finally:
        session.close()


def config(
    variant: str, *, amcl: AmclParams | None = None, neo: NeoLocalizationParams | None = None
) -> StackConfig:
    """The benchmark variant's stack configuration on the given localizer parameters."""
    base = StackConfig(amcl=amcl or AmclParams(), neo_localization2_node=neo or NeoLocalizationParams())
    return variant_config(variant, base)


def run(
    scenario: Scenario,
    waypoints: Sequence[Sequence[float]],
    configs: Mapping[str, StackConfig],
    *,
    start: SE2,
    grid: OccupancyGrid,
    seed: int = 0,
    rng_seed: int = 0,
    initial_pose: SE2 | None = None,
    init_std_m: float = 0.1,
    init_std_deg: float = 3.0,
    speed_mps: float = 0.8,
    max_time_s: float = 60.0,
    warmup_s: float = 0.0,
    prepare: Callable[[StackRun], None] | None = None,
    on_tick: Callable[[LocalizationResult, float], None] | None = None,
) -> LocalizationResult:
    """Drive ``waypoints`` from ``start`` with the scripted follower; every stack is scored.
    Each stack's localizer draws from ``default_rng(rng_seed)``."""
    return run_localization(
        scenario,
        configs,
        start=start,
        waypoints=[(float(p[0]), float(p[1])) for p in waypoints],
        seed=seed,
        grid=grid,
        rngs={name: np.random.default_rng(rng_seed) for name in configs},
        initial_pose=initial_pose,
        init_std_m=init_std_m,
        init_std_deg=init_std_deg,
        speed_mps=speed_mps,
        warmup_s=warmup_s,
        max_time_s=max_time_s,
        prepare=prepare,
        on_tick=on_tick,
    )
