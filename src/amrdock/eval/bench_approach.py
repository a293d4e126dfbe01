"""``amrdock bench approach``: the thesis's table 1 with the stack in the loop.

From each of the five start poses of ``warehouse-v1`` (the thesis's approach
distances) the robot navigates itself to the dock's staging pose: the whole
stack (merger, EKF, scan matcher, costmaps, planner, follower, protective
fields, mux) runs on the simulated sensors; it starts from an ``/initialpose``
whose error is drawn from the trial's seed (0.05 m, 1 deg per axis), stands
``settle_s`` for the localizer, then gets a NavigateToPose goal in ``map``.
Ground truth scores it.

Methods: the path follower (``neo_thesis``, ``amrdock``). Conditions:

* ``static``: the scenario as it is (its standing mannequins, the walker in the
  south-east);
* ``people``: plus a person who walks back and forth across the planned path,
  at 45 % of its length, at 0.8 m/s;
* ``blocked``: plus a pallet (1.2 x 0.8 m) standing on the planned path (the
  first of 50, 40, 60, 30, 70 % of its length that leaves a way around), which
  is not in the robot's map.

Per row: ``time_s`` (goal to result), ``path_m`` (length of the first plan),
``bound_s`` (the time-optimal time along that plan under the robot's limits,
:func:`~amrdock.control.time_optimal_bound`), ``ratio``, the true final error at
the staging pose, ``collisions`` (MuJoCo contacts), ``min_clearance_m`` (true
footprint to the nearest obstacle or person), ``protective_stops``,
``planner_ms`` (every plan of the trial), ``thesis_time_s`` (the thesis's table 1
interpolated at the same path length).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from amrdock.config.scenario import Box, Mannequin, ObstacleKind, Scenario
from amrdock.control import time_optimal_bound
from amrdock.description import load_robot
from amrdock.eval.probes import ClearanceProbe, TruthTrack
from amrdock.eval.stackrun import publish_initial_pose, start_stack_run
from amrdock.eval.stats import distribution
from amrdock.geometry.se2 import SE2, wrap_angle
from amrdock.maps.grid import OccupancyGrid
from amrdock.messages import NavPath
from amrdock.navigation import GridPlanner, LayeredCostmap, PlanningError
from amrdock.navigation.corners import round_corners
from amrdock.sim.mapping import world_map
from amrdock.sim.simulator import SimOptions
from amrdock.sim.world import build_world
from amrdock.stack.action import GoalStatus
from amrdock.stack.config import StackConfig, load_stack_config
from amrdock.stack.nodes.navigation import FollowerKind, NavigateToPoseGoal

__all__ = [
    "CONDITIONS",
    "METHODS",
    "STARTS",
    "THESIS_TABLE",
    "approach_rows",
    "approach_units",
    "run_approach_trial",
    "thesis_time_s",
]

F64 = NDArray[np.float64]
STARTS = ("front_right", "front_near", "far_right", "building_center", "building_far_left")
METHODS = ("neo_thesis", "amrdock")
CONDITIONS = ("static", "people", "blocked")
# thesis table 1: path length (m) -> approach time (s)
THESIS_TABLE = ((1.0, 15.0), (3.0, 20.0), (9.0, 34.0), (12.5, 40.0), (25.0, 55.0))


def thesis_time_s(path_m: float) -> float:
    """The thesis's approach time at ``path_m``, interpolated (extrapolated linearly)."""
    d = np.array([p for p, _ in THESIS_TABLE])
    t = np.array([s for _, s in THESIS_TABLE])
    if path_m >= d[-1]:
        return float(t[-1] + (path_m - d[-1]) * (t[-1] - t[-2]) / (d[-1] - d[-2]))
    return float(np.interp(path_m, d, t))


def approach_units(trials: int) -> list[tuple[str, str, str, int]]:
    """The trials of a run: ``(start, method, condition, k)``; both methods see the same
    ``(start, condition, k)`` world and seed."""
    return [(s, m, c, k) for s in STARTS for c in CONDITIONS for k in range(trials) for m in METHODS]


def _plan(
    scenario: Scenario, grid: OccupancyGrid, start: SE2, goal: SE2, config: StackConfig | None = None
) -> F64:
    """The plan the stack of ``config`` (default ``amr-v1``) makes on ``grid``: same costmap,
    planner and corner rounding, so the person and the pallet stand on the robot's real path."""
    cfg = config or load_stack_config("amr-v1")
    robot = load_robot(scenario.robot)
    lc = LayeredCostmap(cfg.global_costmap, robot.footprint(), static_map=grid)
    cm = lc.update()
    path = GridPlanner(cfg.planner_server).create_plan(cm, start, goal)
    return round_corners(path, cm) if cfg.navigator.round_corners else path


def _at_fraction(path: F64, frac: float) -> tuple[F64, float]:
    seg = np.linalg.norm(np.diff(path[:, :2], axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    i = int(np.searchsorted(s, frac * s[-1]))
    i = min(max(i, 1), len(path) - 1)
    d = path[i, :2] - path[i - 1, :2]
    return path[i, :2], math.atan2(d[1], d[0])


def _free_extent(grid: OccupancyGrid, p: F64, direction: float, max_m: float) -> float:
    r = grid.raycast((float(p[0]), float(p[1])), np.array([direction]), max_m)[0]
    return float(min(r, max_m))


class NotApplicableError(Exception):
    """A condition that cannot be staged for this start (e.g. no room for a blocking pallet)."""


def _crossing_point(path: F64) -> tuple[F64, float]:
    """Where the person crosses: 45 % along the path, but at least 1.5 m from both ends when the
    path is long enough (else its middle)."""
    total = float(np.linalg.norm(np.diff(path[:, :2], axis=0), axis=1).sum())
    frac = min(max(0.45, 1.5 / total), 1.0 - 1.5 / total) if total > 3.0 else 0.5
    return _at_fraction(path, frac)


def _blocked(scenario: Scenario, path: F64, start: SE2, goal: SE2) -> tuple[Scenario, dict[str, Any]]:
    """A pallet (1.2 x 0.8 m, across the path) on the planned path, at the first of 50, 40, 60,
    30, 70 % of its length that leaves a way around, clear of the start and the goal (shifted
    sideways off the path by up to 0.6 m where the path is too short for that)."""
    w = scenario.world
    robot = load_robot(scenario.robot)
    for lateral in (0.0, 0.3, 0.6):
        for frac in (0.5, 0.4, 0.6, 0.3, 0.7):
            p, heading = _at_fraction(path, frac)
            c = p + lateral * np.array([-math.sin(heading), math.cos(heading)])
            if min(math.hypot(c[0] - q.x, c[1] - q.y) for q in (start, goal)) < 1.4:
                continue
            pallet = Box(
                name="blocking_pallet",
                center=(float(c[0]), float(c[1])),
                size=(1.2, 0.8, 1.1),
                yaw_deg=math.degrees(heading) + 90.0,  # across the path
                kind=ObstacleKind.PALLET,
            )
            sc = replace(scenario, world=replace(w, boxes=(*w.boxes, pallet)))
            truth = world_map(build_world(sc, robot), sc.world.size)
            try:
                _plan(sc, truth, start, goal)
            except PlanningError:
                continue
            return sc, {"pallet": [float(c[0]), float(c[1])], "fraction": frac, "lateral_m": lateral}
    raise NotApplicableError("the path is too short for a pallet between start and goal with a way around it")


def condition_scenario(
    scenario: Scenario, grid: OccupancyGrid, start: SE2, goal: SE2, condition: str
) -> tuple[Scenario, dict[str, Any]]:
    """The scenario of a condition (the robot's map stays ``grid``) and what was added."""
    if condition == "static":
        return scenario, {}
    path = _plan(scenario, grid, start, goal)
    w = scenario.world
    if condition == "people":
        p, heading = _crossing_point(path)
        n = heading + math.pi / 2
        a = _free_extent(grid, p, n, 3.0) - 0.4
        b = _free_extent(grid, p, n + math.pi, 3.0) - 0.4
        ends = (
            (p[0] + a * math.cos(n), p[1] + a * math.sin(n)),
            (p[0] - b * math.cos(n), p[1] - b * math.sin(n)),
        )
        crosser = Mannequin(name="crosser", center=ends[0], waypoints=(ends[1],), speed_mps=0.8)
        return replace(scenario, world=replace(w, mannequins=(*w.mannequins, crosser))), {
            "crosser": [list(ends[0]), list(ends[1])]
        }
    if condition == "blocked":
        return _blocked(scenario, path, start, goal)
    raise ValueError(f"unknown condition {condition!r} (known: {', '.join(CONDITIONS)})")


def approach_config(method: str, params: str | None) -> StackConfig:
    """The stack of a method: the parameter file's (default: ``amr-v1``) with the follower set
    and no camera work (the approach does not need the dock)."""
    cfg = load_stack_config(params or "amr-v1")
    ctl = replace(cfg.controller_server, follower=FollowerKind(method))
    return replace(cfg, controller_server=ctl, stack=replace(cfg.stack, perception=False))


def run_approach_trial(
    scenario: Scenario,
    grid: OccupancyGrid,
    *,
    start: str,
    method: str,
    condition: str,
    seed: int,
    params: str | None = None,
    settle_s: float = 1.0,
    timeout_s: float = 150.0,
    progress: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """One approach; returns its measurements (JSON-ready)."""
    start_pose = scenario.start_pose(start)
    dock = scenario.dock()
    goal = scenario.staging_in_map(dock.id)
    try:
        sc, added = condition_scenario(scenario, grid, start_pose, goal, condition)
    except NotApplicableError as exc:
        return {"start": start, "method": method, "condition": condition, "skipped": str(exc)}
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(7,)))
    exy = rng.normal(0.0, 0.05, 2)
    err = SE2(float(exy[0]), float(exy[1]), math.radians(float(rng.normal(0.0, 1.0))))
    run = start_stack_run(
        sc,
        approach_config(method, params),
        seed=seed,
        options=SimOptions(camera=False, start_pose=start_pose),
        grid=grid,
        timer=time.perf_counter,
    )
    try:
        session, stack = run.session, run.stack
        bus, sched = session.bus, session.scheduler
        truth = TruthTrack(bus)
        clearance = ClearanceProbe(session.sim, truth, session.sim.robot.footprint())
        sched.add(clearance, period_ns=100_000_000, offset_ns=50_000_000)
        plans: list[NavPath] = []

        def keep_plan(msg: object) -> None:
            if isinstance(msg, NavPath):
                plans.append(msg)

        bus.subscribe(stack.topic("/plan"), keep_plan)
        publish_initial_pose(bus, stack, start_pose * err, std_xy_m=0.1, std_yaw_rad=math.radians(3.0))
        sched.run_for(settle_s)
        t_goal = sched.now_ns
        handle = stack.navigation.send_goal(NavigateToPoseGoal(goal), t_goal)
        while not handle.done and (sched.now_ns - t_goal) * 1e-9 < timeout_s:
            sched.run_for(0.1)
        t_end = handle.ended_ns if handle.ended_ns is not None else sched.now_ns
        sched.run_for(0.3)  # the base settles; the final pose is measured stopped
        final = truth.latest or start_pose
        res = handle.result
        first = plans[0] if plans else None
        path = np.array([[p.pose.position.x, p.pose.position.y, 0.0] for p in first.poses]) if first else None
        limits = session.sim.robot.limits
        bound = time_optimal_bound(path, limits) if path is not None and len(path) > 1 else math.nan
        path_m = (
            float(np.linalg.norm(np.diff(path[:, :2], axis=0), axis=1).sum()) if path is not None else 0.0
        )
        success = handle.status is GoalStatus.SUCCEEDED
        elapsed = (t_end - t_goal) * 1e-9
        out = {
            "start": start,
            "method": method,
            "condition": condition,
            "success": success,
            "error_code": int(res.error_code) if res is not None else -1,
            "error_msg": res.error_msg if res is not None else "timeout",
            "time_s": elapsed,
            "path_m": path_m,
            "bound_s": bound,
            "ratio": elapsed / bound if bound > 0 else math.nan,
            "final_pos_err_cm": 100.0 * math.hypot(final.x - goal.x, final.y - goal.y),
            "final_yaw_err_deg": abs(math.degrees(wrap_angle(final.yaw - goal.yaw))),
            "collisions": session.sim.collisions,
            "min_clearance_m": clearance.min_m,
            "protective_stops": stack.safety.stops if stack.safety is not None else 0,
            "planner_ms": list(res.planner_ms) if res is not None else [],
            "replans": res.replans if res is not None else 0,
            "recoveries": res.recoveries if res is not None else 0,
            "thesis_time_s": thesis_time_s(path_m),
            "initial_error": [err.x, err.y, err.yaw],
            "added": added,
        }
        if progress is not None:
            progress(
                f"{start} {method} {condition}: {'ok' if success else 'FAILED ' + str(out['error_msg'])} "
                f"{elapsed:.1f} s (bound {bound:.1f}), err {out['final_pos_err_cm']:.2f} cm "
                f"{out['final_yaw_err_deg']:.2f} deg"
            )
        return out
    finally:
        run.close()


def approach_rows(results: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """One row per ``start`` x ``method`` x ``condition`` (contract keys)."""
    groups: dict[tuple[str, str, str], list[Mapping[str, Any]]] = {}
    skipped: dict[tuple[str, str, str], str] = {}
    for r in results:
        key = (r["start"], r["method"], r["condition"])
        if "skipped" in r:
            skipped[key] = str(r["skipped"])
            continue
        groups.setdefault(key, []).append(r)
    rows: list[dict[str, Any]] = [
        {"start": s, "method": m, "condition": c, "trials": 0, "skipped": why}
        for (s, m, c), why in skipped.items()
        if (s, m, c) not in groups
    ]
    for (start, method, condition), rs in groups.items():
        row: dict[str, Any] = {"start": start, "method": method, "condition": condition, "trials": len(rs)}
        row["success_rate"] = sum(bool(r["success"]) for r in rs) / len(rs)
        for field_name in (
            "path_m",
            "time_s",
            "bound_s",
            "ratio",
            "final_pos_err_cm",
            "final_yaw_err_deg",
            "thesis_time_s",
        ):
            row[field_name] = distribution([float(r[field_name]) for r in rs])
        row["collisions"] = int(sum(int(r["collisions"]) for r in rs))
        row["min_clearance_m"] = float(min(float(r["min_clearance_m"]) for r in rs))
        row["protective_stops"] = int(sum(int(r["protective_stops"]) for r in rs))
        row["planner_ms"] = distribution([float(v) for r in rs for v in r["planner_ms"]])
        row["replans"] = int(sum(int(r["replans"]) for r in rs))
        row["codes"] = _codes(rs)
        rows.append(row)
    return rows


def _codes(rs: Sequence[Mapping[str, Any]]) -> dict[str, int]:
    out: dict[str, int] = {}
    for r in rs:
        out[str(r["error_code"])] = out.get(str(r["error_code"]), 0) + 1
    return out
