"""``ApproachAndDock``: the approach-and-dock behaviour as a pure state machine with action semantics.

The host (the stack's docking node) owns the DockRobot
:class:`~amrdock.stack.action.ActionServer`; on a goal it calls :meth:`ApproachAndDock.start`,
then every control period :meth:`ApproachAndDock.step` with what the world said
(:class:`~amrdock.docking.interfaces.DockingInputs`) and does what the returned
:class:`~amrdock.docking.interfaces.Commands` say. No clock, no middleware.

Phases (Nav2's ``DockRobot`` feedback states):

* NAV_TO_STAGING_POSE: a NavigateToPose goal to the staging pose (the dock type's contact pose
  moved ``staging_offset_m`` out along the dock's x, in ``map``). Skipped with
  ``navigate_to_staging_pose=False``, or on the first attempt when ``robot_in_map`` is within
  ``dock_prestaging_tolerance_m``. Docking sends no twist meanwhile (navigation drives).
* INITIAL_PERCEPTION: the robot stands still until the marker-visibility check passes (a fresh
  estimate, seen continuously for ``visibility_confirm_s``). Not seen within
  ``initial_perception_timeout_s``: a yaw sweep; still not seen: FAILED_TO_DETECT_DOCK, retried
  by reverting to navigation to the staging pose.
* CONTROLLING: the host's docking controller drives towards ``dock_contact`` (target in
  ``base_footprint`` each step). The behaviour never plans a reversing manoeuvre to fix a lateral
  error: an omnidirectional controller corrects it on the way in. Dock lost for more than
  ``dock_lost_timeout_s``: stop, sweep; found again: resume; not found: FAILED_TO_DETECT_DOCK
  (retried). Docked test: contact within the tolerances and the robot settled for ``settle_s``.
* WAIT_FOR_CHARGE: zero twist every step (no creeping) until charging current flows; not within
  ``wait_charge_timeout_s``: FAILED_TO_CHARGE (retried).
* RETRY: stop; if the robot had left the staging pose towards the dock, back off in a straight
  line to the staging pose computed from the last dock estimate; then navigate again (or
  re-perceive when navigation is off). After ``max_retries`` retries the next failure ends the
  goal with its own code.

Failures while navigating (FAILED_TO_STAGE) or backing off are final, as in Nav2; so are 901
and 902 (checked on the first step) and the overall ``docking_timeout_s`` (TIMEOUT). A cancel
in any phase stops at once, cancels a running navigation goal and ends CANCELED. A new goal
preempts the running one: :meth:`~ApproachAndDock.start` returns the old goal's end (ABORTED,
"preempted").
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

from amrdock.control.interfaces import Twist2D
from amrdock.docking._motion import StraightMove, YawSweep
from amrdock.docking.action import (
    DockingState,
    DockRobotFeedback,
    DockRobotGoal,
    DockRobotResult,
    ThesisState,
)
from amrdock.docking.errors import (
    DockingError,
    DockingTimeoutError,
    DockNotInDatabaseError,
    DockNotValidError,
    FailedToChargeError,
    FailedToControlError,
    FailedToDetectDockError,
    FailedToStageError,
)
from amrdock.docking.interfaces import (
    Commands,
    ControllerCommand,
    ControllerStatus,
    DockCatalog,
    DockEstimate,
    DockingInputs,
    DockTypeLike,
    Finish,
    NavRequest,
)
from amrdock.docking.params import DockingParams
from amrdock.geometry.se2 import SE2
from amrdock.stack.action import GoalStatus

__all__ = ["ApproachAndDock", "DockingCommands", "ResolvedDock", "resolve_dock", "staging_in_dock"]

DockingCommands = Commands[DockRobotFeedback, DockRobotResult]

_RETRYABLE = (DockingState.INITIAL_PERCEPTION, DockingState.CONTROLLING, DockingState.WAIT_FOR_CHARGE)


def staging_in_dock(dock_type: DockTypeLike) -> SE2:
    """The staging pose in the dock frame: the contact pose moved ``staging_offset_m`` out along x."""
    c = dock_type.contact
    return SE2(c.x + dock_type.staging_offset_m, c.y, c.yaw)


@dataclass(frozen=True, slots=True)
class ResolvedDock:
    """The dock of a goal: its name (``""`` for an ad-hoc pose), type name, the contact and staging
    poses in ``map``, and the staging pose in the ``dock_contact`` frame."""

    name: str
    type_name: str
    contact_in_map: SE2
    staging_in_map: SE2
    staging_in_contact: SE2


def resolve_dock(catalog: DockCatalog, goal: DockRobotGoal) -> ResolvedDock:
    """Look the goal's dock up; :class:`DockNotInDatabaseError` (901) or :class:`DockNotValidError` (902)."""
    if goal.use_dock_id:
        inst = catalog.docks.get(goal.dock_id)
        if inst is None:
            known = ", ".join(catalog.docks) or "none"
            raise DockNotInDatabaseError(
                f"dock {goal.dock_id!r} is not in the dock database (known: {known})"
            )
        if inst.frame != "map":
            raise DockNotValidError(
                f"dock {goal.dock_id!r} is posed in frame {inst.frame!r}; docking needs map"
            )
        name, type_name, dock_in_map = goal.dock_id, inst.type, inst.pose_se2
    else:
        name, type_name, dock_in_map = "", goal.dock_type, goal.dock_pose
        if not type_name:
            if len(catalog.types) != 1:
                raise DockNotValidError(
                    f"dock_type is empty and the database has {len(catalog.types)} dock types "
                    f"({', '.join(catalog.types) or 'none'}); name one"
                )
            type_name = next(iter(catalog.types))
    dtype = catalog.types.get(type_name)
    if dtype is None:
        raise DockNotValidError(
            f"dock type {type_name!r} is not in the dock database "
            f"(known: {', '.join(catalog.types) or 'none'})"
        )
    staging = staging_in_dock(dtype)
    return ResolvedDock(
        name=name,
        type_name=type_name,
        contact_in_map=dock_in_map * dtype.contact,
        staging_in_map=dock_in_map * staging,
        staging_in_contact=dtype.contact.inverse() * staging,
    )


def _fmt(p: SE2) -> str:
    return f"({p.x:.3f} m, {p.y:.3f} m, {math.degrees(p.yaw):.1f} deg)"


class _Out:
    """The commands being assembled in one step."""

    __slots__ = ("cancel_nav", "controller", "send_nav", "twist")

    def __init__(self) -> None:
        self.controller: ControllerCommand | None = None
        self.twist: Twist2D | None = None
        self.send_nav: NavRequest | None = None
        self.cancel_nav: int | None = None

    def stop(self) -> None:
        self.controller, self.twist = None, Twist2D()


class ApproachAndDock:
    """The approach-and-dock behaviour (see the module docstring).

    ``catalog``: the dock database (types and instances; :class:`~amrdock.perception.docks.DockDatabase`).
    Poses: the staging goal in ``map``; the dock estimate and the robot in the fixed frame;
    controller targets in ``base_footprint``.
    """

    def __init__(self, catalog: DockCatalog, params: DockingParams | None = None) -> None:
        self.catalog = catalog
        self.params = params if params is not None else DockingParams()
        self._next_id = 1
        self._goal: DockRobotGoal | None = None
        self._pending_cancel_nav: int | None = None
        self.docked_type = ""  # the type of the last successful docking ("" if none)
        self.last_error: DockingError | None = None  # the failure that caused the last retry
        # times INITIAL_PERCEPTION was entered (monotonic): the host resets the dock filter on each
        self.perception_entries = 0
        self._accepted_s = 0.0
        self._dock: ResolvedDock | None = None
        self._phase = DockingState.NONE
        self._thesis = ThesisState.READ_POSE
        self._phase_start_s = 0.0
        self._retries = 0
        self._nav_id: int | None = None
        self._ctrl_id: int | None = None
        self._ctrl_reached = False
        self._frozen_contact: SE2 | None = None
        self._estimate: DockEstimate | None = None
        self._visible_since_s: float | None = None
        self._search: YawSweep | None = None
        self._search_start_s = 0.0
        self._back_off: StraightMove | None = None
        self._prev_pose: tuple[float, SE2] | None = None
        self._history: deque[tuple[float, SE2]] = deque()  # (t_s, robot in the fixed frame)
        self._robot = SE2()
        self._finish: tuple[GoalStatus, DockRobotResult] | None = None

    # --- action semantics ---

    @property
    def active(self) -> bool:
        return self._goal is not None

    @property
    def phase(self) -> DockingState:
        return self._phase

    @property
    def thesis_state(self) -> ThesisState:
        return self._thesis

    @property
    def num_retries(self) -> int:
        return self._retries

    def start(self, goal: DockRobotGoal, now_s: float) -> Finish[DockRobotResult] | None:
        """Accept ``goal`` at ``now_s``; a running goal is preempted and its end returned (ABORTED,
        "preempted"); its navigation goal is cancelled on the next step."""
        preempted: Finish[DockRobotResult] | None = None
        if self._goal is not None:
            preempted = Finish(
                GoalStatus.ABORTED,
                DockRobotResult(
                    success=False,
                    num_retries=self._retries,
                    error_msg=f"preempted by a new DockRobot goal in phase {self._phase.name}",
                ),
            )
            self._pending_cancel_nav = self._nav_id
        self._reset(now_s)
        self._goal = goal
        return preempted

    def step(self, now_s: float, inputs: DockingInputs) -> DockingCommands:
        """One control period at ``now_s``: read ``inputs``, say what to do."""
        out = _Out()
        out.cancel_nav, self._pending_cancel_nav = self._pending_cancel_nav, None
        goal = self._goal
        if goal is None:
            return Commands(cancel_nav=out.cancel_nav)
        self._observe(now_s, inputs)
        if inputs.cancel_requested:
            return self._end(
                now_s,
                out,
                GoalStatus.CANCELED,
                DockRobotResult(
                    success=False,
                    num_retries=self._retries,
                    error_msg=f"canceled in phase {self._phase.name}",
                ),
            )
        try:
            if now_s - self._accepted_s > self.params.docking_timeout_s:
                raise DockingTimeoutError(
                    f"docking did not finish within {self.params.docking_timeout_s:g} s "
                    f"(phase {self._phase.name}, {self._retries} retries)"
                )
            if self._dock is None:
                self._dock = resolve_dock(self.catalog, goal)
                self._enter_navigation(now_s, inputs, out, first=True)
            else:
                self._run_phase(now_s, inputs, out)
        except DockingError as exc:
            if self._phase in _RETRYABLE and not isinstance(exc, DockingTimeoutError):
                if self._retries < self.params.max_retries:
                    self._begin_retry(now_s, exc, out)
                else:
                    return self._fail(now_s, out, exc, exhausted=True)
            else:
                return self._fail(now_s, out, exc, exhausted=False)
        if self._finish is not None:
            return self._end(now_s, out, *self._finish)
        return self._commands(now_s, out, None)

    # --- bookkeeping ---

    def _reset(self, now_s: float) -> None:
        self.last_error = None
        self._accepted_s = now_s
        self._dock = None
        self._phase = DockingState.NONE
        self._thesis = ThesisState.READ_POSE
        self._phase_start_s = now_s
        self._retries = 0
        self._nav_id = None
        self._ctrl_id = None
        self._ctrl_reached = False
        self._frozen_contact = None
        self._estimate = None
        self._visible_since_s = None
        self._search = None
        self._search_start_s = now_s
        self._back_off = None
        self._prev_pose = None
        self._history.clear()
        self._robot = SE2()
        self._finish = None

    def _new_id(self) -> int:
        self._next_id += 1
        return self._next_id - 1

    def _observe(self, now_s: float, inputs: DockingInputs) -> None:
        est = inputs.dock_estimate
        if est is not None and (self._estimate is None or est.stamp_s >= self._estimate.stamp_s):
            self._estimate = est
        self._history.append((now_s, inputs.robot_in_fixed))
        horizon = now_s - max(self.params.settle_s, 1.0) - 0.5
        while self._history and self._history[0][0] < horizon:
            self._history.popleft()
        self._prev_pose = (now_s, inputs.robot_in_fixed)
        self._robot = inputs.robot_in_fixed

    def _settled_for(self, now_s: float, duration_s: float) -> bool:
        """The robot has been still for ``duration_s``: over that window it moved less than the
        settle speeds times the window (a window, not step-to-step speeds, so that the
        odometry's own jitter at standstill does not count as motion)."""
        p = self.params
        window = [(t, q) for t, q in self._history if t >= now_s - duration_s - 1e-9]
        if not window or now_s - window[0][0] < duration_s - 0.05:
            return False
        ref = window[0][1]
        for _, q in window[1:]:
            d = ref.inverse() * q
            if math.hypot(d.x, d.y) > p.settle_linear_mps * duration_s:
                return False
            if abs(d.yaw) > p.settle_angular_rps * duration_s:
                return False
        return True

    def _seen(self, now_s: float, since_s: float) -> bool:
        e = self._estimate
        if e is None:
            return False
        return e.stamp_s >= since_s - 1e-9 and now_s - e.stamp_s <= self.params.estimate_max_age_s

    def _contact_in_base(self) -> SE2 | None:
        if self._frozen_contact is not None:
            return self._robot.inverse() * self._frozen_contact
        return None if self._estimate is None else self._robot.inverse() * self._estimate.contact_in_fixed

    def _commands(self, now_s: float, out: _Out, finish: Finish[DockRobotResult] | None) -> DockingCommands:
        c = self._contact_in_base()
        fb = DockRobotFeedback(
            state=self._phase,
            thesis_state=self._thesis,
            docking_time_s=now_s - self._accepted_s,
            num_retries=self._retries,
            distance_to_contact_m=None if c is None else math.hypot(c.x, c.y),
        )
        return Commands(
            controller=out.controller,
            cmd_twist=out.twist,
            send_nav=out.send_nav,
            cancel_nav=out.cancel_nav,
            feedback=fb,
            finish=finish,
        )

    def _end(self, now_s: float, out: _Out, status: GoalStatus, result: DockRobotResult) -> DockingCommands:
        out.stop()
        out.send_nav = None
        if self._nav_id is not None:
            out.cancel_nav = self._nav_id
        cmds = self._commands(now_s, out, Finish(status, result))
        self._goal = None
        self._nav_id = None
        return cmds

    def _fail(self, now_s: float, out: _Out, exc: DockingError, *, exhausted: bool) -> DockingCommands:
        msg = str(exc)
        if exhausted:
            msg = f"{msg} (all {self._retries} retries used)"
        result = DockRobotResult(success=False, error_code=exc.code, num_retries=self._retries, error_msg=msg)
        return self._end(now_s, out, GoalStatus.ABORTED, result)

    def _set(self, phase: DockingState, thesis: ThesisState, now_s: float) -> None:
        self._phase, self._thesis, self._phase_start_s = phase, thesis, now_s

    # --- phases ---

    def _run_phase(self, now_s: float, inputs: DockingInputs, out: _Out) -> None:
        if self._phase is DockingState.NAV_TO_STAGING_POSE:
            self._navigation(now_s, inputs, out)
        elif self._phase is DockingState.INITIAL_PERCEPTION:
            self._perception(now_s, out)
        elif self._phase is DockingState.CONTROLLING:
            self._controlling(now_s, inputs, out)
        elif self._phase is DockingState.WAIT_FOR_CHARGE:
            self._wait_for_charge(now_s, inputs, out)
        elif self._phase is DockingState.RETRY:
            self._retry(now_s, inputs, out)

    def _enter_navigation(self, now_s: float, inputs: DockingInputs, out: _Out, *, first: bool) -> None:
        assert self._goal is not None
        assert self._dock is not None
        staging = self._dock.staging_in_map
        near = (
            first
            and inputs.robot_in_map is not None
            and math.hypot(inputs.robot_in_map.x - staging.x, inputs.robot_in_map.y - staging.y)
            < self.params.dock_prestaging_tolerance_m
        )
        if not self._goal.navigate_to_staging_pose or near:
            self._enter_perception(now_s, out)
            return
        self._set(DockingState.NAV_TO_STAGING_POSE, ThesisState.GO_TO_POSE, now_s)
        self._nav_id = self._new_id()
        out.controller, out.twist = None, None  # navigation drives
        out.send_nav = NavRequest(request_id=self._nav_id, pose_in_map=staging)

    def _navigation(self, now_s: float, inputs: DockingInputs, out: _Out) -> None:
        assert self._goal is not None
        assert self._dock is not None
        self._thesis = ThesisState.WAIT_REACH_POSE
        rep = inputs.nav
        if rep is not None and rep.request_id == self._nav_id:
            if rep.status is GoalStatus.SUCCEEDED:
                self._nav_id = None
                self._enter_perception(now_s, out)
                return
            if rep.status.terminal:
                self._nav_id = None
                raise FailedToStageError(
                    f"navigation to the staging pose {_fmt(self._dock.staging_in_map)} in map ended "
                    f"{rep.status.name}: error {rep.error_code}: {rep.error_msg or 'no message'}"
                )
        if now_s - self._phase_start_s > self._goal.max_staging_time_s:
            out.cancel_nav, self._nav_id = self._nav_id, None
            raise FailedToStageError(
                f"navigation to the staging pose {_fmt(self._dock.staging_in_map)} in map did not finish "
                f"within max_staging_time {self._goal.max_staging_time_s:g} s"
            )

    def _enter_perception(self, now_s: float, out: _Out) -> None:
        self._set(DockingState.INITIAL_PERCEPTION, ThesisState.READ_POSE, now_s)
        self.perception_entries += 1
        self._visible_since_s = None
        self._search = None
        self._perception(now_s, out)

    def _visible(self, now_s: float, since_s: float) -> bool:
        """The marker-visibility check: seen (after ``since_s``) continuously for ``visibility_confirm_s``."""
        if not self._seen(now_s, since_s):
            self._visible_since_s = None
            return False
        if self._visible_since_s is None:
            self._visible_since_s = now_s
        return now_s - self._visible_since_s >= self.params.visibility_confirm_s - 1e-9

    def _perception(self, now_s: float, out: _Out) -> None:
        p = self.params
        out.stop()
        if self._visible(now_s, self._phase_start_s):
            self._search = None
            self._enter_controlling(now_s, out)
            return
        if self._search is None and now_s - self._phase_start_s > p.initial_perception_timeout_s:
            self._search = YawSweep(
                start_yaw_rad=self._robot.yaw,
                amplitude_rad=p.search_amplitude_rad,
                rate_rps=p.search_yaw_rate_rps,
                now_s=now_s,
            )
        if self._search is not None and self._visible_since_s is None:
            twist = self._search.step(now_s, self._robot.yaw)
            if twist is None:
                self._search = None
                raise FailedToDetectDockError(
                    f"dock not seen at the staging pose within {p.initial_perception_timeout_s:g} s, "
                    f"nor during a ±{math.degrees(p.search_amplitude_rad):.0f} deg search"
                )
            out.twist = twist

    def _enter_controlling(self, now_s: float, out: _Out) -> None:
        self._set(DockingState.CONTROLLING, ThesisState.GO_TO_DOCK, now_s)
        self._ctrl_id = self._new_id()
        self._ctrl_reached = False
        self._frozen_contact = None
        self._search = None
        self._drive(out)

    def _drive(self, out: _Out) -> None:
        assert self._estimate is not None
        assert self._ctrl_id is not None
        target = self._estimate.contact_in_fixed
        out.twist = None
        out.controller = ControllerCommand(
            request_id=self._ctrl_id, target_in_base=self._robot.inverse() * target, target_in_fixed=target
        )

    def _in_tolerance(self, c: SE2) -> bool:
        p = self.params
        near = math.hypot(c.x, c.y) <= p.docked_linear_tolerance_m
        return near and abs(c.yaw) <= p.docked_angular_tolerance_rad

    def _controlling(self, now_s: float, inputs: DockingInputs, out: _Out) -> None:
        p = self.params
        assert self._estimate is not None
        c = self._contact_in_base()
        assert c is not None
        if self._search is not None:  # the dock was lost: sweeping for it
            out.stop()
            self._thesis = ThesisState.READ_POSE
            if self._visible(now_s, self._search_start_s):
                self._search = None
                self._thesis = ThesisState.GO_TO_DOCK
                self._ctrl_id = self._new_id()  # a new controller run from here
                self._ctrl_reached = False
                self._frozen_contact = None
                self._drive(out)
                return
            if self._visible_since_s is None:
                twist = self._search.step(now_s, self._robot.yaw)
                if twist is None:
                    raise FailedToDetectDockError(
                        f"dock lost for more than {p.dock_lost_timeout_s:g} s during the approach, "
                        f"{math.hypot(c.x, c.y):.3f} m from the contact, and not found by a "
                        f"±{math.degrees(p.search_amplitude_rad):.0f} deg search"
                    )
                out.twist = twist
            return
        # lost only matters while approaching: a robot stopped at the contact may be too close for
        # the camera to see the whole dock, and the dock does not move
        if not self._ctrl_reached and now_s - self._estimate.stamp_s > p.dock_lost_timeout_s:
            out.stop()
            self._thesis = ThesisState.READ_POSE
            self._search_start_s = now_s
            self._visible_since_s = None
            self._search = YawSweep(
                start_yaw_rad=self._robot.yaw,
                amplitude_rad=p.search_amplitude_rad,
                rate_rps=p.search_yaw_rate_rps,
                now_s=now_s,
            )
            return
        if self._in_tolerance(c) and self._settled_for(now_s, p.settle_s):
            self._enter_wait_for_charge(now_s, inputs, out)
            return
        if now_s - self._phase_start_s > p.dock_approach_timeout_s:
            raise FailedToControlError(
                f"timed out approaching the dock after {p.dock_approach_timeout_s:g} s, "
                f"{_fmt(c)} from the contact in base_footprint"
            )
        rep = inputs.controller
        if rep is not None and rep.request_id == self._ctrl_id:
            if rep.status is ControllerStatus.FAILED:
                raise FailedToControlError(f"docking controller failed: {rep.message or 'no message'}")
            if rep.status is ControllerStatus.REACHED and not self._ctrl_reached:
                self._ctrl_reached = True
                # the docked test judges the target the controller converged on: at the contact the
                # camera is too close for the estimate to improve on it (it only degrades)
                self._frozen_contact = self._estimate.contact_in_fixed
        if not self._ctrl_reached:
            self._drive(out)
            return
        out.stop()
        if self._settled_for(now_s, p.settle_s):
            raise FailedToControlError(
                f"controller reported the dock reached, but the contact is "
                f"{1000 * math.hypot(c.x, c.y):.1f} mm / {math.degrees(c.yaw):.2f} deg from base_footprint "
                f"(tolerance {1000 * p.docked_linear_tolerance_m:.1f} mm / "
                f"{math.degrees(p.docked_angular_tolerance_rad):.2f} deg)"
            )

    def _enter_wait_for_charge(self, now_s: float, inputs: DockingInputs, out: _Out) -> None:
        self._set(DockingState.WAIT_FOR_CHARGE, ThesisState.TARGET_REACHED, now_s)
        out.stop()
        self._wait_for_charge(now_s, inputs, out)

    def _wait_for_charge(self, now_s: float, inputs: DockingInputs, out: _Out) -> None:
        p = self.params
        out.stop()  # no creeping while waiting
        ch = inputs.charge
        charging = ch is not None and ch.charging and ch.current_a >= p.charging_current_min_a
        if charging or not p.require_charging:
            self._succeed()
            return
        if now_s - self._phase_start_s > p.wait_charge_timeout_s:
            state = "no battery state" if ch is None else f"charging={ch.charging}, {ch.current_a:.2f} A"
            raise FailedToChargeError(
                f"docked, but charging did not start within {p.wait_charge_timeout_s:g} s ({state})"
            )

    def _succeed(self) -> None:
        assert self._dock is not None
        self.docked_type = self._dock.type_name
        self._thesis = ThesisState.TARGET_REACHED
        self._finish = (GoalStatus.SUCCEEDED, DockRobotResult(success=True, num_retries=self._retries))

    def _begin_retry(self, now_s: float, exc: DockingError, out: _Out) -> None:
        assert self._dock is not None
        moved = self._phase in (DockingState.CONTROLLING, DockingState.WAIT_FOR_CHARGE)
        self._retries += 1
        self._set(DockingState.RETRY, ThesisState.WAIT_REACH_POSE, now_s)
        self.last_error = exc
        self._search = None
        self._ctrl_id = None
        out.stop()
        if out.cancel_nav is None and self._nav_id is not None:
            out.cancel_nav, self._nav_id = self._nav_id, None
        self._back_off = None
        if moved and self._estimate is not None:
            target = self._estimate.contact_in_fixed * self._dock.staging_in_contact
            self._back_off = StraightMove(target, self.params.back_off)

    def _retry(self, now_s: float, inputs: DockingInputs, out: _Out) -> None:
        if self._back_off is not None:
            twist = self._back_off.step(now_s, self._robot)
            if twist is not None:
                if now_s - self._phase_start_s > self.params.dock_approach_timeout_s:
                    raise FailedToControlError(
                        f"backing off to the staging pose {_fmt(self._back_off.target_in_fixed)} "
                        f"(fixed frame) did not finish within {self.params.dock_approach_timeout_s:g} s"
                    )
                out.twist = twist
                return
            self._back_off = None
        self._enter_navigation(now_s, inputs, out, first=False)
