"""``amrdock demo``: the flagship run in simulation, with pictures and a summary.

Until the approach-and-dock issue lands, a scripted follower on ground truth
drives a route, while the stack runs on the sensors as it would on the robot:
scan merger -> EKF -> scan matcher (localization on the exported map) and the
dock perception on the camera. The summary compares what the stack believes
with ground truth.
"""

from __future__ import annotations

import contextlib
import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from amrdock.config.scenario import Scenario
from amrdock.errors import ConfigError
from amrdock.eval.overview import save_image, save_overview
from amrdock.eval.stats import distribution
from amrdock.geometry.se2 import SE2, wrap_angle
from amrdock.localization import default_registry
from amrdock.messages import Image, LaserScan
from amrdock.perception.docks import dock_database_from_scenario
from amrdock.runtime.nodes import DockPerceptionBusNode, EkfNode, LocalizerNode, ScanMergerNode
from amrdock.runtime.recorder import Recorder
from amrdock.scan.merge import MergerParams
from amrdock.sim.driver import RouteDriver
from amrdock.sim.mapping import world_map
from amrdock.sim.session import SimSession, make_session
from amrdock.sim.simulator import SimOptions

__all__ = ["DemoResult", "run_route_demo"]


@dataclass(frozen=True, slots=True)
class DemoResult:
    scenario: str
    route: str
    reached: bool
    sim_time_s: float
    wall_time_s: float
    path_m: float
    collisions: int
    localization_err_cm: dict[str, float | int]  # distribution over the run
    dock_err_mm: float | None  # final filtered dock contact estimate vs truth (map)
    dock_err_deg: float | None
    overview_png: Path
    camera_png: Path | None
    bag: Path | None
    message_counts: dict[str, int]


def _scan_points_in_map(session_scans: dict[str, LaserScan], session: SimSession) -> np.ndarray:
    """Points ``(N, 2)`` in map of the last scan of every lidar, placed at the true pose."""
    pose = session.sim.true_pose()
    pts = []
    for lidar in session.sim.robot.lidars:
        scan = session_scans.get(lidar.name)
        if scan is None:
            continue
        r = scan.ranges.astype(np.float64)
        a = scan.angles()
        ok = np.isfinite(r)
        local = np.stack([r[ok] * np.cos(a[ok]), r[ok] * np.sin(a[ok])], axis=1)
        mount = SE2(lidar.xyz[0], lidar.xyz[1], math.radians(lidar.yaw_deg))
        pts.append((pose * mount).apply(local))
    return np.vstack(pts) if pts else np.zeros((0, 2))


class _Scorer:
    """Samples the stack's pose belief against ground truth (a benchmark probe)."""

    def __init__(self, session: SimSession, ekf: EkfNode, loc: LocalizerNode) -> None:
        self.name = "demo_scorer"
        self.session, self.ekf, self.loc = session, ekf, loc
        self.period_ns = 100_000_000
        self.errors_cm: list[float] = []
        self.believed: list[tuple[float, float, float]] = []

    def tick(self, now_ns: int) -> None:
        if self.loc.localizer.last_estimate is None:
            return
        est = self.loc.localizer.map_to_odom * self.ekf.ekf.pose
        truth = self.session.sim.true_pose()
        self.errors_cm.append(100.0 * math.hypot(est.x - truth.x, est.y - truth.y))
        self.believed.append((est.x, est.y, est.yaw))


def run_route_demo(
    scenario: Scenario,
    *,
    route: str,
    out_dir: Path,
    record: Path | None = None,
    seed: int | None = None,
    camera: bool = True,
    max_time_s: float = 120.0,
) -> DemoResult:
    """Drive the scenario's ``route`` with the scripted follower while the stack runs;
    write pictures (and a bag)."""
    if route not in scenario.routes:
        raise ConfigError(
            scenario.id, f"routes.{route}", f"no such route (known: {', '.join(scenario.routes)})"
        )
    pts = scenario.routes[route]
    first = pts[0]
    heading = math.atan2(pts[1][1] - first[1], pts[1][0] - first[0]) if len(pts) > 1 else 0.0
    start = SE2(first[0], first[1], heading)
    session = make_session(scenario, seed=seed, options=SimOptions(camera=camera, start_pose=start))
    bus, sched, robot = session.bus, session.scheduler, session.sim.robot
    # the stack
    merger = ScanMergerNode(bus, robot, MergerParams(deskew=True), odom_topic="/odom")  # EKF twist
    ekf = EkfNode(bus, start_s=0.0)
    grid = world_map(session.sim.world, scenario.world.size)
    localizer = default_registry().create("scan_matcher", grid, None, np.random.default_rng(session.seed))
    loc = LocalizerNode(bus, localizer, ekf.ekf)
    loc.set_initial_pose(start)
    dock = scenario.dock()
    _, dock_type = dock_database_from_scenario(scenario).dock(dock.id)
    perception = DockPerceptionBusNode(bus, dock_type, robot, ekf.ekf) if camera else None
    sched.add(ekf, period_ns=ekf.period_ns)
    sched.add(merger, period_ns=merger.period_ns, offset_ns=merger.period_ns // 2)
    scorer = _Scorer(session, ekf, loc)
    sched.add(scorer, period_ns=scorer.period_ns)
    # the scripted driver (ground truth: stands in for navigation until it lands)
    driver = RouteDriver(session.sim, bus, pts[1:])
    sched.add(driver, period_ns=driver.period_ns)
    last_scans: dict[str, LaserScan] = {}
    last_image: list[Image] = []
    counts: dict[str, int] = {}

    def keep(topic: str, msg: object, _now: int) -> None:
        counts[topic] = counts.get(topic, 0) + 1
        if isinstance(msg, LaserScan) and topic != "/scan":
            last_scans[msg.header.frame_id] = msg
        elif isinstance(msg, Image):
            last_image[:] = [msg]

    bus.tap(keep)
    recorder = Recorder(record, bus) if record is not None else None
    t0 = time.perf_counter()
    try:
        with recorder if recorder is not None else contextlib.nullcontext():
            while not driver.done and sched.now_ns < max_time_s * 1e9:
                sched.run_for(0.5)
            sched.run_for(2.0)  # stand at the goal: the dock filter settles
    finally:
        session.close()
    wall = time.perf_counter() - t0
    dock_mm: float | None = None
    dock_deg: float | None = None
    est = perception.last if perception is not None else None
    if est is not None:
        believed = localizer.map_to_odom * est.contact_in_fixed  # odom -> map with the stack's own belief
        truth = scenario.contact_in_map(dock.id)
        dock_mm = 1000.0 * math.hypot(believed.x - truth.x, believed.y - truth.y)
        dock_deg = abs(math.degrees(wrap_angle(believed.yaw - truth.yaw)))
    tr = np.asarray(driver.trace)
    path_m = float(np.linalg.norm(np.diff(tr[:, :2], axis=0), axis=1).sum()) if len(tr) > 1 else 0.0
    out_dir.mkdir(parents=True, exist_ok=True)
    overview = save_overview(
        out_dir / "overview.png",
        scenario,
        grid,
        trajectory=driver.trace,
        scan_points=_scan_points_in_map(last_scans, session),
        believed=scorer.believed,
        title=f"{scenario.id}: route {route} (scripted on ground truth; stack localizing)",
    )
    cam_png = save_image(out_dir / "camera.png", last_image[0].data) if last_image else None
    return DemoResult(
        scenario=scenario.id,
        route=route,
        reached=driver.done,
        sim_time_s=sched.now_ns * 1e-9,
        wall_time_s=wall,
        path_m=path_m,
        collisions=session.sim.collisions,
        localization_err_cm=distribution(scorer.errors_cm),
        dock_err_mm=dock_mm,
        dock_err_deg=dock_deg,
        overview_png=overview,
        camera_png=cam_png,
        bag=record,
        message_counts=counts,
    )
