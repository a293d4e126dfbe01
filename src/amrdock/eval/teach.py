"""``amrdock teach``: commission a dock in simulation (the teach-in), writing its taught observation.

The commissioning run, as an integrator does it on a real site:

1. **The robot is put at the true contact pose.** On a real site a person pushes it onto the
   contacts; here the simulator teleports it there (the only ground truth the teach-in uses: the
   person's placement). It is told its pose (``/initialpose``) and stands ``settle_s``; its
   ``base_footprint`` in ``odom`` then is the *taught pose*.
2. It stands ``hold_s`` more, undocks (UndockRobot: straight back out to the staging pose) and
   stands ``hold_s`` there, the camera perceiving the dock the whole way. Every frame's marker
   detections and the odometry pose at its stamp are recorded.
3. **The frames are replayed in reverse**, staging to contact, through a fresh dock pose filter
   of the stack's own kind and parameters (nominal camera extrinsic, the camera's CameraInfo):
   the sequence a docking sees, far to near. The taught observation is the filter's final
   estimate referred to the taught pose: ``dock_contact`` in the taught ``base_footprint``.
   ``frames`` is the number of frames fused; ``spread`` the per-frame standard deviation of the
   raw measurements at the contact.

Why the replay: at the contact only the centre marker of a V dock is in view, and a single
frontal marker confuses yaw with a lateral shift (a rotation about the marker), so the average at
the contact alone (returned as ``at_contact``, for comparison) is not what a docking's filter
converges on: there the frames with the wings in view fix yaw and the near frames, weighted most
(the filter discounts frames by the odometry travelled since), fix the position. Replayed far to
near, the teach-in's filter weights its frames as a docking does, and odometry enters only
between each frame and the taught pose, as in a docking (a real out-and-back drive would add the
odometry error of the way back).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from amrdock.config.scenario import Scenario
from amrdock.docking import UndockRobotGoal
from amrdock.docking.teach import TaughtDock, taught_dock_from_observations
from amrdock.eval.stackrun import publish_initial_pose, start_stack_run
from amrdock.geometry.se2 import SE2
from amrdock.perception.camera import PinholeCamera
from amrdock.perception.detector import Detection
from amrdock.perception.dock_pose import DockPoseEstimate, DockPoseEstimator
from amrdock.sim.simulator import SimOptions
from amrdock.stack.action import GoalStatus
from amrdock.stack.config import StackConfig, load_stack_config
from amrdock.stack.tf import TfError

__all__ = ["TeachResult", "teach_dock"]

FRAME_POLL_S = 1.0 / 30.0  # twice the camera rate: every image's detections are seen


@dataclass(frozen=True, slots=True)
class TeachResult:
    """A commissioning run: the taught observation, the raw average at the contact alone
    (``at_contact``, for comparison), the undock's status and the run's sim time (s)."""

    taught: TaughtDock
    at_contact: TaughtDock | None
    undock_status: str
    sim_time_s: float


@dataclass(frozen=True, slots=True)
class _Frame:
    stamp_s: float
    detections: tuple[Detection, ...]
    base_in_odom: SE2
    at_contact: bool


def _replay(frames: list[_Frame], estimator: DockPoseEstimator) -> DockPoseEstimate | None:
    """Feed ``frames`` to ``estimator`` last to first, on a mirrored clock (time runs forward)."""
    t_end = frames[-1].stamp_s
    est: DockPoseEstimate | None = None
    for f in reversed(frames):
        e = estimator.update(f.detections, now_s=t_end - f.stamp_s, base_in_fixed=f.base_in_odom)
        est = e if e is not None else est
    return est


def teach_dock(
    scenario: Scenario,
    dock_id: str | None = None,
    *,
    config: StackConfig | None = None,
    seed: int = 0,
    settle_s: float = 1.5,
    hold_s: float = 1.5,
    timeout_s: float = 30.0,
) -> TeachResult:
    """Commission dock ``dock_id`` (default: the scenario's first) of ``scenario`` (see the module).

    Raises:
        RuntimeError: the dock was not seen at the contact, or undocking failed.
    """
    dock = scenario.dock(dock_id)
    contact = scenario.contact_in_map(dock.id)
    cfg = config if config is not None else load_stack_config("amr-v1")
    run = start_stack_run(scenario, cfg, seed=seed, options=SimOptions(camera=True, start_pose=contact))
    try:
        bus, sched, stack = run.session.bus, run.session.scheduler, run.stack
        perception = stack.perception
        if perception is None:
            raise RuntimeError("teach-in needs the stack's dock perception (stack.perception: true)")
        publish_initial_pose(bus, stack, contact, std_xy_m=0.005, std_yaw_rad=math.radians(0.2))
        sched.run_for(settle_s)
        taught_pose = stack.tf.lookup_se2("odom", "base_footprint", None)
        frames: list[_Frame] = []
        seen: tuple[int, tuple[Detection, ...]] | None = None

        def record(duration_s: float, *, at_contact: bool) -> None:
            nonlocal seen
            end = sched.now_ns + round(duration_s * 1e9)
            while sched.now_ns < end:
                sched.run_for(FRAME_POLL_S)
                last = perception.last_detections
                if last is None or last is seen:
                    continue
                seen = last
                try:
                    base = stack.tf.lookup_se2("odom", "base_footprint", last[0])
                except TfError:
                    continue
                frames.append(_Frame(last[0] * 1e-9, last[1], base, at_contact))

        record(hold_s, at_contact=True)
        h = stack.docking.send_undock(UndockRobotGoal(max_undocking_time_s=timeout_s), sched.now_ns)
        t0 = sched.now_ns
        while not h.done and sched.now_ns - t0 < timeout_s * 1e9:
            record(0.1, at_contact=False)
        if h.status is not GoalStatus.SUCCEEDED:
            raise RuntimeError(f"teach-in: undocking ended {h.status.name}: {h.result}")
        record(hold_s, at_contact=False)
        info = perception.camera_info
        if info is None or not any(f.at_contact and f.detections for f in frames):
            raise RuntimeError(f"teach-in: dock {dock.id!r} was not seen from its contact pose")
        optical_in_base = stack.tf.lookup("base_footprint", info.header.frame_id)
        estimator = DockPoseEstimator(
            perception.dock_type.rig(),
            PinholeCamera.from_camera_info(info),
            optical_in_base,
            cfg.dock_perception.dock,
        )
        final = _replay(frames, estimator)
        if final is None:
            raise RuntimeError(f"teach-in: no dock estimate from the {len(frames)} frames")
        # the raw per-frame measurements at the contact: their spread, and their plain average
        near = []
        for f in frames:
            if f.at_contact:
                for m in estimator.measure(f.detections, f.base_in_odom)[:1]:
                    c = taught_pose.inverse() * SE2(float(m.z[0]), float(m.z[1]), float(m.z[2]))
                    near.append((c.x, c.y, c.yaw))
        at_contact = taught_dock_from_observations(np.array(near)) if near else None
        c = taught_pose.inverse() * final.contact_in_fixed
        taught = TaughtDock(
            contact_in_base=(c.x, c.y, c.yaw),
            spread=at_contact.spread if at_contact is not None else (0.0, 0.0, 0.0),
            frames=sum(1 for f in frames if f.detections),
            note=(
                f"{scenario.id} dock {dock.id}: commissioning run (seed {seed}), placed at the contact, "
                "undocked to staging, frames replayed staging to contact"
            ),
        )
        return TeachResult(taught, at_contact, h.status.name, sched.now_ns * 1e-9)
    finally:
        run.close()
