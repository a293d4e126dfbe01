"""The localization health monitor's pure core: agreement, NIS gate, hysteresis, config."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from amrdock.errors import ConfigError
from amrdock.geometry.se2 import SE2
from amrdock.localization import NeoLocalizationParams, Observation, ScanMatcher, beams_from_points
from amrdock.localization.health import (
    AgreementField,
    HealthLevel,
    HealthMonitor,
    LocalizationMonitorParams,
    innovation_nis,
    instant_level,
)
from amrdock.maps.grid import FREE, OCCUPIED, OccupancyGrid
from amrdock.stack.config import load_stack_config

RES = 0.05


def room_grid() -> OccupancyGrid:
    """An 8 x 6 m room (walls one cell thick) with an L-shaped block and a pillar: not symmetric."""
    data = np.full((round(6.0 / RES), round(8.0 / RES)), FREE, dtype=np.int8)
    data[0, :] = data[-1, :] = OCCUPIED
    data[:, 0] = data[:, -1] = OCCUPIED
    data[20:40, 100:104] = OCCUPIED  # x 5.0-5.2, y 1.0-2.0
    data[36:40, 80:104] = OCCUPIED  # x 4.0-5.2, y 1.8-2.0
    data[80:86, 30:36] = OCCUPIED  # pillar near x 1.5-1.8, y 4.0-4.3
    return OccupancyGrid(data, RES, (0.0, 0.0))


def scan(grid: OccupancyGrid, pose: SE2, n: int = 360) -> np.ndarray:
    """Ray-cast returns (base frame, m) of the grid from ``pose``."""
    a = np.linspace(-math.pi, math.pi, n, endpoint=False)
    pts = []
    for b in a:
        d = np.array([math.cos(pose.yaw + b), math.sin(pose.yaw + b)])
        for r in np.arange(0.1, 12.0, RES / 2):
            q = np.array([pose.x, pose.y]) + r * d
            if grid.occupied_at(q[None, :])[0]:
                pts.append((r * math.cos(b), r * math.sin(b)))
                break
    return np.asarray(pts)


@pytest.fixture(scope="module")
def room() -> tuple[OccupancyGrid, SE2, np.ndarray]:
    g = room_grid()
    truth = SE2(2.6, 2.9, 0.4)
    return g, truth, scan(g, truth)


def test_scan_agreement_is_high_at_the_true_pose_and_low_when_lost(room) -> None:
    g, truth, pts = room
    f = AgreementField(g)
    p = LocalizationMonitorParams()
    ok = f.fraction(pts, truth, p.inlier_distance_m)
    assert ok > 0.95
    off = f.fraction(pts, truth * SE2(0.5, 0.3, math.radians(15.0)), p.inlier_distance_m)
    assert off < p.lost_fraction
    assert instant_level(ok, 1.0, 0.01, len(pts), p).level is HealthLevel.OK
    assert instant_level(off, 1.0, 0.01, len(pts), p).level is HealthLevel.LOST
    # a scan half of which hits unmapped things: degraded, not lost
    half = np.vstack([pts[: len(pts) // 2], pts[len(pts) // 2 :] * 0.5])
    mixed = f.fraction(half, truth, p.inlier_distance_m)
    assert p.lost_fraction <= mixed < p.ok_fraction
    assert instant_level(mixed, 1.0, 0.01, len(pts), p).level is HealthLevel.DEGRADED
    assert instant_level(ok, 1.0, 0.01, 3, p).level is HealthLevel.DEGRADED  # too few points
    assert math.isnan(f.fraction(np.zeros((0, 2)), truth, 0.1))


def test_nis_gate_and_spread() -> None:
    p = LocalizationMonitorParams()
    cov = np.diag([0.01**2, 0.01**2, 0.005**2])
    odom0, odom1 = SE2(0.0, 0.0, 0.0), SE2(1.0, 0.0, 0.0)  # drove 1 m forward
    prev = SE2(3.0, 2.0, math.pi / 2)
    moved = prev * SE2(1.0, 0.0, 0.0)
    small = innovation_nis((prev, cov, odom0), moved * SE2(0.02, 0.0, 0.0), cov, odom1, p)
    jump = innovation_nis((prev, cov, odom0), moved * SE2(0.5, 0.0, 0.0), cov, odom1, p)
    assert small < p.nis_gate < jump
    assert instant_level(0.9, small, 0.01, 100, p).level is HealthLevel.OK
    ev = instant_level(0.9, jump, 0.01, 100, p)
    assert ev.level is HealthLevel.DEGRADED and "NIS" in ev.reason
    # a large covariance allows the same jump
    wide = np.diag([0.5**2, 0.5**2, 0.1])
    assert innovation_nis((prev, wide, odom0), moved * SE2(0.5, 0.0, 0.0), wide, odom1, p) < p.nis_gate
    assert instant_level(0.9, 1.0, 0.4, 100, p).level is HealthLevel.DEGRADED  # particles spread
    assert instant_level(0.9, 1.0, 1.5, 100, p).level is HealthLevel.LOST


def test_hysteresis() -> None:
    p = LocalizationMonitorParams()
    m = HealthMonitor(p)
    good = instant_level(0.9, 1.0, 0.01, 100, p)
    lost = instant_level(0.1, 1.0, 0.01, 100, p)
    partial = instant_level(0.55, 1.0, 0.01, 100, p)
    t = 0.0
    assert m.state is HealthLevel.DEGRADED  # not yet confirmed
    while t < p.ok_after_s - 0.1:
        assert m.step(t, good) is HealthLevel.DEGRADED
        t += 0.1
    t += 0.1
    assert m.step(t, good) is HealthLevel.OK
    # one bad update is not enough, persistence is
    t += 0.1
    assert m.step(t, lost) is HealthLevel.OK
    t += 0.1
    assert m.step(t, good) is HealthLevel.OK
    t0 = t + 0.1
    t = t0
    while m.state is not HealthLevel.LOST:
        m.step(t, lost)
        t += 0.1
        assert t - t0 < p.lost_after_s + 0.15
    # good evidence must last ok_after_s before it is OK again
    t1 = t
    while m.step(t, good) is HealthLevel.LOST:
        t += 0.1
    assert t - t1 >= p.ok_after_s - 1e-9
    # long partial agreement ends in LOST too
    t2 = t + 0.1
    t = t2
    while m.step(t, partial) is not HealthLevel.LOST:
        t += 0.1
        assert t - t2 < p.degraded_to_lost_s + 0.15


def test_scan_matcher_global_initialization_finds_a_kidnapped_robot(room) -> None:
    g, truth, pts = room
    sm = ScanMatcher(g, NeoLocalizationParams(set_initial_pose=False), np.random.default_rng(0))
    beams = beams_from_points(pts, range_min=0.05, range_max=30.0)
    sm.set_initial_pose(SE2(6.5, 4.5, -2.0))  # far off
    est = sm.update(Observation(0.0, (beams,)), SE2())
    assert est is not None and math.hypot(est.pose.x - truth.x, est.pose.y - truth.y) > 1.0
    sm.global_initialize()
    est = sm.update(Observation(0.1, (beams,)), SE2())
    assert est is not None
    assert math.hypot(est.pose.x - truth.x, est.pose.y - truth.y) < 0.05
    assert abs(est.pose.yaw - truth.yaw) < math.radians(2.0)
    # and a local relocalization over a widened window recovers 0.6 m / 20 deg
    sm.set_initial_pose(truth * SE2(0.4, -0.45, math.radians(20.0)))
    sm.relocalize(1.0, 0.5)
    est = sm.update(Observation(0.2, (beams,)), SE2())
    assert est is not None and math.hypot(est.pose.x - truth.x, est.pose.y - truth.y) < 0.05


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (
            "localization_monitor: {ros__parameters: {inlier_distance: 0.1}}",
            "localization_monitor.ros__parameters.inlier_distance: unknown key",
        ),
        (
            "localization_monitor: {ros__parameters: {inlier_distance_m: -0.1}}",
            "localization_monitor.ros__parameters.inlier_distance_m: must be > 0",
        ),
        (
            "localization_monitor: {ros__parameters: {lost_fraction: 0.9}}",
            "lost_fraction: must be < degraded_fraction <= ok_fraction",
        ),
        (
            "localization_monitor: {ros__parameters: {stop: maybe}}",
            "localization_monitor.ros__parameters.stop",
        ),
    ],
)
def test_config_errors_name_file_key_and_rule(tmp_path: Path, text: str, message: str) -> None:
    f = tmp_path / "bad.yaml"
    f.write_text(text, encoding="utf-8")
    with pytest.raises(ConfigError) as exc:
        load_stack_config(f)
    assert str(exc.value).startswith(f"{f}: ")
    assert message in str(exc.value)
