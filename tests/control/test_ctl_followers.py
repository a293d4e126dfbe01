"""Both followers on a noiseless kinematic plant (50 Hz): goals, limits, speed."""

from __future__ import annotations

import math
from dataclasses import fields

import numpy as np
import pytest
from ctlsim import DT_S, Trace, line, polyline, run

from amrdock.config import from_mapping
from amrdock.control import (
    AmrdockFollower,
    AmrdockFollowerParams,
    ControlError,
    FollowerStatus,
    FollowPathParams,
    NeoThesisFollower,
    PathFollower,
    Twist2D,
    default_registry,
    time_optimal_bound,
)
from amrdock.description.robot import Limits
from amrdock.errors import ConfigError
from amrdock.geometry.se2 import SE2, wrap_angle

LIMITS = Limits()
PATHS = {
    "straight": line(0, 0, 5, 0, 0.0),
    "l_turn": polyline([(0, 0), (3, 0), (3, 3)], math.pi / 2),
    "lateral": line(0, 0, 0, 0.6, 0.0),  # goal 0.6 m to the left, same yaw
}
XY_TOL, YAW_TOL = 0.01, math.radians(0.3)


def _errors(trace: Trace, path: np.ndarray) -> tuple[float, float]:
    g = path[-1]
    f = trace.final
    return math.hypot(f.x - g[0], f.y - g[1]), abs(wrap_angle(f.yaw - g[2]))


@pytest.fixture(scope="module")
def traces() -> dict[tuple[str, str], Trace]:
    reg = default_registry()
    return {(n, k): run(reg.create(n), p, SE2(), LIMITS, t_max_s=60.0) for n in reg for k, p in PATHS.items()}


@pytest.mark.parametrize("name", ["neo_thesis", "amrdock"])
@pytest.mark.parametrize("case", list(PATHS))
def test_reaches_goal_within_tolerance(traces: dict[tuple[str, str], Trace], name: str, case: str) -> None:
    tr = traces[name, case]
    xy, yaw = _errors(tr, PATHS[case])
    assert tr.status[-1] is FollowerStatus.SUCCEEDED
    assert xy <= XY_TOL and yaw <= YAW_TOL, (xy, math.degrees(yaw))


@pytest.mark.parametrize("name", ["neo_thesis", "amrdock"])
@pytest.mark.parametrize("case", list(PATHS))
def test_commands_within_velocity_limits(traces: dict[tuple[str, str], Trace], name: str, case: str) -> None:
    cmd = traces[name, case].cmds
    assert np.all(np.abs(cmd[:, 0]) <= LIMITS.max_vel_x + 1e-9)
    assert np.all(np.abs(cmd[:, 1]) <= LIMITS.max_vel_y + 1e-9)
    assert np.all(np.abs(cmd[:, 2]) <= LIMITS.max_vel_theta + 1e-9)


@pytest.mark.parametrize("case", list(PATHS))
def test_amrdock_commands_within_acceleration_limits(traces: dict[tuple[str, str], Trace], case: str) -> None:
    acc = np.abs(np.diff(traces["amrdock", case].cmds, axis=0)) / DT_S
    assert np.all(acc <= np.array([LIMITS.acc_lim_x, LIMITS.acc_lim_y, LIMITS.acc_lim_theta]) + 1e-6)
    assert np.all(
        np.hypot(traces["amrdock", case].cmds[:, 0], traces["amrdock", case].cmds[:, 1]) <= 1.2 + 1e-9
    )


def _l_deviation(poses: np.ndarray) -> float:
    x, y = poses[:, 0], poses[:, 1]
    leg1 = np.where(x <= 3.0, np.abs(y), np.hypot(x - 3.0, y))
    leg2 = np.where(y >= 0.0, np.abs(x - 3.0), np.hypot(x - 3.0, y))
    return float(np.minimum(leg1, leg2).max())


def test_amrdock_does_not_overshoot_and_stays_on_the_path(traces: dict[tuple[str, str], Trace]) -> None:
    straight = traces["amrdock", "straight"].poses
    assert straight[:, 0].max() <= 5.0 + 0.002
    lateral = traces["amrdock", "lateral"].poses
    assert lateral[:, 1].max() <= 0.6 + 0.002
    assert np.abs(lateral[:, 0]).max() <= 0.01  # strafes, does not swing out
    assert _l_deviation(traces["amrdock", "l_turn"].poses) <= 0.05


def test_amrdock_is_faster_than_neo_thesis(traces: dict[tuple[str, str], Trace]) -> None:
    for case in ("straight", "lateral"):
        assert traces["amrdock", case].t_done_s < traces["neo_thesis", case].t_done_s, case
    # On the sharp L neo's pure pursuit cuts the corner; amrdock keeps to the path and slows for it.
    assert _l_deviation(traces["neo_thesis", "l_turn"].poses) > 2 * _l_deviation(
        traces["amrdock", "l_turn"].poses
    )


def test_amrdock_25m_within_1p1_of_the_bound() -> None:
    path = line(0, 0, 25, 0, 0.0)
    tr = run(AmrdockFollower(), path, SE2(), LIMITS, t_max_s=40.0)
    bound = time_optimal_bound(path, LIMITS)
    assert bound == pytest.approx(23.233, abs=0.01)
    assert tr.t_done_s <= 1.1 * bound, (tr.t_done_s, bound)
    assert _errors(tr, path)[0] <= XY_TOL


def test_amrdock_plans_with_the_safety_scale() -> None:
    path = line(0, 0, 6, 0, 0.0)
    full = run(AmrdockFollower(), path, SE2(), LIMITS)
    slowed = run(AmrdockFollower(), path, SE2(), LIMITS, scale_fn=lambda t: 0.5 if t > 2.0 else 1.0)
    assert slowed.t_done_s > full.t_done_s + 1.0
    assert _errors(slowed, path)[0] <= XY_TOL
    after = slowed.cmds[slowed.t > 4.0]
    assert np.all(np.abs(after[:, 0]) <= 0.5 * LIMITS.max_vel_x + 1e-9)
    acc = np.abs(np.diff(slowed.cmds[:, 0])) / DT_S
    assert acc.max() <= LIMITS.acc_lim_x + 1e-6  # the slow-down is a ramp, not a step


def test_eta_and_distance_remaining_count_down() -> None:
    f = AmrdockFollower()
    path = line(0, 0, 5, 0, 0.0)
    f.set_path(path, 0.0)
    first = f.compute(SE2(), Twist2D(), 0.0)
    assert first.status is FollowerStatus.RUNNING
    assert first.distance_remaining_m == pytest.approx(5.0)
    assert first.eta_s == pytest.approx(time_optimal_bound(path, LIMITS), rel=0.1)
    later = f.compute(SE2(0.5, 0.0, 0.0), Twist2D(1.0, 0.0, 0.0), 1.0)  # within the 1 m search window
    assert later.distance_remaining_m == pytest.approx(4.5)
    assert later.eta_s < first.eta_s
    slowed = f.compute(SE2(0.52, 0.0, 0.0), Twist2D(1.0, 0.0, 0.0), 1.02, max_speed_scale=0.25)
    assert slowed.eta_s > later.eta_s


def test_no_path_and_far_off_path_fail() -> None:
    for follower in (AmrdockFollower(), NeoThesisFollower()):
        assert follower.compute(SE2(), Twist2D(), 0.0).status is FollowerStatus.FAILED
    f = AmrdockFollower()
    f.set_path(line(0, 0, 5, 0, 0.0), 0.0)
    assert f.compute(SE2(1.0, 2.0, 0.0), Twist2D(), 0.0).status is FollowerStatus.FAILED
    with pytest.raises(ControlError, match=r"path must have shape \(N, 3\)"):
        f.set_path(np.zeros((3, 2)), 0.0)


def test_reset_forgets_the_path() -> None:
    for follower in (AmrdockFollower(), NeoThesisFollower()):
        follower.set_path(line(0, 0, 5, 0, 0.0), 0.0)
        follower.reset()
        assert follower.compute(SE2(), Twist2D(), 0.0).status is FollowerStatus.FAILED


def test_registry_conformance_and_duplicates() -> None:
    reg = default_registry()
    assert reg.names() == ("neo_thesis", "amrdock")
    for name in reg:
        follower = reg.create(name)
        assert isinstance(follower, PathFollower)
        assert follower.name == name
    with pytest.raises(ControlError, match="path follower 'amrdock' is already registered"):
        reg.register("amrdock", AmrdockFollowerParams, lambda p: AmrdockFollower())
    with pytest.raises(ControlError, match=r"no path follower 'dwb' \(known: neo_thesis, amrdock\)"):
        reg.create("dwb")
    with pytest.raises(ControlError, match="follower 'amrdock' takes AmrdockFollowerParams"):
        reg.create("amrdock", FollowPathParams())


def test_follow_path_params_are_the_thesis_values() -> None:
    p = FollowPathParams()
    assert (p.max_vel_x, p.min_vel_x, p.max_vel_y, p.max_rot_vel) == (1.2, -0.5, 0.5, 1.0)
    assert (p.acc_lim_x, p.acc_lim_y, p.acc_lim_theta) == (0.5, 0.5, 0.8)
    assert (p.lookahead_time, p.lookahead_dist, p.start_yaw_error) == (0.4, 1.0, 0.5)
    assert (p.pos_x_gain, p.pos_y_gain, p.static_yaw_gain, p.low_pass_gain) == (10.0, 10.0, 15.0, 0.1)
    assert (p.max_curve_vel, p.max_goal_dist, p.min_stop_dist) == (0.3, 0.2, 0.6)
    assert (p.xy_goal_tolerance, p.yaw_goal_tolerance, p.differential_drive) == (0.01, 0.005, False)


def test_params_load_from_ros_yaml_mappings() -> None:
    p = from_mapping(FollowPathParams, {"max_vel_x": 0.8, "differential_drive": True}, file="nav.yaml")
    assert p.max_vel_x == 0.8 and p.differential_drive
    with pytest.raises(ConfigError, match=r"nav.yaml: FollowPath.max_vel_z: unknown key"):
        from_mapping(FollowPathParams, {"max_vel_z": 1.0}, file="nav.yaml", prefix="FollowPath")
    with pytest.raises(ConfigError, match=r"nav.yaml: acc_scale: must be <= 1.0 \(got 1.5\)"):
        from_mapping(AmrdockFollowerParams, {"acc_scale": 1.5}, file="nav.yaml")
    with pytest.raises(ConfigError, match="min_vel_x: must be <= max_vel_x"):
        from_mapping(FollowPathParams, {"min_vel_x": 2.0}, file="nav.yaml")
    q = AmrdockFollowerParams.from_limits(Limits(max_vel_x=0.9), acc_scale=0.8)
    assert (q.max_vel_x, q.max_trans_vel, q.acc_scale) == (0.9, 0.9, 0.8)
    assert all(f.kw_only for f in fields(AmrdockFollowerParams))
