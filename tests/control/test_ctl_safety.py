"""Protective fields: zones, hysteresis, braking distance, speed."""

from __future__ import annotations

import time

import numpy as np
import pytest
from ctlsim import DT_S, Plant

from amrdock.config import from_mapping
from amrdock.control import (
    FieldKind,
    ProtectiveField,
    ProtectiveFieldParams,
    Twist2D,
    limit_twist,
    points_in_convex_polygon,
    protective_zones,
)
from amrdock.description.robot import Limits
from amrdock.errors import ConfigError

P = ProtectiveFieldParams()
FAST = Twist2D(1.2, 0.0, 0.0)


def _ray_cast_inside(pt: np.ndarray, poly: np.ndarray) -> bool:
    """Slow even-odd oracle."""
    inside = False
    n = len(poly)
    for i in range(n):
        (x1, y1), (x2, y2) = poly[i], poly[(i + 1) % n]
        if (y1 > pt[1]) != (y2 > pt[1]) and pt[0] < x1 + (pt[1] - y1) * (x2 - x1) / (y2 - y1):
            inside = not inside
    return inside


def test_point_in_polygon_matches_a_ray_casting_oracle() -> None:
    stop, _ = protective_zones(P, Twist2D(0.8, 0.3, 0.4))
    pts = np.random.default_rng(1).uniform(-2.5, 2.5, (2000, 2))
    mask = points_in_convex_polygon(pts, stop)
    assert mask.any() and not mask.all()
    assert all(mask[i] == _ray_cast_inside(p, stop) for i, p in enumerate(pts))
    assert not points_in_convex_polygon(np.array([[np.nan, 0.0], [np.inf, 0.0]]), stop).any()


def test_stop_inside_stop_zone_and_slow_inside_slow_zone() -> None:
    d_stop = 1.2 * P.response_time_s + 1.2**2 / (2 * P.decel_mps2)  # 1.58 m past the front
    front = 0.5 + P.stop_margin_m
    field = ProtectiveField()
    r = field.update(np.array([[front + d_stop - 0.05, 0.0]]), FAST, 0.0)
    assert r.stop and r.violated is FieldKind.STOP and r.speed_scale == 0.0
    field = ProtectiveField()
    r = field.update(np.array([[front + d_stop + 0.2, 0.0]]), FAST, 0.0)
    assert not r.stop and r.violated is FieldKind.SLOW and r.speed_scale == P.slow_speed_scale
    field = ProtectiveField()
    r = field.update(np.array([[8.0, 0.0], [-3.0, 2.0], [np.inf, 0.0]]), FAST, 0.0)
    assert r.violated is FieldKind.NONE and r.speed_scale == 1.0
    # a point behind the base is outside the stop zone when driving forward fast
    assert ProtectiveField().update(np.array([[-1.0, 0.0]]), FAST, 0.0).violated is not FieldKind.STOP


def test_clears_only_after_the_clear_time() -> None:
    field = ProtectiveField()
    obstacle = np.array([[0.53, 0.0]])  # inside the stop zone at rest (front 0.55 m)
    assert field.update(obstacle, Twist2D(), 0.0).stop
    empty = np.zeros((0, 2))
    assert field.update(empty, Twist2D(), 0.2).stop
    assert field.update(empty, Twist2D(), 0.49).stop
    r = field.update(empty, Twist2D(), 0.51)
    assert not r.stop and r.violated is FieldKind.NONE
    # the obstacle comes back: the clock restarts
    assert field.update(obstacle, Twist2D(), 0.6).stop
    assert field.update(empty, Twist2D(), 1.0).stop


def test_zones_grow_with_speed_in_the_direction_of_travel() -> None:
    areas = []
    for v in (0.0, 0.4, 0.8, 1.2):
        stop, slow = protective_zones(P, Twist2D(v, 0.0, 0.0))
        x, y = stop[:, 0], stop[:, 1]
        areas.append(0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))
        assert slow[:, 0].max() > stop[:, 0].max()
        assert stop[:, 0].max() == pytest.approx(
            0.5 + P.stop_margin_m + v * P.response_time_s + v * v, rel=0.01
        )
        assert stop[:, 0].min() == pytest.approx(-0.5 - P.stop_margin_m, rel=0.01)
    assert areas == sorted(areas) and areas[-1] > 2 * areas[0]
    sideways, _ = protective_zones(P, Twist2D(0.0, -0.5, 0.0))
    assert sideways[:, 1].min() < -0.4 - P.stop_margin_m - 0.25 + 0.01
    turning, _ = protective_zones(P, Twist2D(0.0, 0.0, 1.0))
    assert np.hypot(*turning.T).max() > np.hypot(0.5, 0.4) + P.stop_margin_m


@pytest.mark.parametrize("v", [0.5, 1.2])
def test_plant_stops_within_the_braking_distance(v: float) -> None:
    lim = Limits()
    plant = Plant(lim)
    plant.ramped[:] = plant.twist[:] = (v, 0.0, 0.0)
    stopped = limit_twist(
        Twist2D(v, 0.0, 0.0),
        ProtectiveField().update(np.array([[0.6, 0.0]]), Twist2D(v, 0, 0), 0.0),
        max_vel_x=1.2,
        max_vel_y=0.5,
        max_rot_vel=1.0,
    )
    assert stopped == Twist2D()
    x0 = plant.pose.x
    for _ in range(500):
        plant.step(stopped.as_array())
    travelled = plant.pose.x - x0
    braking = v * v / (2 * lim.acc_lim_x)
    assert travelled <= braking + v * (lim.actuator_lag_s + DT_S) + 0.01
    # and the stop zone at v covers it (response time >= lag + one control period)
    stop, _ = protective_zones(P, Twist2D(v, 0.0, 0.0))
    assert stop[:, 0].max() - 0.5 >= travelled


def test_limit_twist_scales_uniformly_and_is_idempotent() -> None:
    r = ProtectiveField().update(np.array([[2.9, 0.0]]), FAST, 0.0)  # beyond the stop zone, in the slow one
    assert r.violated is FieldKind.SLOW
    t = limit_twist(Twist2D(1.2, 0.2, 0.5), r, max_vel_x=1.2, max_vel_y=0.5, max_rot_vel=1.0)
    scale = ProtectiveFieldParams().slow_speed_scale
    assert t.vx_mps == pytest.approx(1.2 * scale) and t.vy_mps / t.vx_mps == pytest.approx(0.2 / 1.2)
    assert limit_twist(t, r, max_vel_x=1.2, max_vel_y=0.5, max_rot_vel=1.0) == t


def test_evaluation_is_fast() -> None:
    field = ProtectiveField()
    pts = np.random.default_rng(0).uniform(-6.0, 6.0, (720, 2))
    field.update(pts, FAST, 0.0)
    runs = []
    for k in range(30):
        t0 = time.process_time()
        field.update(pts, FAST, 0.04 * k)
        runs.append(time.process_time() - t0)
    assert float(np.median(runs)) < 1e-3


def test_params_rules() -> None:
    with pytest.raises(ConfigError, match=r"safety.yaml: slow_margin_m: must be >= stop_margin_m"):
        from_mapping(ProtectiveFieldParams, {"slow_margin_m": 0.01}, file="safety.yaml")
    p = from_mapping(
        ProtectiveFieldParams, {"footprint": [[0.6, 0.4], [-0.6, 0.4], [0, -0.4]]}, file="s.yaml"
    )
    assert p.footprint == ((0.6, 0.4), (-0.6, 0.4), (0.0, -0.4))
