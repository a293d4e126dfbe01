"""The realistic base (``noise.base``): latency, wheel deadband and quantization, per-wheel gain
error, slip on the dock lip's edge and encoder odometry, on the real MuJoCo plant."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from amrdock.config.scenario import BaseNoise, OdomNoise, Scenario, load_scenario
from amrdock.description import Limits, MecanumWheels, RobotDescription
from amrdock.errors import ConfigError
from amrdock.geometry.se2 import SE2
from amrdock.sim.plant import IDEAL_BASE, DriveModel, LipEdge
from amrdock.sim.session import make_session
from amrdock.sim.simulator import SimOptions, Simulator

ONLY = {
    "latency": replace(IDEAL_BASE, latency_s=0.03),
    "deadband": replace(IDEAL_BASE, wheel_deadband_mps=0.003),
    "quantum": replace(IDEAL_BASE, wheel_quantum_mps=0.0005),
    "gain": replace(IDEAL_BASE, wheel_gain_std=0.02),
    "slip": replace(IDEAL_BASE, lip_slip_max=0.3),
}


def _with_base(sc: Scenario, base: BaseNoise) -> Scenario:
    return replace(sc, noise=replace(sc.noise, base=base))


def _sim(sc: Scenario, robot: RobotDescription, base: BaseNoise, start: SE2 | None = None) -> Simulator:
    opts = SimOptions(camera=False, start="center", start_pose=start)
    return Simulator(_with_base(sc, base), robot, opts, base_rng=np.random.default_rng(7))


def _hold(sim: Simulator, twist: tuple[float, float, float], seconds: float, step_s: float = 0.02) -> None:
    """Command ``twist`` (body) every ``step_s`` for ``seconds``, as a controller would."""
    end = sim.now_ns + round(seconds * 1e9)
    while sim.now_ns < end:
        sim.set_cmd_vel(*twist)
        sim.advance_to(sim.now_ns + round(step_s * 1e9))


def _onset_s(sim: Simulator, speed: float) -> float:
    """Step response: command ``speed`` forward at rest; seconds until the true speed passes 5 mm/s."""
    t0 = sim.now_ns
    sim.set_cmd_vel(speed, 0.0, 0.0)
    while sim.now_ns - t0 < 1e9:
        sim.advance_to(sim.now_ns + 2_000_000)
        if sim.true_twist()[0] > 0.005:
            return (sim.now_ns - t0) * 1e-9
    raise AssertionError("the base never moved")


def test_command_latency_is_30_ms_in_the_step_response(room: Scenario, robot: RobotDescription) -> None:
    ideal = _onset_s(_sim(room, robot, IDEAL_BASE), 0.3)
    late = _onset_s(_sim(room, robot, ONLY["latency"]), 0.3)
    default = _onset_s(_sim(room, robot, room.noise.base), 0.3)
    assert room.noise.base.latency_s == pytest.approx(0.03)  # on in default_noise
    assert late - ideal == pytest.approx(0.030, abs=0.003)
    assert default - ideal == pytest.approx(0.030, abs=0.006)


def test_deadband_holds_the_base_still_below_threshold(room: Scenario, robot: RobotDescription) -> None:
    def moved(base: BaseNoise, twist: tuple[float, float, float]) -> SE2:
        sim = _sim(room, robot, base)
        start = sim.true_pose()
        _hold(sim, twist, 2.0)
        return start.inverse() * sim.true_pose()

    base = room.noise.base
    for slow in ((0.002, 0.0, 0.0), (0.0, -0.002, 0.0), (0.0, 0.0, math.radians(0.2))):
        m = moved(base, slow)
        assert math.hypot(m.x, m.y) < 1e-4 and abs(m.yaw) < math.radians(0.01), slow
        ideal = moved(IDEAL_BASE, slow)  # the ideal base creeps
        assert math.hypot(ideal.x, ideal.y) > 2e-3 or abs(ideal.yaw) > math.radians(0.3)
    fast = moved(base, (0.006, 0.0, 0.0))  # above the deadband it moves
    assert fast.x == pytest.approx(0.012, rel=0.15)
    turn = moved(base, (0.0, 0.0, math.radians(0.5)))
    assert math.degrees(turn.yaw) == pytest.approx(1.0, rel=0.15)


def test_wheel_setpoints_are_quantized() -> None:
    limits = Limits(acc_lim_x=100.0, acc_lim_y=100.0, acc_lim_theta=100.0, actuator_lag_s=0.0)
    drive = DriveModel(limits, ONLY["quantum"], MecanumWheels())
    drive.command(np.array([0.01234, 0.0, 0.0]))
    out = drive.update(0.01)
    steps = drive.setpoint / 0.0005
    assert np.allclose(steps, np.round(steps)) and np.allclose(drive.setpoint, 0.0125)
    assert out[0] == pytest.approx(0.0125)
    drive.command(np.array([0.01234, 0.00111, 0.0]))
    drive.update(0.01)
    assert np.allclose(drive.setpoint / 0.0005, np.round(drive.setpoint / 0.0005))
    ideal = DriveModel(limits, IDEAL_BASE, MecanumWheels())
    ideal.command(np.array([0.01234, 0.0, 0.0]))
    assert ideal.update(0.01)[0] == pytest.approx(0.01234)


def test_quantization_shows_in_the_travel(room: Scenario, robot: RobotDescription) -> None:
    sim = _sim(room, robot, ONLY["quantum"])
    start = sim.true_pose()
    _hold(sim, (0.01234, 0.0, 0.0), 4.0)
    _hold(sim, (0.0, 0.0, 0.0), 0.5)
    travel = (start.inverse() * sim.true_pose()).x
    assert travel == pytest.approx(0.0125 * 4.0, abs=2e-4)  # not 0.01234 * 4 = 0.04936


def test_per_wheel_gain_error_turns_and_drifts_the_base_but_not_the_odometry(
    room: Scenario, robot: RobotDescription
) -> None:
    sc = _with_base(room, ONLY["gain"])
    exact = OdomNoise(alpha1=0, alpha2=0, alpha3=0, alpha4=0, alpha5=0)
    sc = replace(sc, noise=replace(sc.noise, odom=exact))
    session = make_session(sc, seed=5, options=SimOptions(camera=False, start="center"))
    sim = session.sim
    gains = sim.drive.gains
    assert np.all(np.abs(gains - 1.0) <= 0.06) and np.std(gains) > 0.002  # seeded, about 2 %
    # the same seed draws the same wheels; another seed others
    again = make_session(sc, seed=5, options=SimOptions(camera=False)).sim.drive.gains
    other = make_session(sc, seed=6, options=SimOptions(camera=False)).sim.drive.gains
    assert np.array_equal(gains, again) and not np.allclose(gains, other)
    start = sim.true_pose()
    cmd = np.array([0.3, 0.0, 0.0])
    end = sim.now_ns + 3_000_000_000
    while sim.now_ns < end:
        sim.set_cmd_vel(*cmd)
        session.scheduler.run_for(0.02)
    session.scheduler.run_for(1.0)  # the command times out; the base stops
    true = start.inverse() * sim.true_pose()
    j = MecanumWheels().jacobian()
    v = np.linalg.pinv(j) @ (gains * (j @ cmd))  # what the wheels do to a 0.3 m/s command
    assert math.degrees(true.yaw) / math.degrees(v[2] / v[0] * true.x) == pytest.approx(1.0, rel=0.1)
    assert abs(math.degrees(true.yaw)) > 0.2  # a real turn from 2 % gain errors over ~1 m
    odom = session.odom.pose  # encoders: the wheels' rotations with the nominal geometry
    assert abs(odom.yaw) < 0.1 * abs(true.yaw) and abs(odom.y) < 0.1 * abs(true.y)
    assert true.x / odom.x == pytest.approx(v[0] / 0.3, abs=2e-3)


def test_lip_edge_is_the_strip_across_the_dock_at_its_edge() -> None:
    lip = LipEdge(SE2(1.0, 2.0, math.pi / 2), edge_x_m=0.65, half_width_m=0.45, zone_m=0.06)
    pts = np.array([[1.0, 2.65], [1.2, 2.67], [1.0, 2.70], [1.0, 2.30], [1.5, 2.65], [1.0, 2.62]])
    assert lip.contains(pts).tolist() == [True, True, False, False, False, True]


def test_lip_slip_happens_only_on_the_lip(room: Scenario, robot: RobotDescription) -> None:
    contact = room.contact_in_map()
    dock = room.dock().pose_se2
    edge_x = room.dock_types[room.dock().type].lip_length_m
    sim = _sim(room, robot, ONLY["slip"], start=contact * SE2(-0.25, 0.0, 0.0))  # 25 cm out
    wheels = robot.wheels.positions()
    slipped, dips = [], []
    enc0 = sim.wheel_encoders()
    while (contact.inverse() * sim.true_pose()).x < -0.02:
        # the drive updates (and looks at the wheels) every 10 ms, first thing in advance_to
        local = (dock.inverse() * sim.true_pose()).apply(wheels)
        on = np.abs(local[:, 0] - edge_x) <= 0.03
        sim.set_cmd_vel(0.05, 0.0, 0.0)
        sim.advance_to(sim.now_ns + 10_000_000)
        slip = sim.drive.slip
        assert np.all(slip[~on] == 0.0)  # never off the edge
        slipped.append(slip.copy())
        if slip.any():
            dips.append(sim.true_twist()[0])
    hist = np.array(slipped)
    assert hist[:, :2].max() > 0.02  # the front wheels crossed it and slipped
    assert np.all(hist[:, 2:] == 0.0)  # the rear wheels never reach it
    assert min(dips) < 0.05 * (1.0 - hist[:, :2].max() / 8.0)  # slipping, the base is slower
    # encoders count the wheels' rotations: further than the base went
    true_m = (contact * SE2(-0.25, 0.0, 0.0)).inverse() * sim.true_pose()
    wheel_m = float(np.mean(sim.wheel_encoders() - enc0))
    assert wheel_m > true_m.x * 1.002
    # the same crossing without slip: no slip anywhere, encoders match
    calm = _sim(room, robot, IDEAL_BASE, start=contact * SE2(-0.25, 0.0, 0.0))
    _hold(calm, (0.05, 0.0, 0.0), 4.0, step_s=0.01)
    assert not calm.drive.slip.any()


def test_a_bad_base_key_names_file_key_and_rule(tmp_path: Path) -> None:
    text = (Path(__file__).parents[2] / "src/amrdock/data/scenarios/benchmark_room-v1.yaml").read_text()
    assert "latency_s: 0.03" in text
    for old, new, key, rule_text in (
        ("latency_s: 0.03", "latency_s: -0.01", "noise.base.latency_s", "must be >= 0.0"),
        ("lip_slip_max: 0.3", "lip_slip_max: 1.0", "noise.base.lip_slip_max", "must be < 1.0"),
        ("latency_s: 0.03", "latency: 0.03", "noise.base.latency", "unknown key"),
    ):
        p = tmp_path / "scene.yaml"
        p.write_text(text.replace(old, new))
        with pytest.raises(ConfigError) as info:
            load_scenario(p)
        assert info.value.file == str(p) and info.value.key == key and rule_text in info.value.rule
        assert str(p) in str(info.value) and key in str(info.value)
