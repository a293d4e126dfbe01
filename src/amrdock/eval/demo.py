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
from amrdock.docking import DockRobotGoal
from amrdock.errors import ConfigError
from amrdock.eval.overview import save_image, save_overview, save_trajectory_plot
from amrdock.eval.probes import DockProbe, PoseProbe, TruthTrack
from amrdock.eval.stackrun import publish_initial_pose, start_stack_run
from amrdock.eval.stats import distribution
from amrdock.eval.viz import CameraFormat, add_recording_viz
from amrdock.geometry.se2 import SE2, wrap_angle
from amrdock.live.attach import LiveOptions, LiveView, start_live
from amrdock.messages import Image, LaserScan, NavPath
from amrdock.perception.draw import draw_detections
from amrdock.runtime.recorder import DEFAULT_EPOCH_NS, Recorder
from amrdock.runtime.scheduler import Scheduler
from amrdock.sim.faults import faulted_world, install_faults
from amrdock.sim.simulator import SimOptions
from amrdock.stack.action import GoalStatus
from amrdock.stack.build import Stack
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
    final_pos_err_cm: float  # true base_footprint vs the staging pose, on arrival
    final_yaw_err_deg: float
    docking: DockingOutcome | None  # the DockRobot goal after the approach (None: not run)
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


@dataclass(frozen=True, slots=True)
class DockingOutcome:
    """A DockRobot goal as ground truth saw it: the result, the phase start times (s from the
    goal), the staging-to-docked time, the true final error of ``base_footprint`` in the dock
    contact frame (x along the dock axis, mm / deg) and whether the battery charges."""

    status: str
    error_code: int
    error_msg: str
    retries: int
    phases_s: dict[str, float]  # phase -> first entered (s from the goal)
    staging_to_docked_s: float
    err_x_mm: float
    err_y_mm: float
    err_yaw_deg: float
    charging: bool
    current_a: float
    started_s: float | None = None  # sim time of the goal

    @property
    def succeeded(self) -> bool:
        return self.status == GoalStatus.SUCCEEDED.name


def run_docking(
    stack: Stack, sched: Scheduler, truth: TruthTrack, scenario: Scenario, *, timeout_s: float
) -> DockingOutcome:
    """Dock at the scenario's dock from where the robot stands (a DockRobot goal without
    navigation to the staging pose), wait for the result, and score it against ground truth."""
    dock_id = scenario.dock().id
    t0 = sched.now_ns
    h = stack.docking.send_goal(
        DockRobotGoal(use_dock_id=True, dock_id=dock_id, navigate_to_staging_pose=False),
        t0,
        keep_feedback=True,
    )
    while not h.done and (sched.now_ns - t0) * 1e-9 < timeout_s:
        sched.run_for(0.1)
    if not h.done:
        h.cancel()
        sched.run_for(0.2)
    t_end = h.ended_ns if h.ended_ns is not None else sched.now_ns
    sched.run_for(0.5)  # docked: the robot must stay put while it charges
    phases: dict[str, float] = {}
    for fb in h.feedback_log:
        phases.setdefault(fb.state.name, fb.docking_time_s)
    start = phases.get("INITIAL_PERCEPTION", 0.0)
    docked_at = phases.get("WAIT_FOR_CHARGE", (t_end - t0) * 1e-9)
    pose = truth.latest
    e = (
        scenario.contact_in_map(dock_id).inverse() * pose
        if pose is not None
        else SE2(math.nan, math.nan, math.nan)
    )
    res = h.result
    battery = stack.docking.charge
    return DockingOutcome(
        status=h.status.name,
        error_code=int(res.error_code) if res is not None else -1,
        error_msg=res.error_msg if res is not None else "timeout",
        retries=res.num_retries if res is not None else 0,
        phases_s=phases,
        staging_to_docked_s=docked_at - start,
        err_x_mm=1000.0 * e.x,
        err_y_mm=1000.0 * e.y,
        err_yaw_deg=math.degrees(e.yaw),
        charging=battery is not None and battery.charging,
        current_a=battery.current_a if battery is not None else 0.0,
        started_s=t0 * 1e-9,
    )


def _camera_picture(path: Path, images: list[Image], stack: Stack) -> Path | None:
    """The last camera frame with the markers the stack detected in it drawn (when it has them)."""
    if not images:
        return None
    perception = stack.perception
    frame = images[-1].data
    if perception is not None and perception.last_detections is not None:
        stamp, detections = perception.last_detections
        match = [im for im in images if im.header.stamp.to_ns() == stamp]
        if match:
            frame = draw_detections(match[-1].data, detections)
    return save_image(path, frame)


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
    dock: bool = True,
    timeout_s: float = 150.0,
    config: StackConfig | None = None,
    camera_format: CameraFormat = CameraFormat.RAW,
    markers: bool = True,
    epoch_ns: int = DEFAULT_EPOCH_NS,
    live: LiveOptions | None = None,
) -> DemoResult:
    """Navigate from ``start`` to the dock's staging pose with the stack in the loop, then (with
    ``dock`` and the camera) dock with a DockRobot goal and charge; write
    pictures (and a bag: ``camera_format`` raw or compressed, the marker topics when
    ``markers``, sim time 0 written as ``epoch_ns``); with ``live``, serve the run to Foxglove
    as it goes (paced to the wall clock, the same topics and stamps as the bag)."""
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
        scenario,
        config,
        seed=seed,
        options=SimOptions(camera=camera, start_pose=start_pose),
        sim_scenario=faulted_world(scenario, scenario.faults),  # the scenario's faults: block
    )
    session, stack = run.session, run.stack
    injector = install_faults(session, scenario.faults, seed=seed) if scenario.faults else None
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
            last_image[:] = [*last_image[-4:], msg]
        elif isinstance(msg, NavPath):
            plans.append(msg)

    bus.tap(keep)
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(11,)))
    exy = rng.normal(0.0, 0.05, 2)
    err = SE2(float(exy[0]), float(exy[1]), math.radians(float(rng.normal(0.0, 1.0))))
    recorder = None
    live_view: LiveView | None = None
    if record is not None or live is not None:  # the marker topics, for the bag and the live view
        sizes = [m.size_m for m in scenario.dock_types[scenario.dock().type].markers]
        exclude = add_recording_viz(
            bus, stack, robot.footprint(), marker_sizes_m=sizes, camera_format=camera_format, markers=markers
        )
        if record is not None:
            recorder = Recorder(record, bus, epoch_ns=epoch_ns, exclude=exclude)
        if live is not None:
            live_view = start_live(sched, stack, live, epoch_ns=epoch_ns)
    t0 = time.perf_counter()
    try:
        with (
            recorder if recorder is not None else contextlib.nullcontext(),
            live_view if live_view is not None else contextlib.nullcontext(),
        ):
            publish_initial_pose(bus, stack, start_pose * err, std_xy_m=0.1, std_yaw_rad=math.radians(3.0))
            sched.run_for(1.0)  # the localizer settles on the given pose
            t_goal = sched.now_ns
            if injector is not None:
                injector.start(t_goal)  # the faults' at_s count from the navigation goal
            handle = stack.navigation.send_goal(NavigateToPoseGoal(goal), t_goal)
            while not handle.done and (sched.now_ns - t_goal) * 1e-9 < timeout_s:
                sched.run_for(0.2)
            t_end = handle.ended_ns if handle.ended_ns is not None else sched.now_ns
            sched.run_for(0.5)  # at the staging pose
            at_staging = truth.latest or start_pose
            docking = None
            if dock and camera and handle.status is GoalStatus.SUCCEEDED:
                docking = run_docking(stack, sched, truth, scenario, timeout_s=60.0)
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
    cam_png = _camera_picture(out_dir / "camera.png", last_image, stack)
    log = np.asarray(truth.log, dtype=np.float64).reshape(-1, 7)
    np.savetxt(
        out_dir / "trajectory.csv",
        log,
        delimiter=",",
        header="t_s,x_m,y_m,yaw_rad,vx_mps,vy_mps,wz_rps (true base_footprint in map; body twist)",
        fmt="%.6f",
    )
    events = [(t_goal * 1e-9, "navigate")]
    if docking is not None and docking.started_s is not None:
        events += [(docking.started_s + v, k.lower()) for k, v in docking.phases_s.items()]
    save_trajectory_plot(
        out_dir / "trajectory.png", log, events=events, title=f"{scenario.id}: {start} -> dock"
    )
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
        final_pos_err_cm=100.0 * math.hypot(at_staging.x - goal.x, at_staging.y - goal.y),
        final_yaw_err_deg=abs(math.degrees(wrap_angle(at_staging.yaw - goal.yaw))),
        docking=docking,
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
