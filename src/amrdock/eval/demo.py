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
from amrdock.description.robot import RobotDescription
from amrdock.errors import ConfigError
from amrdock.eval.overview import save_image, save_overview
from amrdock.eval.probes import DockProbe, PoseProbe, TruthTrack
from amrdock.eval.stackrun import publish_initial_pose, start_stack_run
from amrdock.eval.stats import distribution
from amrdock.geometry.se2 import SE2
from amrdock.messages import Image, LaserScan
from amrdock.runtime.recorder import Recorder
from amrdock.sim.driver import RouteDriver
from amrdock.sim.simulator import SimOptions
from amrdock.stack.config import StackConfig, load_stack_config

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


def _scan_points_in_map(scans: dict[str, LaserScan], pose: SE2, robot: RobotDescription) -> np.ndarray:
    """Points ``(N, 2)`` in map of the last scan of every lidar, placed at ``pose`` (the truth)."""
    pts = []
    for lidar in robot.lidars:
        scan = scans.get(lidar.name)
        if scan is None:
            continue
        r = scan.ranges.astype(np.float64)
        a = scan.angles()
        ok = np.isfinite(r)
        local = np.stack([r[ok] * np.cos(a[ok]), r[ok] * np.sin(a[ok])], axis=1)
        mount = SE2(lidar.xyz[0], lidar.xyz[1], math.radians(lidar.yaw_deg))
        pts.append((pose * mount).apply(local))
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
    config: StackConfig | None = None,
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
    config = config or load_stack_config(None)
    run = start_stack_run(
        scenario,
        config,
        seed=scenario.seed if seed is None else seed,
        options=SimOptions(camera=camera, start_pose=start),
    )
    session, stack = run.session, run.stack
    bus, sched, robot = session.bus, session.scheduler, session.sim.robot
    truth = TruthTrack(bus)
    publish_initial_pose(bus, stack, start, std_xy_m=0.1, std_yaw_rad=math.radians(3.0))
    probe = PoseProbe(bus, stack, truth, period_ns=100_000_000, phase_ns=20_000_000)
    sched.add(probe, period_ns=probe.period_ns, offset_ns=probe.phase_ns)
    dock = scenario.dock()
    dock_probe = DockProbe(bus, stack, dock.id) if camera else None
    # the scripted driver (ground truth: stands in for navigation until it lands), through the mux
    driver = RouteDriver(session.sim, bus, pts[1:], topic=stack.topic("/cmd_vel/teleop"))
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
    dock_err = dock_probe.error() if dock_probe is not None else None
    dock_mm, dock_deg = dock_err if dock_err is not None else (None, None)
    tr = np.asarray(driver.trace)
    path_m = float(np.linalg.norm(np.diff(tr[:, :2], axis=0), axis=1).sum()) if len(tr) > 1 else 0.0
    out_dir.mkdir(parents=True, exist_ok=True)
    overview = save_overview(
        out_dir / "overview.png",
        scenario,
        run.grid,
        trajectory=driver.trace,
        scan_points=_scan_points_in_map(last_scans, truth.latest or start, robot),
        believed=probe.samples.believed,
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
        localization_err_cm=distribution(probe.samples.pos_err_cm),
        dock_err_mm=dock_mm,
        dock_err_deg=dock_deg,
        overview_png=overview,
        camera_png=cam_png,
        bag=record,
        message_counts=counts,
    )
