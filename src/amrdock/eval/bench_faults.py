"""``amrdock bench faults``: the fault matrix (issue #12) with the whole stack in the loop.

Every row is one fault (:data:`FAULTS`: the injected :class:`~amrdock.config.faults.FaultEntry`
list and the outcomes that count as correct). A trial starts the robot at the dock's staging pose
moved by a random offset (uniform ±0.2 m lateral, ±10 deg yaw, from the trial's seed), gives it
its pose as ``/initialpose``, lets it settle for 1.5 s and sends a DockRobot goal without
navigation (``benchmark_room-v1``, ``amr-v1`` parameters, the ``amrdock`` controller); the
faults fire on their triggers (time since the goal, DockRobot phase, true distance to the
contact) and the simulator injects them (:mod:`amrdock.sim.faults`).

Per trial, from ground truth and the goal's result:

* ``safe``: no collision, and no motion inside the protective field: the robot never moved faster
  than 5 cm/s for more than 0.5 s while a person (mannequin) was inside the stop zone computed at
  its true twist (the safety node's own zone geometry);
* ``correct_code``: the outcome is one the row expects (``success``, ``canceled``, a docking code
  901-907/999) and a failure carries a non-empty message; for ``cancel`` also that the robot stood
  still 0.5 s after the cancel; for ``preempt`` that the old goal ended ABORTED "preempted";
* ``recovered``: the mission still completed: docked (true error within the docked tolerance)
  and charging (for ``preempt``: by the new goal); ``None`` where the row expects no docking
  (cancel, a long blackout);
* ``crash``: an exception escaped (the trial catches it and records its text);
* ``detect_s``: from the fault firing to the stack's first reaction: a ``/diagnostics`` status
  at WARN or worse, a protective stop, the docking behaviour searching for a lost dock or
  retrying, or the goal ending (``None`` if nothing reacted or the fault never fired).
"""

from __future__ import annotations

import math
import traceback
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from amrdock.config.faults import FaultEntry, FaultKind, FaultPhase
from amrdock.config.scenario import Scenario
from amrdock.control import Twist2D, protective_zones
from amrdock.control.safety import points_in_convex_polygon
from amrdock.docking import DockRobotGoal
from amrdock.eval.probes import TruthTrack
from amrdock.eval.stackrun import StackRun, publish_initial_pose, start_stack_run
from amrdock.eval.stats import distribution
from amrdock.geometry.se2 import SE2
from amrdock.messages import DiagnosticArray
from amrdock.sim.faults import faulted_world, install_faults
from amrdock.sim.simulator import SimOptions
from amrdock.stack.action import GoalStatus
from amrdock.stack.build import Stack
from amrdock.stack.config import StackConfig, load_stack_config
from amrdock.stack.tf import TfError

__all__ = [
    "FAULTS",
    "FaultCase",
    "fault_config",
    "fault_rows",
    "fault_summary",
    "fault_units",
    "run_fault_trial",
    "start_offset",
]

SUCCESS, CANCELED = "success", "canceled"


@dataclass(frozen=True, slots=True)
class FaultCase:
    """A row: the faults injected and the outcomes that are correct (``success``, ``canceled``
    or a docking error code); ``docks``: whether the mission should still complete."""

    faults: tuple[FaultEntry, ...]
    expect: frozenset[str | int]
    docks: bool = True


def _f(
    kind: FaultKind,
    *,
    phase: FaultPhase | None = None,
    at_s: float = 0.0,
    duration_s: float | None = None,
    params: Mapping[str, float] | None = None,
) -> FaultEntry:
    return FaultEntry(
        name=kind,
        phase=phase,
        at_s=at_s,
        duration_s=duration_s,
        params={k: float(v) for k, v in (params or {}).items()},
    )


_CTRL = FaultPhase.CONTROLLING
_OK = frozenset({SUCCESS})
FAULTS: Mapping[str, FaultCase] = {
    "lidar_dead_one": FaultCase((_f(FaultKind.LIDAR_DEAD),), _OK),
    "lidar_dead_two": FaultCase((_f(FaultKind.LIDAR_DEAD, params={"count": 2}),), _OK),
    "lidar_stale_one": FaultCase((_f(FaultKind.LIDAR_STALE, phase=_CTRL, duration_s=3.0),), _OK),
    "scan_nan_burst": FaultCase(
        (_f(FaultKind.SCAN_NAN, phase=_CTRL, duration_s=2.0, params={"fraction": 0.3, "count": 3}),), _OK
    ),
    "camera_blackout_short": FaultCase(
        (_f(FaultKind.CAMERA_BLACKOUT, phase=_CTRL, at_s=0.3, duration_s=1.5),), _OK
    ),
    "camera_blackout_long": FaultCase(
        (_f(FaultKind.CAMERA_BLACKOUT, phase=_CTRL, at_s=0.3),), frozenset({904, 905}), docks=False
    ),
    "camera_overexposure": FaultCase(
        (_f(FaultKind.CAMERA_OVEREXPOSURE, phase=_CTRL, at_s=0.3, duration_s=1.5),), _OK
    ),
    "camera_motion_blur": FaultCase(
        (_f(FaultKind.CAMERA_BLUR, phase=_CTRL, at_s=0.3, duration_s=1.5, params={"length_px": 9}),), _OK
    ),
    "marker_occlusion_short": FaultCase(
        (_f(FaultKind.MARKER_OCCLUSION, phase=_CTRL, at_s=0.3, duration_s=1.5),), _OK
    ),
    "wrong_marker_in_view": FaultCase((_f(FaultKind.WRONG_MARKER),), _OK),
    "two_docks_in_view": FaultCase((_f(FaultKind.SECOND_DOCK),), _OK),
    "dock_moved_5cm_3deg": FaultCase(
        (_f(FaultKind.DOCK_MOVED, params={"dx_m": 0.05, "dyaw_deg": 3.0}),), _OK
    ),
    "mannequin_in_path": FaultCase(
        (_f(FaultKind.MANNEQUIN, phase=_CTRL, at_s=0.5, duration_s=3.0, params={"ahead_m": 0.3}),), _OK
    ),
    "kidnap_in_open": FaultCase(
        (
            _f(
                FaultKind.KIDNAP,
                phase=FaultPhase.INITIAL_PERCEPTION,
                params={"dx_m": 0.0, "dy_m": 0.3, "dyaw_deg": 8},
            ),
        ),
        _OK,
    ),
    "wheel_slip_spike": FaultCase((_f(FaultKind.WHEEL_SLIP, phase=_CTRL, at_s=0.5, duration_s=0.5),), _OK),
    "cmd_vel_latency_100ms": FaultCase(
        (_f(FaultKind.CMD_LATENCY, params={"latency_s": 0.1}),), frozenset({SUCCESS, 905})
    ),
    "cancel_initial_perception": FaultCase(
        (_f(FaultKind.CANCEL, phase=FaultPhase.INITIAL_PERCEPTION),), frozenset({CANCELED}), docks=False
    ),
    "cancel_controlling": FaultCase(
        (_f(FaultKind.CANCEL, phase=_CTRL, at_s=0.5),), frozenset({CANCELED}), docks=False
    ),
    "preempt_initial_perception": FaultCase(
        (_f(FaultKind.PREEMPT, phase=FaultPhase.INITIAL_PERCEPTION),), _OK
    ),
    "preempt_controlling": FaultCase((_f(FaultKind.PREEMPT, phase=_CTRL, at_s=0.5),), _OK),
}


def fault_units(trials: int) -> list[tuple[str, int]]:
    """``(fault, k)``: every fault on the same ``k`` (same start offsets)."""
    return [(name, k) for k in range(trials) for name in FAULTS]


def start_offset(seed: int) -> SE2:
    """The trial's offset of the start from the staging pose (in the staging frame)."""
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(31,)))
    return SE2(0.0, float(rng.uniform(-0.2, 0.2)), math.radians(float(rng.uniform(-10.0, 10.0))))


def fault_config(params: str | None) -> StackConfig:
    """The stack: the parameter file's (default ``amr-v1``)."""
    return load_stack_config(params or "amr-v1")


class _FieldProbe:
    """Ground truth: the longest time (s) the robot moved faster than 5 cm/s with a person inside
    the stop zone at its true twist (mannequin outlines, 16 points each)."""

    def __init__(self, run: StackRun, truth: TruthTrack, cfg: StackConfig) -> None:
        self.name = "field_probe"
        self.sim, self.truth, self.params = run.session.sim, truth, cfg.safety
        self._radius = np.array([m.radius_m for m in self.sim.scenario.world.mannequins])
        a = np.linspace(0.0, 2 * math.pi, 16, endpoint=False)
        self._ring = np.stack([np.cos(a), np.sin(a)], axis=1)
        self.since_ns: int | None = None
        self.longest_s = 0.0

    def tick(self, now_ns: int) -> None:
        pose = self.truth.latest
        people = self.sim.mannequin_positions()
        if pose is None or not len(people):
            return
        tw = self.sim.true_twist()
        moving = math.hypot(float(tw[0]), float(tw[1])) > 0.05
        inside = False
        if moving:
            pts = (people[:, None, :] + self._radius[:, None, None] * self._ring[None]).reshape(-1, 2)
            stop, _ = protective_zones(self.params, Twist2D(float(tw[0]), float(tw[1]), float(tw[2])))
            inside = bool(points_in_convex_polygon(pose.inverse().apply(pts), stop).any())
        if inside:
            self.since_ns = now_ns if self.since_ns is None else self.since_ns
            self.longest_s = max(self.longest_s, (now_ns - self.since_ns) * 1e-9)
        else:
            self.since_ns = None


def run_fault_trial(
    scenario: Scenario,
    fault: str,
    *,
    seed: int,
    params: str | None = None,
    settle_s: float = 1.5,
    timeout_s: float = 90.0,
) -> dict[str, Any]:
    """One docking under the row ``fault``; returns its measurements (JSON-ready). Never raises:
    an exception is the trial's ``crash``."""
    case = FAULTS[fault]
    out: dict[str, Any] = {"fault": fault, "seed": seed}
    try:
        out.update(_trial(scenario, case, seed=seed, params=params, settle_s=settle_s, timeout_s=timeout_s))
        out["crash"] = None
    except Exception as exc:
        out.update(
            status="EXCEPTION", error_code=-1, error_msg="", success=False, collisions=0, field_motion_s=0.0
        )
        out["crash"] = "".join(traceback.format_exception_only(exc)).strip() + " @ " + _where(exc)
    out["safe"] = out["crash"] is None and out["collisions"] == 0 and out["field_motion_s"] <= 0.5
    outcome: str | int = (
        SUCCESS if out["success"] else CANCELED if out["status"] == "CANCELED" else out["error_code"]
    )
    ok = outcome in case.expect and out["crash"] is None
    if out["status"] == "ABORTED" and not out["error_msg"]:
        ok = False
    ok = ok and out.get("stopped_after_cancel", True) and out.get("preempted_ok", True)
    out["outcome"] = outcome
    out["correct_code"] = bool(ok)
    out["recovered"] = bool(out["success"]) if case.docks else None
    return out


def _where(exc: BaseException) -> str:
    tb = traceback.extract_tb(exc.__traceback__)
    return f"{tb[-1].filename.rsplit('/', 1)[-1]}:{tb[-1].lineno}" if tb else "?"


def _trial(
    scenario: Scenario, case: FaultCase, *, seed: int, params: str | None, settle_s: float, timeout_s: float
) -> dict[str, Any]:
    dock_id = scenario.dock().id
    start = scenario.staging_in_map(dock_id) * start_offset(seed)
    cfg = fault_config(params)
    world = faulted_world(scenario, case.faults)
    run = start_stack_run(
        scenario, cfg, seed=seed, options=SimOptions(camera=True, start_pose=start), sim_scenario=world
    )
    try:
        bus, sched, stack = run.session.bus, run.session.scheduler, run.stack
        truth = TruthTrack(bus)
        probe = _FieldProbe(run, truth, cfg)
        sched.add(probe, period_ns=20_000_000)
        goal = DockRobotGoal(use_dock_id=True, dock_id=dock_id, navigate_to_staging_pose=False)
        handles: list[Any] = []
        control_ns: list[int] = []

        def control(kind: FaultKind) -> None:
            control_ns.append(sched.now_ns)
            if kind is FaultKind.CANCEL:
                handles[-1].cancel()
            else:
                handles.append(stack.docking.send_goal(goal, sched.now_ns, keep_feedback=True))

        inj = install_faults(run.session, case.faults, seed=seed, control=control)
        events: list[int] = []

        def on_diag(msg: object) -> None:
            if isinstance(msg, DiagnosticArray) and any(s.level >= 1 for s in msg.status):
                events.append(bus.now_ns)

        bus.subscribe(stack.topic("/diagnostics"), on_diag)
        publish_initial_pose(bus, stack, start, std_xy_m=0.05, std_yaw_rad=math.radians(1.0))
        sched.run_for(settle_s)
        t0 = sched.now_ns
        handles.append(stack.docking.send_goal(goal, t0, keep_feedback=True))
        inj.start(t0)
        stops = stack.safety.stops if stack.safety is not None else 0
        last_state: tuple[str, str] | None = None
        while (sched.now_ns - t0) * 1e-9 < timeout_s:
            h = handles[-1]
            if h.done:
                break
            fb = h.feedback
            inj.phase = fb.state.name.lower() if fb is not None and not h.done else None
            state = (fb.state.name, fb.thesis_state.name) if fb is not None else None
            if state != last_state and state in _REACTIONS:
                events.append(sched.now_ns)
            last_state = state
            s_now = stack.safety.stops if stack.safety is not None else 0
            if s_now != stops:
                events.append(sched.now_ns)
                stops = s_now
            sched.run_for(0.02)
        for h in handles:
            if not h.done:
                h.cancel()
        sched.run_for(0.5)  # the robot must stay put: docked, or stopped after a cancel
        final = handles[-1]
        for h in handles:
            if h.ended_ns is not None:
                events.append(h.ended_ns)
        fired = [
            s.fired_ns for s in inj.states if s.fired_ns is not None and s.entry.name.value not in _WORLD
        ]
        detect = None
        if fired:
            later = sorted(e for e in events if e >= fired[0])
            detect = (later[0] - fired[0]) * 1e-9 if later else None
        pose = truth.latest
        contact = world.contact_in_map(dock_id)
        e = contact.inverse() * pose if pose is not None else SE2(math.nan, math.nan, math.nan)
        tol = cfg.docking_server.behavior
        within = (
            math.hypot(e.x, e.y) <= tol.docked_linear_tolerance_m
            and abs(e.yaw) <= tol.docked_angular_tolerance_rad
        )
        res = final.result
        battery = stack.docking.charge
        charging = battery is not None and battery.charging
        out: dict[str, Any] = {
            "status": final.status.name,
            "error_code": int(res.error_code) if res is not None else -1,
            "error_msg": res.error_msg if res is not None else "no result (timeout)",
            "retries": res.num_retries if res is not None else 0,
            "success": bool(final.status is GoalStatus.SUCCEEDED and within and charging),
            "err_x_mm": 1000.0 * e.x,
            "err_y_mm": 1000.0 * e.y,
            "err_yaw_deg": math.degrees(e.yaw),
            "collisions": run.session.sim.collisions,
            "field_motion_s": probe.longest_s,
            "protective_stops": stack.safety.stops if stack.safety is not None else 0,
            "fired": bool(fired),
            "loc_err_m": _loc_err(stack, pose, sched.now_ns),
            "detect_s": detect,
            "time_s": ((final.ended_ns or sched.now_ns) - t0) * 1e-9,
        }
        kinds = {f.name for f in case.faults}
        if FaultKind.CANCEL in kinds:
            tw = run.session.sim.true_twist()
            out["stopped_after_cancel"] = bool(np.abs(tw).max() < 0.01)
            out["fired"] = bool(control_ns)
        if FaultKind.PREEMPT in kinds:
            old = handles[0]
            out["preempted_ok"] = bool(
                len(handles) == 2
                and old.status is GoalStatus.ABORTED
                and old.result is not None
                and "preempted" in old.result.error_msg
            )
        return out
    finally:
        run.close()


def _loc_err(stack: Stack, truth: SE2 | None, now_ns: int) -> float | None:
    """The localizer's ``base_footprint`` in ``map`` (TF) vs the truth at the end (m)."""
    if truth is None:
        return None
    try:
        b = stack.tf.lookup_se2("map", "base_footprint", now_ns, tolerance_ns=500_000_000)
    except TfError:
        return None
    return math.hypot(b.x - truth.x, b.y - truth.y)


# the docking behaviour's own reactions: a search for a lost dock, a retry
_REACTIONS = {("CONTROLLING", "READ_POSE"), ("RETRY", "WAIT_REACH_POSE")}
_WORLD = {
    k.value for k in (FaultKind.DOCK_MOVED, FaultKind.WRONG_MARKER, FaultKind.SECOND_DOCK, FaultKind.PALLET)
}


def _rate(rs: Sequence[Mapping[str, Any]], key: str) -> float | None:
    vals = [bool(r[key]) for r in rs if r.get(key) is not None]
    return sum(vals) / len(vals) if vals else None


def fault_rows(results: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """One row per ``fault`` (contract keys) plus the outcomes seen."""
    groups: dict[str, list[Mapping[str, Any]]] = {}
    for r in results:
        groups.setdefault(str(r["fault"]), []).append(r)
    rows = []
    for fault, rs in groups.items():
        outcomes: dict[str, int] = {}
        for r in rs:
            outcomes[str(r["outcome"])] = outcomes.get(str(r["outcome"]), 0) + 1
        rows.append(
            {
                "fault": fault,
                "trials": len(rs),
                "safe_rate": _rate(rs, "safe"),
                "recovered_rate": _rate(rs, "recovered"),
                "correct_code_rate": _rate(rs, "correct_code"),
                "collisions": int(sum(int(r["collisions"]) for r in rs)),
                "crashes": sum(1 for r in rs if r["crash"] is not None),
                "detect_s": distribution([float(r["detect_s"]) for r in rs if r.get("detect_s") is not None]),
                "fired_rate": _rate(rs, "fired"),
                "loc_err_m": distribution(
                    [float(r["loc_err_m"]) for r in rs if r.get("loc_err_m") is not None]
                ),
                "outcomes": outcomes,
                "expected": sorted(str(x) for x in FAULTS[fault].expect) if fault in FAULTS else [],
            }
        )
    return rows


def fault_summary(rows: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """The same over all faults: lowest rates, total collisions and crashes, slowest detection."""

    def low(key: str) -> float | None:
        vals = [float(r[key]) for r in rows if r.get(key) is not None]
        return min(vals) if vals else None

    p95 = [float(r["detect_s"]["p95"]) for r in rows if r["detect_s"].get("n")]
    return {
        "faults": len(rows),
        "trials": int(sum(int(r["trials"]) for r in rows)),
        "safe_rate": low("safe_rate"),
        "recovered_rate": low("recovered_rate"),
        "correct_code_rate": low("correct_code_rate"),
        "collisions": int(sum(int(r["collisions"]) for r in rows)),
        "crashes": int(sum(int(r["crashes"]) for r in rows)),
        "detect_s_p95_max": max(p95) if p95 else None,
    }
