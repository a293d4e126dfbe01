"""``amrdock bench markers``: the thesis's 5.2 experiments, with ground truth.

Conditions (``benchmark_room`` scenarios; base distances are from the dock
contact pose):

* ``static``: the robot stands at the staging pose, 1 m in front of the dock
  contact (camera about 1.4 m from the dock face), for ``static_s`` of sim
  time; each trial jitters the pose by up to 1 cm and 0.5 deg.
* ``moving``: the robot drives away from 1 m to 2.5 m along a line at 10 deg
  to the dock's axis at 0.3 m/s (omni base, yaw held toward the dock), driven
  by a scripted driver on ground truth (:class:`amrdock.sim.driver.LineDriver`,
  through ``/cmd_vel``, not part of the stack);
  each trial shifts the line sideways by up to 1 cm.

Docks: ``default`` (``benchmark_room-v1``) and ``thesis_single``
(``benchmark_room_single-v1``, the thesis's one 0.15 m marker).

Methods, all on the same rendered frames: ``amrdock`` (ROI tracking,
edge-refined corners, joint planar fit, flip hypotheses, Kalman filter),
``ros2_aruco_baseline`` (per frame, no refinement, iterative PnP, no filter),
and two ablations of amrdock's filter: ``amrdock_ema`` (Nav2's exponential
filter, coefficient 0.1) and ``amrdock_nofilter``.

Errors are against simulator ground truth: the dock contact in ``map``
(estimated with the *true* base pose as base -> map, so perception alone is
measured; the base-frame error is then the same number) against
:meth:`Scenario.contact_in_map`; markers in the camera optical frame against
the scenario's marker poses seen from :meth:`Simulator.camera_optical_in_map`.
``dock_err_x_mm`` / ``dock_err_y_mm`` are the error components in the dock
contact frame (x along the dock axis). A *flip* is a frame whose dock yaw
error exceeds 5 deg. ``dock_spread_x_mm`` is the thesis's measure: half of
(max - min) of the estimated contact x (map) over one run, one value per
trial. ``dock_nees`` is the normalised estimation error squared of the
reported covariance (3 DOF: mean 3 if the covariance is consistent; methods
without a covariance have none). ``detect_ms`` is the wall time per frame of the method as run (image
to dock pose), ``detect_full_ms`` / ``detect_track_ms`` split it into frames
that searched the full image and frames whose ROI search succeeded.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, field, fields
from typing import Any

import numpy as np

from amrdock.config.scenario import Scenario, load_scenario
from amrdock.description import load_robot
from amrdock.eval.stats import distribution
from amrdock.geometry.se2 import SE2, wrap_angle
from amrdock.geometry.se3 import SE3
from amrdock.messages import Image, PoseStamped
from amrdock.perception.camera import PinholeCamera
from amrdock.perception.dock_pose import DockPoseParams, FilterKind
from amrdock.perception.docks import dock_database_from_scenario
from amrdock.perception.pipeline import (
    DockPerception,
    FrameResult,
    MarkerDockPipeline,
    PipelineParams,
    Ros2ArucoBaseline,
)
from amrdock.perception.pose import marker_yaw_in_camera
from amrdock.sim.driver import LineDriver
from amrdock.sim.session import make_session
from amrdock.sim.simulator import SimOptions
from amrdock.stack.tf import se2_of

__all__ = [
    "DOCKS",
    "METHODS",
    "markers_rows",
    "markers_summary",
    "markers_units",
    "run_markers_bench",
    "run_markers_trial",
]

DOCKS: Mapping[str, str] = {"default": "benchmark_room-v1", "thesis_single": "benchmark_room_single-v1"}
METHODS = ("amrdock", "ros2_aruco_baseline", "amrdock_ema", "amrdock_nofilter")
CONDITIONS = ("static", "moving")
FLIP_DEG = 5.0
LINE_DEG = 10.0
SPEED_MPS = 0.3
START_M, END_M = 1.0, 2.5


def _make_method(name: str, sc: Scenario) -> DockPerception:
    robot = load_robot(sc.robot)
    cam = PinholeCamera(robot.camera.camera_matrix(), np.zeros(5), robot.camera.width, robot.camera.height)
    db = dock_database_from_scenario(sc)
    _, dtype = db.dock(sc.docks[0].id)
    mount = robot.camera.optical_in_base
    if name == "ros2_aruco_baseline":
        return Ros2ArucoBaseline(dtype, cam, mount)
    filt = {"amrdock": FilterKind.KALMAN, "amrdock_ema": FilterKind.EMA, "amrdock_nofilter": FilterKind.NONE}[
        name
    ]
    return MarkerDockPipeline(dtype, cam, mount, PipelineParams(dock=DockPoseParams(filter=filt)))


@dataclass
class _Acc:
    """Per (method, condition, dock) accumulators."""

    frames: int = 0
    detected: int = 0
    marker_pos_mm: list[float] = field(default_factory=list)
    marker_yaw_deg: list[float] = field(default_factory=list)
    dock_pos_mm: list[float] = field(default_factory=list)
    dock_yaw_deg: list[float] = field(default_factory=list)
    dock_x_mm: list[float] = field(default_factory=list)
    dock_y_mm: list[float] = field(default_factory=list)
    spread_x_mm: list[float] = field(default_factory=list)
    spread_yaw_deg: list[float] = field(default_factory=list)
    ms: list[float] = field(default_factory=list)
    full_ms: list[float] = field(default_factory=list)
    track_ms: list[float] = field(default_factory=list)
    flips: int = 0
    nees: list[float] = field(default_factory=list)

    def extend(self, other: _Acc) -> None:
        """Append ``other``'s samples (a later trial) to these."""
        for f in fields(self):
            mine, theirs = getattr(self, f.name), getattr(other, f.name)
            if isinstance(mine, list):
                mine.extend(theirs)
            else:
                setattr(self, f.name, mine + theirs)

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> _Acc:
        return cls(**{f.name: data[f.name] for f in fields(cls)})


def _record(
    acc: _Acc,
    res: FrameResult,
    ms: float,
    *,
    truth_contact: SE2,
    cam_in_map: SE3,
    markers_in_map: Mapping[int, SE3],
    run_x: list[float],
    run_yaw: list[float],
) -> None:
    acc.frames += 1
    acc.ms.append(ms)
    (acc.full_ms if res.full_frame else acc.track_ms).append(ms)
    if any(d.marker_id in markers_in_map for d in res.detections):
        acc.detected += 1
    cam_inv = cam_in_map.inverse()
    for mid, est in res.marker_poses.items():
        if mid not in markers_in_map:
            continue
        true = cam_inv * markers_in_map[mid]
        acc.marker_pos_mm.append(1e3 * float(np.linalg.norm(est.translation - true.translation)))
        acc.marker_yaw_deg.append(
            math.degrees(wrap_angle(marker_yaw_in_camera(est) - marker_yaw_in_camera(true)))
        )
    if res.estimate is None:
        return
    est_c = res.estimate.contact_in_fixed
    err = truth_contact.inverse() * est_c
    yaw_deg = math.degrees(err.yaw)
    acc.dock_pos_mm.append(1e3 * math.hypot(err.x, err.y))
    acc.dock_yaw_deg.append(yaw_deg)
    acc.dock_x_mm.append(1e3 * err.x)
    acc.dock_y_mm.append(1e3 * err.y)
    acc.flips += int(abs(yaw_deg) > FLIP_DEG)
    cov = res.estimate.covariance
    if np.any(cov != 0.0):
        e = np.array([est_c.x - truth_contact.x, est_c.y - truth_contact.y, err.yaw])
        acc.nees.append(float(e @ np.linalg.solve(cov, e)))
    run_x.append(est_c.x)
    run_yaw.append(est_c.yaw)


def _markers_in_map(sc: Scenario) -> dict[int, SE3]:
    d = sc.docks[0]
    p = d.pose_se2
    dock3 = SE3.from_xyz_rpy((p.x, p.y, 0.0), (0.0, 0.0, p.yaw))
    return {mk.id: dock3 * mk.in_dock for mk in sc.dock_types[d.type].markers}


def _run_one(
    sc: Scenario,
    condition: str,
    seed: int,
    accs: Mapping[str, _Acc],
    *,
    static_s: float,
) -> None:
    rng = np.random.default_rng(seed)
    contact = sc.contact_in_map()
    dock = sc.docks[0].pose_se2
    direction = dock.yaw + math.radians(LINE_DEG)
    if condition == "static":
        jitter = SE2(
            float(rng.uniform(-0.01, 0.01)),
            float(rng.uniform(-0.01, 0.01)),
            math.radians(float(rng.uniform(-0.5, 0.5))),
        )
        start = sc.staging_in_map() * jitter
        origin = contact
    else:
        side = float(rng.uniform(-0.01, 0.01))  # the line is shifted sideways by up to 1 cm per trial
        origin = SE2(contact.x - side * math.sin(direction), contact.y + side * math.cos(direction), 0.0)
        p0 = SE2(origin.x + START_M * math.cos(direction), origin.y + START_M * math.sin(direction), 0.0)
        start = SE2(p0.x, p0.y, math.atan2(dock.y - p0.y, dock.x - p0.x))
    session = make_session(sc, seed=seed, options=SimOptions(camera=True, start_pose=start))
    methods = {name: _make_method(name, sc) for name in accs}
    markers = _markers_in_map(sc)
    runs: dict[str, tuple[list[float], list[float]]] = {name: ([], []) for name in accs}
    sim = session.sim
    optical_in_base = sim.robot.camera.optical_in_base
    images: dict[int, Image] = {}

    def on_image(msg: object) -> None:
        assert isinstance(msg, Image)
        images[msg.header.stamp.to_ns()] = msg

    def on_camera_truth(msg: object) -> None:
        """A probe: the true optical pose of the frame just published; the true base pose
        follows from the fixed camera mount (perception alone is measured)."""
        assert isinstance(msg, PoseStamped)
        image = images.pop(msg.header.stamp.to_ns(), None)
        if image is None:
            return
        q, t = msg.pose.orientation, msg.pose.position
        cam_in_map = SE3.from_quat((t.x, t.y, t.z), np.array([q.x, q.y, q.z, q.w]))
        base = se2_of(cam_in_map * optical_in_base.inverse())
        process(image, base, cam_in_map)

    def process(msg: Image, base: SE2, cam_in_map: SE3) -> None:
        now_s = msg.header.stamp.to_s()
        for name, method in methods.items():
            t0 = time.perf_counter()
            res = method.process(msg.data, now_s=now_s, base_in_fixed=base)
            ms = 1e3 * (time.perf_counter() - t0)
            rx, ry = runs[name]
            _record(
                accs[name],
                res,
                ms,
                truth_contact=contact,
                cam_in_map=cam_in_map,
                markers_in_map=markers,
                run_x=rx,
                run_yaw=ry,
            )

    session.bus.subscribe("/camera/image_raw", on_image)
    session.bus.subscribe("/ground_truth/camera_pose", on_camera_truth, privileged=True)
    try:
        if condition == "static":
            session.scheduler.run_for(static_s)
        else:
            driver = LineDriver(
                sim,
                session.bus,
                origin=origin,
                direction_rad=direction,
                s_end=END_M,
                look_at=(dock.x, dock.y),
                speed_mps=SPEED_MPS,
            )
            session.scheduler.add(driver, period_ns=driver.period_ns)
            for _ in range(200):  # at most 20 s
                session.scheduler.run_for(0.1)
                if driver.done:
                    break
    finally:
        session.close()
    for name, (xs, yaws) in runs.items():
        if xs:
            accs[name].spread_x_mm.append(1e3 * 0.5 * (max(xs) - min(xs)))
            yw = np.unwrap(np.asarray(yaws))
            accs[name].spread_yaw_deg.append(math.degrees(0.5 * float(yw.max() - yw.min())))


def markers_units(
    trials: int, docks: Sequence[str] = tuple(DOCKS), conditions: Sequence[str] = CONDITIONS
) -> list[tuple[str, str, int]]:
    """The trials of a run, in order: ``(dock, condition, k)``, ``k < trials``."""
    return [(d, c, k) for d in docks for c in conditions for k in range(trials)]


def run_markers_trial(
    sc: Scenario,
    condition: str,
    *,
    seed: int,
    methods: Sequence[str] = METHODS,
    static_s: float = 3.0,
) -> dict[str, Any]:
    """One run of ``condition`` on ``sc`` with every method on the same frames; returns
    ``{method: samples}`` (JSON-ready; the per-frame errors and counts of one trial)."""
    accs = {m: _Acc() for m in methods}
    _run_one(sc, condition, seed, accs, static_s=static_s)
    return {m: asdict(a) for m, a in accs.items()}


def _trial_p95(result: Mapping[str, Any], method: str) -> float:
    pos = result[method]["dock_pos_mm"]
    return float(np.percentile(np.abs(pos), 95)) if pos else float("nan")


def markers_rows(
    units: Sequence[tuple[str, str, int]],
    results: Sequence[Mapping[str, Any]],
    *,
    trials: int,
    scenario_ids: Mapping[str, str],
    methods: Sequence[str] = METHODS,
) -> list[dict[str, Any]]:
    """Rows keyed by ``method`` x ``condition`` x ``dock`` from :func:`run_markers_trial`
    results (the samples of a row's trials concatenated in trial order)."""
    groups: dict[tuple[str, str], dict[str, _Acc]] = {}
    for (dock_name, condition, _), res in zip(units, results, strict=True):
        accs = groups.setdefault((dock_name, condition), {m: _Acc() for m in methods})
        for m in methods:
            accs[m].extend(_Acc.from_json(res[m]))
    rows: list[dict[str, Any]] = []
    for (dock_name, condition), accs in groups.items():
        for m in methods:
            a = accs[m]
            rows.append(
                {
                    "method": m,
                    "condition": condition,
                    "dock": dock_name,
                    "scenario": scenario_ids[dock_name],
                    "trials": trials,
                    "frames": a.frames,
                    "detect_rate": a.detected / a.frames if a.frames else float("nan"),
                    "marker_pos_err_mm": distribution(a.marker_pos_mm),
                    "marker_yaw_err_deg": distribution(a.marker_yaw_deg),
                    "dock_pos_err_mm": distribution(a.dock_pos_mm),
                    "dock_yaw_err_deg": distribution(a.dock_yaw_deg),
                    "dock_err_x_mm": distribution(a.dock_x_mm),
                    "dock_err_y_mm": distribution(a.dock_y_mm),
                    "dock_spread_x_mm": distribution(a.spread_x_mm),
                    "dock_spread_yaw_deg": distribution(a.spread_yaw_deg),
                    "flips": a.flips,
                    "flip_rate": a.flips / len(a.dock_pos_mm) if a.dock_pos_mm else float("nan"),
                    "dock_nees": distribution(a.nees),
                    "detect_ms": distribution(a.ms),
                    "detect_full_ms": distribution(a.full_ms),
                    "detect_track_ms": distribution(a.track_ms),
                }
            )
    return rows


def run_markers_bench(
    *,
    trials: int,
    seed: int,
    progress: Callable[[str], None] | None = None,
    scenarios: Mapping[str, Scenario | str] | None = None,
    methods: tuple[str, ...] = METHODS,
    conditions: tuple[str, ...] = CONDITIONS,
    static_s: float = 3.0,
) -> list[dict[str, Any]]:
    """Rows keyed by ``method`` x ``condition`` x ``dock`` (see the module docstring).

    ``trials`` repetitions per condition and dock with seeds ``seed + k``
    (camera noise, the static pose jitter and the moving line's sideways
    shift); ``scenarios`` maps dock names to scenarios (default :data:`DOCKS`);
    ``methods`` and ``conditions`` select rows (default: all). Trial
    ``(dock, condition, k)`` is :func:`run_markers_trial` with seed ``seed + k``.
    """
    refs = dict(scenarios) if scenarios is not None else dict(DOCKS)
    docks = {name: load_scenario(ref) if isinstance(ref, str) else ref for name, ref in refs.items()}
    units = markers_units(trials, tuple(docks), conditions)
    results: list[dict[str, Any]] = []
    for dock_name, condition, k in units:
        res = run_markers_trial(
            docks[dock_name], condition, seed=seed + k, methods=methods, static_s=static_s
        )
        results.append(res)
        if progress is not None:
            progress(
                f"{dock_name} {condition} trial {k + 1}/{trials}: "
                f"{methods[0]} dock p95 {_trial_p95(res, methods[0]):.2f} mm"
            )
    ids = {name: sc.id for name, sc in docks.items()}
    return markers_rows(units, results, trials=trials, scenario_ids=ids, methods=methods)


def markers_summary(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """The issue's targets for the ``default`` dock, checked on ``rows`` (p95 values)."""

    def row(method: str, condition: str, dock: str = "default") -> dict[str, Any] | None:
        for r in rows:
            if r["method"] == method and r["condition"] == condition and r["dock"] == dock:
                return r
        return None

    out: dict[str, Any] = {}
    limits = {"static": (2.0, 0.2), "moving": (5.0, 0.5)}
    for cond, (mm, deg) in limits.items():
        a, b = row("amrdock", cond), row("ros2_aruco_baseline", cond)
        if a is None:
            continue
        pos, yaw = a["dock_pos_err_mm"]["p95"], a["dock_yaw_err_deg"]["p95"]
        entry: dict[str, Any] = {
            "dock_pos_p95_mm": pos,
            "dock_yaw_p95_deg": yaw,
            "pos_ok": pos <= mm,
            "yaw_ok": yaw <= deg,
            "flips": a["flips"],
        }
        if b is not None:
            entry["baseline_over_amrdock_pos_p95"] = b["dock_pos_err_mm"]["p95"] / max(pos, 1e-12)
            entry["baseline_over_amrdock_yaw_p95"] = b["dock_yaw_err_deg"]["p95"] / max(yaw, 1e-12)
        entry["detect_track_ms_p50"] = a["detect_track_ms"]["p50"]
        entry["detect_full_ms_p50"] = a["detect_full_ms"]["p50"]
        out[cond] = entry
    return out
