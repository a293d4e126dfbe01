"""The stack's actions over ROS 2: DockRobot / UndockRobot / NavigateToPose servers and a
NavigateToPose client, mapped onto :mod:`amrdock.stack.action` goal handles.

Types are Nav2's (``nav2_msgs/action/...``, from the ``nav2_msgs`` compat package when the
real one is absent), so a Nav2 client talks to these servers and the docking server talks to
Nav2's ``navigate_to_pose``. Action names are Nav2's: ``dock_robot``, ``undock_robot``,
``navigate_to_pose``.

Server side: a goal is handed to the stack node's ``send_goal`` (single-goal policy: a new
goal preempts the running one, which ends ABORTED "preempted", as in the core). After each of
the node's ticks :meth:`_Bridge.poll` forwards cancel requests (the ROS goal's
``is_cancel_requested`` -> :meth:`GoalHandle.cancel`), publishes new feedback, and ends the ROS
goal with the core's terminal status and result. The execute callback is a coroutine that
awaits that end (the executor resumes it on every spin).

Client side: :class:`NavigateToPoseClient` is a
:data:`amrdock.stack.nodes.docking.NavigateClient`: it returns a core goal handle at once
and fills in its status and result from the ROS action's responses; the core's ``cancel()``
(status CANCELING) is sent as a ROS cancel request by :meth:`NavigateToPoseClient.poll`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Generic, TypeVar

import numpy as np
from rclpy.action import ActionClient, ActionServer, CancelResponse, GoalResponse
from rclpy.node import Node as RosNode
from rclpy.task import Future

from amrdock import messages as m
from amrdock.docking import (
    DockRobotFeedback,
    DockRobotGoal,
    DockRobotResult,
    UndockRobotGoal,
    UndockRobotResult,
)
from amrdock.geometry.se2 import SE2
from amrdock.geometry.se3 import quat_from_yaw, yaw_from_quat
from amrdock.stack.action import GoalHandle, GoalStatus
from amrdock.stack.nodes.docking import DockingNode
from amrdock.stack.nodes.navigation import (
    NavErrorCode,
    NavigateToPoseFeedback,
    NavigateToPoseGoal,
    NavigateToPoseResult,
    NavigationNode,
)
from amrdock_ros.convert import ros_class, to_ros

__all__ = [
    "DockingActions",
    "NavHandle",
    "NavigateToPoseClient",
    "NavigationActions",
    "pose_stamped_from_se2",
    "se2_from_pose_stamped",
]

DOCK_ACTION = "nav2_msgs/action/DockRobot"
UNDOCK_ACTION = "nav2_msgs/action/UndockRobot"
NAV_ACTION = "nav2_msgs/action/NavigateToPose"

G = TypeVar("G")
F = TypeVar("F")
R = TypeVar("R")


def se2_from_pose_stamped(p: Any) -> SE2:
    """The planar pose ``(x, y, yaw)`` of a ``geometry_msgs/PoseStamped`` (its frame is the caller's)."""
    q = p.pose.orientation
    return SE2(p.pose.position.x, p.pose.position.y, yaw_from_quat(np.array([q.x, q.y, q.z, q.w])))


def pose_stamped_from_se2(pose: SE2, frame_id: str, stamp_ns: int) -> Any:
    """A ``geometry_msgs/PoseStamped`` of a planar pose in ``frame_id`` at ``stamp_ns``."""
    msg = m.PoseStamped(
        m.Header(m.Time.from_ns(stamp_ns), frame_id),
        m.Pose(m.Point(pose.x, pose.y, 0.0), m.Quaternion.from_array(quat_from_yaw(pose.yaw))),
    )
    return to_ros(msg)


def _duration(seconds: float) -> Any:
    d = ros_class("builtin_interfaces/msg/Duration")()
    s = max(0.0, seconds)
    d.sec = math.floor(s)
    d.nanosec = min(round((s - d.sec) * 1e9), 999_999_999)
    return d


@dataclass
class _Active(Generic[G, F, R]):
    ros_goal: Any
    core: GoalHandle[G, F, R]
    done: Future
    feedback_sent: object | None = None


class _Bridge(Generic[G, F, R]):
    """One rclpy ActionServer in front of a core action (goal -> handle, poll after ticks)."""

    def __init__(
        self,
        node: RosNode,
        type_name: str,
        action_name: str,
        *,
        send: Callable[[Any, int], GoalHandle[G, F, R]],
        feedback: Callable[[F], Any] | None,
        result: Callable[[R | None, GoalStatus], Any],
        now_ns: Callable[[], int],
    ) -> None:
        self.action_type = ros_class(type_name)
        self._send, self._feedback, self._result, self._now = send, feedback, result, now_ns
        self._active: list[_Active[G, F, R]] = []
        self.goals = 0
        self.server = ActionServer(
            node,
            self.action_type,
            action_name,
            execute_callback=self._execute,
            goal_callback=lambda _req: GoalResponse.ACCEPT,
            cancel_callback=lambda _gh: CancelResponse.ACCEPT,
        )

    async def _execute(self, ros_goal: Any) -> Any:
        core = self._send(ros_goal.request, self._now())
        self.goals += 1
        entry: _Active[G, F, R] = _Active(ros_goal, core, Future())
        self._active.append(entry)
        return await entry.done

    def poll(self, _now_ns: int = 0) -> None:
        """Forward cancel requests and feedback; end the ROS goals whose core goal has ended."""
        keep: list[_Active[G, F, R]] = []
        for e in self._active:
            core, rg = e.core, e.ros_goal
            if rg.is_cancel_requested and not core.done and core.status is not GoalStatus.CANCELING:
                core.cancel()
            if (
                self._feedback is not None
                and core.feedback is not None
                and core.feedback is not e.feedback_sent
            ):
                e.feedback_sent = core.feedback
                if rg.is_active:
                    rg.publish_feedback(self._feedback(core.feedback))
            if not core.done:
                keep.append(e)
                continue
            res = self._result(core.result, core.status)
            if core.status is GoalStatus.SUCCEEDED:
                rg.succeed()
            elif core.status is GoalStatus.CANCELED and rg.is_cancel_requested:
                rg.canceled()
            else:
                rg.abort()
            e.done.set_result(res)
        self._active = keep

    def destroy(self) -> None:
        self.server.destroy()


class DockingActions:
    """``dock_robot`` and ``undock_robot`` (nav2_msgs) served by a :class:`DockingNode`."""

    def __init__(self, ros: RosNode, docking: DockingNode, now_ns: Callable[[], int]) -> None:
        dock_t: Any = ros_class(DOCK_ACTION)
        undock_t: Any = ros_class(UNDOCK_ACTION)

        def dock_goal(req: Any) -> DockRobotGoal:
            return DockRobotGoal(
                use_dock_id=bool(req.use_dock_id),
                dock_id=str(req.dock_id),
                dock_pose=se2_from_pose_stamped(req.dock_pose),
                dock_type=str(req.dock_type),
                max_staging_time_s=float(req.max_staging_time),
                navigate_to_staging_pose=bool(req.navigate_to_staging_pose),
            )

        def dock_feedback(fb: DockRobotFeedback) -> Any:
            msg = dock_t.Feedback()
            msg.state = int(fb.state)
            msg.docking_time = _duration(fb.docking_time_s)
            msg.num_retries = int(fb.num_retries)
            return msg

        def dock_result(res: DockRobotResult | None, status: GoalStatus) -> Any:
            msg = dock_t.Result()
            if res is None:
                msg.success, msg.error_code, msg.error_msg = (
                    False,
                    999,
                    f"ended {status.name} without a result",
                )
            else:
                msg.success, msg.error_code = bool(res.success), int(res.error_code)
                msg.num_retries, msg.error_msg = int(res.num_retries), res.error_msg
            return msg

        def undock_result(res: UndockRobotResult | None, status: GoalStatus) -> Any:
            msg = undock_t.Result()
            if res is None:
                msg.success, msg.error_code, msg.error_msg = (
                    False,
                    999,
                    f"ended {status.name} without a result",
                )
            else:
                msg.success, msg.error_code, msg.error_msg = (
                    bool(res.success),
                    int(res.error_code),
                    res.error_msg,
                )
            return msg

        self.dock: _Bridge[DockRobotGoal, DockRobotFeedback, DockRobotResult] = _Bridge(
            ros,
            DOCK_ACTION,
            "dock_robot",
            send=lambda req, now: docking.send_goal(dock_goal(req), now),
            feedback=dock_feedback,
            result=dock_result,
            now_ns=now_ns,
        )
        self.undock: _Bridge[UndockRobotGoal, None, UndockRobotResult] = _Bridge(
            ros,
            UNDOCK_ACTION,
            "undock_robot",
            send=lambda req, now: docking.send_undock(
                UndockRobotGoal(
                    dock_type=str(req.dock_type), max_undocking_time_s=float(req.max_undocking_time)
                ),
                now,
            ),
            feedback=None,
            result=undock_result,
            now_ns=now_ns,
        )

    def poll(self, now_ns: int = 0) -> None:
        self.dock.poll(now_ns)
        self.undock.poll(now_ns)

    def destroy(self) -> None:
        self.dock.destroy()
        self.undock.destroy()


class NavigationActions:
    """``navigate_to_pose`` (nav2_msgs) served by amrdock's :class:`NavigationNode` (pose in ``map``)."""

    def __init__(self, ros: RosNode, nav: NavigationNode, now_ns: Callable[[], int]) -> None:
        nav_t: Any = ros_class(NAV_ACTION)

        def feedback(fb: NavigateToPoseFeedback) -> Any:
            msg = nav_t.Feedback()
            msg.current_pose = pose_stamped_from_se2(fb.current_pose, "map", now_ns())
            msg.navigation_time = _duration(fb.navigation_time_s)
            est = fb.estimated_time_remaining_s
            msg.estimated_time_remaining = _duration(est if math.isfinite(est) else 0.0)
            msg.number_of_recoveries = int(fb.number_of_recoveries)
            dist = fb.distance_remaining_m
            msg.distance_remaining = float(dist) if math.isfinite(dist) else 0.0
            return msg

        def result(res: NavigateToPoseResult | None, status: GoalStatus) -> Any:
            msg = nav_t.Result()
            if res is None:
                msg.error_code, msg.error_msg = (
                    int(NavErrorCode.UNKNOWN),
                    f"ended {status.name} without a result",
                )
            else:
                msg.error_code, msg.error_msg = int(res.error_code), res.error_msg
            return msg

        self.bridge: _Bridge[NavigateToPoseGoal, NavigateToPoseFeedback, NavigateToPoseResult] = _Bridge(
            ros,
            NAV_ACTION,
            "navigate_to_pose",
            send=lambda req, now: nav.send_goal(NavigateToPoseGoal(se2_from_pose_stamped(req.pose)), now),
            feedback=feedback,
            result=result,
            now_ns=now_ns,
        )

    def poll(self, now_ns: int = 0) -> None:
        self.bridge.poll(now_ns)

    def destroy(self) -> None:
        self.bridge.destroy()


NavHandle = GoalHandle[NavigateToPoseGoal, NavigateToPoseFeedback, NavigateToPoseResult]
_STATUS = {4: GoalStatus.SUCCEEDED, 5: GoalStatus.CANCELED, 6: GoalStatus.ABORTED}


class NavigateToPoseClient:
    """The docking server's approach through a ``navigate_to_pose`` action server (Nav2's, or
    amrdock's :class:`NavigationActions` in another process). Goal poses are sent in ``map``."""

    def __init__(
        self, ros: RosNode, action_name: str = "navigate_to_pose", *, server_timeout_s: float = 10.0
    ) -> None:
        self.ros = ros
        self.action_name = action_name
        self.client = ActionClient(ros, ros_class(NAV_ACTION), action_name)
        self.server_timeout_s = server_timeout_s  # wall time to wait for discovery of the server
        self._waiting: list[tuple[NavHandle, float]] = []  # goals held until the server is discovered
        self._next_id = 1
        self._ros_goals: dict[int, Any] = {}  # core goal id -> ROS ClientGoalHandle
        self._cancel_sent: set[int] = set()
        self.handles: list[NavHandle] = []
        self.sent = 0

    def __call__(self, goal: NavigateToPoseGoal, now_ns: int) -> NavHandle:
        handle: NavHandle = GoalHandle(self._next_id, goal, now_ns)
        self._next_id += 1
        self.handles.append(handle)
        if self.client.server_is_ready():
            self._send(handle)
        else:  # discovery may still be under way: poll() sends it, or aborts after the timeout
            self._waiting.append((handle, time.monotonic() + self.server_timeout_s))
        return handle

    def _send(self, handle: NavHandle) -> None:
        nav_t: Any = ros_class(NAV_ACTION)
        req = nav_t.Goal()
        req.pose = pose_stamped_from_se2(handle.goal.pose, "map", self._now())
        self.sent += 1
        self.client.send_goal_async(req).add_done_callback(lambda f: self._on_accepted(handle, f))

    def _now(self) -> int:
        return int(self.ros.get_clock().now().nanoseconds)

    def _end(self, handle: NavHandle, status: GoalStatus, code: int, text: str) -> None:
        if handle.done:
            return
        try:
            err = NavErrorCode(code)
        except ValueError:
            err, text = NavErrorCode.UNKNOWN, f"error code {code}: {text}"
        handle.status, handle.result, handle.ended_ns = status, NavigateToPoseResult(err, text), self._now()

    def _on_accepted(self, handle: NavHandle, fut: Future) -> None:
        gh = fut.result()
        if gh is None or not gh.accepted:
            self._end(handle, GoalStatus.ABORTED, NavErrorCode.UNKNOWN, "navigate_to_pose rejected the goal")
            return
        self._ros_goals[handle.goal_id] = gh
        if handle.status is GoalStatus.ACCEPTED:
            handle.status = GoalStatus.EXECUTING
        gh.get_result_async().add_done_callback(lambda f: self._on_result(handle, f))

    def _on_result(self, handle: NavHandle, fut: Future) -> None:
        self._ros_goals.pop(handle.goal_id, None)
        resp = fut.result()
        status = _STATUS.get(int(resp.status), GoalStatus.ABORTED)
        self._end(handle, status, int(resp.result.error_code), str(resp.result.error_msg))

    def poll(self, _now_ns: int = 0) -> None:
        """Send the goals held for discovery (or abort them after ``server_timeout_s``), and a
        ROS cancel request for every goal the docking server canceled."""
        waiting, self._waiting = self._waiting, []
        ready = self.client.server_is_ready() if waiting else False
        for h, deadline in waiting:
            if h.status is GoalStatus.CANCELING:
                self._end(h, GoalStatus.CANCELED, NavErrorCode.NONE, "canceled before it was sent")
            elif ready:
                self._send(h)
            elif time.monotonic() > deadline:
                text = f"{self.action_name}: no action server within {self.server_timeout_s:g} s"
                self._end(h, GoalStatus.ABORTED, NavErrorCode.UNKNOWN, text)
            else:
                self._waiting.append((h, deadline))
        for h in self.handles:
            if h.status is GoalStatus.CANCELING and h.goal_id not in self._cancel_sent:
                gh = self._ros_goals.get(h.goal_id)
                if gh is not None:
                    self._cancel_sent.add(h.goal_id)
                    gh.cancel_goal_async()
        self.handles = [h for h in self.handles if not h.done]
