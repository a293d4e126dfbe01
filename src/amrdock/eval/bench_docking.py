"""``amrdock bench docking``: the last metre (thesis 5.3) with the stack in the loop.

Each trial puts the robot at the dock's staging pose moved by a random offset
(uniform ±0.3 m lateral, ±15 deg yaw, drawn from the trial's seed), gives it its
pose as ``/initialpose``, lets the localizer and the dock filter settle for
``settle_s``, and sends a DockRobot goal without navigation to the staging pose.
The stack (perception on the camera, the docking server with the controller
under test, protective fields, mux) drives; the battery charges when the contacts
close. Every controller runs the same trials (same offsets, same sensor noise).

Methods: the docking controllers ``thesis_p``, ``graceful``, ``amrdock``.
Conditions: ``default_noise`` (``benchmark_room-v1``'s V dock and noise),
``thesis_dock`` (``benchmark_room_single-v1``: the thesis's single 0.15 m marker),
``camera_real`` (``benchmark_room_camera_real-v1``: the same room through a wide-angle
lens, k1 = -0.3, a slightly wrong calibration and the real image formation),
``mount_error`` (``benchmark_room_mount-v1``: the camera 3 mm / 0.3 deg off its nominal
mount, the stack keeping the nominal extrinsic) and ``mount_error_taught`` (the same, docking
to the taught observation of one commissioning run, :func:`amrdock.eval.teach.teach_dock`,
seed ``COMMISSIONING_SEED``, independent of the trials and done once per process, as an
integrator commissions a dock once).

Per trial: success (DockRobot succeeded *and* the true error is within the
docked test's tolerance), the true final error of ``base_footprint`` in the dock
contact frame (x along the dock axis, y across, yaw), ``time_s`` from the goal to
the docked test (WAIT_FOR_CHARGE), ``bound_s`` (the kinematic lower bound for the
offset, :func:`~amrdock.control.docking.time_optimal_dock_bound`), retries and the
result code.
"""

from __future__ import annotations

import atexit
import functools
import math
import shutil
import tempfile
from collections.abc import Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from amrdock.config.scenario import Scenario, load_scenario
from amrdock.control.docking import time_optimal_dock_bound
from amrdock.docking.teach import TaughtDocks, taught_docks_yaml
from amrdock.eval.demo import run_docking
from amrdock.eval.probes import TruthTrack
from amrdock.eval.stackrun import publish_initial_pose, start_stack_run
from amrdock.eval.stats import distribution
from amrdock.eval.teach import teach_dock
from amrdock.geometry.se2 import SE2
from amrdock.sim.simulator import SimOptions
from amrdock.stack.config import StackConfig, load_stack_config
from amrdock.stack.nodes.docking import DockingControllerKind

__all__ = [
    "CONDITIONS",
    "METHODS",
    "TAUGHT_CONDITIONS",
    "commissioned_file",
    "docking_rows",
    "docking_units",
    "run_docking_trial",
]

METHODS = ("thesis_p", "graceful", "amrdock")
CONDITIONS: Mapping[str, str] = {
    "default_noise": "benchmark_room-v1",
    "thesis_dock": "benchmark_room_single-v1",
    "camera_real": "benchmark_room_camera_real-v1",
    "mount_error": "benchmark_room_mount-v1",
    "mount_error_taught": "benchmark_room_mount-v1",
    # not in the list: the calibration's principal-point error is a camera pan that no
    # marker view can tell from the robot's yaw; the teach-in cancels it as it does a mount error
    "camera_real_taught": "benchmark_room_camera_real-v1",
}
TAUGHT_CONDITIONS = frozenset({"mount_error_taught", "camera_real_taught"})  # dock to a taught observation
COMMISSIONING_SEED = 1_000_003  # the teach-in run's seed: not one of the trials'


BASELINES = ("thesis_p", "graceful")


def docking_units(trials: int, baseline_trials: int | None = None) -> list[tuple[str, str, int]]:
    """``(condition, method, k)``: every method on the same ``(condition, k)``; the
    baselines (``thesis_p``, ``graceful``, several times slower because of their
    retries) only on the first ``baseline_trials`` of each condition when given."""
    nb = trials if baseline_trials is None else baseline_trials
    return [
        (c, m, k) for c in CONDITIONS for k in range(trials) for m in METHODS if m not in BASELINES or k < nb
    ]


def docking_config(method: str, params: str | None, *, taught_file: str = "") -> StackConfig:
    """The stack of a method: the parameter file's (default ``amr-v1``) with the docking controller
    set (and, if given, the taught-docks file)."""
    cfg = load_stack_config(params or "amr-v1")
    ds = replace(cfg.docking_server, controller=DockingControllerKind(method))
    if taught_file:
        ds = replace(ds, taught_file=taught_file)
    return replace(cfg, docking_server=ds)


@functools.cache
def commissioned_file(scenario_id: str, dock_id: str, params: str | None) -> str:
    """Teach dock ``dock_id`` of built-in ``scenario_id`` once (per process) and return the path
    of the taught-docks file (in a temporary folder removed at exit)."""
    res = teach_dock(
        load_scenario(scenario_id),
        dock_id,
        config=load_stack_config(params or "amr-v1"),
        seed=COMMISSIONING_SEED,
    )
    folder = tempfile.mkdtemp(prefix="amrdock-taught-")
    atexit.register(shutil.rmtree, folder, True)
    path = Path(folder) / f"{scenario_id}.taught.yaml"
    path.write_text(taught_docks_yaml(TaughtDocks({dock_id: res.taught})))
    return str(path)


def staging_offset(seed: int) -> SE2:
    """The trial's offset of the start from the staging pose (in the staging frame)."""
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(13,)))
    return SE2(0.0, float(rng.uniform(-0.3, 0.3)), math.radians(float(rng.uniform(-15.0, 15.0))))


def run_docking_trial(
    scenario: Scenario,
    *,
    method: str,
    condition: str,
    seed: int,
    params: str | None = None,
    settle_s: float = 1.5,
    timeout_s: float = 60.0,
) -> dict[str, Any]:
    """One docking from a randomized staging pose; returns its measurements (JSON-ready)."""
    dock_id = scenario.dock().id
    staging = scenario.staging_in_map(dock_id)
    start = staging * staging_offset(seed)
    taught = commissioned_file(scenario.id, dock_id, params) if condition in TAUGHT_CONDITIONS else ""
    cfg = docking_config(method, params, taught_file=taught)
    run = start_stack_run(scenario, cfg, seed=seed, options=SimOptions(camera=True, start_pose=start))
    try:
        bus, sched, stack = run.session.bus, run.session.scheduler, run.stack
        truth = TruthTrack(bus)
        publish_initial_pose(bus, stack, start, std_xy_m=0.05, std_yaw_rad=math.radians(1.0))
        sched.run_for(settle_s)
        d = run_docking(stack, sched, truth, scenario, timeout_s=timeout_s)
        contact = scenario.contact_in_map(dock_id)
        tol = cfg.docking_server.behavior
        within = (
            math.hypot(d.err_x_mm, d.err_y_mm) <= 1000.0 * tol.docked_linear_tolerance_m
            and abs(math.radians(d.err_yaw_deg)) <= tol.docked_angular_tolerance_rad
        )
        return {
            "method": method,
            "condition": condition,
            "success": bool(d.succeeded and within),
            "status": d.status,
            "error_code": d.error_code,
            "error_msg": d.error_msg,
            "retries": d.retries,
            "err_x_mm": d.err_x_mm,
            "err_y_mm": d.err_y_mm,
            "err_yaw_deg": d.err_yaw_deg,
            "time_s": d.phases_s.get("WAIT_FOR_CHARGE", math.nan),
            "bound_s": time_optimal_dock_bound(start.inverse() * contact, run.session.sim.robot.limits),
            "collisions": run.session.sim.collisions,
            "charging": d.charging,
            "offset": [staging_offset(seed).y, staging_offset(seed).yaw],
        }
    finally:
        run.close()


def docking_rows(results: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """One row per ``method`` x ``condition`` (contract keys)."""
    groups: dict[tuple[str, str], list[Mapping[str, Any]]] = {}
    for r in results:
        groups.setdefault((r["method"], r["condition"]), []).append(r)
    rows = []
    for (method, condition), rs in groups.items():
        ok = [r for r in rs if r["success"]]
        row: dict[str, Any] = {"method": method, "condition": condition, "trials": len(rs)}
        row["success_rate"] = len(ok) / len(rs)
        for key in ("err_x_mm", "err_y_mm", "err_yaw_deg"):
            row[key] = distribution([abs(float(r[key])) for r in rs])
        row["time_s"] = distribution([float(r["time_s"]) for r in ok if math.isfinite(float(r["time_s"]))])
        row["bound_s"] = distribution([float(r["bound_s"]) for r in rs])
        row["retries"] = distribution([float(r["retries"]) for r in rs])
        codes: dict[str, int] = {}
        for r in rs:
            codes[str(r["error_code"])] = codes.get(str(r["error_code"]), 0) + 1
        row["codes"] = codes
        row["collisions"] = int(sum(int(r["collisions"]) for r in rs))
        rows.append(row)
    return rows
