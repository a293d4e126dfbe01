"""``navigation``: NavigateToPose for the stack (bt_navigator + planner_server + controller_server).

One node keeps the global costmap (static map + obstacles from the merged
scan + inflation, in ``map``) and a rolling local costmap (in ``odom``),
plans on the global one, follows the plan with a registered path follower,
and runs the recoveries: replan around a blocked path, wait, back up and
replan, within limits; then fail with a result code and a message that says
what blocked it. The goal, feedback and result follow NavigateToPose
(:class:`~amrdock.stack.action.ActionServer`); commands go to
``/cmd_vel/navigation`` (the mux), the plan to ``/plan``.

Poses come from TF (``map -> base_footprint``); the body twist from ``/odom``;
the protective fields' slow-down from ``/speed_limit``.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from amrdock.config import rule
from amrdock.control import AmrdockFollowerParams, FollowerStatus, FollowPathParams, PathFollower, Twist2D
from amrdock.control import default_registry as follower_registry
from amrdock.geometry.se2 import SE2, wrap_angle
from amrdock.maps.grid import OccupancyGrid
from amrdock.messages import (
    Header,
    LaserScan,
    NavPath,
    Odometry,
    PoseStamped,
    SpeedLimit,
    String,
    Time,
    Twist,
    Vector3,
    pose_from_se2,
)
from amrdock.navigation import (
    INSCRIBED_INFLATED_OBSTACLE,
    CostmapParams,
    GridPlanner,
    LayeredCostmap,
    Observation,
    PlannerParams,
    PlannerResultCode,
    PlanningError,
    footprint_cost,
    local_costmap_params,
)
from amrdock.navigation.corners import round_corners
from amrdock.stack.action import ActionServer, GoalHandle, GoalStatus
from amrdock.stack.node import NodeSpec, Outputs, Port
from amrdock.stack.tf import TfError, TransformLookup

__all__ = [
    "ControllerServerParams",
    "FollowerKind",
    "NavErrorCode",
    "NavPhase",
    "NavigateToPoseFeedback",
    "NavigateToPoseGoal",
    "NavigateToPoseResult",
    "NavigationNode",
    "NavigatorParams",
    "global_costmap_params",
]

F64 = NDArray[np.float64]


class FollowerKind(enum.Enum):
    """The registered path followers (:func:`amrdock.control.default_registry`)."""

    AMRDOCK = "amrdock"
    NEO_THESIS = "neo_thesis"


class NavErrorCode(enum.IntEnum):
    """NavigateToPose ``error_code``: nav2's own and the servers' codes it passes on."""

    NONE = 0
    # FollowPath (controller_server)
    FOLLOW_FAILED = 101
    FAILED_TO_MAKE_PROGRESS = 106
    # ComputePathToPose (planner_server): PlannerResultCode 200-208 pass through
    START_OUTSIDE_MAP = 203
    GOAL_OUTSIDE_MAP = 204
    START_OCCUPIED = 205
    GOAL_OCCUPIED = 206
    PLANNER_TIMEOUT = 207
    NO_VALID_PATH = 208
    # bt_navigator
    UNKNOWN = 9000
    TF_ERROR = 9002
    TIMEOUT = 9003


class NavPhase(enum.Enum):
    """What the navigator is doing (feedback)."""

    FOLLOWING = "following"
    STOPPED = "stopped"  # held by the protective field
    WAITING = "waiting"  # path blocked, no way around yet
    BACKING_UP = "backing_up"
    SETTLING = "settling"  # at the goal, waiting for localization to settle


@dataclass(frozen=True, slots=True)
class NavigateToPoseGoal:
    """``pose``: where ``base_footprint`` must end, in ``map``."""

    pose: SE2


@dataclass(frozen=True, slots=True)
class NavigateToPoseFeedback:
    """NavigateToPose feedback (pose in ``map``; s, m)."""

    current_pose: SE2
    navigation_time_s: float
    estimated_time_remaining_s: float
    distance_remaining_m: float
    number_of_recoveries: int
    phase: NavPhase


@dataclass(frozen=True, slots=True)
class NavigateToPoseResult:
    """NavigateToPose result: ``error_code`` 0 on success, ``error_msg`` says what went wrong."""

    error_code: NavErrorCode
    error_msg: str = ""
    replans: int = 0
    recoveries: int = 0
    planner_ms: tuple[float, ...] = ()
    path_m: float = 0.0  # length of the first plan


@dataclass(frozen=True, slots=True, kw_only=True)
class ControllerServerParams:
    """``controller_server``: the follower plugin in use and each plugin's parameters
    (``FollowPath`` holds neo_local_planner's names, ``AmrdockFollowPath`` ours)."""

    controller_frequency: float = field(default=20.0, metadata=rule(gt=0.0, le=200.0))
    follower: FollowerKind = FollowerKind.AMRDOCK
    FollowPath: FollowPathParams = field(default_factory=FollowPathParams)
    AmrdockFollowPath: AmrdockFollowerParams = field(default_factory=AmrdockFollowerParams)


@dataclass(frozen=True, slots=True, kw_only=True)
class NavigatorParams:
    """``navigator``: recoveries and limits (s, m, m/s).

    The remaining path is checked against the global costmap up to
    ``blocked_check_distance_m`` ahead at every costmap update; a blocked path is
    replanned at once. With no way around, the robot waits ``wait_s``, then backs
    up ``backup_distance_m`` at ``backup_speed_mps`` (if the costmap behind is
    clear) and replans; after ``max_recoveries`` it fails. Without
    ``progress_distance_m`` of progress in ``progress_timeout_s`` it fails too,
    and any goal fails after ``goal_timeout_s``. Every ``replan_period_s`` a new plan
    from the current pose replaces the one being followed when it is shorter than
    ``replan_gain`` times what is left of it (a way that has cleared is taken).
    At the goal the robot stays until localization has settled: while ``map -> odom``
    moved by more than ``settle_drift_m`` over the last ``settle_window_s`` (a belief still
    catching up after the drive), it waits (at most ``settle_timeout_s``), then re-approaches
    the goal if the settled belief is off it (at most ``max_reapproaches`` times).
    A robot held by its protective field for ``hold_limit_s`` in all without making
    progress (something the costmap lets it pass but the field does not) backs up and
    replans, as a recovery. ``round_corners`` replaces the plan's vertices by clear arcs
    (:func:`~amrdock.navigation.corners.round_corners`), so that a follower need not stop
    at them.
    """

    transform_tolerance_s: float = field(default=0.3, metadata=rule(gt=0.0, le=5.0))
    blocked_check_distance_m: float = field(default=4.0, metadata=rule(gt=0.0))
    wait_s: float = field(default=3.0, metadata=rule(ge=0.0))
    backup_distance_m: float = field(default=0.3, metadata=rule(ge=0.0, le=2.0))
    backup_speed_mps: float = field(default=0.15, metadata=rule(gt=0.0, le=1.0))
    max_recoveries: int = field(default=3, metadata=rule(ge=0, le=100))
    progress_distance_m: float = field(default=0.2, metadata=rule(gt=0.0))
    progress_timeout_s: float = field(default=20.0, metadata=rule(gt=0.0))
    goal_timeout_s: float = field(default=600.0, metadata=rule(gt=0.0))
    replan_period_s: float = field(default=2.0, metadata=rule(gt=0.0))
    hold_limit_s: float = field(default=6.0, metadata=rule(gt=0.0))
    settle_drift_m: float = field(default=0.003, metadata=rule(gt=0.0))
    settle_window_s: float = field(default=0.5, metadata=rule(gt=0.0, le=5.0))
    settle_timeout_s: float = field(default=2.0, metadata=rule(ge=0.0, le=30.0))
    max_reapproaches: int = field(default=2, metadata=rule(ge=0, le=10))
    replan_gain: float = field(default=0.85, metadata=rule(gt=0.0, le=1.0))
    round_corners: bool = True


def global_costmap_params() -> CostmapParams:
    """The global costmap: the whole map in ``map``, unknown space tracked (never planned through
    beyond the map)."""
    return CostmapParams(
        global_frame="map", rolling_window=False, track_unknown_space=True, update_frequency=5.0
    )


def _scan_points(scan: LaserScan) -> tuple[F64, NDArray[np.bool_]]:
    """Beam end points ``(N, 2)`` in the scan frame; beams with no return (``+inf``) are placed at
    ``range_max`` and flagged."""
    r = scan.ranges.astype(np.float64)
    a = scan.angles()
    no_return = np.isposinf(r)
    ok = np.isfinite(r) | no_return
    rr = np.where(no_return, scan.range_max, r)[ok]
    pts = np.stack([rr * np.cos(a[ok]), rr * np.sin(a[ok])], axis=1)
    return pts, no_return[ok]


@dataclass
class _Active:
    """The running goal's state."""

    handle: GoalHandle[NavigateToPoseGoal, NavigateToPoseFeedback, NavigateToPoseResult]
    start_ns: int
    path: F64 | None = None
    phase: NavPhase = NavPhase.FOLLOWING
    replans: int = 0
    recoveries: int = 0
    planner_ms: list[float] = field(default_factory=list)
    first_path_m: float = 0.0
    wait_since_ns: int | None = None
    backup_from: SE2 | None = None
    progress_pose: SE2 | None = None
    progress_ns: int = 0
    stopped: bool = False
    held_s: float = 0.0  # time held by the protective field since the last progress
    settle_since_ns: int | None = None
    reapproaches: int = 0
    held_last_ns: int | None = None
    blocked_at: tuple[float, float] | None = None
    planned_ns: int = 0


class NavigationNode:
    """NavigateToPose over the stack (see the module docstring)."""

    def __init__(
        self,
        grid: OccupancyGrid,
        footprint: F64,
        tf: TransformLookup,
        *,
        navigator: NavigatorParams | None = None,
        controller: ControllerServerParams | None = None,
        planner: PlannerParams | None = None,
        global_costmap: CostmapParams | None = None,
        local_costmap: CostmapParams | None = None,
        timer: Callable[[], float] | None = None,
        name: str = "navigation",
        pause_topic: str | None = None,
    ) -> None:
        """``pause_topic``: a ``std_msgs/String`` health state (the localization monitor's);
        while it says ``LOST`` the goal is paused (the robot held, its clocks stopped) and
        re-planned from the relocalized pose when it says anything else."""
        self.tf = tf
        self._pause_topic = pause_topic
        self.paused = False
        self._replan_on_resume = False
        self.params = navigator or NavigatorParams()
        self.controller = controller or ControllerServerParams()
        self.planner = GridPlanner(planner or PlannerParams())
        self.global_costmap = LayeredCostmap(
            global_costmap or global_costmap_params(), footprint, static_map=grid
        )
        self.local_costmap = LayeredCostmap(local_costmap or local_costmap_params(), footprint)
        self.footprint = self.global_costmap.footprint
        c = self.controller
        reg = follower_registry()
        fparams: object = c.AmrdockFollowPath if c.follower is FollowerKind.AMRDOCK else c.FollowPath
        self.follower: PathFollower = reg.create(c.follower.value, fparams)
        self._timer = timer  # wall clock for planner timing (benchmarks only); None: not timed
        self.server: ActionServer[NavigateToPoseGoal, NavigateToPoseFeedback, NavigateToPoseResult] = (
            ActionServer()
        )
        self.spec = NodeSpec(
            name,
            inputs=(
                Port("/scan", LaserScan),
                Port("/odom", Odometry),
                Port("/speed_limit", SpeedLimit),
                *((Port(pause_topic, String),) if pause_topic else ()),
            ),
            outputs=(Port("/cmd_vel/navigation", Twist), Port("/plan", NavPath)),
            period_ns=round(1e9 / c.controller_frequency),
        )
        gp, lp = self.global_costmap.params, self.local_costmap.params
        self._global_period_ns = round(1e9 / gp.update_frequency)
        self._local_period_ns = round(1e9 / lp.update_frequency)
        self._next_global_ns = 0
        self._next_local_ns = 0
        self._pending_scans: list[LaserScan] = []
        self._twist = Twist2D()
        self._speed_scale = 1.0
        self._active: _Active | None = None
        self._goal_queue: list[
            GoalHandle[NavigateToPoseGoal, NavigateToPoseFeedback, NavigateToPoseResult]
        ] = []
        self.costmap_updates = 0

    # ------------------------------------------------------------------- action
    def send_goal(
        self, goal: NavigateToPoseGoal, now_ns: int, *, keep_feedback: bool = False
    ) -> GoalHandle[NavigateToPoseGoal, NavigateToPoseFeedback, NavigateToPoseResult]:
        """Accept a goal (preempting a running one); it starts at the next tick."""
        handle, old = self.server.accept(goal, now_ns, keep_feedback=keep_feedback)
        if old is not None:
            self.server.finish(
                old, GoalStatus.ABORTED, NavigateToPoseResult(NavErrorCode.NONE, "preempted"), now_ns
            )
        self._goal_queue = [handle]
        return handle

    # ----------------------------------------------------------------- messages
    def on_message(self, topic: str, msg: object, now_ns: int) -> Outputs:
        if isinstance(msg, String) and topic == self._pause_topic:
            lost = msg.data == "LOST"
            if self.paused and not lost:
                self._replan_on_resume = True
            self.paused = lost
            return self._stop() if lost and self._active is not None else []
        if isinstance(msg, LaserScan):
            self._pending_scans = [*self._pending_scans[-2:], msg]
        elif isinstance(msg, Odometry):
            t = msg.twist.twist
            self._twist = Twist2D(t.linear.x, t.linear.y, t.angular.z)
        elif isinstance(msg, SpeedLimit):
            self._speed_scale = min(
                1.0, max(0.0, msg.speed_limit / 100.0 if msg.percentage else msg.speed_limit)
            )
        return []

    def _observations(self, frame: str) -> list[Observation]:
        out: list[Observation] = []
        for scan in self._pending_scans:
            try:
                sensor = self.tf.lookup_se2(
                    frame,
                    scan.header.frame_id,
                    scan.header.stamp.to_ns(),
                    tolerance_ns=round(self.params.transform_tolerance_s * 1e9),
                )
            except TfError:
                continue
            pts, no_ret = _scan_points(scan)
            out.append(Observation(sensor.apply(pts), (sensor.x, sensor.y), no_ret))
        return out

    def _update_costmaps(self, now_ns: int, pose_map: SE2) -> bool:
        """Update the costmaps that are due; ``True`` when the global one changed."""
        changed = False
        if now_ns >= self._next_global_ns:
            self.global_costmap.update(pose_map, self._observations("map"))
            self._next_global_ns = now_ns + self._global_period_ns
            self.costmap_updates += 1
            changed = True
        if now_ns >= self._next_local_ns:
            try:
                pose_odom = self.tf.lookup_se2("odom", "base_footprint", now_ns, tolerance_ns=self._tol_ns)
                self.local_costmap.update(pose_odom, self._observations("odom"))
            except TfError:
                pass
            self._next_local_ns = now_ns + self._local_period_ns
        self._pending_scans = []
        return changed

    @property
    def _tol_ns(self) -> int:
        return round(self.params.transform_tolerance_s * 1e9)

    # -------------------------------------------------------------------- ticks
    def on_tick(self, now_ns: int) -> Outputs:
        if self._active is None and not self._goal_queue:
            return []  # idle: the costmaps are brought up to date (the last scans) with the next goal
        if self.paused:  # localization lost: hold, and let neither progress nor timeout clocks run
            if self._active is not None:
                self._active.progress_ns = now_ns
                self._active.start_ns += self.spec.period_ns or 0
            return self._stop()
        try:
            pose = self.tf.lookup_se2("map", "base_footprint", now_ns, tolerance_ns=self._tol_ns)
        except TfError as exc:
            if self._active is not None or self._goal_queue:
                return self._abort_all(now_ns, NavErrorCode.TF_ERROR, f"no robot pose: {exc}")
            return []
        if self._active is None:  # a new goal: plan on a current costmap
            self._next_global_ns = self._next_local_ns = now_ns
        changed = self._update_costmaps(now_ns, pose)
        out: Outputs = []
        if self._goal_queue:
            handle = self._goal_queue.pop()
            self._active = _Active(handle, now_ns, progress_pose=pose, progress_ns=now_ns)
            handle.status = GoalStatus.EXECUTING
            out += self._plan(now_ns, pose, first=True)
        act = self._active
        if act is None:
            return out
        if act.handle.status is GoalStatus.CANCELING:
            return out + self._end(now_ns, GoalStatus.CANCELED, NavErrorCode.NONE, "canceled")
        if act.handle.done:  # ended while planning
            return out
        if (now_ns - act.start_ns) * 1e-9 > self.params.goal_timeout_s:
            return out + self._end(now_ns, GoalStatus.ABORTED, NavErrorCode.TIMEOUT, "goal timeout")
        if self._replan_on_resume:  # relocalized: the old plan started from a wrong pose
            self._replan_on_resume = False
            if act.phase is NavPhase.FOLLOWING:
                out += self._plan(now_ns, pose)
                if self._active is None:
                    return out
        if changed and act.phase is NavPhase.FOLLOWING:
            if self._path_blocked(pose, act):
                out += self._plan(now_ns, pose)
            elif (now_ns - act.planned_ns) * 1e-9 >= self.params.replan_period_s:
                out += self._maybe_shorter(now_ns, pose, act)
            if self._active is None:
                return out
        if act.phase is NavPhase.SETTLING:
            return out + self._settle(now_ns, pose, act)
        if act.phase is NavPhase.WAITING:
            return out + self._wait(now_ns, pose, act)
        if act.phase is NavPhase.BACKING_UP:
            return out + self._back_up(now_ns, pose, act)
        return out + self._follow(now_ns, pose, act)

    def _stop(self) -> Outputs:
        return [("/cmd_vel/navigation", Twist())]

    def _follow(self, now_ns: int, pose: SE2, act: _Active) -> Outputs:
        now_s = now_ns * 1e-9
        scale = self._speed_scale
        if scale <= 0.0:  # the protective field holds the robot
            act.stopped = True
            act.phase = NavPhase.FOLLOWING
            self._feedback(now_ns, pose, act, math.nan, math.inf, phase=NavPhase.STOPPED)
            act.progress_ns = now_ns  # waiting for a person is not a lack of progress...
            if act.held_last_ns is not None:
                act.held_s += (now_ns - act.held_last_ns) * 1e-9
            act.held_last_ns = now_ns
            if act.held_s > self.params.hold_limit_s:  # ...but being held again and again is
                return self._stop() + self._held(now_ns, pose, act)
            return self._stop()
        act.held_last_ns = None
        if act.stopped and act.path is not None:  # resume: re-profile from the current state
            self.follower.set_path(act.path, now_s)
            act.stopped = False
        res = self.follower.compute(pose, self._twist, now_s, max_speed_scale=scale)
        self._feedback(now_ns, pose, act, res.distance_remaining_m, res.eta_s, phase=NavPhase.FOLLOWING)
        if res.status is FollowerStatus.SUCCEEDED:
            return self._stop() + self._settle(now_ns, pose, act)
        if res.status is FollowerStatus.FAILED:
            act.recoveries += 1
            if act.recoveries > self.params.max_recoveries:
                return self._stop() + self._end(
                    now_ns, GoalStatus.ABORTED, NavErrorCode.FOLLOW_FAILED, "the follower lost the path"
                )
            return self._stop() + self._plan(now_ns, pose)
        if act.progress_pose is not None:
            moved = math.hypot(pose.x - act.progress_pose.x, pose.y - act.progress_pose.y)
            turned = abs(wrap_angle(pose.yaw - act.progress_pose.yaw))
            if moved >= self.params.progress_distance_m or turned > 0.3:
                act.progress_pose, act.progress_ns = pose, now_ns
                act.held_s = 0.0
            elif (
                now_ns - act.progress_ns
            ) * 1e-9 > self.params.progress_timeout_s and res.distance_remaining_m > 0.05:
                return self._stop() + self._end(
                    now_ns,
                    GoalStatus.ABORTED,
                    NavErrorCode.FAILED_TO_MAKE_PROGRESS,
                    f"no progress for {self.params.progress_timeout_s:.0f} s at ({pose.x:.2f}, {pose.y:.2f})",
                )
        t = res.twist
        return [("/cmd_vel/navigation", Twist(Vector3(t.vx_mps, t.vy_mps, 0.0), Vector3(0.0, 0.0, t.wz_rps)))]

    def _feedback(
        self, now_ns: int, pose: SE2, act: _Active, dist_m: float, eta_s: float, *, phase: NavPhase
    ) -> None:
        if math.isnan(dist_m):
            prev = act.handle.feedback
            dist_m = prev.distance_remaining_m if prev is not None else math.inf
        self.server.publish_feedback(
            NavigateToPoseFeedback(pose, (now_ns - act.start_ns) * 1e-9, eta_s, dist_m, act.recoveries, phase)
        )

    # ----------------------------------------------------------- plan / blocked
    def _plan(self, now_ns: int, pose: SE2, *, first: bool = False) -> Outputs:
        act = self._active
        assert act is not None
        t0 = self._timer() if self._timer is not None else None
        try:
            path = self.planner.create_plan(self.global_costmap.costmap, pose, act.handle.goal.pose)
        except PlanningError as exc:
            if t0 is not None and self._timer is not None:
                act.planner_ms.append((self._timer() - t0) * 1e3)
            outside = (PlannerResultCode.START_OUTSIDE_MAP, PlannerResultCode.GOAL_OUTSIDE_MAP)
            if exc.code not in outside:
                # something (a person, a pallet) is in the way right now: wait, back up, retry
                act.blocked_at = act.blocked_at or (pose.x, pose.y)
                act.phase = NavPhase.WAITING
                act.wait_since_ns = now_ns
                return self._stop()
            return self._stop() + self._end(now_ns, GoalStatus.ABORTED, NavErrorCode(int(exc.code)), str(exc))
        if t0 is not None and self._timer is not None:
            act.planner_ms.append((self._timer() - t0) * 1e3)
        if first:
            act.first_path_m = float(np.linalg.norm(np.diff(path[:, :2], axis=0), axis=1).sum())
            act.replans -= 1  # the first plan is not a replan
        return self._adopt(now_ns, act, path)

    def _adopt(self, now_ns: int, act: _Active, path: F64) -> Outputs:
        """Follow ``path`` (its corners rounded where the costmap allows) from now on and publish it."""
        if self.params.round_corners:
            path = round_corners(path, self.global_costmap.costmap)
        act.replans += 1
        act.planned_ns = now_ns
        act.path = path
        act.phase = NavPhase.FOLLOWING
        act.stopped = False
        self.follower.set_path(path, now_ns * 1e-9)
        header = Header(Time.from_ns(now_ns), "map")
        msg = NavPath(header, tuple(PoseStamped(header, pose_from_se2(SE2(*p))) for p in path))
        return [("/plan", msg)]

    def _remaining_m(self, pose: SE2, path: F64) -> float:
        i0 = int(np.argmin(np.hypot(path[:, 0] - pose.x, path[:, 1] - pose.y)))
        rest = path[i0:, :2]
        return float(np.linalg.norm(np.diff(rest, axis=0), axis=1).sum()) + math.hypot(
            rest[0, 0] - pose.x, rest[0, 1] - pose.y
        )

    def _maybe_shorter(self, now_ns: int, pose: SE2, act: _Active) -> Outputs:
        """Take a new plan when it is clearly shorter than what is left of the current one."""
        act.planned_ns = now_ns
        if act.path is None:
            return []
        try:
            cand = self.planner.create_plan(self.global_costmap.costmap, pose, act.handle.goal.pose)
        except PlanningError:
            return []
        length = float(np.linalg.norm(np.diff(cand[:, :2], axis=0), axis=1).sum())
        if length >= self.params.replan_gain * self._remaining_m(pose, act.path):
            return []
        return self._adopt(now_ns, act, cand)

    def _path_blocked(self, pose: SE2, act: _Active) -> bool:
        path = act.path
        if path is None:
            return False
        d = np.hypot(path[:, 0] - pose.x, path[:, 1] - pose.y)
        i0 = int(np.argmin(d))
        seg = np.linalg.norm(np.diff(path[i0:, :2], axis=0), axis=1)
        s = np.concatenate([[0.0], np.cumsum(seg)])
        ahead = path[i0:][(s > 0.3) & (s <= self.params.blocked_check_distance_m)]
        if not len(ahead):
            return False
        cost = self.global_costmap.costmap.cost_at(ahead[:, :2])
        bad = cost >= INSCRIBED_INFLATED_OBSTACLE
        if bad.any():
            k = int(np.argmax(bad))
            act.blocked_at = (float(ahead[k, 0]), float(ahead[k, 1]))
            return True
        return False

    # -------------------------------------------------------------------- goal
    def _drift_m(self, now_ns: int) -> float:
        """How far ``map -> odom`` moved over the last settle window (m; inf if unknown)."""
        w = round(self.params.settle_window_s * 1e9)
        try:
            a = self.tf.lookup_se2("map", "odom", now_ns - w, tolerance_ns=self._tol_ns)
            b = self.tf.lookup_se2("map", "odom", now_ns, tolerance_ns=self._tol_ns)
        except TfError:
            return math.inf
        return math.hypot(b.x - a.x, b.y - a.y) + 0.5 * abs(wrap_angle(b.yaw - a.yaw))

    def _settle(self, now_ns: int, pose: SE2, act: _Active) -> Outputs:
        """At the goal: succeed once localization is still; re-approach if it settled elsewhere."""
        p = self.params
        if act.settle_since_ns is None:
            act.settle_since_ns = now_ns
        act.phase = NavPhase.SETTLING
        goal = act.handle.goal.pose
        self._feedback(
            now_ns, pose, act, math.hypot(goal.x - pose.x, goal.y - pose.y), 0.0, phase=NavPhase.SETTLING
        )
        waited = (now_ns - act.settle_since_ns) * 1e-9
        if self._drift_m(now_ns) > p.settle_drift_m and waited < p.settle_timeout_s:
            return self._stop()
        act.settle_since_ns = None
        c = self.controller
        tol_xy, tol_yaw = (
            (c.AmrdockFollowPath.xy_goal_tolerance, c.AmrdockFollowPath.yaw_goal_tolerance)
            if c.follower is FollowerKind.AMRDOCK
            else (c.FollowPath.xy_goal_tolerance, c.FollowPath.yaw_goal_tolerance)
        )
        off = (
            math.hypot(goal.x - pose.x, goal.y - pose.y) > 2.0 * tol_xy
            or abs(wrap_angle(goal.yaw - pose.yaw)) > 2.0 * tol_yaw
        )
        if off and act.reapproaches < p.max_reapproaches:
            act.reapproaches += 1
            act.phase = NavPhase.FOLLOWING
            n = max(2, math.ceil(math.hypot(goal.x - pose.x, goal.y - pose.y) / 0.02) + 1)
            xy = np.linspace([pose.x, pose.y], [goal.x, goal.y], n)
            path = np.column_stack([xy, np.full(n, goal.yaw)])
            self.follower.set_path(path, now_ns * 1e-9)
            return []
        return self._end(now_ns, GoalStatus.SUCCEEDED, NavErrorCode.NONE, "")

    # --------------------------------------------------------------- recoveries
    def _held(self, now_ns: int, pose: SE2, act: _Active) -> Outputs:
        """Held by the protective field too long: back up and replan (a recovery)."""
        act.held_s = 0.0
        act.recoveries += 1
        act.blocked_at = act.blocked_at or (pose.x, pose.y)
        if act.recoveries > self.params.max_recoveries:
            return self._end(
                now_ns,
                GoalStatus.ABORTED,
                NavErrorCode.FAILED_TO_MAKE_PROGRESS,
                f"held by the protective field near ({pose.x:.2f}, {pose.y:.2f}) "
                f"after {act.recoveries - 1} recoveries",
            )
        act.phase, act.backup_from, act.wait_since_ns = NavPhase.BACKING_UP, pose, now_ns
        return []

    def _wait(self, now_ns: int, pose: SE2, act: _Active) -> Outputs:
        self._feedback(now_ns, pose, act, math.nan, math.inf, phase=NavPhase.WAITING)
        assert act.wait_since_ns is not None
        if (now_ns - act.wait_since_ns) * 1e-9 < self.params.wait_s:
            return self._stop()
        act.recoveries += 1
        if act.recoveries > self.params.max_recoveries:
            where = f" near ({act.blocked_at[0]:.2f}, {act.blocked_at[1]:.2f})" if act.blocked_at else ""
            return self._stop() + self._end(
                now_ns,
                GoalStatus.ABORTED,
                NavErrorCode.NO_VALID_PATH,
                f"path blocked{where}: no way around after {act.recoveries - 1} recoveries",
            )
        out = self._plan(now_ns, pose)
        if act.phase is NavPhase.WAITING and self.params.backup_distance_m > 0.0:
            act.phase, act.backup_from = NavPhase.BACKING_UP, pose
        return out

    def _back_up(self, now_ns: int, pose: SE2, act: _Active) -> Outputs:
        self._feedback(now_ns, pose, act, math.nan, math.inf, phase=NavPhase.BACKING_UP)
        start = act.backup_from
        assert start is not None
        done = math.hypot(pose.x - start.x, pose.y - start.y) >= self.params.backup_distance_m
        behind = pose * SE2(-0.1, 0.0, 0.0)
        clear = footprint_cost(self.local_costmap.costmap, self._in_odom(behind, now_ns), self.footprint)
        if done or clear >= INSCRIBED_INFLATED_OBSTACLE:
            act.phase, act.wait_since_ns = NavPhase.WAITING, now_ns
            return self._stop() + self._plan(now_ns, pose)
        return [("/cmd_vel/navigation", Twist(Vector3(-self.params.backup_speed_mps, 0.0, 0.0), Vector3()))]

    def _in_odom(self, pose_map: SE2, now_ns: int) -> SE2:
        try:
            m2o = self.tf.lookup_se2("map", "odom", now_ns, tolerance_ns=self._tol_ns)
        except TfError:
            return pose_map
        return m2o.inverse() * pose_map

    # ------------------------------------------------------------------ ending
    def _end(self, now_ns: int, status: GoalStatus, code: NavErrorCode, msg: str) -> Outputs:
        act = self._active
        assert act is not None
        res = NavigateToPoseResult(
            code, msg, act.replans, act.recoveries, tuple(act.planner_ms), act.first_path_m
        )
        self.server.finish(act.handle, status, res, now_ns)
        self._active = None
        self.follower.reset()
        return self._stop() if status is not GoalStatus.SUCCEEDED else []

    def _abort_all(self, now_ns: int, code: NavErrorCode, msg: str) -> Outputs:
        for h in self._goal_queue:
            self._active = _Active(h, now_ns)
            self._end(now_ns, GoalStatus.ABORTED, code, msg)
        self._goal_queue = []
        if self._active is not None:
            return self._end(now_ns, GoalStatus.ABORTED, code, msg)
        return []
