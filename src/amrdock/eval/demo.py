"""``amrdock demo``: the flagship run in simulation, with pictures and a summary.

The robot drives itself: from a start pose of the scenario the whole stack
runs on the simulated sensors (scan merger -> EKF -> scan matcher on the
exported map; costmaps, planner, follower, protective fields, mux; the dock's
marker perception on the camera). It is given its initial pose as
``/initialpose`` (with a small error drawn from the seed, as a person sets it),
stands a second, and gets a NavigateToPose goal: the dock's staging pose.
Ground truth only scores it.
"""

from __future__ import annotations

import contextlib
import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from amrdock.config.scenario import Scenario
from amrdock.control import time_optimal_bound
from amrdock.description.robot import RobotDescription
from amrdock.errors import ConfigError
from amrdock.eval.overview import save_image, save_overview
from amrdock.eval.probes import DockProbe, PoseProbe, TruthTrack
from amrdock.eval.stackrun import publish_initial_pose, start_stack_run
from amrdock.eval.stats import distribution
from amrdock.geometry.se2 import SE2, wrap_angle
from amrdock.messages import Image, LaserScan, NavPath
from amrdock.runtime.recorder import Recorder
from amrdock.sim.simulator import SimOptions
from amrdock.stack.action import GoalStatus
from amrdock.stack.config import StackConfig, load_stack_config
from amrdock.stack.nodes.navigation import NavigateToPoseGoal

__all__ = ["DemoResult", "run_demo"]


@dataclass(frozen=True, slots=True)
class DemoResult:
    scenario: str
    start: str
    status: str  # the goal's final status
    error_code: int
    error_msg: str
    sim_time_s: float
    wall_time_s: float
    nav_time_s: float  # goal to result
    bound_s: float  # time-optimal along the first plan
    path_m: float  # driven (truth)
    plan_m: float  # first plan
    final_pos_err_cm: float  # true base_footprint vs the staging pose
    final_yaw_err_deg: float
    collisions: int
    protective_stops: int
    replans: int
    localization_err_cm: dict[str, float | int]  # distribution over the run
    dock_err_mm: float | None  # final filtered dock contact belief vs truth (map)
    dock_err_deg: float | None
    overview_png: Path
    camera_png: Path | None
    bag: Path | None
    message_counts: dict[str, int]

    @property
    def succeeded(self) -> bool:
        return self.status == GoalStatus.SUCCEEDED.name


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


def run_demo(
    scenario: Scenario,
    *,
    start: str = "building_far_left",
    out_dir: Path,
    record: Path | None = None,
    seed: int | None = None,
    camera: bool = True,
    timeout_s: float = 150.0,
    config: StackConfig | None = None,
) -> DemoResult:
    """Navigate from ``start`` to the dock's staging pose with the stack in the loop; write
    pictures (and a bag)."""
    if start not in scenario.starts:
        raise ConfigError(
            scenario.id, f"starts.{start}", f"no such start (known: {', '.join(scenario.starts)})"
        )
    seed = scenario.seed if seed is None else seed
    start_pose = scenario.start_pose(start)
    goal = scenario.staging_in_map(scenario.dock().id)
    config = config or load_stack_config("amr-v1")
    out_dir.mkdir(parents=True, exist_ok=True)  # fail before the run, not after it
    run = start_stack_run(
        scenario, config, seed=seed, options=SimOptions(camera=camera, start_pose=start_pose)
    )
    session, stack = run.session, run.stack
    bus, sched, robot = session.bus, session.scheduler, session.sim.robot
    truth = TruthTrack(bus, keep_s=2.0)
    probe = PoseProbe(bus, stack, truth, period_ns=100_000_000, phase_ns=20_000_000)
    sched.add(probe, period_ns=probe.period_ns, offset_ns=probe.phase_ns)
    dock_probe = DockProbe(bus, stack, scenario.dock().id) if camera else None
    plans: list[NavPath] = []
    last_scans: dict[str, LaserScan] = {}
    last_image: list[Image] = []
    counts: dict[str, int] = {}

    def keep(topic: str, msg: object, _now: int) -> None:
        counts[topic] = counts.get(topic, 0) + 1
        if isinstance(msg, LaserScan) and topic != stack.topic("/scan"):
            last_scans[msg.header.frame_id] = msg
        elif isinstance(msg, Image):
            last_image[:] = [msg]
        elif isinstance(msg, NavPath):
            plans.append(msg)

    bus.tap(keep)
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(11,)))
    exy = rng.normal(0.0, 0.05, 2)
    err = SE2(float(exy[0]), float(exy[1]), math.radians(float(rng.normal(0.0, 1.0))))
    recorder = Recorder(record, bus) if record is not None else None
    t0 = time.perf_counter()
    try:
        with recorder if recorder is not None else contextlib.nullcontext():
            publish_initial_pose(bus, stack, start_pose * err, std_xy_m=0.1, std_yaw_rad=math.radians(3.0))
            sched.run_for(1.0)  # the localizer settles on the given pose
            t_goal = sched.now_ns
            handle = stack.navigation.send_goal(NavigateToPoseGoal(goal), t_goal)
            while not handle.done and (sched.now_ns - t_goal) * 1e-9 < timeout_s:
                sched.run_for(0.2)
            t_end = handle.ended_ns if handle.ended_ns is not None else sched.now_ns
            sched.run_for(2.0)  # stand at the staging pose: the dock filter settles
    finally:
        session.close()
    wall = time.perf_counter() - t0
    final = truth.latest or start_pose
    dock_err = dock_probe.error() if dock_probe is not None else None
    dock_mm, dock_deg = dock_err if dock_err is not None else (None, None)
    tr = np.asarray(truth.path)
    path_m = float(np.linalg.norm(np.diff(tr[:, :2], axis=0), axis=1).sum()) if len(tr) > 1 else 0.0
    plan = np.array([[p.pose.position.x, p.pose.position.y, 0.0] for p in plans[0].poses]) if plans else None
    bound = time_optimal_bound(plan, robot.limits) if plan is not None and len(plan) > 1 else math.nan
    plan_m = float(np.linalg.norm(np.diff(plan[:, :2], axis=0), axis=1).sum()) if plan is not None else 0.0
    res = handle.result
    overview = save_overview(
        out_dir / "overview.png",
        scenario,
        run.grid,
        trajectory=truth.path[::5],
        scan_points=_scan_points_in_map(last_scans, final, robot),
        believed=probe.samples.believed,
        plan=plan,
        title=f"{scenario.id}: {start} -> staging pose (the stack navigating)",
        show_routes=False,
    )
    cam_png = save_image(out_dir / "camera.png", last_image[0].data) if last_image else None
    return DemoResult(
        scenario=scenario.id,
        start=start,
        status=handle.status.name,
        error_code=int(res.error_code) if res is not None else -1,
        error_msg=res.error_msg if res is not None else "timeout",
        sim_time_s=sched.now_ns * 1e-9,
        wall_time_s=wall,
        nav_time_s=(t_end - t_goal) * 1e-9,
        bound_s=bound,
        path_m=path_m,
        plan_m=plan_m,
        final_pos_err_cm=100.0 * math.hypot(final.x - goal.x, final.y - goal.y),
        final_yaw_err_deg=abs(math.degrees(wrap_angle(final.yaw - goal.yaw))),
        collisions=session.sim.collisions,
        protective_stops=stack.safety.stops if stack.safety is not None else 0,
        replans=res.replans if res is not None else 0,
        localization_err_cm=distribution(probe.samples.pos_err_cm),
        dock_err_mm=dock_mm,
        dock_err_deg=dock_deg,
        overview_png=overview,
        camera_png=cam_png,
        bag=record,
        message_counts=counts,
    )
