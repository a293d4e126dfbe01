"""UndockBehavior with a tiny kinematic integration; error codes and parameter checks."""

from __future__ import annotations

import math

import pytest

from amrdock.docking import (
    ChargeState,
    DockErrorCode,
    DockingError,
    DockingParams,
    UndockBehavior,
    UndockInputs,
    UndockRobotGoal,
    error_class,
)
from amrdock.docking.errors import DockingTimeoutError, DockNotInDatabaseError
from amrdock.geometry.se2 import SE2
from amrdock.stack.action import GoalStatus

from .dockworld import CONTACT_IN_MAP, DT_S, STAGING_IN_MAP, database, integrate


def undock(
    goal: UndockRobotGoal,
    *,
    cancel_at_s: float | None = None,
    charging: bool = False,
    current_type: str = "vee",
    two_types: bool = False,
):
    b = UndockBehavior(database(two_types=two_types))
    assert b.start(goal, 0.0, current_dock_type=current_type) is None
    robot, t, twists = CONTACT_IN_MAP, 0.0, []
    for _ in range(5000):
        c = b.step(
            t,
            UndockInputs(
                robot_in_fixed=robot,
                charge=ChargeState(charging=charging, current_a=1.0 if charging else 0.0),
                cancel_requested=cancel_at_s is not None and t >= cancel_at_s,
            ),
        )
        if c.finish is not None:
            return c, robot, twists
        assert c.cmd_twist is not None
        twists.append(c.cmd_twist)
        robot = integrate(robot, c.cmd_twist, DT_S)
        t += DT_S
    raise AssertionError("undock did not end")


def test_undock_drives_straight_back_out_to_the_staging_pose():
    c, robot, twists = undock(UndockRobotGoal())
    assert c.finish is not None
    assert c.finish.status is GoalStatus.SUCCEEDED
    assert c.finish.result.success
    assert c.stop
    d = robot.inverse() * STAGING_IN_MAP
    assert math.hypot(d.x, d.y) < 0.05
    assert all(tw.vx_mps <= 0.0 and abs(tw.vy_mps) < 1e-6 and abs(tw.wz_rps) < 1e-6 for tw in twists)
    assert max(-tw.vx_mps for tw in twists) <= 0.15 + 1e-9


def test_undock_cancel_stops_at_once():
    c, robot, _ = undock(UndockRobotGoal(), cancel_at_s=1.0)
    assert c.finish is not None
    assert c.finish.status is GoalStatus.CANCELED
    assert c.stop
    assert math.hypot(*(robot.inverse() * STAGING_IN_MAP).as_array()[:2]) > 0.3


def test_undock_without_dock_information_gives_902():
    c, _, _ = undock(UndockRobotGoal(), current_type="", two_types=True)
    assert c.finish is not None
    assert c.finish.result.error_code is DockErrorCode.DOCK_NOT_VALID
    assert c.finish.result.error_msg == (
        "no dock information to undock from: the goal names no dock_type, there was no docking, "
        "and the database has 2 dock types"
    )
    c, _, _ = undock(UndockRobotGoal(dock_type="round"))
    assert c.finish is not None
    assert c.finish.result.error_msg == "dock type 'round' is not in the dock database (known: vee)"


def test_undock_timeout_and_still_charging_give_905():
    c, _, _ = undock(UndockRobotGoal(max_undocking_time_s=1.0))
    assert c.finish is not None
    assert c.finish.result.error_code is DockErrorCode.FAILED_TO_CONTROL
    assert c.finish.result.error_msg == "undocking timed out after 1 s"
    c, _, _ = undock(UndockRobotGoal(), charging=True)
    assert c.finish is not None
    assert c.finish.result.error_code is DockErrorCode.FAILED_TO_CONTROL
    assert c.finish.result.error_msg == "reached the staging pose but still charging (1.00 A)"


def test_undock_preempt():
    b = UndockBehavior(database())
    b.start(UndockRobotGoal(), 0.0, current_dock_type="vee")
    b.step(0.0, UndockInputs(robot_in_fixed=SE2()))
    ended = b.start(UndockRobotGoal(), 1.0, current_dock_type="vee")
    assert ended is not None
    assert ended.status is GoalStatus.ABORTED
    assert ended.result.error_msg == "preempted by a new UndockRobot goal"


def test_codes_are_nav2s_plus_timeout():
    assert {c.name: c.value for c in DockErrorCode} == {
        "NONE": 0,
        "DOCK_NOT_IN_DB": 901,
        "DOCK_NOT_VALID": 902,
        "FAILED_TO_STAGE": 903,
        "FAILED_TO_DETECT_DOCK": 904,
        "FAILED_TO_CONTROL": 905,
        "FAILED_TO_CHARGE": 906,
        "TIMEOUT": 907,
        "UNKNOWN": 999,
    }
    for code in DockErrorCode:
        if code is DockErrorCode.NONE:
            with pytest.raises(ValueError, match="NONE is not a failure code"):
                error_class(code)
        else:
            cls = error_class(code)
            assert cls.code is code
            assert issubclass(cls, DockingError)
    assert DockNotInDatabaseError.code == 901
    assert DockingTimeoutError.code == 907


def test_params_check_their_ranges():
    with pytest.raises(ValueError, match=r"^max_retries: must be >= 0 \(got -1\)$"):
        DockingParams(max_retries=-1)
    with pytest.raises(ValueError, match=r"^settle_linear_mps: must be > 0.0 \(got 0.0\)$"):
        DockingParams(settle_linear_mps=0.0)
