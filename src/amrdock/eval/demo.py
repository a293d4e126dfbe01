"""``amrdock demo``: the flagship run in simulation, with a picture and a summary."""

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
from amrdock.geometry.se2 import SE2
from amrdock.messages import Image, LaserScan
from amrdock.runtime.recorder import Recorder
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
        yaw = math.radians(lidar.yaw_deg)
        c, s = math.cos(yaw), math.sin(yaw)
        base = local @ np.array([[c, s], [-s, c]]) + np.array(lidar.xyz[:2])
        pts.append(pose.apply(base))
    return np.vstack(pts) if pts else np.zeros((0, 2))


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
    """Drive the scenario's ``route`` with the scripted follower; write pictures (and a bag)."""
    if route not in scenario.routes:
        raise ConfigError(
            scenario.id, f"routes.{route}", f"no such route (known: {', '.join(scenario.routes)})"
        )
    pts = scenario.routes[route]
    first = pts[0]
    heading = math.atan2(pts[1][1] - first[1], pts[1][0] - first[0]) if len(pts) > 1 else 0.0
    start = SE2(first[0], first[1], heading)
    session = make_session(scenario, seed=seed, options=SimOptions(camera=camera, start_pose=start))
    driver = RouteDriver(session.sim, session.bus, pts[1:])
    session.scheduler.add(driver, period_ns=driver.period_ns)
    last_scans: dict[str, LaserScan] = {}
    last_image: list[Image] = []
    counts: dict[str, int] = {}

    def keep(topic: str, msg: object, _now: int) -> None:
        counts[topic] = counts.get(topic, 0) + 1
        if isinstance(msg, LaserScan):
            last_scans[msg.header.frame_id] = msg
        elif isinstance(msg, Image):
            last_image[:] = [msg]

    session.bus.tap(keep)
    recorder = Recorder(record, session.bus) if record is not None else None
    t0 = time.perf_counter()
    try:
        with recorder if recorder is not None else contextlib.nullcontext():
            while not driver.done and session.scheduler.now_ns < max_time_s * 1e9:
                session.scheduler.run_for(0.5)
            session.scheduler.run_for(0.5)
    finally:
        session.close()
    wall = time.perf_counter() - t0
    tr = np.asarray(driver.trace)
    path_m = float(np.linalg.norm(np.diff(tr[:, :2], axis=0), axis=1).sum()) if len(tr) > 1 else 0.0
    grid = world_map(session.sim.world, scenario.world.size)
    out_dir.mkdir(parents=True, exist_ok=True)
    overview = save_overview(
        out_dir / "overview.png",
        scenario,
        grid,
        trajectory=driver.trace,
        scan_points=_scan_points_in_map(last_scans, session),
        title=f"{scenario.id}: route {route} (scripted, ground truth)",
    )
    cam_png = save_image(out_dir / "camera.png", last_image[0].data) if last_image else None
    return DemoResult(
        scenario=scenario.id,
        route=route,
        reached=driver.done,
        sim_time_s=session.scheduler.now_ns * 1e-9,
        wall_time_s=wall,
        path_m=path_m,
        collisions=session.sim.collisions,
        overview_png=overview,
        camera_png=cam_png,
        bag=record,
        message_counts=counts,
    )
