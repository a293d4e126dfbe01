"""A tiny scripted world for the docking behaviours: a kinematic omnidirectional base, a navigator
that arrives after a few steps, a proportional docking controller, a dock estimate that can be
hidden, and a charger. Pure Python; ``map`` and the fixed frame coincide."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

from amrdock.control.interfaces import Twist2D
from amrdock.docking import (
    ApproachAndDock,
    ChargeState,
    ControllerReport,
    ControllerStatus,
    DockEstimate,
    DockingCommands,
    DockingInputs,
    NavReport,
)
from amrdock.geometry.se2 import SE2
from amrdock.perception.docks import DockDatabase, parse_dock_database
from amrdock.stack.action import GoalStatus

DT_S = 0.05
DOCK_IN_MAP = SE2(5.0, 2.0, math.pi / 2)
CONTACT_IN_DOCK = SE2(0.9, 0.0, math.pi)
STAGING_OFFSET_M = 1.0
CONTACT_IN_MAP = DOCK_IN_MAP * CONTACT_IN_DOCK
STAGING_IN_MAP = DOCK_IN_MAP * SE2(0.9 + STAGING_OFFSET_M, 0.0, math.pi)


def database(*, two_types: bool = False) -> DockDatabase:
    marker = {
        "id": 7,
        "dictionary": "DICT_5X5_250",
        "size_m": 0.18,
        "contact_in_marker_xyz": [0.0, -0.35, 0.9],
        "contact_in_marker_rpy": [1.5708, 0.0, -1.5708],
    }
    vee = {
        "plugin": "amrdock::ArucoMarkerDock",
        "contact_in_dock": [CONTACT_IN_DOCK.x, CONTACT_IN_DOCK.y, CONTACT_IN_DOCK.yaw],
        "staging_offset_m": STAGING_OFFSET_M,
        "markers": [marker],
    }
    params: dict[str, object] = {
        "dock_plugins": ["vee", "flat"] if two_types else ["vee"],
        "docks": ["dock_1"],
        "vee": vee,
        "dock_1": {"type": "vee", "frame": "map", "pose": [DOCK_IN_MAP.x, DOCK_IN_MAP.y, DOCK_IN_MAP.yaw]},
    }
    if two_types:
        params["flat"] = {**vee, "staging_offset_m": 0.5}
    return parse_dock_database({"docking_server": {"ros__parameters": params}}, file="<test>")


def integrate(pose: SE2, twist: Twist2D, dt_s: float) -> SE2:
    """Exact enough for small steps: body twist applied at the mid-step heading."""
    return pose * SE2(twist.vx_mps * dt_s, twist.vy_mps * dt_s, twist.wz_rps * dt_s)


def p_controller(target_in_base: SE2, *, gain: float = 1.5, vmax: float = 0.3) -> tuple[Twist2D, bool]:
    """An omnidirectional proportional law: (twist, reached within 1 mm / 0.02 deg)."""
    vx, vy = gain * target_in_base.x, gain * target_in_base.y
    n = math.hypot(vx, vy)
    if n > vmax:
        vx, vy = vx * vmax / n, vy * vmax / n
    wz = max(-0.5, min(0.5, gain * target_in_base.yaw))
    reached = math.hypot(target_in_base.x, target_in_base.y) < 1e-3 and abs(target_in_base.yaw) < 3.5e-4
    return (Twist2D() if reached else Twist2D(vx, vy, wz)), reached


@dataclass
class World:
    """Steps ``behavior`` every ``DT_S`` and plays the world's side.

    ``visible(world)``: whether perception sees the dock now. ``nav_steps``: steps until the
    navigator arrives (teleports to the goal); ``nav_outcome``: its terminal status.
    ``controller_outcome``: ``None`` for the P law, or a status to report every step.
    ``charger(world)``: the charge state now.
    """

    behavior: ApproachAndDock
    robot: SE2 = field(default_factory=lambda: SE2(0.0, 0.0, 0.0))
    t_s: float = 0.0
    visible: Callable[[World], bool] = lambda w: True
    nav_steps: int = 10
    nav_outcome: GoalStatus = GoalStatus.SUCCEEDED
    controller_outcome: ControllerStatus | None = None
    charger: Callable[[World], ChargeState | None] = lambda w: ChargeState(
        charging=w.at_contact(), current_a=2.0 if w.at_contact() else 0.0
    )
    cancel: bool = False
    estimate: DockEstimate | None = None
    nav: tuple[int, SE2, int] | None = None  # request id, goal in map, steps left
    nav_report: NavReport | None = None
    ctrl_report: ControllerReport | None = None
    sent_nav: list[tuple[float, int, SE2]] = field(default_factory=list)
    cancelled_nav: list[int] = field(default_factory=list)
    log: list[tuple[float, DockingCommands]] = field(default_factory=list)

    def at_contact(self, tol_m: float = 0.01) -> bool:
        d = self.robot.inverse() * CONTACT_IN_MAP
        return math.hypot(d.x, d.y) < tol_m

    def inputs(self) -> DockingInputs:
        if self.visible(self):
            self.estimate = DockEstimate(contact_in_fixed=CONTACT_IN_MAP, stamp_s=self.t_s)
        return DockingInputs(
            robot_in_fixed=self.robot,
            robot_in_map=self.robot,
            dock_estimate=self.estimate,
            nav=self.nav_report,
            controller=self.ctrl_report,
            charge=self.charger(self),
            cancel_requested=self.cancel,
        )

    def step(self) -> DockingCommands:
        cmds = self.behavior.step(self.t_s, self.inputs())
        self.log.append((self.t_s, cmds))
        if cmds.cancel_nav is not None:
            self.cancelled_nav.append(cmds.cancel_nav)
            if self.nav is not None and self.nav[0] == cmds.cancel_nav:
                self.nav = None
                self.nav_report = NavReport(request_id=cmds.cancel_nav, status=GoalStatus.CANCELED)
        if cmds.send_nav is not None:
            self.sent_nav.append((self.t_s, cmds.send_nav.request_id, cmds.send_nav.pose_in_map))
            self.nav = (cmds.send_nav.request_id, cmds.send_nav.pose_in_map, self.nav_steps)
            self.nav_report = None
        twist = cmds.cmd_twist
        if cmds.controller is not None:
            c = cmds.controller
            twist, reached = p_controller(c.target_in_base)
            status = ControllerStatus.REACHED if reached else ControllerStatus.RUNNING
            if self.controller_outcome is not None:
                status = self.controller_outcome
                if status is not ControllerStatus.RUNNING:
                    twist = Twist2D()
            d = math.hypot(c.target_in_base.x, c.target_in_base.y)
            msg = "scripted failure" if status is ControllerStatus.FAILED else ""
            self.ctrl_report = ControllerReport(
                request_id=c.request_id, status=status, distance_m=d, message=msg
            )
        if twist is not None:
            self.robot = integrate(self.robot, twist, DT_S)
        elif self.nav is not None:  # navigation drives
            rid, goal, left = self.nav
            if left <= 0:
                self.nav = None
                if self.nav_outcome is GoalStatus.SUCCEEDED:
                    self.robot = goal
                    self.nav_report = NavReport(request_id=rid, status=GoalStatus.SUCCEEDED)
                else:
                    self.nav_report = NavReport(
                        request_id=rid, status=self.nav_outcome, error_code=208, error_msg="no valid path"
                    )
            else:
                self.nav = (rid, goal, left - 1)
        self.t_s = round(self.t_s + DT_S, 9)
        return cmds

    def run(self, until: Callable[[DockingCommands], bool], max_steps: int = 20000) -> DockingCommands:
        for _ in range(max_steps):
            cmds = self.step()
            if until(cmds) or cmds.finish is not None:
                return cmds
        raise AssertionError(f"not reached within {max_steps} steps (phase {self.behavior.phase.name})")

    def run_to_end(self, max_steps: int = 20000) -> DockingCommands:
        return self.run(lambda c: False, max_steps)

    def phases(self) -> list[str]:
        out: list[str] = []
        for _, c in self.log:
            if c.feedback is not None and (not out or out[-1] != c.feedback.state.name):
                out.append(c.feedback.state.name)
        return out
