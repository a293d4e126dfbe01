"""Particle-filter pieces: resampling, KLD bound, clusters, motion models, likelihood fields."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.special import ndtri

from amrdock.localization.likelihood import BeamSkip, LikelihoodField, beam_log_likelihoods, subsample_beams
from amrdock.localization.motion import sample_differential, sample_omni
from amrdock.localization.pf import (
    cluster_stats,
    converged,
    kld_limit,
    kld_sample_count,
    systematic_resample,
)
from amrdock.maps.grid import FREE, OCCUPIED, OccupancyGrid


@settings(max_examples=60, deadline=None)
@given(
    st.lists(st.floats(min_value=0.0, max_value=1.0), min_size=1, max_size=60),
    st.integers(min_value=1, max_value=500),
    st.integers(min_value=0, max_value=2**31),
)
def test_systematic_resampling_is_low_variance(weights, n, seed) -> None:
    w = np.asarray(weights) + 1e-3
    idx = systematic_resample(w, n, np.random.default_rng(seed))
    assert idx.shape == (n,) and np.all(np.diff(idx) >= 0)
    counts = np.bincount(idx, minlength=w.size)
    expected = n * w / w.sum()
    # every particle gets floor or ceil of its expected count (that is what "low variance" buys)
    assert np.all(counts >= np.floor(expected - 1e-9)) and np.all(counts <= np.ceil(expected + 1e-9))


def test_kld_bound_uses_the_quantile_of_pf_z() -> None:
    k, err = 50, 0.05
    z = ndtri(0.99)
    assert z == pytest.approx(2.3263, abs=1e-4)
    b = 2.0 / (9.0 * (k - 1))
    expect = math.ceil((k - 1) / (2 * err) * (1 - b + math.sqrt(b) * z) ** 3)
    assert kld_limit(k, pf_err=err, pf_z=0.99, min_particles=1, max_particles=10**6) == expect
    # nav2 plugs 0.99 in as the quantile itself: a bound about a quarter lower
    nav2 = math.ceil((k - 1) / (2 * err) * (1 - b + math.sqrt(b) * 0.99) ** 3)
    assert expect > 1.2 * nav2
    assert kld_limit(1, pf_err=err, pf_z=0.99, min_particles=500, max_particles=2000) == 2000
    assert kld_limit(3, pf_err=err, pf_z=0.99, min_particles=500, max_particles=2000) == 500


def test_kld_sample_count_grows_with_spread() -> None:
    rng = np.random.default_rng(0)
    tight = rng.normal(0.0, [0.05, 0.05, 0.02], size=(2000, 3))  # straddles 8 bins
    wide = rng.normal(0.0, [2.0, 2.0, 1.0], size=(2000, 3))
    kw = {"pf_err": 0.05, "pf_z": 0.99, "min_particles": 100, "max_particles": 2000}
    n_tight = kld_sample_count(tight, **kw)
    assert n_tight == kld_limit(8, pf_err=0.05, pf_z=0.99, min_particles=100, max_particles=2000) + 1
    assert 100 < n_tight < 250
    assert kld_sample_count(wide, **kw) == 2000
    # nav2's bound for a single occupied bin is max_particles
    one_bin = rng.normal([0.25, 0.25, math.radians(5.0)], [0.03, 0.03, 0.01], size=(2000, 3))
    assert kld_sample_count(one_bin, **kw) == 2000


def test_clusters_pick_the_heavier_hypothesis() -> None:
    rng = np.random.default_rng(1)
    a = rng.normal([1.0, 1.0, 0.3], [0.05, 0.05, 0.02], size=(300, 3))
    b = rng.normal([6.0, 4.0, -2.0], [0.05, 0.05, 0.02], size=(300, 3))
    w = np.r_[np.full(300, 1.0), np.full(300, 2.0)]
    st_ = cluster_stats(np.vstack([a, b]), w)
    assert st_.clusters == 2
    np.testing.assert_allclose(st_.best_mean, [6.0, 4.0, -2.0], atol=0.02)
    assert st_.best_weight == pytest.approx(2.0 / 3.0)
    assert not converged(np.vstack([a, b])) and converged(a)
    single = cluster_stats(a, np.ones(300))
    assert single.set_cov[0, 0] == pytest.approx(np.var(a[:, 0]), rel=1e-6)
    assert single.set_cov[2, 2] == pytest.approx(0.02**2, rel=0.2)  # circular variance ~ sigma^2


@pytest.mark.parametrize("sampler", [sample_omni, sample_differential])
def test_motion_models_move_by_the_odometry_delta_without_noise(sampler) -> None:
    parts = np.array([[1.0, 2.0, 0.5], [0.0, 0.0, -1.0]])
    # odometry moved 0.3 m forward-left and turned 0.2 rad, starting at odom yaw 0.1
    old = 0.1
    local = (0.3 * math.cos(0.4), 0.3 * math.sin(0.4))
    delta = (
        math.cos(old) * local[0] - math.sin(old) * local[1],
        math.sin(old) * local[0] + math.cos(old) * local[1],
        0.2,
    )
    out = sampler(parts, delta, old, (0.0,) * 5, np.random.default_rng(0))
    for p, q in zip(parts, out, strict=True):
        if sampler is sample_omni:
            exp_xy = p[:2] + 0.3 * np.array([math.cos(p[2] + 0.4), math.sin(p[2] + 0.4)])
            np.testing.assert_allclose(q[:2], exp_xy, atol=1e-12)
        assert q[2] == pytest.approx(p[2] + 0.2)


def test_omni_noise_has_nav2s_variance_convention() -> None:
    n = 40000
    parts = np.zeros((n, 3))
    alphas = (0.1, 0.05, 0.2, 0.02, 0.08)
    out = sample_omni(parts, (0.5, 0.0, 0.3), 0.0, alphas, np.random.default_rng(3))
    a1, a2, a3, a4, a5 = alphas
    d, r = 0.5, 0.3
    assert np.std(out[:, 0]) == pytest.approx(math.sqrt(a3 * d * d + a4 * r * r), rel=0.03)  # along
    assert np.std(out[:, 1]) == pytest.approx(math.sqrt(a4 * r * r + a5 * d * d), rel=0.03)  # strafe
    assert np.std(out[:, 2]) == pytest.approx(math.sqrt(a1 * r * r + a2 * d * d), rel=0.03)
    np.testing.assert_allclose(out.mean(axis=0), [0.5, 0.0, 0.3], atol=0.01)


def room_grid() -> OccupancyGrid:
    """A 4 x 3 m room (0.05 m cells) with 0.1 m walls, origin at (-0.1, -0.1)."""
    data = np.full((62, 82), FREE, dtype=np.int8)
    data[:2, :] = data[-2:, :] = OCCUPIED
    data[:, :2] = data[:, -2:] = OCCUPIED
    return OccupancyGrid(data, 0.05, (-0.1, -0.1))


def test_likelihood_field_matches_a_brute_force_distance() -> None:
    g = room_grid()
    f = LikelihoodField(g, 2.0)
    xs, ys = g.cell_centers()
    occ = np.argwhere(g.data == OCCUPIED)
    occ_xy = np.stack([xs[occ[:, 1]], ys[occ[:, 0]]], axis=1)
    rng = np.random.default_rng(0)
    for _ in range(30):
        r, c = rng.integers(0, g.shape[0]), rng.integers(0, g.shape[1])
        brute = min(2.0, float(np.min(np.hypot(occ_xy[:, 0] - xs[c], occ_xy[:, 1] - ys[r]))))
        assert f.dist[r, c] == pytest.approx(brute, abs=1e-6)
    assert f.lookup(np.array([50.0]), np.array([50.0]))[0] == pytest.approx(2.0)  # off map


def test_interpolated_field_measures_to_the_wall_face() -> None:
    f = LikelihoodField(room_grid(), 2.0, interpolate=True)
    # the west wall's face is x = 0; points along a row away from other walls
    x = np.array([0.0, 0.013, 0.21, 0.5])
    d = f.lookup(x, np.full(4, 1.5))
    np.testing.assert_allclose(d, x, atol=1e-6)
    nav2 = LikelihoodField(room_grid(), 2.0).lookup(x, np.full(4, 1.5))
    assert nav2[1] == pytest.approx(0.05)  # nav2: centre-to-centre, quantized to the cell


def scan_endpoints(pose: tuple[float, float, float], n: int = 90) -> np.ndarray:
    """Exact beam endpoints (base frame) of a 360-degree scan in the room of room_grid()."""
    x, y, yaw = pose
    a = np.linspace(-math.pi, math.pi, n, endpoint=False) + yaw
    with np.errstate(divide="ignore"):
        tx = np.where(np.cos(a) > 0, (4.0 - x) / np.cos(a), np.where(np.cos(a) < 0, -x / np.cos(a), np.inf))
        ty = np.where(np.sin(a) > 0, (3.0 - y) / np.sin(a), np.where(np.sin(a) < 0, -y / np.sin(a), np.inf))
    r = np.minimum(tx, ty)
    b = a - yaw
    return np.stack([r * np.cos(b), r * np.sin(b)], axis=1)


@pytest.mark.parametrize("prob", [False, True])
def test_sensor_model_prefers_the_true_pose(prob: bool) -> None:
    f = LikelihoodField(room_grid(), 2.0)
    truth = (1.3, 1.1, 0.2)
    ends = scan_endpoints(truth) * 0.999  # returns just in front of the faces
    parts = np.array([truth, (1.45, 1.1, 0.2), (1.3, 1.25, 0.2), (1.3, 1.1, 0.35)])
    sigma = 0.05 if prob else 0.2  # the thesis's sigma_hit with its 1 + sum pz^3 model
    logw = beam_log_likelihoods(
        f, parts, ends, z_hit=0.9, z_rand=0.1, sigma_hit=sigma, range_max=20.0, prob_model=prob
    )
    assert int(np.argmax(logw)) == 0


def test_beam_skipping_ignores_unmapped_obstacles() -> None:
    f = LikelihoodField(room_grid(), 2.0)
    truth = (2.0, 1.5, 0.0)
    ends = scan_endpoints(truth, 60)
    ends[:20] *= 0.5  # a third of the beams hit something that is not in the map
    rng = np.random.default_rng(0)
    parts = np.vstack([truth, np.array(truth) + rng.normal(0, [0.02, 0.02, 0.01], size=(199, 3))])
    kw = {"z_hit": 0.9, "z_rand": 0.1, "sigma_hit": 0.05, "range_max": 20.0, "prob_model": True}
    skip = BeamSkip(distance_m=0.1, threshold=0.3, error_threshold=0.9)
    full = beam_log_likelihoods(f, parts, ends, **kw)
    skipped = beam_log_likelihoods(f, parts, ends, beam_skip=skip, **kw)
    clean = beam_log_likelihoods(f, parts, ends[20:], **kw)
    np.testing.assert_allclose(skipped, clean)  # exactly the corrupted beams are dropped
    assert not np.allclose(full, clean)


def test_beam_subsampling_follows_nav2() -> None:
    assert subsample_beams(720, 60, prob_model=False).tolist() == list(range(0, 720, 12))
    assert subsample_beams(720, 60, prob_model=True).tolist() == list(range(0, 720, 12))
    assert subsample_beams(50, 60, prob_model=False).tolist() == list(range(50))
    assert subsample_beams(1623, 60, prob_model=False)[1] == 27
