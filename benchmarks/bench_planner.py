"""Global planner timing on the warehouse costmap: amrdock A* vs skimage MCP_Geometric vs pyastar2d.

Usage::

    .venv/bin/python benchmarks/bench_planner.py [--queries 50] [--synthetic]

Builds the warehouse-v1 map at 5 cm (``amrdock.sim.mapping.world_map``; or a
synthetic warehouse-like grid with ``--synthetic``), the global costmap
(static + inflation with amr-v1's footprint), draws random start/goal pairs
in free cells (seeded) and times each planner on the same queries. Path cost
is the planner's cost model (``amrdock.navigation.path_cost``: metres times
``1 + w * cost / 252``) of each output polyline, relative to amrdock's grid
path (before smoothing). Needs ``scikit-image`` and ``pyastar2d`` (optional
rows are skipped when absent).

* ``amrdock A*``: :class:`amrdock.navigation.GridPlanner` (numba A*,
  no corner cutting, any-angle smoothing, poses every 5 cm).
* ``amrdock Dijkstra``: the same with ``use_astar: false``.
* ``skimage MCP_Geometric``: Dijkstra (Cython) on the same per-cell
  multipliers and the same edge costs, stopping at the goal (it may cut
  corners between two blocked cells, so it can be marginally cheaper).
* ``pyastar2d``: C++ A* on the same multipliers; its edge cost is the
  weight of the entered cell regardless of step length, so its path is
  optimal for a different model.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from amrdock.config.scenario import load_scenario
from amrdock.description import load_robot
from amrdock.geometry.se2 import SE2
from amrdock.maps.grid import OCCUPIED, UNKNOWN, OccupancyGrid
from amrdock.navigation import (
    CostmapParams,
    GridPlanner,
    LayeredCostmap,
    PlannerParams,
    PlanningError,
    path_cost,
    traversal_multiplier,
)
from amrdock.navigation._astar import grid_astar
from amrdock.navigation.planner import traversal_lut
from amrdock.sim.mapping import world_map
from amrdock.sim.world import build_world

try:
    from skimage.graph import MCP_Geometric
except ImportError:  # optional reference
    MCP_Geometric = None
try:
    import pyastar2d
except ImportError:  # optional reference
    pyastar2d = None


def real_map() -> tuple[OccupancyGrid, np.ndarray]:
    sc = load_scenario("warehouse-v1")
    robot = load_robot(sc.robot)
    return world_map(build_world(sc, robot), sc.world.size, resolution_m=0.05), robot.footprint()


def synthetic_map() -> tuple[OccupancyGrid, np.ndarray]:
    res = 0.05
    data = np.zeros((500, 800), dtype=np.int8)
    data[[0, -1], :] = OCCUPIED
    data[:, [0, -1]] = OCCUPIED
    for row_y in (8.0, 11.6, 15.2):  # rack rows, 1 m deep, 21 m long
        r = int(row_y / res)
        data[r : r + 20, 60:480] = OCCUPIED
    data[140, 520:800] = OCCUPIED  # a wall with a 2 m door
    data[140, 560:600] = 0
    data[280:420, 520] = OCCUPIED
    rng = np.random.default_rng(3)
    for _ in range(25):  # pallets
        r, c = rng.integers(20, 480), rng.integers(20, 780)
        data[r : r + 16, c : c + 24] = OCCUPIED
    data[460:, 700:] = UNKNOWN
    fp = np.array([[0.5, 0.4], [-0.5, 0.4], [-0.5, -0.4], [0.5, -0.4]])
    return OccupancyGrid(data, res, (0.0, 0.0)), fp


def stats(ms: list[float]) -> tuple[float, float]:
    a = np.asarray(ms)
    return float(np.median(a)), float(np.percentile(a, 95))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--queries", type=int, default=50)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--synthetic", action="store_true")
    a = ap.parse_args()

    grid, footprint = synthetic_map() if a.synthetic else real_map()
    lc = LayeredCostmap(CostmapParams(track_unknown_space=True), footprint, static_map=grid)
    lc.update()
    infl = []
    for _ in range(20):
        t0 = time.perf_counter()
        cm = lc.update()
        infl.append((time.perf_counter() - t0) * 1e3)
    rows, cols = cm.shape
    print(
        f"map {'synthetic' if a.synthetic else 'warehouse-v1'}: {cols} x {rows} cells at {cm.resolution_m} m"
    )
    med, p95 = stats(infl)
    print(f"global costmap update (static + inflation): median {med:.1f} ms, p95 {p95:.1f} ms")

    params = PlannerParams()
    lut = traversal_lut(params)
    mult = traversal_multiplier(cm, params)
    free = np.argwhere(cm.costs < 128)
    rng = np.random.default_rng(a.seed)
    queries = []
    while len(queries) < a.queries:
        s, g = free[rng.integers(len(free), size=2)]
        status, _, _, _ = grid_astar(cm.costs, lut, (int(s[0]), int(s[1])), (int(g[0]), int(g[1])))
        if status == 0 and np.hypot(*(s - g)) * cm.resolution_m > 5.0:
            queries.append((s, g))
    xy = lambda rc: cm.cell_to_world(np.asarray(rc)[None, :])[0]  # noqa: E731

    def cost_rc(path_rc: np.ndarray) -> float:
        return path_cost(cm, cm.cell_to_world(path_rc), params)

    planners: dict[str, object] = {}
    astar = GridPlanner(params)
    dijkstra = GridPlanner(PlannerParams(use_astar=False))
    raw = GridPlanner(PlannerParams(smooth_path=False))

    def run_amrdock(pl: GridPlanner):
        def f(s, g):
            return pl.create_plan(cm, SE2(*xy(s), 0.0), SE2(*xy(g), 0.0))[:, :2]

        return f

    planners["amrdock A* (smoothed)"] = run_amrdock(astar)
    planners["amrdock A* (grid path)"] = run_amrdock(raw)
    planners["amrdock Dijkstra (smoothed)"] = run_amrdock(dijkstra)
    if MCP_Geometric is not None:

        def run_mcp(s, g):
            m = MCP_Geometric(mult, fully_connected=True)
            m.find_costs([tuple(s)], [tuple(g)], find_all_ends=True)
            return cm.cell_to_world(np.asarray(m.traceback(tuple(g))))

        planners["skimage MCP_Geometric"] = run_mcp
    else:
        print("(scikit-image not installed: skipping MCP_Geometric)")
    if pyastar2d is not None:
        w32 = np.where(np.isfinite(mult), mult, np.inf).astype(np.float32)

        def run_pyastar(s, g):
            path = pyastar2d.astar_path(w32, tuple(s), tuple(g), allow_diagonal=True)
            return cm.cell_to_world(path)

        planners["pyastar2d (entered-cell weights)"] = run_pyastar
    else:
        print("(pyastar2d not installed: skipping)")

    ref_cost = []
    for s, g in queries:
        ref_cost.append(path_cost(cm, run_amrdock(raw)(s, g), params))
    print(f"{a.queries} random queries (straight distance > 5 m), seed {a.seed}\n")
    print(f"{'planner':36s} {'median ms':>10s} {'p95 ms':>8s} {'max ms':>8s} {'cost / A* grid':>15s}")
    for name, f in planners.items():
        f(*queries[0])  # warm up (JIT, caches)
        ms, rel = [], []
        for (s, g), ref in zip(queries, ref_cost, strict=True):
            t0 = time.perf_counter()
            try:
                path = f(s, g)
            except PlanningError as exc:
                print(f"  {name}: {exc}")
                continue
            ms.append((time.perf_counter() - t0) * 1e3)
            c = path_cost(cm, path, params)
            rel.append(c / ref if math.isfinite(c) else math.inf)
        med, p95 = stats(ms)
        r = np.asarray(rel)
        fin = r[np.isfinite(r)]
        rel_txt = f"{np.median(fin):.4f}" + ("" if len(fin) == len(r) else f" ({len(r) - len(fin)} cut)")
        print(f"{name:36s} {med:10.1f} {p95:8.1f} {max(ms):8.1f} {rel_txt:>15s}")


if __name__ == "__main__":
    main()
