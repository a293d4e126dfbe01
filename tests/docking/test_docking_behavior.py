"""ApproachAndDock driven by scripted inputs (tests/docking/dockworld.py): phases, cancel, retries,
search and recovery, codes, preemption."""

from __future__ import annotations

import math

import pytest

from amrdock.control.interfaces import Twist2D
from amrdock.docking import (
    ApproachAndDock,
    ChargeState,
    ControllerStatus,
    DockErrorCode,
    DockingInputs,
    DockingParams,
    DockingState,
    DockRobotGoal,
    FailedToDetectDockError,
    NavReport,
    ThesisState,
)
from amrdock.geometry.se2 import SE2
from amrdock.stack.action import ActionServer, GoalStatus

from .dockworld import CONTACT_IN_MAP, DOCK_IN_MAP, STAGING_IN_MAP, World, database

GOAL = DockRobotGoal(dock_id="dock_1")


def world(params: DockingParams | None = None, goal: DockRobotGoal = GOAL, **kw: object) -> World:
    b = ApproachAndDock(database(), params)
    w = World(b, **kw)  # type: ignore[arg-type]
    assert b.start(goal, 0.0) is None
    return w


def in_phase(phase: DockingState):
    return lambda c: c.feedback is not None and c.feedback.state is phase


def err_mm(w: World) -> float:
    d = w.robot.inverse() * CONTACT_IN_MAP
    return 1000 * math.hypot(d.x, d.y)


# --- the whole approach ---


def test_happy_path_goes_through_every_phase_and_thesis_state():
    w = world()
    end = w.run_to_end()
    assert end.finish is not None
    assert end.finish.status is GoalStatus.SUCCEEDED
    assert end.finish.result.success
    assert end.finish.result.error_code is DockErrorCode.NONE
    assert end.finish.result.num_retries == 0
    assert w.phases() == ["NAV_TO_STAGING_POSE", "INITIAL_PERCEPTION", "CONTROLLING", "WAIT_FOR_CHARGE"]
    thesis = {c.feedback.thesis_state for _, c in w.log if c.feedback is not None}
    assert thesis == set(ThesisState)
    assert len(w.sent_nav) == 1
    assert w.sent_nav[0][2] == STAGING_IN_MAP
    assert err_mm(w) < 10.0
    assert end.stop
    assert w.behavior.docked_type == "vee"
    assert not w.behavior.active


def test_staging_pose_is_the_contact_moved_out_along_the_dock_x():
    s_in_dock = DOCK_IN_MAP.inverse() * STAGING_IN_MAP
    c_in_dock = DOCK_IN_MAP.inverse() * CONTACT_IN_MAP
    assert s_in_dock.x == pytest.approx(c_in_dock.x + 1.0)
    assert s_in_dock.y == pytest.approx(c_in_dock.y)
    assert s_in_dock.yaw == pytest.approx(c_in_dock.yaw)


def test_feedback_reports_time_retries_and_distance_to_contact():
    w = world()
    w.run(in_phase(DockingState.CONTROLLING))
    for _ in range(5):
        w.step()
    fb = w.log[-1][1].feedback
    assert fb is not None
    assert fb.docking_time_s == pytest.approx(w.log[-1][0])
    assert fb.num_retries == 0
    d = w.robot.inverse() * CONTACT_IN_MAP
    assert fb.distance_to_contact_m is not None
    assert fb.distance_to_contact_m == pytest.approx(math.hypot(d.x, d.y), abs=0.05)
    first = w.log[0][1].feedback
    assert first is not None
    assert first.distance_to_contact_m is not None  # the world shows the dock from the start


def test_navigation_is_skipped_when_not_asked_for():
    w = world(goal=DockRobotGoal(dock_id="dock_1", navigate_to_staging_pose=False), robot=STAGING_IN_MAP)
    end = w.run_to_end()
    assert end.finish is not None
    assert end.finish.status is GoalStatus.SUCCEEDED
    assert w.sent_nav == []
    assert w.phases()[0] == "INITIAL_PERCEPTION"


def test_navigation_is_skipped_within_the_prestaging_tolerance():
    w = world(robot=STAGING_IN_MAP * SE2(0.2, 0.1, 0.05))
    end = w.run_to_end()
    assert end.finish is not None
    assert end.finish.status is GoalStatus.SUCCEEDED
    assert w.sent_nav == []


def test_no_twist_is_sent_while_navigation_drives():
    w = world()
    w.run(in_phase(DockingState.INITIAL_PERCEPTION))
    nav = [c for _, c in w.log if c.feedback and c.feedback.state is DockingState.NAV_TO_STAGING_POSE]
    assert nav
    assert all(c.cmd_twist is None and c.controller is None for c in nav)
    assert nav[0].feedback.thesis_state is ThesisState.GO_TO_POSE
    assert nav[-1].feedback.thesis_state is ThesisState.WAIT_REACH_POSE


def test_visibility_check_waits_for_a_fresh_estimate_seen_long_enough():
    p = DockingParams(visibility_confirm_s=0.5)
    w = world(p, robot=STAGING_IN_MAP, goal=DockRobotGoal(dock_id="dock_1", navigate_to_staging_pose=False))
    w.run(in_phase(DockingState.CONTROLLING))
    start = next(t for t, c in w.log if c.feedback and c.feedback.state is DockingState.CONTROLLING)
    assert start == pytest.approx(0.5)
    perception = [c for _, c in w.log if c.feedback.state is DockingState.INITIAL_PERCEPTION]
    assert all(c.stop for c in perception)  # stands still while looking


def test_stale_reports_are_ignored():
    b = ApproachAndDock(database())
    b.start(GOAL, 0.0)
    c = b.step(0.0, DockingInputs(robot_in_fixed=SE2()))
    assert c.send_nav is not None
    stale = NavReport(request_id=c.send_nav.request_id + 100, status=GoalStatus.SUCCEEDED)
    c = b.step(0.1, DockingInputs(robot_in_fixed=SE2(), nav=stale))
    assert b.phase is DockingState.NAV_TO_STAGING_POSE


# --- goal resolution ---


def test_dock_not_in_database_gives_901_at_once():
    w = world(goal=DockRobotGoal(dock_id="dock_9"))
    c = w.step()
    assert c.finish is not None
    assert c.finish.status is GoalStatus.ABORTED
    assert c.finish.result.error_code is DockErrorCode.DOCK_NOT_IN_DB == 901
    assert c.finish.result.error_msg == "dock 'dock_9' is not in the dock database (known: dock_1)"
    assert c.send_nav is None
    assert c.stop


def test_unknown_dock_type_gives_902():
    w = world(goal=DockRobotGoal(use_dock_id=False, dock_pose=DOCK_IN_MAP, dock_type="round"))
    c = w.step()
    assert c.finish is not None
    assert c.finish.result.error_code is DockErrorCode.DOCK_NOT_VALID
    assert c.finish.result.error_msg == "dock type 'round' is not in the dock database (known: vee)"


def test_ad_hoc_dock_pose_without_type_needs_a_single_type():
    b = ApproachAndDock(database(two_types=True))
    b.start(DockRobotGoal(use_dock_id=False, dock_pose=DOCK_IN_MAP), 0.0)
    c = b.step(0.0, DockingInputs(robot_in_fixed=SE2()))
    assert c.finish is not None
    assert c.finish.result.error_code is DockErrorCode.DOCK_NOT_VALID
    assert c.finish.result.error_msg == (
        "dock_type is empty and the database has 2 dock types (vee, flat); name one"
    )


def test_ad_hoc_dock_pose_docks_there():
    shifted = DOCK_IN_MAP * SE2(0.0, 0.5, 0.0)
    w = world(goal=DockRobotGoal(use_dock_id=False, dock_pose=shifted))
    w.step()
    assert w.sent_nav[0][2] == shifted * SE2(1.9, 0.0, math.pi)


# --- cancel ---


def _run_to_retry(w: World) -> None:
    w.charger = lambda _w: ChargeState(charging=False)
    w.run(in_phase(DockingState.RETRY))


@pytest.mark.parametrize(
    "phase",
    [
        DockingState.NAV_TO_STAGING_POSE,
        DockingState.INITIAL_PERCEPTION,
        DockingState.CONTROLLING,
        DockingState.WAIT_FOR_CHARGE,
        DockingState.RETRY,
    ],
)
def test_cancel_in_each_phase_stops_at_once(phase: DockingState):
    w = world(DockingParams(wait_charge_timeout_s=1.0))
    if phase is DockingState.RETRY:
        _run_to_retry(w)
    else:
        if phase is DockingState.WAIT_FOR_CHARGE:
            w.charger = lambda _w: None
        w.run(in_phase(phase))
    w.step()  # one step inside the phase
    nav_running = w.nav[0] if w.nav is not None else None
    w.cancel = True
    c = w.step()
    assert c.finish is not None
    assert c.finish.status is GoalStatus.CANCELED
    assert c.finish.result.error_msg == f"canceled in phase {phase.name}"
    assert c.stop
    assert c.controller is None
    if phase is DockingState.NAV_TO_STAGING_POSE:
        assert nav_running is not None
        assert c.cancel_nav == nav_running
    else:
        assert c.cancel_nav is None
    assert not w.behavior.active
    assert w.behavior.step(w.t_s + 0.1, w.inputs()).finish is None  # nothing after the end


# --- charging ---


def test_robot_is_commanded_zero_while_waiting_for_charge():
    w = world(DockingParams(wait_charge_timeout_s=2.0))
    w.charger = lambda _w: ChargeState(charging=False, current_a=0.0)
    w.run(in_phase(DockingState.RETRY))
    waiting = [c for _, c in w.log if c.feedback and c.feedback.state is DockingState.WAIT_FOR_CHARGE]
    assert len(waiting) >= 2.0 / 0.05
    assert all(c.cmd_twist == Twist2D() and c.controller is None for c in waiting)
    assert all(c.feedback.thesis_state is ThesisState.TARGET_REACHED for c in waiting)


def test_charging_not_starting_retries_then_906():
    p = DockingParams(wait_charge_timeout_s=1.0, max_retries=2)
    w = world(p, charger=lambda _w: ChargeState(charging=False, current_a=0.0))
    end = w.run_to_end()
    assert end.finish is not None
    r = end.finish.result
    assert end.finish.status is GoalStatus.ABORTED
    assert r.error_code is DockErrorCode.FAILED_TO_CHARGE == 906
    assert r.num_retries == 2
    assert r.error_msg == (
        "docked, but charging did not start within 1 s (charging=False, 0.00 A) (all 2 retries used)"
    )
    assert w.phases().count("WAIT_FOR_CHARGE") == 3
    assert w.phases().count("RETRY") == 2
    assert len(w.sent_nav) == 3  # navigated again to the staging pose after each back-off
    assert end.stop


def test_retry_backs_off_to_the_staging_pose_in_a_straight_line():
    w = world(DockingParams(wait_charge_timeout_s=0.5))
    w.charger = lambda _w: ChargeState(charging=False)
    w.run(in_phase(DockingState.RETRY))
    first = w.log[-1][1]
    assert first.stop  # stops at once
    w.run(lambda c: c.feedback is not None and c.feedback.state is not DockingState.RETRY)
    backing = [c for _, c in w.log if c.feedback and c.feedback.state is DockingState.RETRY][1:]
    assert backing
    assert all(c.cmd_twist is not None and c.cmd_twist.vx_mps <= 0.0 for c in backing)  # straight back out
    assert all(abs(c.cmd_twist.vy_mps) < 1e-3 for c in backing)
    d = w.robot.inverse() * STAGING_IN_MAP
    assert math.hypot(d.x, d.y) < 0.05
    assert w.behavior.phase is DockingState.NAV_TO_STAGING_POSE


def test_charging_after_a_retry_succeeds_with_one_retry():
    tries = {"n": 0}

    def charger(w: World) -> ChargeState:
        if w.behavior.phase is DockingState.RETRY:
            tries["n"] = 1
        ok = tries["n"] > 0 and w.at_contact()
        return ChargeState(charging=ok, current_a=1.5 if ok else 0.0)

    w = world(DockingParams(wait_charge_timeout_s=1.0), charger=charger)
    end = w.run_to_end()
    assert end.finish is not None
    assert end.finish.status is GoalStatus.SUCCEEDED
    assert end.finish.result.num_retries == 1


def test_no_charging_needed_for_a_non_charging_dock():
    w = world(DockingParams(require_charging=False), charger=lambda _w: None)
    end = w.run_to_end()
    assert end.finish is not None
    assert end.finish.status is GoalStatus.SUCCEEDED


# --- perception: search, lost marker, recovery ---


def test_dock_not_seen_at_staging_searches_then_reverts_to_navigation():
    p = DockingParams(initial_perception_timeout_s=1.0, max_retries=1)
    w = world(p, visible=lambda _w: False)
    end = w.run_to_end()
    assert end.finish is not None
    r = end.finish.result
    assert r.error_code is DockErrorCode.FAILED_TO_DETECT_DOCK == 904
    assert r.error_msg == (
        "dock not seen at the staging pose within 1 s, nor during a ±10 deg search (all 1 retries used)"
    )
    assert w.phases() == ["NAV_TO_STAGING_POSE", "INITIAL_PERCEPTION", "RETRY"] * 1 + [
        "NAV_TO_STAGING_POSE",
        "INITIAL_PERCEPTION",
    ]
    assert len(w.sent_nav) == 2  # reverted to navigation
    sweep = [c.cmd_twist for _, c in w.log if c.cmd_twist is not None and c.cmd_twist.wz_rps != 0.0]
    assert {math.copysign(1.0, s.wz_rps) for s in sweep} == {-1.0, 1.0}
    assert all(s.vx_mps == 0.0 and s.vy_mps == 0.0 for s in sweep)  # turns in place
    assert max(abs(s.wz_rps) for s in sweep) <= p.search_yaw_rate_rps
    # the sweep comes back to the staging heading
    assert w.robot.yaw == pytest.approx(STAGING_IN_MAP.yaw, abs=0.02)


def test_dock_found_during_the_search_goes_on_to_control():
    p = DockingParams(initial_perception_timeout_s=0.5)

    def visible(w: World) -> bool:  # seen once the robot has turned 5 deg to the left
        return (w.robot.yaw - STAGING_IN_MAP.yaw) > math.radians(5.0)

    w = world(p, visible=lambda w: visible(w) or w.behavior.phase is not DockingState.INITIAL_PERCEPTION)
    end = w.run_to_end()
    assert end.finish is not None
    assert end.finish.status is GoalStatus.SUCCEEDED
    assert end.finish.result.num_retries == 0


def _lost_near_dock(w: World) -> bool:
    d = w.robot.inverse() * CONTACT_IN_MAP
    return not (w.behavior.phase is DockingState.CONTROLLING and math.hypot(d.x, d.y) < 0.5)


def test_marker_lost_mid_approach_stops_searches_and_recovers_by_retry():
    p = DockingParams(dock_lost_timeout_s=0.5, max_retries=1)
    hidden = {"on": True}

    def visible(w: World) -> bool:
        if not hidden["on"]:
            return True
        seen = _lost_near_dock(w) and w.behavior.phase is not DockingState.RETRY
        if w.behavior.phase is DockingState.RETRY:
            hidden["on"] = False  # comes back for the second attempt
        return seen

    w = world(p, visible=visible)
    end = w.run_to_end()
    assert end.finish is not None
    assert end.finish.status is GoalStatus.SUCCEEDED
    assert end.finish.result.num_retries == 1
    assert w.phases() == [
        "NAV_TO_STAGING_POSE",
        "INITIAL_PERCEPTION",
        "CONTROLLING",
        "RETRY",
        "NAV_TO_STAGING_POSE",
        "INITIAL_PERCEPTION",
        "CONTROLLING",
        "WAIT_FOR_CHARGE",
    ]
    ctl = [(t, c) for t, c in w.log if c.feedback and c.feedback.state is DockingState.CONTROLLING]
    searching = [(t, c) for t, c in ctl if c.feedback.thesis_state is ThesisState.READ_POSE]
    assert searching
    t_stop, first = searching[0]
    assert first.stop  # stopped at once when the loss was declared
    assert any(c.cmd_twist is not None and c.cmd_twist.wz_rps != 0.0 for _, c in searching)
    before = [c for t, c in ctl if t < t_stop]
    assert before[-1].controller is not None  # it was driving until the loss
    assert isinstance(w.behavior.last_error, FailedToDetectDockError)
    assert str(w.behavior.last_error).startswith("dock lost for more than 0.5 s during the approach")


def test_marker_lost_error_message_and_code_when_retries_are_exhausted():
    p = DockingParams(dock_lost_timeout_s=0.5, max_retries=0)
    w = world(p, visible=_lost_near_dock)
    end = w.run_to_end()
    assert end.finish is not None
    r = end.finish.result
    assert r.error_code is DockErrorCode.FAILED_TO_DETECT_DOCK
    assert r.error_msg.startswith("dock lost for more than 0.5 s during the approach, 0.")
    assert r.error_msg.endswith("m from the contact, and not found by a ±10 deg search (all 0 retries used)")


def test_marker_back_during_the_search_resumes_the_approach():
    p = DockingParams(dock_lost_timeout_s=0.3)
    state = {"lost_at": None}

    def visible(w: World) -> bool:
        if state["lost_at"] is None and not _lost_near_dock(w):
            state["lost_at"] = w.t_s
        return state["lost_at"] is None or w.t_s > state["lost_at"] + 1.0

    w = world(p, visible=visible)
    end = w.run_to_end()
    assert end.finish is not None
    assert end.finish.status is GoalStatus.SUCCEEDED
    assert end.finish.result.num_retries == 0
    runs = {c.controller.request_id for _, c in w.log if c.controller is not None}
    assert len(runs) == 2  # a new controller run after the search


# --- controller outcomes, docked test ---


def test_controller_failure_retries_then_905():
    w = world(DockingParams(max_retries=1), controller_outcome=ControllerStatus.FAILED)
    end = w.run_to_end()
    assert end.finish is not None
    r = end.finish.result
    assert r.error_code is DockErrorCode.FAILED_TO_CONTROL == 905
    assert r.num_retries == 1
    assert r.error_msg == "docking controller failed: scripted failure (all 1 retries used)"


def test_reached_out_of_tolerance_fails_after_settling():
    w = world(DockingParams(max_retries=0), controller_outcome=ControllerStatus.REACHED)
    end = w.run_to_end()
    assert end.finish is not None
    r = end.finish.result
    assert r.error_code is DockErrorCode.FAILED_TO_CONTROL
    assert r.error_msg.startswith("controller reported the dock reached, but the contact is 1000.0 mm")
    assert "(tolerance 10.0 mm / 0.30 deg)" in r.error_msg


def test_docked_needs_the_robot_settled():
    p = DockingParams(settle_s=1.0)
    w = world(p)
    w.run(in_phase(DockingState.WAIT_FOR_CHARGE))
    ctl = [(t, c) for t, c in w.log if c.feedback and c.feedback.state is DockingState.CONTROLLING]
    t_within = next(t for t, c in ctl if c.feedback.distance_to_contact_m < p.docked_linear_tolerance_m)
    t_docked = w.log[-1][0]
    assert t_docked - t_within >= p.settle_s - 1e-9  # within tolerance is not enough: settled too
    assert err_mm(w) < 10.0


def test_approach_timeout_gives_905():
    w = world(DockingParams(dock_approach_timeout_s=1.0, max_retries=0))
    end = w.run_to_end()
    assert end.finish is not None
    assert end.finish.result.error_code is DockErrorCode.FAILED_TO_CONTROL
    assert end.finish.result.error_msg.startswith("timed out approaching the dock after 1 s, (")


def test_lateral_offset_is_corrected_without_a_reversing_manoeuvre():
    start = STAGING_IN_MAP * SE2(0.0, 0.3, math.radians(15.0))
    w = world(goal=DockRobotGoal(dock_id="dock_1", navigate_to_staging_pose=False), robot=start)
    end = w.run_to_end()
    assert end.finish is not None
    assert end.finish.status is GoalStatus.SUCCEEDED
    assert "RETRY" not in w.phases()
    targets = [c.controller.target_in_base for _, c in w.log if c.controller is not None]
    assert all(t.x >= -1e-3 for t in targets)  # the contact is never behind the robot
    assert err_mm(w) < 10.0


# --- navigation failures, timeouts ---


def test_navigation_failure_gives_903_without_retry():
    w = world(nav_outcome=GoalStatus.ABORTED)
    end = w.run_to_end()
    assert end.finish is not None
    r = end.finish.result
    assert r.error_code is DockErrorCode.FAILED_TO_STAGE == 903
    assert r.num_retries == 0
    assert r.error_msg == (
        "navigation to the staging pose (5.000 m, 3.900 m, -90.0 deg) in map ended ABORTED: "
        "error 208: no valid path"
    )


def test_staging_time_exceeded_cancels_navigation_and_gives_903():
    w = world(goal=DockRobotGoal(dock_id="dock_1", max_staging_time_s=1.0), nav_steps=1000)
    end = w.run_to_end()
    assert end.finish is not None
    assert end.finish.result.error_code is DockErrorCode.FAILED_TO_STAGE
    assert end.finish.result.error_msg.endswith("did not finish within max_staging_time 1 s")
    assert w.cancelled_nav == [w.sent_nav[0][1]]


def test_overall_timeout_gives_907():
    w = world(DockingParams(docking_timeout_s=2.0), nav_steps=1000)
    end = w.run_to_end()
    assert end.finish is not None
    assert end.finish.result.error_code is DockErrorCode.TIMEOUT == 907
    assert end.finish.result.error_msg == (
        "docking did not finish within 2 s (phase NAV_TO_STAGING_POSE, 0 retries)"
    )
    assert end.cancel_nav == w.sent_nav[0][1]
    assert end.stop


# --- preemption, with the stack's ActionServer as the host keeps it ---


def test_a_new_goal_preempts_the_running_one():
    server: ActionServer[DockRobotGoal, object, object] = ActionServer()
    b = ApproachAndDock(database())
    w = World(b, nav_steps=1000)
    h1, _ = server.accept(GOAL, 0)
    b.start(GOAL, 0.0)
    w.step()
    w.step()
    old_nav = w.sent_nav[0][1]
    second = DockRobotGoal(dock_id="dock_1", navigate_to_staging_pose=False)
    h2, old = server.accept(second, 100)
    assert old is h1
    ended = b.start(second, w.t_s)
    assert ended is not None
    assert ended.status is GoalStatus.ABORTED
    assert ended.result.error_msg == "preempted by a new DockRobot goal in phase NAV_TO_STAGING_POSE"
    server.finish(h1, ended.status, ended.result, 100)
    c = w.step()
    assert c.cancel_nav == old_nav  # the old goal's navigation is cancelled
    assert c.send_nav is None
    assert b.phase is DockingState.INITIAL_PERCEPTION
    assert h1.status is GoalStatus.ABORTED
    assert server.active is h2
