"""The neo_localization2-style scan matcher: field, solver, constraint modes, covariance."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from locsim import config, run, scenario_map

from amrdock.config.scenario import Scenario
from amrdock.geometry.se2 import SE2
from amrdock.localization import (
    ConstraintMode,
    LocalizationError,
    NeoLocalizationParams,
    Observation,
    ScanMatcher,
    beams_from_points,
)
from amrdock.localization.scan_matcher import SurfaceField, _solve, scan_normals
from amrdock.maps.grid import FREE, OCCUPIED, OccupancyGrid
from amrdock.sim.plant import IDEAL_BASE


def corridor_grid(length_m: float = 30.0, width_m: float = 3.0, thick_cells: int = 4) -> OccupancyGrid:
    """A corridor along x between two thick walls (no end walls), 0.05 m cells, origin (0, 0)."""
    res = 0.05
    rows = round(width_m / res) + 2 * thick_cells
    data = np.full((rows, round(length_m / res)), FREE, dtype=np.int8)
    data[:thick_cells] = OCCUPIED
    data[-thick_cells:] = OCCUPIED
    return OccupancyGrid(data, res, (0.0, -thick_cells * res))


def corridor_points(pose: SE2, n: int = 400, width_m: float = 3.0) -> np.ndarray:
    """Exact returns (base frame) from both corridor faces, y = 0 and y = width."""
    a = np.linspace(-math.pi, math.pi, n, endpoint=False)
    wa = a + pose.yaw
    s = np.sin(wa)
    with np.errstate(divide="ignore"):
        r = np.where(s > 0, (width_m - pose.y) / s, np.where(s < 0, -pose.y / s, np.inf))
    ok = np.isfinite(r) & (r < 25.0)
    return np.stack([r[ok] * np.cos(a[ok]), r[ok] * np.sin(a[ok])], axis=1)


def test_scan_normals_follow_the_scan_not_the_index_order() -> None:
    rng = np.random.default_rng(0)
    t = np.linspace(0.0, 1.0, 101)
    wall = np.stack([2.0 + 0.3 * t, 1.0 - 1.0 * t], axis=1)  # a line, normal ~(0.958, 0.287)
    noisy = wall + rng.normal(0.0, 0.002, wall.shape)
    corner = np.concatenate([np.stack([t, np.zeros_like(t)], 1), np.stack([np.ones_like(t), t], 1)[1:]])
    n = scan_normals(noisy, np.arange(len(noisy)))
    expect = np.array([1.0, 0.3]) / math.hypot(1.0, 0.3)
    assert np.all(np.abs(np.abs(n @ expect) - 1.0) < 0.01)
    nc = scan_normals(corner, np.arange(len(corner)))
    assert np.all(np.isnan(nc[99:102, 0]))  # the corner is not a surface
    np.testing.assert_allclose(np.abs(nc[:90, 1]), 1.0, atol=1e-9)  # the x-axis leg: normal along y


def test_field_peaks_on_the_face_of_thick_walls() -> None:
    f = SurfaceField(corridor_grid(), num_smooth=5)
    y = np.linspace(-0.1, 0.3, 401)
    sdf, _, gy = f.lookup(np.full_like(y, 10.0), y)
    v = f.value(sdf)
    assert y[int(np.argmax(v))] == pytest.approx(0.0, abs=0.002)  # the face, not the wall's middle
    np.testing.assert_allclose(sdf[y > 0.05], y[y > 0.05], atol=1e-6)  # metric distance in free space
    assert f.amplitude == pytest.approx(1.0 / (math.sqrt(2.0 * math.pi) * math.sqrt(5 * 0.558022)), rel=1e-6)
    assert np.all(gy[(y > 0.03) & (y < 0.3)] > 0.99)
    # the complex fast path agrees with the plain lookup
    z = (np.full_like(y, 10.0) + 1j * y).astype(np.complex64)
    np.testing.assert_allclose(f.lookup_complex(z)[0], sdf, atol=1e-5)


def test_solver_converges_across_the_walls_but_not_along_them() -> None:
    f = SurfaceField(corridor_grid(), num_smooth=5)
    truth = SE2(12.0, 1.2, 0.1)
    pts = corridor_points(truth)
    start = np.array([[truth.x + 0.3, truth.y + 0.03, truth.yaw - 0.01]])
    sol, score = _solve(f, pts, np.ones(len(pts)), start, iterations=60, gain=0.1, damping=1000.0)
    assert sol[0, 1] == pytest.approx(truth.y, abs=1e-3)
    assert sol[0, 2] == pytest.approx(truth.yaw, abs=1e-3)
    assert sol[0, 0] == pytest.approx(truth.x + 0.3, abs=1e-3)  # nothing constrains x
    assert score[0] == pytest.approx(f.amplitude, rel=0.01)


def corridor_matcher(**kw: object) -> ScanMatcher:
    p = NeoLocalizationParams(**kw)  # type: ignore[arg-type]
    return ScanMatcher(corridor_grid(), p, np.random.default_rng(0))


def test_corridor_is_1d_and_the_covariance_says_so() -> None:
    sm = corridor_matcher()
    truth = SE2(12.0, 1.2, 0.0)
    sm.set_initial_pose(SE2(12.05, 1.22, 0.002), np.diag([0.1**2, 0.1**2, 0.02**2]))
    pts = corridor_points(truth)
    beams = beams_from_points(pts, range_min=0.05, range_max=30.0)
    first = sm.update(Observation(-0.1, (beams,)), SE2())
    assert first is not None
    # update_gain blending: half of the (converged) correction, in the constrained directions only
    assert first.pose.y == pytest.approx(1.22 + 0.5 * (1.2 - 1.22), abs=1e-3)
    assert first.pose.yaw == pytest.approx(0.002 + 0.5 * (0.0 - 0.002), abs=2e-4)
    assert first.pose.x == pytest.approx(12.05, abs=1e-9)
    std_xy, std_yaw = sm.sample_std_xy, sm.sample_std_yaw
    est = None
    for k in range(30):  # standing still: odom does not move
        est = sm.update(Observation(0.1 * k, (beams,)), SE2())
        assert est is not None
        assert est.mode is ConstraintMode.ONE_D_YAW
    assert est is not None
    assert est.pose.y == pytest.approx(1.2, abs=2e-3)
    assert est.pose.yaw == pytest.approx(0.0, abs=1e-3)
    assert est.pose.x == pytest.approx(12.05, abs=1e-9)  # not pulled along the wall
    c = est.covariance
    assert c[0, 0] == pytest.approx(0.1**2)  # along the corridor: still the prior
    assert c[1, 1] < 1e-4 * c[0, 0]
    # confidence: 1D+yaw keeps the xy spread (no motion) and shrinks the yaw spread
    assert sm.sample_std_xy == pytest.approx(std_xy)
    assert sm.sample_std_yaw == pytest.approx(std_yaw * 0.99**30, rel=1e-6)
    # driving along the corridor grows the along-track variance with odometry_std_xy
    for k in range(10):
        est = sm.update(Observation(3.0 + 0.1 * k, (beams,)), SE2(0.1 * (k + 1), 0.0, 0.0))
    assert est is not None and est.covariance[0, 0] > c[0, 0] + 9 * (0.01 * 0.1) ** 2
    assert sm.sample_std_xy == pytest.approx(min(0.5, std_xy + 10 * 0.1 * 0.01))


def pillar_corridor(pillars: list[tuple[float, int]]) -> OccupancyGrid:
    """:func:`corridor_grid` with 0.4 m wide pillars ``(x_m, depth_cells)`` on the far wall."""
    grid = corridor_grid()
    for x0, depth in pillars:
        c0 = round(x0 / 0.05)
        grid.data[-4 - depth : -4, c0 : c0 + 8] = OCCUPIED
    return grid


def weak_run(map_grid: OccupancyGrid, world: OccupancyGrid, *, weak: bool, noise_m: float = 0.01) -> list:
    """40 updates standing at (12, 1.2) seeing ``world`` (raycast, noisy), starting 5 cm off in x."""
    truth = SE2(12.0, 1.2, 0.0)
    a = np.linspace(-math.pi, math.pi, 720, endpoint=False)
    r0 = world.raycast((truth.x, truth.y), a, 20.0)
    ok = np.isfinite(r0)
    rng = np.random.default_rng(0)
    prior = np.diag([0.1**2, 0.01**2, 0.01**2])
    sm = ScanMatcher(map_grid, NeoLocalizationParams(weak_constraints=weak), np.random.default_rng(0))
    sm.set_initial_pose(SE2(12.05, 1.2, 0.0), prior)
    out = []
    for k in range(40):
        r = r0[ok] + noise_m * rng.standard_normal(int(ok.sum()))
        pts = np.stack([r * np.cos(a[ok]), r * np.sin(a[ok])], axis=1)
        est = sm.update(
            Observation(0.1 * k, (beams_from_points(pts, range_min=0.05, range_max=30.0),)), SE2()
        )
        assert est is not None
        assert est.mode is ConstraintMode.ONE_D_YAW  # too weak for neo's 2D mode
        assert est.covariance[0, 0] <= prior[0, 0] * (1.0 + 1e-9)  # never more unknown
        out.append(est)
    return out


def test_weak_features_pull_along_the_corridor_only_with_weak_constraints() -> None:
    grid = pillar_corridor([(14.0, 4), (15.5, 8)])  # two faces towards the robot, at 2 and 3.5 m
    neo = weak_run(grid, grid, weak=False)[-1]
    assert neo.pose.x == pytest.approx(12.05, abs=1e-6)  # neo: odometry only along x
    assert neo.covariance[0, 0] == pytest.approx(0.1**2, rel=1e-3)
    runs = weak_run(grid, grid, weak=True)
    errs = np.array([e.pose.x - 12.0 for e in runs])
    sds = np.sqrt([e.covariance[0, 0] for e in runs])
    assert np.all(np.abs(errs) <= 0.05 + 1e-9)  # never pushed away
    assert np.all(np.abs(errs) <= 3.0 * sds)  # never claims more than it knows
    assert 0.002 < sds[-1] < 0.5 * 0.1  # less unknown than the prior, still weak
    assert abs(errs[-1]) < 0.01
    assert runs[-1].covariance[0, 0] > 5.0 * runs[-1].covariance[1, 1]  # along the corridor: weakest


def test_one_surface_or_an_unmapped_object_does_not_fool_the_weak_update() -> None:
    # a single surface facing along the corridor could be an unmapped object: no pull
    one = pillar_corridor([(14.0, 4)])
    last = weak_run(one, one, weak=True)[-1]
    assert last.pose.x == pytest.approx(12.05, abs=1e-6)
    # an unmapped box 10 cm in front of one of two mapped faces: pulled, but honestly
    grid = pillar_corridor([(14.0, 4), (15.5, 8)])
    world = OccupancyGrid(grid.data.copy(), grid.resolution_m, grid.origin_xy)
    c0 = round(14.0 / 0.05)
    world.data[-10:-4, c0 - 2 : c0] = OCCUPIED
    runs = weak_run(grid, world, weak=True)
    errs = np.array([e.pose.x - 12.0 for e in runs])
    sds = np.sqrt([e.covariance[0, 0] for e in runs])
    assert np.all(np.abs(errs) <= 3.0 * sds)
    assert np.all(np.abs(errs) <= 0.07)  # at most 2 cm worse than the 5 cm it started with


@pytest.mark.parametrize("deg", [5.0, 20.0, 45.0])
def test_corridor_off_the_grid_is_not_pulled_by_its_staircase(deg: float) -> None:
    # a straight 3 m corridor at an angle to the grid: the map's staircase faces along the
    # corridor, the scan's straight walls do not; nothing may pull the pose along it
    th = math.radians(deg)
    res, n = 0.05, 600
    yy, xx = np.mgrid[0:n, 0:n]
    cx, cy = (xx + 0.5) * res - 15.0, (yy + 0.5) * res - 15.0
    across = -math.sin(th) * cx + math.cos(th) * cy
    data = np.where((across < 0.0) | (across > 3.0), OCCUPIED, FREE).astype(np.int8)
    grid = OccupancyGrid(data, res, (-15.0, -15.0))
    truth = SE2(-1.2 * math.sin(th), 1.2 * math.cos(th), th)
    a = np.linspace(-math.pi, math.pi, 720, endpoint=False)
    s = np.sin(a)
    with np.errstate(divide="ignore"):
        r = np.where(s > 0, 1.8 / s, np.where(s < 0, -1.2 / s, np.inf))
    ok = np.isfinite(r) & (r < 12.0)
    pts = np.stack([r[ok] * np.cos(a[ok]), r[ok] * np.sin(a[ok])], axis=1)
    beams = beams_from_points(pts, range_min=0.05, range_max=30.0)
    along = np.array([math.cos(th), math.sin(th)])
    offsets: dict[bool, list[float]] = {}
    for weak in (True, False):
        sm = ScanMatcher(grid, NeoLocalizationParams(weak_constraints=weak), np.random.default_rng(0))
        start = SE2(truth.x + 0.05 * along[0], truth.y + 0.05 * along[1], th)
        sm.set_initial_pose(start, np.diag([0.01, 0.01, 1e-4]))
        offsets[weak] = []
        for k in range(40):
            est = sm.update(Observation(0.1 * k, (beams,)), SE2())
            assert est is not None
            offsets[weak].append(float(np.array([est.pose.x - truth.x, est.pose.y - truth.y]) @ along))
            if weak:
                assert float(along @ est.covariance[:2, :2] @ along) > 0.9 * 0.01  # still unknown
    # neo's own update drifts a little along a staircase; the weak update adds nothing
    np.testing.assert_allclose(offsets[True], offsets[False], atol=1e-3)
    assert np.all(np.abs(np.asarray(offsets[True]) - 0.05) < 0.005)


def test_update_period_and_initialization_rules() -> None:
    sm = corridor_matcher(set_initial_pose=False)
    beams = beams_from_points(corridor_points(SE2(5.0, 1.0, 0.0)), range_min=0.05, range_max=30.0)
    with pytest.raises(LocalizationError, match="no initial pose"):
        sm.update(Observation(0.0, (beams,)), SE2())
    sm.set_initial_pose(SE2(5.0, 1.0, 0.0))
    assert sm.update(Observation(0.0, (beams,)), SE2()) is not None
    assert sm.update(Observation(0.05, (beams,)), SE2()) is None  # loc_update_time = 100 ms
    assert sm.update(Observation(0.1, (beams,)), SE2()) is not None
    few = beams_from_points(corridor_points(SE2(5.0, 1.0, 0.0), n=20)[:10], range_min=0.05, range_max=30.0)
    assert sm.update(Observation(0.3, (few,)), SE2()) is None  # fewer than min_points


@pytest.fixture(scope="module")
def warehouse_map(warehouse: Scenario):
    return scenario_map(warehouse)


def test_featureless_wall_gives_1d_mode_in_the_simulation(warehouse: Scenario, warehouse_map) -> None:
    start = SE2(21.0, 23.2, math.pi)  # in the corridor along the north wall, heading west
    modes: list[ConstraintMode] = []
    covs: list[np.ndarray] = []

    def grab(h, t: float) -> None:
        e = h.run.stack.localizer.localizer.last_estimate
        if e is not None and 7.0 < e.pose.x < 18.0:
            modes.append(e.mode)
            covs.append(e.covariance)

    # along the featureless wall the position is the odometry's: on the ideal base here (with
    # the realistic base's 1 % wheel-gain errors the along-wall error is the odometry's scale
    # error, p95 5.3 cm over this 9 m stretch, measured)
    ideal = dataclasses.replace(warehouse, noise=dataclasses.replace(warehouse.noise, base=IDEAL_BASE))
    h = run(
        ideal,
        [(12.0, 23.2)],
        {"D_scan_matcher": config("D_scan_matcher")},
        start=start,
        grid=warehouse_map,
        init_std_m=0.02,
        init_std_deg=math.degrees(0.01),
        speed_mps=1.0,
        on_tick=grab,
    )
    assert len(modes) > 20
    one_d = sum(m in (ConstraintMode.ONE_D, ConstraintMode.ONE_D_YAW) for m in modes) / len(modes)
    assert one_d > 0.9
    # along the wall (x) the covariance is much larger than across it (y)
    # along the wall (x) the covariance is much larger than across it (y)
    assert np.median([c[0, 0] / c[1, 1] for c in covs]) > 10.0
    s = h.samples["D_scan_matcher"].pose
    assert np.percentile(s.pos_err_cm, 95) < 2.0 and np.percentile(np.abs(s.yaw_err_deg), 95) < 0.5


def test_outputs_are_deterministic_per_seed(warehouse: Scenario, warehouse_map) -> None:
    start = SE2(30.0, 12.0, 0.3)

    def trace(seed: int) -> list[tuple[float, ...]]:
        out: list[tuple[float, ...]] = []

        def grab(h, t: float) -> None:
            e = h.run.stack.localizer.localizer.last_estimate
            if e is not None:
                out.append((e.stamp_s, e.pose.x, e.pose.y, e.pose.yaw, *e.covariance.ravel()))

        run(
            warehouse,
            [(31.0, 12.3)],
            {"D_scan_matcher": config("D_scan_matcher")},
            start=start,
            grid=warehouse_map,
            init_std_m=0.0,  # no covariance in /initialpose: the localizer's default (maximum) spread
            init_std_deg=0.0,
            on_tick=grab,
            max_time_s=3.0,
            seed=seed,
            rng_seed=seed,
        )
        return out

    a, b, c = trace(3), trace(3), trace(4)
    assert len(a) > 5 and a == b
    assert a != c
