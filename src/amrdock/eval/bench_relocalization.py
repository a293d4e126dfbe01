"""``amrdock bench relocalization``: does the stack notice when it is lost, and recover?

One trial: the whole stack (EKF, merger, localizer, localization monitor, mux;
perception and protective fields off) on a simulated robot that a scripted
follower on ground truth drives along a route of ``warehouse-v1`` through the
mux's teleop input (so the monitor's stop overrides it). After ``settle_s`` the
bench injects a pose error with a privileged sim action: the robot is teleported
(the odometry does not see it) either by ``(error_m, error_deg)`` in a random
direction with a random yaw sign (an error of that size in the localizer's
belief), or, for ``kidnap``, 4 to 8 m further along the route. The trial then
runs ``horizon_s`` more and scores, every ``sample_s``, the monitor's state
against the true error of the stack's ``map -> base_footprint``:

* ``detect_s``: from the injection to the monitor's first non-OK report
  (``lost_s``: to its first LOST);
* ``recovered``: at the end the monitor says OK and the true error is below
  ``recovered_m`` / ``recovered_deg``; ``recover_s``: from the injection to the
  start of that final OK stretch;
* ``unnoticed_lost_s``: sample time the monitor reported OK while the true
  error was more than 0.3 m (from the first OK on; 0.1 s resolution).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import replace
from typing import Any

import numpy as np

from amrdock.config.scenario import Scenario
from amrdock.eval.stackrun import publish_initial_pose, start_stack_run
from amrdock.geometry.se2 import SE2, wrap_angle
from amrdock.localization.health import AgreementField, HealthLevel
from amrdock.sim.driver import RouteDriver
from amrdock.sim.simulator import SimOptions
from amrdock.stack.config import LocalizerKind, StackConfig, load_stack_config
from amrdock.stack.nodes.localizer import LocalizerInput
from amrdock.stack.tf import TfError

__all__ = [
    "CONDITIONS",
    "ROUTES",
    "VARIANTS",
    "relocalization_rows",
    "relocalization_summary",
    "relocalization_units",
    "run_relocalization_trial",
]

# condition -> (error_m, error_deg); None: a kidnapping along the route
CONDITIONS: dict[str, tuple[float, float] | None] = {
    "err_0.1m_3deg": (0.1, 3.0),
    "err_0.3m_10deg": (0.3, 10.0),
    "err_0.6m_20deg": (0.6, 20.0),
    "err_1.0m_30deg": (1.0, 30.0),
    "kidnap": None,
}
VARIANTS = ("scan_matcher", "amcl")
ROUTES = ("aisle", "wall", "building")
UNNOTICED_M = 0.3  # the contract's "lost" distance


def relocalization_units(trials: int) -> list[tuple[str, str, int]]:
    """``(condition, variant, k)`` for every trial of a run: ``trials`` per cell."""
    return [(c, v, k) for c in CONDITIONS for v in VARIANTS for k in range(trials)]


def variant_stack_config(base: StackConfig, variant: str) -> StackConfig:
    """The stack of a variant: its localizer on the merged cloud; perception and the
    protective fields off (the follower drives on ground truth)."""
    cfg = base.with_localizer(LocalizerKind(variant))
    cfg = replace(cfg, localizer=replace(cfg.localizer, input=LocalizerInput.CLOUD))
    return replace(
        cfg,
        stack=replace(cfg.stack, perception=False, docking=False),
        safety=replace(cfg.safety, enabled=False),
        localization_monitor=replace(cfg.localization_monitor, enabled=True),
    )


def _polyline_point(pts: np.ndarray, s: float) -> tuple[int, np.ndarray, float]:
    """``(leg, point, heading)`` at arc length ``s`` (m) along ``pts`` ``(N, 2)``."""
    seg = np.diff(pts, axis=0)
    lengths = np.hypot(seg[:, 0], seg[:, 1])
    s = min(max(s, 0.0), float(lengths.sum()) - 1e-6)
    cum = np.concatenate([[0.0], np.cumsum(lengths)])
    leg = int(np.searchsorted(cum, s, side="right") - 1)
    leg = min(leg, len(lengths) - 1)
    u = seg[leg] / lengths[leg]
    return leg, pts[leg] + u * (s - cum[leg]), math.atan2(u[1], u[0])


def _arc_position(pts: np.ndarray, xy: np.ndarray) -> float:
    """Arc length (m) of the point of ``pts`` ``(N, 2)`` nearest to ``xy``."""
    seg = np.diff(pts, axis=0)
    lengths = np.hypot(seg[:, 0], seg[:, 1])
    cum = np.concatenate([[0.0], np.cumsum(lengths)])
    best, best_d = 0.0, math.inf
    for i in range(len(seg)):
        t = float(np.clip((xy - pts[i]) @ seg[i] / lengths[i] ** 2, 0.0, 1.0))
        d = float(np.hypot(*(pts[i] + t * seg[i] - xy)))
        if d < best_d:
            best, best_d = cum[i] + t * lengths[i], d
    return best


def run_relocalization_trial(
    scenario: Scenario,
    *,
    condition: str,
    variant: str,
    seed: int,
    params: str | None = None,
    settle_s: float = 5.0,
    horizon_s: float = 18.0,
    sample_s: float = 0.1,
    speed_mps: float = 0.6,
    recovered_m: float = 0.1,
    recovered_deg: float = 3.0,
) -> dict[str, Any]:
    """One trial (module docstring); JSON-ready result. ``seed`` decides the route, the
    injection's direction and the simulation's noise."""
    rng = np.random.default_rng(seed)
    route_name = ROUTES[seed % len(ROUTES)]
    pts = np.asarray(scenario.routes[route_name], dtype=np.float64)
    start = SE2(float(pts[0, 0]), float(pts[0, 1]), math.atan2(pts[1, 1] - pts[0, 1], pts[1, 0] - pts[0, 0]))
    cfg = variant_stack_config(load_stack_config(params or "amr-v1"), variant)
    run = start_stack_run(scenario, cfg, seed=seed, options=SimOptions(camera=False, start_pose=start))
    try:
        bus, sched, sim = run.session.bus, run.session.scheduler, run.session.sim
        stack = run.stack
        monitor = stack.monitor
        assert monitor is not None
        clearance = AgreementField(run.grid)
        publish_initial_pose(bus, stack, start, std_xy_m=0.05, std_yaw_rad=math.radians(2.0))
        driver = RouteDriver(
            sim, bus, [tuple(p) for p in pts[1:]], speed_mps=speed_mps, topic="/cmd_vel/teleop"
        )
        sched.add(driver, period_ns=driver.period_ns)
        samples: list[tuple[float, int, float, float]] = []  # t, state, true error m, deg

        def sample() -> None:
            t = sched.now_ns * 1e-9
            truth = sim.true_pose()
            try:
                est = stack.tf.lookup_se2("map", "base_footprint", sched.now_ns, tolerance_ns=round(0.2e9))
                err_m = math.hypot(est.x - truth.x, est.y - truth.y)
                err_deg = abs(math.degrees(wrap_angle(est.yaw - truth.yaw)))
            except TfError:
                err_m = err_deg = math.inf
            samples.append((t, int(monitor.state), err_m, err_deg))

        while sched.now_ns * 1e-9 < settle_s - 1e-9:
            sched.run_for(sample_s)
            sample()
        truth = sim.true_pose()
        spec = CONDITIONS[condition]
        if spec is None:
            s0 = _arc_position(pts, np.array([truth.x, truth.y]))
            leg, xy, heading = _polyline_point(pts, s0 + float(rng.uniform(4.0, 8.0)))
            target = SE2(float(xy[0]), float(xy[1]), heading)
            driver.leg = leg  # the follower goes on from the new place (a privileged bench action)
        else:
            err_m, err_deg = spec
            sign = 1.0 if rng.random() < 0.5 else -1.0
            best: tuple[float, SE2] | None = None
            for _ in range(40):  # a direction that keeps the robot clear of the map's surfaces
                a = float(rng.uniform(-math.pi, math.pi))
                cand = SE2(truth.x + err_m * math.cos(a), truth.y + err_m * math.sin(a), truth.yaw)
                room = float(clearance.distances(np.array([[cand.x, cand.y]]))[0])
                if best is None or room > best[0]:
                    best = (room, cand)
                if room >= 0.6:
                    break
            assert best is not None
            c = best[1]
            target = SE2(c.x, c.y, wrap_angle(c.yaw + sign * math.radians(err_deg)))
        t_inject = sched.now_ns * 1e-9
        state_before = HealthLevel(monitor.state).name
        sim.set_pose(target)
        t_end = t_inject + horizon_s
        while sched.now_ns * 1e-9 < t_end - 1e-9:
            sched.run_for(sample_s)
            sample()
        return _score(
            samples,
            t_inject=t_inject,
            condition=condition,
            variant=variant,
            seed=seed,
            route=route_name,
            state_before=state_before,
            relocalizations=list(stack.localizer.relocalizations),
            recovered_m=recovered_m,
            recovered_deg=recovered_deg,
        )
    finally:
        run.close()


def _score(
    samples: Sequence[tuple[float, int, float, float]],
    *,
    t_inject: float,
    condition: str,
    variant: str,
    seed: int,
    route: str,
    state_before: str,
    relocalizations: list[str],
    recovered_m: float,
    recovered_deg: float,
) -> dict[str, Any]:
    a = np.asarray(samples, dtype=np.float64).reshape(-1, 4)
    t, st, em, ed = a[:, 0], a[:, 1].astype(int), a[:, 2], a[:, 3]
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 0.0
    after = t > t_inject
    not_ok = np.flatnonzero(after & (st != int(HealthLevel.OK)))
    lost = np.flatnonzero(after & (st == int(HealthLevel.LOST)))
    detect_s = float(t[not_ok[0]] - t_inject) if not_ok.size else None
    lost_s = float(t[lost[0]] - t_inject) if lost.size else None
    first_ok = np.flatnonzero(st == int(HealthLevel.OK))
    scored = np.zeros(len(t), dtype=bool)
    if first_ok.size:
        scored[first_ok[0] :] = True
    unnoticed = scored & (st == int(HealthLevel.OK)) & (em > UNNOTICED_M)
    # the longest run of unnoticed samples (s)
    longest = run = 0
    for u in unnoticed:
        run = run + 1 if u else 0
        longest = max(longest, run)
    recovered = bool(st[-1] == int(HealthLevel.OK) and em[-1] < recovered_m and ed[-1] < recovered_deg)
    recover_s = None
    if recovered:
        bad = np.flatnonzero(after & (st != int(HealthLevel.OK)))
        last_bad = int(bad[-1]) if bad.size else None
        recover_s = float(t[last_bad + 1] - t_inject) if last_bad is not None else 0.0
    peak = float(em[after].max()) if after.any() else math.nan
    return {
        "condition": condition,
        "variant": variant,
        "seed": seed,
        "route": route,
        "state_before": state_before,
        "detect_s": detect_s,
        "lost_s": lost_s,
        "recovered": recovered,
        "recover_s": recover_s,
        "unnoticed_lost_s": float(unnoticed.sum() * dt),
        "unnoticed_longest_s": float(longest * dt),
        "final_err_m": float(em[-1]),
        "final_err_deg": float(ed[-1]),
        "peak_err_m": peak,
        "relocalizations": relocalizations,
    }


def _median(values: Sequence[float | None]) -> float | None:
    v = [x for x in values if x is not None]
    return float(np.median(v)) if v else None


def relocalization_rows(results: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """One row per (condition, variant): the contract's keys, plus ``detected_rate``,
    ``lost_s``, ``unnoticed_longest_s`` and ``state_before_ok_rate``. ``detect_s`` and
    ``recover_s`` are medians over the trials that detected / recovered;
    ``unnoticed_lost_s`` is the worst trial's."""
    rows: list[dict[str, Any]] = []
    for c in CONDITIONS:
        for v in VARIANTS:
            rs = [r for r in results if r["condition"] == c and r["variant"] == v]
            if not rs:
                continue
            n = len(rs)
            rows.append(
                {
                    "condition": c,
                    "variant": v,
                    "trials": n,
                    "recovered_rate": sum(r["recovered"] for r in rs) / n,
                    "detect_s": _median([r["detect_s"] for r in rs]),
                    "recover_s": _median([r["recover_s"] for r in rs]),
                    "unnoticed_lost_s": max(r["unnoticed_lost_s"] for r in rs),
                    "unnoticed_longest_s": max(r["unnoticed_longest_s"] for r in rs),
                    "detected_rate": sum(r["detect_s"] is not None for r in rs) / n,
                    "lost_s": _median([r["lost_s"] for r in rs]),
                    "state_before_ok_rate": sum(r["state_before"] == "OK" for r in rs) / n,
                }
            )
    return rows


def relocalization_summary(rows: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """The contract's summary: lowest ``recovered_rate`` and longest ``unnoticed_lost_s``."""
    if not rows:
        return {}
    return {
        "min_recovered_rate": min(r["recovered_rate"] for r in rows),
        "max_unnoticed_lost_s": max(r["unnoticed_lost_s"] for r in rows),
    }
