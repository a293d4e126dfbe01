"""Docking controllers on ctlsim's noiseless plant (50 Hz), optionally with command latency and a deadband.

``python tests/control/test_ctl_docking.py`` prints each controller's time to
REACHED against :func:`time_optimal_dock_bound` on the staging offsets.
"""

from __future__ import annotations

import collections
import math
from dataclasses import dataclass, fields

import numpy as np
import pytest
from ctlsim import DT_S, Plant

from amrdock.config import from_mapping
from amrdock.control import (
    AmrdockDockingController,
    AmrdockDockingParams,
    ControlError,
    DockingController,
    DockingFailure,
    DockingOutput,
    DockingStatus,
    GracefulDockingController,
    GracefulParams,
    ThesisPlanarController,
    ThesisPlanarParams,
    Twist2D,
    default_docking_registry,
    time_optimal_dock_bound,
)
from amrdock.control.docking import axis_time_optimal, smooth_control_law
from amrdock.description.robot import Limits
from amrdock.errors import ConfigError
from amrdock.geometry.se2 import SE2

LIMITS = Limits()
LATENCY_S = 0.03
DEADBAND = (0.003, 0.003, math.radians(0.3))  # m/s, m/s, rad/s: smaller commands do nothing
NO_DEADBAND = (0.0, 0.0, 0.0)
STAGING = {  # contact pose in base_footprint at the start
    "straight_1m": SE2(1.0, 0.0, 0.0),
    "lateral_left": SE2(1.0, 0.3, math.radians(15.0)),
    "lateral_right": SE2(0.5, -0.2, math.radians(-10.0)),
}
SUBSTEPS = 2  # the plant runs at 100 Hz so that a 30 ms latency is a whole number of substeps


@dataclass
class DockTrace:
    t: np.ndarray  # (K,) s
    target: np.ndarray  # (K, 3) contact pose in base_footprint (x_m, y_m, yaw_rad) seen by the controller
    cmds: np.ndarray  # (K, 3) body twist commands
    status: list[DockingStatus]
    final: SE2  # contact in base_footprint after settling
    t_done_s: float  # first REACHED, inf if never


def run_dock(
    ctrl: DockingController,
    start_target: SE2,
    *,
    latency_s: float = 0.0,
    deadband: tuple[float, float, float] = NO_DEADBAND,
    t_max_s: float = 40.0,
    settle_s: float = 1.0,
    jump: tuple[float, SE2] | None = None,
) -> DockTrace:
    """Close the loop at 50 Hz: the dock is fixed in ``map`` (the base starts at the origin).

    ``latency_s`` delays each command (FIFO at the 100 Hz substep), commands below
    ``deadband`` per axis have no effect; ``jump = (t_s, delta)`` moves the dock
    by ``delta`` (in the dock frame) at ``t_s`` (a better estimate).
    """
    plant = Plant(LIMITS)
    h = DT_S / SUBSTEPS
    fifo = collections.deque([np.zeros(3)] * round(latency_s / h))
    band = np.array(deadband)
    ts, targets, cmds, status = [], [], [], []
    t, t_done = 0.0, math.inf
    dock = start_target
    while t < t_max_s:
        if jump is not None and t >= jump[0]:
            dock = start_target * jump[1]
        target = plant.pose.inverse() * dock
        out = ctrl.compute(target, Twist2D.from_array(plant.twist), t)
        cmd = out.twist.as_array()
        ts.append(t)
        targets.append(target.as_array())
        cmds.append(cmd)
        status.append(out.status)
        if out.status is DockingStatus.REACHED and math.isinf(t_done):
            t_done = t
        if out.status is DockingStatus.FAILED or t > t_done + settle_s:
            break
        for _ in range(SUBSTEPS):
            fifo.append(cmd)
            applied = fifo.popleft()
            plant.step(np.where(np.abs(applied) < band, 0.0, applied), h)
        t += DT_S
    final = plant.pose.inverse() * dock
    return DockTrace(np.array(ts), np.array(targets), np.array(cmds), status, final, t_done)


def _amrdock_run(name: str, *, jump: tuple[float, SE2] | None = None) -> DockTrace:
    """``amrdock`` (defaults) from a staging offset, with the 30 ms latency and the deadband."""
    ctrl = AmrdockDockingController()
    return run_dock(ctrl, STAGING[name], latency_s=LATENCY_S, deadband=DEADBAND, jump=jump)


# ------------------------------------------------------------------ the bound
def test_bound_analytic_values() -> None:
    assert time_optimal_dock_bound(SE2(1.0, 0.0, 0.0), LIMITS) == pytest.approx(2.0 * math.sqrt(2.0))
    # 3 m ahead cruises at 1.2 m/s: 3 / 1.2 + 1.2 / 0.5
    assert time_optimal_dock_bound(SE2(3.0, 0.0, 0.0), LIMITS) == pytest.approx(2.5 + 2.4)
    # lateral 0.3 m dominates a 0.1 m advance; direction does not matter
    assert time_optimal_dock_bound(SE2(0.1, -0.3, 0.0), LIMITS) == pytest.approx(2.0 * math.sqrt(0.6))
    # pure rotation by 90 deg: yaw cruises at 1 rad/s: pi/2 / 1 + 1 / 0.8
    assert time_optimal_dock_bound(SE2(0.0, 0.0, math.pi / 2), LIMITS) == pytest.approx(math.pi / 2 + 1.25)
    assert time_optimal_dock_bound(SE2(), LIMITS) == 0.0
    assert axis_time_optimal(0.72, 1.2, 0.5) == pytest.approx(2.4)  # peak exactly at the limit
    with pytest.raises(ValueError, match="max_vel and max_acc must be positive"):
        axis_time_optimal(1.0, 0.0, 0.5)


# --------------------------------------------------------------- the registry
def test_registry_names_params_and_duplicates() -> None:
    reg = default_docking_registry()
    assert reg.names() == ("thesis_p", "graceful", "amrdock")
    for name in reg:
        ctrl = reg.create(name)
        assert isinstance(ctrl, DockingController) and ctrl.name == name
    with pytest.raises(ControlError, match="docking controller 'amrdock' is already registered"):
        reg.register("amrdock", AmrdockDockingParams, lambda p: AmrdockDockingController())
    with pytest.raises(
        ControlError, match=r"no docking controller 'pid' \(known: thesis_p, graceful, amrdock\)"
    ):
        reg.create("pid")
    with pytest.raises(ControlError, match="docking controller 'graceful' takes GracefulParams"):
        reg.create("graceful", ThesisPlanarParams())
    assert "amrdock" in reg and "pid" not in reg


def test_params_load_from_yaml_mappings() -> None:
    for cls in (ThesisPlanarParams, GracefulParams, AmrdockDockingParams):
        assert all(f.kw_only for f in fields(cls))
    p = from_mapping(GracefulParams, {"k_phi": 2.0, "v_linear_max": 0.3}, file="dock.yaml")
    assert (p.k_phi, p.v_linear_max, p.k_delta) == (2.0, 0.3, 2.0)
    with pytest.raises(ConfigError, match=r"dock.yaml: controller.k_psi: unknown key"):
        from_mapping(GracefulParams, {"k_psi": 1.0}, file="dock.yaml", prefix="controller")
    with pytest.raises(ConfigError, match="v_linear_min: must not exceed v_linear_max"):
        from_mapping(GracefulParams, {"v_linear_min": 0.5}, file="dock.yaml")
    with pytest.raises(ConfigError, match=r"acc_scale: must be <= 1.0 \(got 1.5\)"):
        from_mapping(AmrdockDockingParams, {"acc_scale": 1.5}, file="dock.yaml")
    with pytest.raises(ConfigError, match="precision_xy: must be below xy_tolerance"):
        from_mapping(AmrdockDockingParams, {"precision_xy": 0.01}, file="dock.yaml")
    with pytest.raises(ConfigError, match="precision_yaw: must be below yaw_tolerance"):
        from_mapping(AmrdockDockingParams, {"precision_yaw": 0.01}, file="dock.yaml")
    q = AmrdockDockingParams.from_limits(Limits(max_vel_x=0.9), gain_xy=5.0)
    assert (q.max_vel_x, q.gain_xy, q.acc_lim_theta) == (0.9, 5.0, 0.8)


# ----------------------------------------------------------------- thesis_p
@pytest.mark.parametrize("case", list(STAGING))
def test_thesis_p_converges_to_its_tolerance(case: str) -> None:
    p = ThesisPlanarParams()
    tr = run_dock(ThesisPlanarController(p), STAGING[case])
    assert math.isfinite(tr.t_done_s)
    f = tr.final
    assert abs(f.x) < p.dist_error_tolerance and abs(f.y) < p.dist_error_tolerance
    assert abs(f.yaw) < p.rotation_error_tolerance
    # rotate first: no translation command until the yaw is within tolerance
    first_move = int(np.argmax(np.hypot(tr.cmds[:, 0], tr.cmds[:, 1]) > 0))
    assert abs(tr.target[first_move, 2]) < p.rotation_error_tolerance
    # 10 Hz: the command changes at most every fifth 50 Hz step
    changes = np.flatnonzero(np.any(np.diff(tr.cmds, axis=0) != 0.0, axis=1)) + 1
    assert np.all(np.round(tr.t[changes] / 0.1, 6) % 1.0 == 0.0)
    assert np.all(np.abs(tr.cmds[:, :2]) <= p.linear_max) and np.all(np.abs(tr.cmds[:, 2]) <= p.angular_max)


def test_thesis_p_stalls_in_the_deadband() -> None:
    """The thesis's P law asks for less than the deadband before its yaw tolerance: it never reaches."""
    tr = run_dock(ThesisPlanarController(), STAGING["lateral_left"], deadband=DEADBAND, t_max_s=30.0)
    assert math.isinf(tr.t_done_s)


# ----------------------------------------------------------------- graceful
def test_smooth_control_law_matches_nav2() -> None:
    p = GracefulParams()
    # straight ahead, far: curvature 0, v at v_linear_max
    assert smooth_control_law(SE2(2.0, 0.0, 0.0), p) == pytest.approx((p.v_linear_max, 0.0))
    # near: slowdown radius, then the v_linear_min floor
    assert smooth_control_law(SE2(0.2, 0.0, 0.0), p)[0] == pytest.approx(0.2)
    assert smooth_control_law(SE2(0.01, 0.0, 0.0), p)[0] == pytest.approx(p.v_linear_min)
    # target to the left and aligned: turn left; mirrored: turn right, same speed
    v_l, w_l = smooth_control_law(SE2(1.0, 0.3, 0.0), p)
    v_r, w_r = smooth_control_law(SE2(1.0, -0.3, 0.0), p)
    assert w_l > 0.0 and w_r == pytest.approx(-w_l) and v_r == pytest.approx(v_l)
    # by hand (Nav2's formulas): target aligned with the base, so phi = delta = line of sight
    los = math.atan2(-0.3, 1.0)
    r = math.hypot(1.0, 0.3)
    prop = p.k_delta * (los - math.atan(-p.k_phi * los))
    feedback = (1.0 + p.k_phi / (1.0 + (p.k_phi * los) ** 2)) * math.sin(los)
    kappa = -(prop + feedback) / r
    v = max(p.v_linear_max / (1.0 + p.beta * abs(kappa) ** p.lambda_), p.v_linear_min)
    assert (v_l, w_l) == pytest.approx((v, kappa * v))
    assert smooth_control_law(SE2(), p) == (0.0, 0.0)


@pytest.mark.parametrize("case", list(STAGING))
def test_graceful_converges_to_its_threshold(case: str) -> None:
    p = GracefulParams()
    tr = run_dock(GracefulDockingController(p), STAGING[case])
    assert math.isfinite(tr.t_done_s)
    done = tr.status.index(DockingStatus.REACHED)
    assert math.hypot(*tr.target[done, :2]) < p.docking_threshold
    assert math.hypot(tr.final.x, tr.final.y) < p.docking_threshold  # coasting included
    assert np.all(tr.cmds[:, 1] == 0.0)  # differential-drive law
    assert np.all(tr.cmds[:done, 0] >= p.v_linear_min - 1e-12)  # forward only, never stops early


def test_graceful_times_out() -> None:
    ctrl = GracefulDockingController(GracefulParams(dock_approach_timeout=1.0))
    assert ctrl.compute(SE2(1.0, 0.0, 0.0), Twist2D(), 10.0).status is DockingStatus.RUNNING
    out = ctrl.compute(SE2(1.0, 0.0, 0.0), Twist2D(), 11.5)
    assert (out.status, out.failure) == (DockingStatus.FAILED, DockingFailure.TIMEOUT)


# ------------------------------------------------------------------ amrdock
@pytest.mark.parametrize("case", list(STAGING))
def test_amrdock_converges_with_latency_and_deadband(case: str) -> None:
    p = AmrdockDockingParams()
    tr = _amrdock_run(case)
    assert math.isfinite(tr.t_done_s)
    f = tr.final
    assert math.hypot(f.x, f.y) < 0.001 and abs(f.yaw) < math.radians(0.05)  # precision phase
    done = tr.status.index(DockingStatus.REACHED)
    assert math.hypot(*tr.target[done, :2]) <= p.xy_tolerance
    assert abs(tr.target[done, 2]) <= p.yaw_tolerance
    assert all(s is DockingStatus.REACHED for s in tr.status[done:])
    assert np.all(tr.cmds[done:] == 0.0)


@pytest.mark.parametrize("case", list(STAGING))
def test_amrdock_never_overshoots_and_respects_limits(case: str) -> None:
    tr = _amrdock_run(case)
    assert tr.target[:, 0].min() > -0.001  # never past the contact along x
    # no reversal, no oscillation: outside its precision band, no axis's error (in the dock frame)
    # grows back (by more than 10 um) or changes sign
    p = AmrdockDockingParams()
    in_dock = np.array([SE2.from_array(row).inverse().as_array() for row in tr.target])
    for err, band in (
        (in_dock[:, 0], p.precision_xy),
        (in_dock[:, 1], p.precision_xy),
        (in_dock[:, 2], p.precision_yaw),
    ):
        mag = np.abs(err)
        assert np.all((mag - np.minimum.accumulate(mag) <= 1e-5) | (mag <= band)), "error grew"
        assert np.all(np.sign(err[mag > band]) == np.sign(err[0])), "error changed sign"
    vmax = np.array([LIMITS.max_vel_x, LIMITS.max_vel_y, LIMITS.max_vel_theta])
    amax = np.array([LIMITS.acc_lim_x, LIMITS.acc_lim_y, LIMITS.acc_lim_theta])
    assert np.all(np.abs(tr.cmds) <= vmax + 1e-12)
    assert np.all(np.abs(np.diff(tr.cmds, axis=0)) <= amax * DT_S + 1e-12)


def test_amrdock_time_within_1_4_of_bound() -> None:
    tr = _amrdock_run("straight_1m")
    bound = time_optimal_dock_bound(STAGING["straight_1m"], LIMITS)
    assert bound == pytest.approx(2.83, abs=0.01)
    assert tr.t_done_s <= 1.4 * bound


@pytest.mark.parametrize("delta", [SE2(0.02, 0.0, 0.0), SE2(-0.02, 0.0, 0.0), SE2(0.0, 0.02, 0.0)])
def test_amrdock_target_jump_mid_approach(delta: SE2) -> None:
    """A 2 cm better estimate 1.5 s in: still reached, no reversal, within the limits."""
    p = AmrdockDockingParams()
    tr = _amrdock_run("straight_1m", jump=(1.5, delta))
    assert math.isfinite(tr.t_done_s)
    assert math.hypot(tr.final.x, tr.final.y) <= p.xy_tolerance
    assert tr.target[:, 0].min() > -0.001
    assert np.all(tr.cmds[:, 0] >= 0.0)  # never backs up
    assert np.all(np.abs(np.diff(tr.cmds, axis=0)) <= np.array([0.5, 0.5, 0.8]) * DT_S + 1e-12)


def test_amrdock_speed_scale_zero_brakes_at_the_limit() -> None:
    ctrl = AmrdockDockingController()
    moving = Twist2D(0.3, 0.0, 0.0)
    ctrl.compute(SE2(1.0, 0.0, 0.0), moving, 0.0)
    out = ctrl.compute(SE2(0.99, 0.0, 0.0), moving, DT_S, speed_scale=0.0)
    assert out.status is DockingStatus.RUNNING
    assert out.twist.vx_mps == pytest.approx(0.3 - LIMITS.acc_lim_x * DT_S)


@dataclass
class _Scaled:
    """A docking controller seen through a constant safety slow-down."""

    inner: DockingController
    scale: float
    name: str = "scaled"

    def compute(
        self, target: SE2, twist: Twist2D, now_s: float, *, speed_scale: float = 1.0
    ) -> DockingOutput:
        return self.inner.compute(target, twist, now_s, speed_scale=self.scale * speed_scale)

    def reset(self) -> None:
        self.inner.reset()


def test_amrdock_speed_scale_slows_down() -> None:
    full = _amrdock_run("straight_1m")
    tr = run_dock(_Scaled(AmrdockDockingController(), 0.3), STAGING["straight_1m"])
    assert math.isfinite(tr.t_done_s) and tr.t_done_s > full.t_done_s
    assert np.abs(tr.cmds[:, 0]).max() <= 0.3 * LIMITS.max_vel_x + 1e-12


def test_amrdock_is_deterministic() -> None:
    a, b = _amrdock_run("lateral_left"), _amrdock_run("lateral_left")
    assert a.t_done_s == b.t_done_s and np.array_equal(a.cmds, b.cmds)


# ------------------------------------------------------------------ failures
@pytest.mark.parametrize("name", ["thesis_p", "graceful", "amrdock"])
@pytest.mark.parametrize(
    ("target", "failure"),
    [
        (SE2(-0.2, 0.0, 0.0), DockingFailure.TARGET_BEHIND),
        (SE2(float("nan"), 0.0, 0.0), DockingFailure.TARGET_INVALID),
        (SE2(0.5, float("inf"), 0.0), DockingFailure.TARGET_INVALID),
        (SE2(25.0, 0.0, 0.0), DockingFailure.TARGET_TOO_FAR),
        (SE2(0.5, 0.0, 2.5), DockingFailure.TARGET_TOO_FAR),
    ],
)
def test_failed_on_unusable_target(name: str, target: SE2, failure: DockingFailure) -> None:
    ctrl = default_docking_registry().create(name)
    out = ctrl.compute(target, Twist2D(), 0.0)
    assert (out.status, out.failure) == (DockingStatus.FAILED, failure)
    assert out.twist == Twist2D()
    # latched until reset
    assert ctrl.compute(SE2(0.5, 0.0, 0.0), Twist2D(), 0.02).status is DockingStatus.FAILED
    ctrl.reset()
    assert ctrl.compute(SE2(0.5, 0.0, 0.0), Twist2D(), 0.04).status is DockingStatus.RUNNING


@pytest.mark.parametrize("name", ["thesis_p", "graceful", "amrdock"])
def test_small_overshoot_is_not_a_failure(name: str) -> None:
    out = default_docking_registry().create(name).compute(SE2(-0.01, 0.0, 0.0), Twist2D(), 0.0)
    assert out.status is not DockingStatus.FAILED


def _report() -> None:
    rows = [
        ("thesis_p", ThesisPlanarController, 0.0, NO_DEADBAND),
        ("graceful", GracefulDockingController, 0.0, NO_DEADBAND),
        ("amrdock", AmrdockDockingController, LATENCY_S, DEADBAND),
    ]
    print(f"{'controller':10s} {'case':14s} {'t_s':>6s} {'bound_s':>7s} {'ratio':>5s}  final (mm, mm, deg)")
    for name, ctor, lat, band in rows:
        for case, tgt in STAGING.items():
            tr = run_dock(ctor(), tgt, latency_s=lat, deadband=band)
            b = time_optimal_dock_bound(tgt, LIMITS)
            f = tr.final
            print(
                f"{name:10s} {case:14s} {tr.t_done_s:6.2f} {b:7.2f} {tr.t_done_s / b:5.2f}  "
                f"({f.x * 1e3:7.2f}, {f.y * 1e3:7.2f}, {math.degrees(f.yaw):7.3f})"
            )


if __name__ == "__main__":
    _report()
