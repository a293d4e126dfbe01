"""``docking_server``: DockRobot / UndockRobot for the stack (opennav_docking's role).

Hosts the pure behaviours of :mod:`amrdock.docking` (the approach-and-dock state
machine and the undock move) and one docking controller plugin of
:mod:`amrdock.control.docking`, chosen in config. Each tick it gathers what the
behaviour needs — the robot in ``odom`` and ``map`` from TF, the latest filtered
dock contact (``/dock_pose``, in ``odom``), the navigation goal's status, the
controller's last outcome, the battery (``/battery_state``) and cancel requests —
and carries out what it answers: NavigateToPose goals through the navigation
client it was given (an action client, as in Nav2), controller steps and twists
on ``/cmd_vel/docking`` (the mux), feedback and the result.
"""

from __future__ import annotations

import enum
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from amrdock.config import rule
from amrdock.control import Twist2D
from amrdock.control.docking import (
    AmrdockDockingParams,
    DockingController,
    DockingStatus,
    GracefulParams,
    ThesisPlanarParams,
    default_docking_registry,
)
from amrdock.docking import (
    ApproachAndDock,
    ChargeState,
    ControllerReport,
    ControllerStatus,
    DockCatalog,
    DockEstimate,
    DockingInputs,
    DockingParams,
    DockRobotFeedback,
    DockRobotGoal,
    DockRobotResult,
    NavReport,
    UndockBehavior,
    UndockInputs,
    UndockParams,
    UndockRobotGoal,
    UndockRobotResult,
)
from amrdock.docking.teach import TaughtDock, TaughtDocks, load_taught_docks, taught_target
from amrdock.geometry.se2 import SE2
from amrdock.geometry.se3 import yaw_from_quat
from amrdock.messages import BatteryState, Odometry, PoseWithCovarianceStamped, String, Twist, Vector3
from amrdock.stack.action import ActionServer, GoalHandle, GoalStatus
from amrdock.stack.node import NodeSpec, Outputs, Port
from amrdock.stack.nodes.navigation import NavigateToPoseFeedback, NavigateToPoseGoal, NavigateToPoseResult
from amrdock.stack.tf import TfError, TransformLookup

__all__ = [
    "PERCEPTION_RESET_TOPIC",
    "DockingControllerKind",
    "DockingNode",
    "DockingServerParams",
    "NavigateClient",
]

PERCEPTION_RESET_TOPIC = "/dock_perception/reset"  # = stack.nodes.perception.RESET_TOPIC

NavHandle = GoalHandle[NavigateToPoseGoal, NavigateToPoseFeedback, NavigateToPoseResult]
NavigateClient = Callable[[NavigateToPoseGoal, int], NavHandle]  # (goal, now_ns) -> handle


class DockingControllerKind(enum.Enum):
    """The registered docking controllers (:func:`amrdock.control.docking.default_docking_registry`)."""

    AMRDOCK = "amrdock"
    GRACEFUL = "graceful"
    THESIS_P = "thesis_p"


@dataclass(frozen=True, slots=True, kw_only=True)
class DockingServerParams:
    """``docking_server``: the controller in use and each plugin's parameters, the behaviours'
    parameters, and the node's rate (Hz) and TF tolerance (s).

    ``taught_file``: a taught-docks file (:mod:`amrdock.docking.teach`, written by ``amrdock
    teach``; ``""``: none). A DockRobot goal naming a taught dock id drives to reproduce its
    taught observation instead of the nominal contact."""

    controller: DockingControllerKind = DockingControllerKind.AMRDOCK
    controller_frequency: float = field(default=50.0, metadata=rule(gt=0.0, le=500.0))
    transform_tolerance_s: float = field(default=0.2, metadata=rule(gt=0.0, le=5.0))
    behavior: DockingParams = field(default_factory=DockingParams)
    undock: UndockParams = field(default_factory=UndockParams)
    amrdock: AmrdockDockingParams = field(default_factory=AmrdockDockingParams)
    graceful: GracefulParams = field(default_factory=GracefulParams)
    thesis_p: ThesisPlanarParams = field(default_factory=ThesisPlanarParams)
    taught_file: str = ""


def _se2(p: PoseWithCovarianceStamped) -> SE2:
    q = p.pose.pose.orientation
    return SE2(p.pose.pose.position.x, p.pose.pose.position.y, yaw_from_quat(np.array([q.x, q.y, q.z, q.w])))


def _twist_msg(t: Twist2D) -> Twist:
    return Twist(Vector3(t.vx_mps, t.vy_mps, 0.0), Vector3(0.0, 0.0, t.wz_rps))


class DockingNode:
    """DockRobot and UndockRobot over the stack (see the module docstring)."""

    def __init__(
        self,
        catalog: DockCatalog,
        tf: TransformLookup,
        navigate: NavigateClient,
        params: DockingServerParams | None = None,
        *,
        fixed_frame: str = "odom",
        name: str = "docking_server",
    ) -> None:
        self.tf, self.navigate = tf, navigate
        self.params = p = params or DockingServerParams()
        self.fixed_frame = fixed_frame
        plugin: object = {"amrdock": p.amrdock, "graceful": p.graceful, "thesis_p": p.thesis_p}[
            p.controller.value
        ]
        self.controller: DockingController = default_docking_registry().create(p.controller.value, plugin)
        self.behavior = ApproachAndDock(catalog, p.behavior)
        self.taught: TaughtDocks | None = None
        if p.taught_file:
            self.taught = load_taught_docks(p.taught_file)
            self.taught.check_known(catalog.docks)
        self._perception_entries = 0  # behaviour's INITIAL_PERCEPTION entries answered with a reset
        self.undock_behavior = UndockBehavior(catalog, p.undock)
        self.dock_server: ActionServer[DockRobotGoal, DockRobotFeedback, DockRobotResult] = ActionServer()
        self.undock_server: ActionServer[UndockRobotGoal, None, UndockRobotResult] = ActionServer()
        self.spec = NodeSpec(
            name,
            inputs=(
                Port("/dock_pose", PoseWithCovarianceStamped),
                Port("/odom", Odometry),
                Port("/battery_state", BatteryState),
            ),
            outputs=(Port("/cmd_vel/docking", Twist), Port(PERCEPTION_RESET_TOPIC, String)),
            period_ns=round(1e9 / p.controller_frequency),
        )
        self._tol_ns = round(p.transform_tolerance_s * 1e9)
        self._estimate: DockEstimate | None = None
        self._twist = Twist2D()
        self._charge: ChargeState | None = None
        self._nav: dict[int, NavHandle] = {}
        self._controller_req: int | None = None
        self._controller_report: ControllerReport | None = None
        self._pending_dock: GoalHandle[DockRobotGoal, DockRobotFeedback, DockRobotResult] | None = None
        self._pending_undock: GoalHandle[UndockRobotGoal, None, UndockRobotResult] | None = None
        self.docked_type: str | None = None

    @property
    def charge(self) -> ChargeState | None:
        """The last battery report (``None`` before the first)."""
        return self._charge

    # ------------------------------------------------------------------ actions
    def send_goal(
        self, goal: DockRobotGoal, now_ns: int, *, keep_feedback: bool = False
    ) -> GoalHandle[DockRobotGoal, DockRobotFeedback, DockRobotResult]:
        """DockRobot: accept ``goal`` (a running one is preempted); it starts at the next tick."""
        handle, old = self.dock_server.accept(goal, now_ns, keep_feedback=keep_feedback)
        if old is not None:
            self.dock_server.finish(
                old, GoalStatus.ABORTED, DockRobotResult(success=False, error_msg="preempted"), now_ns
            )
        self._pending_dock = handle
        return handle

    def send_undock(
        self, goal: UndockRobotGoal, now_ns: int
    ) -> GoalHandle[UndockRobotGoal, None, UndockRobotResult]:
        """UndockRobot: accept ``goal``; it starts at the next tick."""
        handle, old = self.undock_server.accept(goal, now_ns)
        if old is not None:
            self.undock_server.finish(
                old, GoalStatus.ABORTED, UndockRobotResult(success=False, error_msg="preempted"), now_ns
            )
        self._pending_undock = handle
        return handle

    # ----------------------------------------------------------------- messages
    def on_message(self, topic: str, msg: object, now_ns: int) -> Outputs:
        if isinstance(msg, PoseWithCovarianceStamped):
            if msg.header.frame_id == self.fixed_frame:
                self._estimate = DockEstimate(contact_in_fixed=_se2(msg), stamp_s=msg.header.stamp.to_s())
        elif isinstance(msg, Odometry):
            t = msg.twist.twist
            self._twist = Twist2D(t.linear.x, t.linear.y, t.angular.z)
        elif isinstance(msg, BatteryState):
            self._charge = ChargeState(
                charging=msg.power_supply_status == BatteryState.POWER_SUPPLY_STATUS_CHARGING,
                current_a=msg.current,
            )
        return []

    # -------------------------------------------------------------------- ticks
    def _pose(self, frame: str, now_ns: int) -> SE2 | None:
        try:
            return self.tf.lookup_se2(frame, "base_footprint", now_ns, tolerance_ns=self._tol_ns)
        except TfError:
            return None

    def on_tick(self, now_ns: int) -> Outputs:
        now_s = now_ns * 1e-9
        if self._pending_dock is not None:
            handle, self._pending_dock = self._pending_dock, None
            handle.status = GoalStatus.EXECUTING
            # a preempted goal's end was reported to its own handle by send_goal; it must not end
            # the new goal (``done`` belongs to the old one)
            self.behavior.start(handle.goal, now_s)
        if self._pending_undock is not None:
            uh, self._pending_undock = self._pending_undock, None
            uh.status = GoalStatus.EXECUTING
            udone = self.undock_behavior.start(uh.goal, now_s, current_dock_type=self.docked_type or "")
            if udone is not None:
                self.undock_server.finish(uh, udone.status, udone.result, now_ns)
        robot = self._pose(self.fixed_frame, now_ns)
        if robot is None:
            return []
        if self.dock_server.active is not None:
            return self._dock_step(now_ns, robot)
        if self.undock_server.active is not None:
            return self._undock_step(now_ns, robot)
        return []

    def _nav_report(self) -> NavReport | None:
        if not self._nav:
            return None
        rid = max(self._nav)
        h = self._nav[rid]
        res = h.result
        return NavReport(
            request_id=rid,
            status=h.status,
            error_code=int(res.error_code) if res is not None else 0,
            error_msg=res.error_msg if res is not None else "",
        )

    def taught_for(self, goal: DockRobotGoal) -> TaughtDock | None:
        """The taught observation of the goal's dock (``None``: untaught, or an ad-hoc dock pose)."""
        if self.taught is None or not goal.use_dock_id:
            return None
        return self.taught.docks.get(goal.dock_id)

    def _dock_step(self, now_ns: int, robot: SE2) -> Outputs:
        handle = self.dock_server.active
        assert handle is not None
        now_s = now_ns * 1e-9
        estimate = self._estimate
        taught = self.taught_for(handle.goal)
        if estimate is not None and taught is not None:  # drive to reproduce the taught observation
            estimate = DockEstimate(
                contact_in_fixed=taught_target(estimate.contact_in_fixed, taught), stamp_s=estimate.stamp_s
            )
        inputs = DockingInputs(
            robot_in_fixed=robot,
            robot_in_map=self._pose("map", now_ns),
            dock_estimate=estimate,
            nav=self._nav_report(),
            controller=self._controller_report,
            charge=self._charge,
            cancel_requested=handle.status is GoalStatus.CANCELING,
        )
        cmds = self.behavior.step(now_s, inputs)
        out: Outputs = []
        if self.behavior.perception_entries != self._perception_entries:
            # INITIAL_PERCEPTION entered: the dock filter forgets the far-away estimates of the approach
            self._perception_entries = self.behavior.perception_entries
            out.append((PERCEPTION_RESET_TOPIC, String(f"INITIAL_PERCEPTION {handle.goal.dock_id}")))
        if cmds.cancel_nav is not None and cmds.cancel_nav in self._nav:
            self._nav[cmds.cancel_nav].cancel()
        if cmds.send_nav is not None:
            self._nav[cmds.send_nav.request_id] = self.navigate(
                NavigateToPoseGoal(cmds.send_nav.pose_in_map), now_ns
            )
        if cmds.controller is not None:
            c = cmds.controller
            if c.request_id != self._controller_req:
                self.controller.reset()
                self._controller_req = c.request_id
            res = self.controller.compute(c.target_in_base, self._twist, now_s)
            status = {
                DockingStatus.RUNNING: ControllerStatus.RUNNING,
                DockingStatus.REACHED: ControllerStatus.REACHED,
                DockingStatus.FAILED: ControllerStatus.FAILED,
            }[res.status]
            self._controller_report = ControllerReport(
                request_id=c.request_id, status=status, distance_m=res.distance_m, message=res.failure.value
            )
            out.append(("/cmd_vel/docking", _twist_msg(res.twist)))
        elif cmds.cmd_twist is not None:
            out.append(("/cmd_vel/docking", _twist_msg(cmds.cmd_twist)))
        if cmds.feedback is not None:
            self.dock_server.publish_feedback(cmds.feedback)
        if cmds.finish is not None:
            if cmds.finish.result.success:
                self.docked_type = self.behavior.docked_type
            self.dock_server.finish(handle, cmds.finish.status, cmds.finish.result, now_ns)
            self._nav.clear()
            self._controller_req = None
        return out

    def _undock_step(self, now_ns: int, robot: SE2) -> Outputs:
        handle = self.undock_server.active
        assert handle is not None
        cmds = self.undock_behavior.step(
            now_ns * 1e-9,
            UndockInputs(
                robot_in_fixed=robot,
                charge=self._charge,
                cancel_requested=handle.status is GoalStatus.CANCELING,
            ),
        )
        out: Outputs = []
        if cmds.cmd_twist is not None:
            out.append(("/cmd_vel/docking", _twist_msg(cmds.cmd_twist)))
        if cmds.finish is not None:
            if cmds.finish.result.success:
                self.docked_type = None
            self.undock_server.finish(handle, cmds.finish.status, cmds.finish.result, now_ns)
        return out
