"""Tests of the lidar scan merger (hand-computed cases, oracle agreement, deskew)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.linalg import expm

from amrdock.config._validate import from_mapping
from amrdock.description.robot import LidarSpec
from amrdock.errors import ConfigError
from amrdock.eval.bench_merge import random_scene, run_merge_bench, simulate_scan
from amrdock.geometry.se3 import SE3
from amrdock.messages import Header, LaserScan, Time
from amrdock.scan import MergedScan, MergerParams, ScanMerger, merge_scans
from amrdock.scan._reference import reference_merge

NOW = 10.0
INC = 2.0 * math.pi / 720

# amr-v1 geometry, written out so that these tests do not depend on the YAML.
AMR_LIDARS = (
    LidarSpec(name="lidar_fl", xyz=(0.46, 0.36, 0.2), yaw_deg=45.0),
    LidarSpec(name="lidar_fr", xyz=(0.46, -0.36, 0.2), yaw_deg=-45.0),
    LidarSpec(name="lidar_rear", xyz=(-0.46, 0.0, 0.2), yaw_deg=180.0),
)
AMR_MOUNTS = {lidar.name: lidar.mount for lidar in AMR_LIDARS}
AMR_FOOTPRINT = np.array([[0.5, 0.4], [-0.5, 0.4], [-0.5, -0.4], [0.5, -0.4]])


def make_scan(
    frame: str,
    ranges,
    *,
    angle_min: float,
    angle_increment: float = 0.01,
    stamp_s: float = NOW,
    range_min: float = 0.05,
    range_max: float = 30.0,
    time_increment: float = 0.0,
) -> LaserScan:
    r = np.asarray(ranges, dtype=np.float32)
    return LaserScan(
        header=Header(stamp=Time.from_ns(round(stamp_s * 1e9)), frame_id=frame),
        angle_min=angle_min,
        angle_max=angle_min + (r.shape[0] - 1) * angle_increment,
        angle_increment=angle_increment,
        time_increment=time_increment,
        scan_time=0.04,
        range_min=range_min,
        range_max=range_max,
        ranges=r,
    )


def mount(x: float, y: float, z: float = 0.2, yaw: float = 0.0) -> SE3:
    return SE3.from_xyz_rpy((x, y, z), (0.0, 0.0, yaw))


def bin_of(angle: float, params: MergerParams) -> int:
    return round((angle - params.angle_min_rad) / params.bin_increment_rad) % params.bins


def amr_scans(seed: int, *, stamps: tuple[float, float, float] = (NOW, NOW, NOW)):
    rng = np.random.default_rng(seed)
    room, pose = random_scene(rng)
    return [
        simulate_scan(room, pose, lidar, stamp_s=t, rng=rng, body_half=(0.5, 0.4))
        for lidar, t in zip(AMR_LIDARS, stamps, strict=True)
    ]


def assert_matches_reference(merged: MergedScan, scans, mounts, params, **kw) -> None:
    ref = reference_merge(scans, mounts, params, **kw)
    got = merged.scan.ranges
    want = np.asarray(ref.ranges, dtype=np.float32)
    assert not np.isnan(got).any()
    np.testing.assert_array_equal(np.isfinite(got), np.isfinite(want))
    fin = np.isfinite(want)
    if fin.any():
        assert np.max(np.abs(got[fin].astype(np.float64) - want[fin])) <= 1e-5
    xyz = merged.cloud.xyz()
    ref_xyz = np.asarray(ref.points, dtype=np.float64).reshape(-1, 3)
    assert xyz.shape == ref_xyz.shape
    if xyz.size:
        assert np.max(np.abs(xyz - ref_xyz)) <= 1e-5
    assert merged.used == ref.used
    assert merged.stale_or_missing == ref.stale_or_missing


# ---------------------------------------------------------------- bin layout


def test_default_bins_have_no_bin_past_angle_max():
    p = MergerParams()
    assert p.bins == 720
    assert p.full_circle
    assert p.scan_angle_max_rad == pytest.approx(math.pi - INC)
    merged = merge_scans([], {"a": mount(0, 0)}, p, now_s=NOW)
    s = merged.scan
    assert s.ranges.shape == (720,)
    assert round((s.angle_max - s.angle_min) / s.angle_increment) + 1 == s.ranges.shape[0]
    assert s.angle_max < math.pi


def test_partial_window_bins_never_exceed_angle_max():
    p = MergerParams(angle_min_rad=-1.0, angle_max_rad=1.0, angle_increment_rad=0.3)
    assert p.bins == 7  # -1.0 ... 0.8; a bin at 1.1 would lie past angle_max
    assert p.scan_angle_max_rad == pytest.approx(0.8)
    assert not p.full_circle


def test_full_circle_increment_is_adjusted_to_divide_two_pi():
    p = MergerParams(angle_increment_rad=0.01)
    assert p.bins == 628
    assert p.bin_increment_rad * p.bins == pytest.approx(2 * math.pi)


def test_point_exactly_at_pi_lands_in_bin_zero():
    # Virtual origin 1 m ahead of the lidar: the lidar's beam at angle 0 hits
    # (0.5, 0) in base, which is at exactly +pi from the virtual origin (1, 0).
    p = MergerParams(virtual_x_m=1.0, frame_id="virtual_laser")
    scan = make_scan("a", [0.5], angle_min=0.0)
    merged = merge_scans([scan], {"a": mount(0.0, 0.0)}, p, now_s=NOW)
    r = merged.scan.ranges
    assert r.shape == (p.bins,)
    assert r[0] == pytest.approx(0.5)
    assert np.isinf(np.delete(r, 0)).all()


def test_beam_at_angle_pi_wraps_into_bin_zero():
    scan = make_scan("a", [2.0, 2.0], angle_min=math.pi - INC, angle_increment=INC)
    merged = merge_scans([scan], {"a": mount(0.0, 0.0)}, MergerParams(), now_s=NOW)
    r = merged.scan.ranges
    assert r[0] == pytest.approx(2.0)  # the beam at +pi
    assert r[719] == pytest.approx(2.0)  # the beam at pi - inc
    assert np.isfinite(r).sum() == 2


def test_partial_scan_point_at_angle_max_is_in_last_bin():
    p = MergerParams(angle_min_rad=-math.pi / 2, angle_max_rad=math.pi / 2, angle_increment_rad=0.01)
    n = p.bins
    a_last = p.scan_angle_max_rad
    beyond = a_last + 0.02  # more than half a bin past the last bin: dropped
    scan = make_scan("a", [3.0, 4.0], angle_min=a_last, angle_increment=beyond - a_last)
    merged = merge_scans([scan], {"a": mount(0.0, 0.0)}, p, now_s=NOW)
    r = merged.scan.ranges
    assert r.shape == (n,)
    assert r[n - 1] == pytest.approx(3.0)
    assert np.isfinite(r).sum() == 1
    assert merged.cloud.width == 2  # the cloud keeps it; only the scan drops it


# ---------------------------------------------------------------- filtering


def test_z0_points_are_kept_by_default():
    scan = make_scan("a", [1.5], angle_min=0.3)
    merged = merge_scans([scan], {"a": mount(0.0, 0.0, z=0.0)}, MergerParams(), now_s=NOW)
    assert merged.cloud.xyz()[0, 2] == 0.0
    assert merged.scan.ranges[bin_of(0.3, MergerParams())] == pytest.approx(1.5)
    inclusive = MergerParams(min_height_m=0.0, max_height_m=0.0)
    merged = merge_scans([scan], {"a": mount(0.0, 0.0, z=0.0)}, inclusive, now_s=NOW)
    assert np.isfinite(merged.scan.ranges).sum() == 1


def test_height_band_filters_scan_but_not_cloud():
    p = MergerParams(min_height_m=0.3, max_height_m=1.0)
    scan = make_scan("a", [1.5], angle_min=0.3)
    merged = merge_scans([scan], {"a": mount(0.0, 0.0, z=0.2)}, p, now_s=NOW)
    assert np.isinf(merged.scan.ranges).all()
    assert merged.cloud.width == 1


def test_invalid_ranges_are_skipped_and_nan_never_emitted():
    bad = [np.nan, np.inf, -np.inf, -1.0, 0.0, 0.01, 31.0, 2.0]
    scan = make_scan("a", bad, angle_min=0.0, angle_increment=0.1)
    merged = merge_scans([scan], {"a": mount(0.0, 0.0)}, MergerParams(), now_s=NOW)
    r = merged.scan.ranges
    assert r.dtype == np.float32
    assert not np.isnan(r).any()
    assert not np.isneginf(r).any()
    assert np.isfinite(r).sum() == 1
    assert r[bin_of(0.7, MergerParams())] == pytest.approx(2.0)
    assert merged.cloud.width == 1
    assert merged.cloud.is_dense


def test_virtual_range_limits_drop_instead_of_clamping():
    # Lidar 0.5 m behind the virtual origin: ranges 0.55 -> rho 0.05, 0.6 -> rho 0.1.
    p = MergerParams(range_min_m=0.08, range_max_m=2.0)
    scan = make_scan("a", [0.55, 0.6, 2.4, 2.6], angle_min=-0.015, angle_increment=0.01)
    merged = merge_scans([scan], {"a": mount(-0.5, 0.0)}, p, now_s=NOW)
    r = merged.scan.ranges
    assert np.isfinite(r).sum() >= 1
    assert r[np.isfinite(r)].min() >= 0.08
    assert r[np.isfinite(r)].max() <= 2.0


def test_lidar_angle_window_clips_in_lidar_frame():
    angles_deg = np.arange(-135, 136, 15)
    ranges = np.full(angles_deg.shape, 2.0)
    scan = make_scan("a", ranges, angle_min=math.radians(-135), angle_increment=math.radians(15))
    mounts = {"a": mount(0.0, 0.0, yaw=math.radians(90))}
    p = MergerParams(lidar_windows_deg={"a": (-30.0, 45.0)})
    merged = merge_scans([scan], mounts, p, now_s=NOW)
    kept = angles_deg[(angles_deg >= -30) & (angles_deg <= 45)]
    assert merged.cloud.width == kept.size
    xyz = merged.cloud.xyz().astype(np.float64)
    got_deg = np.degrees(np.arctan2(xyz[:, 1], xyz[:, 0])) - 90.0
    np.testing.assert_allclose(got_deg, kept, atol=1e-4)


def test_wraparound_window():
    scan = make_scan("a", [2.0] * 5, angle_min=math.radians(-180), angle_increment=math.radians(90))
    p = MergerParams(lidar_windows_deg={"a": (100.0, -100.0)})  # the sector around +-180 deg
    merged = merge_scans([scan], {"a": mount(0.0, 0.0)}, p, now_s=NOW)
    assert merged.cloud.width == 2  # -180 and +180 deg


def test_footprint_self_filter_drops_points_inside_body():
    # Lidar at the front-left corner inside the body, beams towards the body
    # interior (self hits at 0.3 m) and outwards (real hits at 2 m).
    angles = [math.pi, -math.pi / 2, math.pi / 4, math.pi / 2]
    ranges = [0.3, 0.3, 2.0, 2.0]
    scans = [
        make_scan(f"l{i}", [r], angle_min=a) for i, (a, r) in enumerate(zip(angles, ranges, strict=True))
    ]
    mounts = {f"l{i}": mount(0.46, 0.36) for i in range(4)}
    merged = merge_scans(scans, mounts, MergerParams(), now_s=NOW, footprint=AMR_FOOTPRINT)
    xyz = merged.cloud.xyz()
    assert xyz.shape == (2, 3)
    assert np.all((np.abs(xyz[:, 0]) > 0.5) | (np.abs(xyz[:, 1]) > 0.4))
    unfiltered = merge_scans(scans, mounts, MergerParams(), now_s=NOW)
    assert unfiltered.cloud.width == 4


def test_footprint_padding_is_rounded_and_inclusive():
    # Points 0.015 m outside the front edge, and 0.015 m diagonally off the corner.
    mounts = {"a": mount(0.0, 0.0)}
    edge = make_scan("a", [0.515], angle_min=0.0)
    corner_d = math.hypot(0.5 + 0.015 / math.sqrt(2), 0.4 + 0.015 / math.sqrt(2))
    corner_a = math.atan2(0.4 + 0.015 / math.sqrt(2), 0.5 + 0.015 / math.sqrt(2))
    corner = make_scan("a", [corner_d], angle_min=corner_a)
    for scan in (edge, corner):
        kept = merge_scans(
            [scan],
            mounts,
            MergerParams(footprint_padding_m=0.01),
            now_s=NOW,
            footprint=AMR_FOOTPRINT,
        )
        dropped = merge_scans(
            [scan],
            mounts,
            MergerParams(footprint_padding_m=0.02),
            now_s=NOW,
            footprint=AMR_FOOTPRINT,
        )
        assert kept.cloud.width == 1
        assert dropped.cloud.width == 0
    # Mitred growth would drop a point 0.015 * sqrt(2) off the corner; rounded growth keeps it.
    far_corner = make_scan("a", [math.hypot(0.515, 0.415)], angle_min=math.atan2(0.415, 0.515))
    kept = merge_scans(
        [far_corner],
        mounts,
        MergerParams(footprint_padding_m=0.02),
        now_s=NOW,
        footprint=AMR_FOOTPRINT,
    )
    assert kept.cloud.width == 1


def test_non_convex_footprint_matches_reference_and_hand_check():
    # U-shaped forklift footprint: body x in [-0.5, 0.2], forks at |y| in [0.2, 0.4] to x = 1.2.
    u_shape = np.array(
        [
            [-0.5, -0.4],
            [1.2, -0.4],
            [1.2, -0.2],
            [0.2, -0.2],
            [0.2, 0.2],
            [1.2, 0.2],
            [1.2, 0.4],
            [-0.5, 0.4],
        ]
    )
    mounts = {"a": mount(0.0, 0.0)}
    # beam 0 deg: passes between the forks (point at x = 0.8 kept); 30 deg: ends in a fork.
    scan = make_scan("a", [0.8], angle_min=0.0)
    fork = make_scan("b", [0.6], angle_min=math.radians(30.0))
    mounts["b"] = mount(0.0, 0.0)
    p = MergerParams(footprint_padding_m=0.0)
    merged = merge_scans([scan, fork], mounts, p, now_s=NOW, footprint=u_shape)
    assert merged.cloud.width == 1
    assert merged.cloud.xyz()[0, 0] == pytest.approx(0.8)
    scans = amr_scans(5)
    p2 = MergerParams(footprint_padding_m=0.03)
    merged2 = merge_scans(scans, AMR_MOUNTS, p2, now_s=NOW, footprint=u_shape)
    assert_matches_reference(merged2, scans, AMR_MOUNTS, p2, now_s=NOW, footprint=u_shape)


# ---------------------------------------------------------------- merging


def test_parallax_closer_return_wins_in_either_order():
    # A thin post at (2, 0) hides the wall from lidar A; lidar B's ray to the
    # wall point (5, 0) passes beside the post. Both lie on virtual angle 0.
    a_xy, b_xy = (0.4, 0.3), (0.4, -0.3)
    post, wall = (2.0, 0.0), (5.0, 0.0)

    def beam(src, dst):
        return math.atan2(dst[1] - src[1], dst[0] - src[0]), math.dist(src, dst)

    ang_a, r_a = beam(a_xy, post)
    ang_b, r_b = beam(b_xy, wall)
    scan_a = make_scan("a", [r_a], angle_min=ang_a)
    scan_b = make_scan("b", [r_b], angle_min=ang_b)
    mounts = {"a": mount(*a_xy), "b": mount(*b_xy)}
    p = MergerParams()
    k = bin_of(0.0, p)
    for scans in ([scan_a, scan_b], [scan_b, scan_a]):
        merged = merge_scans(scans, mounts, p, now_s=NOW)
        assert merged.scan.ranges[k] == pytest.approx(2.0, abs=1e-6)
        assert np.isfinite(merged.scan.ranges).sum() == 1
    only_b = merge_scans([scan_b], mounts, p, now_s=NOW)
    assert only_b.scan.ranges[k] == pytest.approx(5.0, abs=1e-6)


def test_order_invariance():
    scans = amr_scans(3)
    merger = ScanMerger(MergerParams(), AMR_MOUNTS, footprint=AMR_FOOTPRINT)
    base = merger.merge(scans, now_s=NOW)
    for order in ([2, 0, 1], [1, 2, 0], [2, 1, 0]):
        other = merger.merge([scans[i] for i in order], now_s=NOW)
        np.testing.assert_array_equal(other.scan.ranges, base.scan.ranges)
        np.testing.assert_array_equal(other.cloud.data, base.cloud.data)
        assert other.used == base.used


def test_dead_lidar_sector_is_empty_and_reported():
    scans = amr_scans(7)
    merger = ScanMerger(MergerParams(), AMR_MOUNTS, footprint=AMR_FOOTPRINT)
    full = merger.merge(scans, now_s=NOW)
    assert full.diagnostics.level == 0
    assert full.stale_or_missing == ()
    stale = amr_scans(7, stamps=(NOW, NOW, NOW - 0.25))
    angles = full.scan.angles()
    rear = np.abs(np.abs(angles) - math.pi) < math.radians(20)
    assert np.isfinite(full.scan.ranges[rear]).mean() > 0.5
    for degraded_input, why in (([scans[0], scans[1], None], "missing"), (stale, "stale")):
        degraded = merger.merge(degraded_input, now_s=NOW)
        r = degraded.scan.ranges
        assert degraded.used == ("lidar_fl", "lidar_fr")
        assert degraded.stale_or_missing == ("lidar_rear",)
        assert degraded.diagnostics.level == 1
        assert "lidar_rear" in degraded.diagnostics.message
        assert {kv.key: kv.value for kv in degraded.diagnostics.values}["lidar_rear"].startswith(why)
        assert np.isinf(r[rear]).all()
        assert not np.isnan(r).any()
        fin = np.isfinite(r)
        assert fin.sum() > 300  # the front lidars are still merged
        assert np.all(r[fin] >= full.scan.ranges[fin])  # fewer lidars: never closer
        assert_matches_reference(
            degraded, degraded_input, AMR_MOUNTS, merger.params, now_s=NOW, footprint=AMR_FOOTPRINT
        )


def test_no_usable_lidar_is_error_with_empty_output():
    old = amr_scans(1, stamps=(NOW - 1.0, NOW - 1.0, NOW + 1.0))
    merged = merge_scans(old, AMR_MOUNTS, MergerParams(), now_s=NOW)
    assert merged.diagnostics.level == 2
    assert merged.used == ()
    assert set(merged.stale_or_missing) == set(AMR_MOUNTS)
    assert np.isinf(merged.scan.ranges).all()
    assert merged.cloud.width == 0


def test_unknown_frame_and_duplicates():
    mounts = {"a": mount(0.0, 0.0)}
    old = make_scan("a", [1.0], angle_min=0.2, stamp_s=NOW - 0.05)
    new = make_scan("a", [3.0], angle_min=0.2, stamp_s=NOW - 0.01)
    stray = make_scan("zzz", [1.0], angle_min=0.2)
    merged = merge_scans([new, stray, old], mounts, MergerParams(), now_s=NOW)
    assert merged.scan.ranges[bin_of(0.2, MergerParams())] == pytest.approx(3.0)
    assert merged.diagnostics.level == 1
    assert "zzz" in {kv.key: kv.value for kv in merged.diagnostics.values}["unknown_frames"]


def test_geometry_change_between_calls_rebuilds_tables():
    merger = ScanMerger(MergerParams(), {"a": mount(0.1, 0.0)})
    s1 = make_scan("a", [1.0, 2.0, 3.0], angle_min=0.0, angle_increment=0.1)
    s2 = make_scan("a", [1.0] * 5, angle_min=-1.0, angle_increment=0.2, range_max=2.0)
    for s in (s1, s2, s1):
        got = merger.merge([s], now_s=NOW)
        want = merge_scans([s], {"a": mount(0.1, 0.0)}, MergerParams(), now_s=NOW)
        np.testing.assert_array_equal(got.scan.ranges, want.scan.ranges)
        np.testing.assert_array_equal(got.cloud.data, want.cloud.data)


def test_output_frame_and_stamp():
    p = MergerParams(frame_id="virtual_laser", virtual_x_m=0.1, virtual_yaw_rad=0.5)
    merged = merge_scans(amr_scans(2), AMR_MOUNTS, p, now_s=12.5)
    for header in (merged.scan.header, merged.cloud.header):
        assert header.frame_id == "virtual_laser"
        assert header.stamp == Time(12, 500_000_000)


# ---------------------------------------------------------------- oracle


def test_oracle_agreement_fixed_seed_amr_v1():
    p = MergerParams(
        frame_id="virtual_laser",
        virtual_x_m=0.05,
        virtual_y_m=-0.02,
        virtual_yaw_rad=0.3,
        lidar_windows_deg={"lidar_rear": (-120.0, 100.0)},
        deskew=True,
    )
    merger = ScanMerger(p, AMR_MOUNTS, footprint=AMR_FOOTPRINT)
    for seed in range(3):
        scans = amr_scans(seed, stamps=(NOW - 0.03, NOW - 0.02, NOW - 0.01))
        motion = (0.7, -0.2, 0.6)
        got = merger.merge(scans, now_s=NOW, motion=motion)
        assert_matches_reference(got, scans, AMR_MOUNTS, p, now_s=NOW, footprint=AMR_FOOTPRINT, motion=motion)


def _random_case(seed: int):
    rng = np.random.default_rng(seed)
    n_lidars = int(rng.integers(1, 4))
    mounts = {}
    for i in range(n_lidars):
        tilt = rng.uniform(-0.1, 0.1, 2) if rng.random() < 0.3 else (0.0, 0.0)
        mounts[f"l{i}"] = SE3.from_xyz_rpy(
            (rng.uniform(-0.6, 0.6), rng.uniform(-0.5, 0.5), rng.uniform(0.0, 0.3)),
            (float(tilt[0]), float(tilt[1]), rng.uniform(-math.pi, math.pi)),
        )
    now = 50.0 + rng.uniform(0, 1)
    scans: list[LaserScan | None] = []
    for name in mounts:
        if rng.random() < 0.15:
            scans.append(None)
            continue
        n = int(rng.integers(5, 250))
        inc = rng.uniform(0.2, 1.0) * 2 * math.pi / n
        r = rng.uniform(0.0, 12.0, n)
        r[rng.random(n) < 0.05] = np.nan
        r[rng.random(n) < 0.05] = np.inf
        r[rng.random(n) < 0.02] = -1.0
        for _ in range(int(rng.integers(1, 3))):  # sometimes a duplicate, older or newer
            scans.append(
                make_scan(
                    name,
                    r,
                    angle_min=rng.uniform(-math.pi, 0.0),
                    angle_increment=inc,
                    stamp_s=now - rng.uniform(-0.05, 0.3),
                    range_min=rng.uniform(0.0, 0.3),
                    range_max=rng.uniform(5.0, 30.0),
                    time_increment=rng.uniform(-1e-4, 2e-4),
                )
            )
            r = rng.uniform(0.0, 12.0, n)
    rng.shuffle(scans)
    if rng.random() < 0.5:
        a_min, a_max, inc = -math.pi, math.pi, 2 * math.pi / int(rng.integers(60, 1500))
    else:
        a_min = rng.uniform(-math.pi, 0.0)
        a_max = rng.uniform(a_min + 0.2, math.pi)
        inc = rng.uniform(0.003, 0.1)
    windows = {}
    for name in mounts:
        if rng.random() < 0.4:
            lo, hi = rng.uniform(-180, 180, 2)
            windows[name] = (float(lo), float(hi))
    params = MergerParams(
        frame_id="virtual_laser",
        angle_min_rad=a_min,
        angle_max_rad=a_max,
        angle_increment_rad=inc,
        range_min_m=rng.uniform(0.0, 0.5),
        range_max_m=rng.uniform(3.0, 30.0),
        min_height_m=rng.uniform(-0.5, 0.15),
        max_height_m=rng.uniform(0.15, 1.0),
        max_scan_age_s=0.2,
        virtual_x_m=rng.uniform(-0.3, 0.3),
        virtual_y_m=rng.uniform(-0.3, 0.3),
        virtual_yaw_rad=rng.uniform(-math.pi, math.pi),
        lidar_windows_deg=windows,
        footprint_padding_m=rng.choice([0.0, rng.uniform(0.0, 0.1)]),
        deskew=bool(rng.random() < 0.5),
    )
    kind = int(rng.integers(0, 4))
    if kind == 0:
        footprint = None
    elif kind == 1:
        footprint = AMR_FOOTPRINT * rng.uniform(0.5, 1.5)
    elif kind == 2:  # random convex polygon, clockwise
        ang = np.sort(rng.uniform(-math.pi, math.pi, int(rng.integers(3, 9))))[::-1]
        footprint = np.stack([0.6 * np.cos(ang), 0.5 * np.sin(ang)], axis=1)
    else:  # random star (non-convex)
        ang = np.linspace(-math.pi, math.pi, 10, endpoint=False)
        rad = rng.uniform(0.2, 0.7, 10)
        footprint = np.stack([rad * np.cos(ang), rad * np.sin(ang)], axis=1)
    motion = None
    if rng.random() < 0.8:
        motion = (rng.uniform(-1.5, 1.5), rng.uniform(-1.0, 1.0), rng.uniform(-2.0, 2.0))
    return scans, mounts, params, now, footprint, motion


@settings(max_examples=150, deadline=None, database=None)
@given(seed=st.integers(min_value=0, max_value=2**32 - 1))
def test_oracle_agreement_property(seed):
    scans, mounts, params, now, footprint, motion = _random_case(seed)
    merger = ScanMerger(params, mounts, footprint=footprint)
    got = merger.merge(scans, now_s=now, motion=motion)
    assert_matches_reference(got, scans, mounts, params, now_s=now, footprint=footprint, motion=motion)
    again = merger.merge(list(reversed(scans)), now_s=now, motion=motion)  # cached tables
    np.testing.assert_array_equal(again.scan.ranges, got.scan.ranges)


# ---------------------------------------------------------------- deskew


def test_deskew_hand_cases():
    p = MergerParams(deskew=True)
    mounts = {"a": mount(0.0, 0.0)}
    # measured 0.1 s before now while turning at 1 rad/s: the point rotates by -0.1 rad
    scan = make_scan("a", [2.0], angle_min=0.0, stamp_s=NOW - 0.1)
    rot = merge_scans([scan], mounts, p, now_s=NOW, motion=(0.0, 0.0, 1.0)).cloud.xyz()[0]
    np.testing.assert_allclose(rot[:2], [2 * math.cos(-0.1), 2 * math.sin(-0.1)], atol=1e-6)
    # ... while driving forward at 1 m/s: the robot has since moved 0.1 m closer
    fwd = merge_scans([scan], mounts, p, now_s=NOW, motion=(1.0, 0.0, 0.0)).cloud.xyz()[0]
    np.testing.assert_allclose(fwd[:2], [1.9, 0.0], atol=1e-6)
    # deskew off, or no motion: points used as measured
    off = merge_scans([scan], mounts, MergerParams(), now_s=NOW, motion=(1.0, 0.0, 1.0))
    none = merge_scans([scan], mounts, p, now_s=NOW, motion=None)
    for m in (off, none):
        np.testing.assert_allclose(m.cloud.xyz()[0, :2], [2.0, 0.0], atol=1e-6)


def _twist_hat(vx, vy, wz):
    return np.array([[0.0, -wz, vx], [wz, 0.0, vy], [0.0, 0.0, 0.0]])


def _cast_room(ox, oy, ang, size):
    """Ranges of rays (origins ox, oy; world angles ang) to the walls of [0, sx] x [0, sy]."""
    sx, sy = size
    dx, dy = np.cos(ang), np.sin(ang)
    with np.errstate(divide="ignore"):
        tx = np.where(dx > 0, (sx - ox) / dx, np.where(dx < 0, -ox / dx, np.inf))
        ty = np.where(dy > 0, (sy - oy) / dy, np.where(dy < 0, -oy / dy, np.inf))
    return np.minimum(tx, ty)


def test_deskew_recovers_static_geometry_of_a_moving_robot():
    size = (10.0, 7.0)
    ref_pose = np.array(
        [[math.cos(0.3), -math.sin(0.3), 4.0], [math.sin(0.3), math.cos(0.3), 3.0], [0.0, 0.0, 1.0]]
    )  # base at now_s in the room
    motion = (0.9, 0.3, 0.8)
    now = NOW
    scans = []
    for k, lidar in enumerate(AMR_LIDARS):
        n = lidar.beams
        stamp = now - 0.06 - 0.01 * k
        t_inc = 0.04 / n
        a = math.radians(lidar.angle_min_deg) + lidar.angle_increment_rad * np.arange(n)
        ranges = np.empty(n)
        for i in range(n):  # the base pose at each beam's time, by matrix exponential
            dt = stamp + i * t_inc - now
            pose = ref_pose @ expm(dt * _twist_hat(*motion))
            o = pose @ np.array([lidar.xyz[0], lidar.xyz[1], 1.0])
            yaw = math.atan2(pose[1, 0], pose[0, 0]) + math.radians(lidar.yaw_deg) + a[i]
            ranges[i] = _cast_room(o[0], o[1], np.array([yaw]), size)[0]
        scans.append(
            make_scan(
                lidar.name,
                ranges,
                angle_min=float(a[0]),
                angle_increment=lidar.angle_increment_rad,
                stamp_s=stamp,
                time_increment=t_inc,
            )
        )

    def wall_error(merged):
        xyz = merged.cloud.xyz().astype(np.float64)
        w = np.c_[xyz[:, :2], np.ones(len(xyz))] @ ref_pose.T
        d = np.minimum.reduce(
            [np.abs(w[:, 0]), np.abs(w[:, 0] - size[0]), np.abs(w[:, 1]), np.abs(w[:, 1] - size[1])]
        )
        return float(d.max())

    p = MergerParams(deskew=True)
    fixed = merge_scans(scans, AMR_MOUNTS, p, now_s=now, motion=motion)
    raw = merge_scans(scans, AMR_MOUNTS, MergerParams(), now_s=now, motion=motion)
    assert fixed.cloud.width == raw.cloud.width == 3 * 541
    assert wall_error(fixed) < 1e-4
    assert wall_error(raw) > 0.05
    # The deskewed virtual scan equals a static scan from the base at now_s up
    # to the virtual-bin quantization: compare against the exact wall distance.
    r = fixed.scan.ranges.astype(np.float64)
    ang = fixed.scan.angles()
    fin = np.isfinite(r)
    exact = _cast_room(4.0, 3.0, ang + 0.3, size)
    assert fin.sum() >= 700
    assert np.max(np.abs(r[fin] - exact[fin])) < 0.08  # <= half a bin of wall slope
    assert np.median(np.abs(r[fin] - exact[fin])) < 0.01


# ---------------------------------------------------------------- params, bench


def test_params_validation_and_yaml_loading():
    with pytest.raises(ValueError, match="angle_max_rad"):
        MergerParams(angle_min_rad=1.0, angle_max_rad=0.5)
    with pytest.raises(ValueError, match="range_max_m"):
        MergerParams(range_min_m=5.0, range_max_m=1.0)
    with pytest.raises(ValueError, match="max_height_m"):
        MergerParams(min_height_m=1.0, max_height_m=0.0)
    with pytest.raises(ValueError, match="frame_id"):
        MergerParams(virtual_yaw_rad=0.1)
    with pytest.raises(ValueError, match="lidar_windows_deg"):
        MergerParams(lidar_windows_deg={"a": (-200.0, 0.0)})
    p = from_mapping(
        MergerParams,
        {"lidar_windows_deg": {"lidar_fl": [-100, 120]}, "deskew": True, "range_max_m": 20},
        file="merger.yaml",
    )
    assert p.lidar_windows_deg == {"lidar_fl": (-100.0, 120.0)}
    assert p.deskew
    with pytest.raises(ConfigError, match=r"merger.yaml: footprint_padding_m: must be >= 0"):
        from_mapping(MergerParams, {"footprint_padding_m": -0.1}, file="merger.yaml")
    with pytest.raises(ConfigError, match="angle_max_rad"):
        from_mapping(MergerParams, {"angle_max_rad": -3.5}, file="merger.yaml")
    with pytest.raises(ValueError, match="mounts"):
        ScanMerger(MergerParams(), {})
    with pytest.raises(ValueError, match="footprint"):
        ScanMerger(MergerParams(), {"a": mount(0, 0)}, footprint=np.zeros((2, 2)))


def test_bench_rows():
    rows = run_merge_bench(trials=3, seed=1)
    assert [r["method"] for r in rows] == ["amrdock", "oracle_loop"]
    for row in rows:
        assert set(row) == {"method", "merge_ms", "beams_in", "bins_out", "max_err_vs_oracle_m"}
        assert row["beams_in"] == 3 * 541
        assert row["bins_out"] == 720
        assert row["merge_ms"]["n"] == 3
    assert rows[0]["max_err_vs_oracle_m"] <= 1e-5
