"""AMCL in the real simulation: convergence, global initialization, determinism."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from locsim import config, route_start, run, scenario_map

from amrdock.config.scenario import Scenario
from amrdock.errors import AmrdockError
from amrdock.geometry.se2 import SE2, wrap_angle
from amrdock.localization import Amcl, AmclParams, Observation
from amrdock.localization.params import tuned_amcl_params


@pytest.fixture(scope="module")
def room_map(room: Scenario):
    return scenario_map(room)


def final_error(h, name: str) -> tuple[float, float]:
    s = h.samples[name].pose
    return s.pos_err_cm[-1], abs(s.yaw_err_deg[-1])


def amcl_of(run) -> Amcl:
    loc = run.stack.localizer.localizer
    assert isinstance(loc, Amcl)
    return loc


@pytest.mark.parametrize(
    ("params", "median_cm"), [(AmclParams(), 12.0), (tuned_amcl_params(), 3.0)], ids=["thesis", "tuned"]
)
def test_converges_from_half_a_metre_and_15_degrees(
    room: Scenario, room_map, params: AmclParams, median_cm: float
) -> None:
    pts = room.routes["loop"]
    start = route_start(pts)
    wrong = start * SE2(0.35, -0.35, math.radians(15.0))  # 0.49 m and 15 deg off
    assert math.hypot(wrong.x - start.x, wrong.y - start.y) > 0.49
    h = run(
        room,
        pts[1:],
        {"A_amcl_scan": config("A_amcl_scan", amcl=params)},
        start=start,
        grid=room_map,
        initial_pose=wrong,  # given as /initialpose, as a user would
        init_std_m=0.5,
        init_std_deg=15.0,
    )
    s = h.samples["A_amcl_scan"].pose
    pos, yaw = final_error(h, "A_amcl_scan")
    assert pos < 5.0 and yaw < 1.5
    # and it stayed converged over the second half of the loop (the thesis's alpha4 = 0.2
    # spreads particles by 9 cm per 0.2 rad of turning on the spot: transients of ~25 cm)
    assert float(np.median(s.pos_err_cm[len(s.pos_err_cm) // 2 :])) < median_cm


def test_global_initialization_finds_the_kidnapped_robot(room: Scenario, room_map) -> None:
    pts = room.routes["loop"]
    found: list[Amcl] = []

    def kidnap(r) -> None:
        amcl = amcl_of(r)
        amcl.global_initialize()
        assert amcl.particles.shape[0] == 2000
        spread = np.ptp(amcl.particles[:, :2], axis=0)
        assert spread[0] > 8.0 and spread[1] > 6.0  # uniform over the room's free space
        found.append(amcl)

    h = run(
        room,
        pts[1:],
        {"A_amcl_scan": config("A_amcl_scan")},
        start=route_start(pts),
        grid=room_map,
        prepare=kidnap,
    )
    amcl = found[0]
    pos, yaw = final_error(h, "A_amcl_scan")
    assert pos < 8.0 and yaw < 2.0
    assert amcl.last_estimate is not None and amcl.last_estimate.info["clusters"] <= 3


def test_outputs_are_deterministic_per_seed(room: Scenario, room_map) -> None:
    pts = room.routes["loop"][:3]

    def trace(seed: int) -> list[tuple[float, ...]]:
        out: list[tuple[float, ...]] = []

        def grab(h, _t: float) -> None:
            e = amcl_of(h.run).last_estimate
            if e is not None:
                out.append((e.stamp_s, e.pose.x, e.pose.y, e.pose.yaw, *e.covariance.ravel()))

        run(
            room,
            pts[1:],
            {"A_amcl_scan": config("A_amcl_scan")},
            start=route_start(pts),
            grid=room_map,
            on_tick=grab,
            max_time_s=8.0,
            seed=seed,
            rng_seed=seed,
        )
        return out

    a, b, c = trace(7), trace(7), trace(8)
    assert len(a) > 10 and a == b
    assert a != c


def test_update_rules_follow_nav2(room_map) -> None:
    p = replace(AmclParams(), set_initial_pose=False)
    amcl = Amcl(room_map, p, np.random.default_rng(0))
    obs = Observation(0.0, ())
    with pytest.raises(AmrdockError, match="no initial pose"):
        amcl.update(obs, SE2())
    amcl.set_initial_pose(SE2(5.0, 4.0, 0.0))
    assert amcl.update(obs, SE2()) is not None  # the first observation always updates
    assert amcl.update(Observation(0.1, ()), SE2(0.2, 0.0, 0.0)) is None  # < update_min_d
    assert amcl.update(Observation(0.2, ()), SE2(0.2, 0.0, 0.19)) is None  # < update_min_a
    assert amcl.update(Observation(0.3, ()), SE2(0.26, 0.0, 0.0)) is not None
    e = amcl.update(Observation(0.4, ()), SE2(0.26, 0.0, -0.25))
    assert e is not None
    # map -> odom is consistent with the published pose
    back = e.map_to_odom * e.odom_pose
    assert back.x == pytest.approx(e.pose.x) and wrap_angle(back.yaw - e.pose.yaw) == pytest.approx(
        0.0, abs=1e-12
    )
