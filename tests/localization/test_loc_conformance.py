"""Every registered localizer honours the Localizer protocol (conformance, Gymnasium style)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from amrdock.geometry.se2 import SE2, wrap_angle
from amrdock.localization import (
    LOCALIZERS,
    LocalizationError,
    Localizer,
    Observation,
    PoseEstimate,
    Registry,
    beams_from_cloud,
    beams_from_points,
    beams_from_scan,
    default_registry,
    observation_from_lidars,
    pose_message,
    transform_message,
)
from amrdock.maps.grid import FREE, OCCUPIED, OccupancyGrid
from amrdock.messages import Header, LaserScan, Time, xyz_cloud


def room() -> OccupancyGrid:
    data = np.full((84, 104), FREE, dtype=np.int8)  # 5 x 4 m inside, 0.1 m walls, 0.05 m cells
    data[:2] = data[-2:] = OCCUPIED
    data[:, :2] = data[:, -2:] = OCCUPIED
    data[30:40, 60:64] = OCCUPIED  # a pillar
    return OccupancyGrid(data, 0.05, (-0.1, -0.1))


def room_scan(pose: SE2, grid: OccupancyGrid) -> np.ndarray:
    a = np.linspace(-math.pi, math.pi, 360, endpoint=False)
    r = grid.raycast((pose.x, pose.y), a + pose.yaw, 20.0)
    ok = np.isfinite(r)
    return np.stack([r[ok] * np.cos(a[ok]), r[ok] * np.sin(a[ok])], axis=1)


@pytest.mark.parametrize("name", sorted(LOCALIZERS))
def test_registered_localizer_conforms(name: str) -> None:
    grid = room()
    loc = LOCALIZERS[name](grid, None, np.random.default_rng(0))
    assert isinstance(loc, Localizer)
    assert loc.name == name
    truth = SE2(2.0, 1.5, 0.3)
    loc.set_initial_pose(truth * SE2(0.03, -0.02, 0.01), np.diag([0.05**2, 0.05**2, 0.02**2]))
    obs = Observation(1.0, (beams_from_points(room_scan(truth, grid), range_min=0.05, range_max=20.0),))
    odom = SE2(10.0, -3.0, 1.0)  # odom frame anywhere: only map -> odom depends on it
    est = loc.update(obs, odom)
    assert isinstance(est, PoseEstimate)
    assert est is loc.last_estimate and est.stamp_s == 1.0 and est.odom_pose == odom
    c = est.covariance
    assert c.shape == (3, 3) and np.allclose(c, c.T) and np.all(np.linalg.eigvalsh(c) >= 0)
    back = loc.map_to_odom * odom
    assert math.hypot(back.x - est.pose.x, back.y - est.pose.y) < 1e-9
    assert abs(wrap_angle(back.yaw - est.pose.yaw)) < 1e-9
    assert math.hypot(est.pose.x - truth.x, est.pose.y - truth.y) < 0.1
    msg = pose_message(est)
    assert msg.header.frame_id == "map" and msg.pose.covariance.shape == (36,)
    assert msg.pose.covariance[0] == c[0, 0] and msg.pose.covariance[35] == c[2, 2]
    tf = transform_message(est, tolerance_s=1.0)
    assert (tf.header.frame_id, tf.child_frame_id) == ("map", "odom")
    assert tf.header.stamp.to_s() == pytest.approx(2.0)
    if loc.supports_global_initialization:
        loc.global_initialize()
    else:
        with pytest.raises(LocalizationError):
            loc.global_initialize()


def test_registry_refuses_duplicates_and_unknown_names() -> None:
    reg = default_registry()
    assert set(reg) == set(LOCALIZERS)
    with pytest.raises(LocalizationError, match="already registered"):
        reg.register("amcl", LOCALIZERS["amcl"])
    with pytest.raises(LocalizationError, match="no localizer 'icp'"):
        reg.create("icp", room(), None, np.random.default_rng(0))
    other = Registry()
    other.register("mine", LOCALIZERS["scan_matcher"])
    assert "mine" in other and "mine" not in reg
    with pytest.raises(LocalizationError, match="expected AmclParams"):
        LOCALIZERS["amcl"](room(), object(), np.random.default_rng(0))


def test_observations_from_scan_cloud_and_lidars_agree() -> None:
    grid = room()
    pose = SE2(2.0, 1.5, 0.0)
    pts = room_scan(pose, grid)
    cloud = xyz_cloud(Header(Time(1), "base_footprint"), np.column_stack([pts, np.full(len(pts), 0.2)]))
    from_cloud = Observation(1.0, (beams_from_points(pts, range_min=0.05, range_max=20.0),))
    b = beams_from_cloud(cloud, range_min=0.05, range_max=20.0, min_height_m=0.0, max_height_m=1.0)
    np.testing.assert_allclose(
        np.sort(b.endpoints_in_base(), axis=0), np.sort(from_cloud.points_in_base(), axis=0), atol=1e-5
    )
    assert (
        beams_from_cloud(cloud, range_min=0.05, range_max=20.0, max_height_m=0.1).endpoints_in_base().size
        == 0
    )
    # a lidar mounted 0.4 m ahead, turned 90 degrees, seeing a point 1 m ahead of itself
    scan = LaserScan(Header(Time(1), "front"), -0.1, 0.1, 0.1, 0.0, 0.04, 0.05, 30.0,
                     np.array([np.inf, 1.0, np.nan], dtype=np.float32))  # fmt: skip
    obs = observation_from_lidars([scan], {"front": SE2(0.4, 0.0, math.pi / 2)}, stamp_s=1.0)
    np.testing.assert_allclose(obs.points_in_base(), [[0.4, 1.0]], atol=1e-7)
    assert beams_from_scan(scan).valid().tolist() == [False, True, False]


def test_amcl_recovery_injects_random_particles_when_the_likelihood_drops() -> None:
    from dataclasses import replace

    from amrdock.localization import Amcl, AmclParams
    from amrdock.localization.params import LaserModelType

    grid = room()
    # a fixed particle count (nav2's w_avg scales with 1 / N) and the product model
    p = replace(
        AmclParams(),
        recovery_alpha_slow=0.001,
        recovery_alpha_fast=0.1,
        min_particles=1000,
        max_particles=1000,
        update_min_d=5e-4,
        laser_model_type=LaserModelType.LIKELIHOOD_FIELD_PROB,
    )
    amcl = Amcl(grid, p, np.random.default_rng(0))
    here = SE2(1.0, 1.0, 0.0)
    amcl.set_initial_pose(here, np.diag([0.01, 0.01, 0.001]))
    seen_here = Observation(0.0, (beams_from_points(room_scan(here, grid), range_min=0.05, range_max=20.0),))
    for k in range(8):  # creeping 1 mm per update: filter updates without real motion
        amcl.update(seen_here, SE2(1e-3 * k, 0.0, 0.0))
    assert np.ptp(amcl.particles[:, 0]) < 1.0
    # kidnapped: the scans now come from elsewhere and the likelihood collapses
    there = SE2(3.8, 3.0, 2.0)
    far_beams = beams_from_points(room_scan(there, grid), range_min=0.05, range_max=20.0)
    seen_there = Observation(1.0, (far_beams,))
    spread = []
    for k in range(8, 48):  # w_fast (alpha 0.1) must first fall below w_slow
        amcl.update(seen_there, SE2(1e-3 * k, 0.0, 0.0))
        spread.append(float(np.ptp(amcl.particles[:, 0])))
    assert max(spread[:5]) < 1.0  # no recovery particles right away
    assert max(spread) > 3.0  # uniform particles over the room were injected
