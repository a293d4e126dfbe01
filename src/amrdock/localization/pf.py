"""Particle-set machinery of nav2_amcl's ``pf.c``, vectorized: resampling, KLD, clusters.

Particles are ``(N, 3)`` arrays ``(x_m, y_m, yaw_rad)`` with weights ``(N,)``.
Histogram bins (for KLD sampling and clustering) are nav2's kd-tree cells:
0.5 m x 0.5 m x 10 deg.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.ndimage import label
from scipy.special import ndtri

__all__ = [
    "BIN_SIZE",
    "ClusterStats",
    "bin_keys",
    "cluster_stats",
    "converged",
    "kld_limit",
    "kld_sample_count",
    "systematic_resample",
]

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]
BIN_SIZE = (0.5, 0.5, math.radians(10.0))
_DIST_THRESHOLD = 0.5  # nav2 pf->dist_threshold (m) for "converged"


def systematic_resample(weights: F64, n: int, rng: np.random.Generator) -> I64:
    """Low-variance (systematic) resampling in O(N + n): ``n`` indices into ``weights``.

    Draws one ``u0 ~ U[0, 1/n)`` and takes the particle under each of
    ``u0 + j/n``; particle ``i`` is copied ``ceil(n C_i - n u0) - ceil(n C_{i-1} - n u0)``
    times, ``C`` the cumulative normalized weights (no search needed).
    """
    w = np.asarray(weights, dtype=np.float64)
    total = float(w.sum())
    if not total > 0.0 or not math.isfinite(total):
        w = np.ones_like(w)
        total = float(w.size)
    cum = np.cumsum(w) / total
    cum[-1] = 1.0
    u0 = float(rng.random())  # in units of 1/n
    upto = np.clip(np.ceil(cum * n - u0), 0, n).astype(np.int64)  # samples with position < C_i
    counts = np.diff(upto, prepend=0)
    return np.repeat(np.arange(w.size, dtype=np.int64), counts)


def kld_limit(k: int, *, pf_err: float, pf_z: float, min_particles: int, max_particles: int) -> int:
    """Fox's KLD bound for ``k`` occupied bins, clamped to ``[min, max]``.

    ``pf_z`` is the probability that the KL divergence stays below ``pf_err``;
    its upper standard normal quantile ``z = Phi^-1(pf_z)`` enters the
    Wilson-Hilferty approximation ``n = (k-1)/(2 err) (1 - 2/(9(k-1)) + sqrt(2/(9(k-1))) z)^3``.
    """
    if k <= 1:
        return max_particles
    z = float(ndtri(pf_z))
    b = 2.0 / (9.0 * (k - 1))
    x = 1.0 - b + math.sqrt(b) * z
    n = math.ceil((k - 1) / (2.0 * pf_err) * x * x * x)
    return max(min_particles, min(max_particles, n))


def _kld_limits(k: I64, pf_err: float, pf_z: float, lo: int, hi: int) -> I64:
    """:func:`kld_limit` for an array of bin counts."""
    kf = np.maximum(k.astype(np.float64) - 1.0, 1.0)
    b = 2.0 / (9.0 * kf)
    x = 1.0 - b + np.sqrt(b) * float(ndtri(pf_z))
    n = np.ceil(kf / (2.0 * pf_err) * x**3)
    out = np.clip(n, lo, hi).astype(np.int64)
    out[k <= 1] = hi
    return out


def bin_keys(particles: F64) -> NDArray[np.int64]:
    """Integer histogram cells ``(N, 3)`` of particles (0.5 m, 0.5 m, 10 deg)."""
    out: NDArray[np.int64] = np.floor(particles / np.asarray(BIN_SIZE)).astype(np.int64)
    return out


def _encode(keys: I64) -> I64:
    k = keys - keys.min(axis=0)
    span = k.max(axis=0) + 1
    return np.asarray(k[:, 0] * (span[1] * span[2]) + k[:, 1] * span[2] + k[:, 2], dtype=np.int64)


def kld_sample_count(
    candidates: F64,
    *,
    pf_err: float,
    pf_z: float,
    min_particles: int,
    max_particles: int,
) -> int:
    """How many samples nav2's KLD loop would draw from ``candidates`` ``(M, 3)`` (in draw order):
    the first ``n`` with ``n > limit(k(n))``, ``k(n)`` the bins occupied by the first ``n``."""
    m = candidates.shape[0]
    if m == 0:
        return min_particles
    code = _encode(bin_keys(candidates))
    _, first = np.unique(code, return_index=True)
    new_bin = np.zeros(m, dtype=np.int64)
    new_bin[first] = 1
    k_of_n = np.cumsum(new_bin)  # bins after drawing n = index + 1 samples
    limits = _kld_limits(np.arange(int(k_of_n[-1]) + 1), pf_err, pf_z, min_particles, max_particles)
    n_drawn = np.arange(1, m + 1)
    ok = np.nonzero(n_drawn > limits[k_of_n])[0]
    n = int(ok[0]) + 1 if ok.size else m
    return max(min_particles, min(max_particles, n))


@dataclass(frozen=True, slots=True)
class ClusterStats:
    """Statistics of a particle set (nav2 ``pf_cluster_stats``).

    Attributes:
        best_mean: ``(3,)`` weighted mean ``(x, y, yaw)`` of the heaviest cluster.
        best_weight: that cluster's share of the total weight.
        set_mean: ``(3,)`` weighted mean of the whole set.
        set_cov: ``(3, 3)`` covariance of the whole set: the weighted x-y covariance
            and the circular yaw variance ``-2 ln R`` (``R`` the mean resultant
            length), no x/y-yaw cross terms (as nav2 publishes it).
        clusters: number of clusters (connected occupied bins).
    """

    best_mean: F64
    best_weight: float
    set_mean: F64
    set_cov: F64
    clusters: int


def _weighted_mean(p: F64, w: F64) -> tuple[F64, F64]:
    tw = float(w.sum())
    mx = float(w @ p[:, 0]) / tw
    my = float(w @ p[:, 1]) / tw
    mc = float(w @ np.cos(p[:, 2])) / tw
    ms = float(w @ np.sin(p[:, 2])) / tw
    return np.array([mx, my, math.atan2(ms, mc)]), np.array([mc, ms])


def cluster_stats(particles: F64, weights: F64) -> ClusterStats:
    """Cluster the set by 26-connected occupied bins and compute its statistics."""
    w = np.asarray(weights, dtype=np.float64)
    w = w / w.sum()
    keys = bin_keys(particles)
    lo = keys.min(axis=0)
    k = keys - lo
    shape = tuple(int(v) + 1 for v in k.max(axis=0))
    occupied = np.zeros(shape, dtype=bool)
    occupied[k[:, 0], k[:, 1], k[:, 2]] = True
    labels, count = label(occupied, structure=np.ones((3, 3, 3), dtype=bool))
    lab = labels[k[:, 0], k[:, 1], k[:, 2]] - 1
    cw = np.bincount(lab, weights=w, minlength=count)
    best = int(np.argmax(cw))
    sel = lab == best
    best_mean, _ = _weighted_mean(particles[sel], w[sel])
    set_mean, cs = _weighted_mean(particles, w)
    dx = particles[:, 0] - set_mean[0]
    dy = particles[:, 1] - set_mean[1]
    cov = np.zeros((3, 3))
    cov[0, 0] = float(w @ (dx * dx))
    cov[1, 1] = float(w @ (dy * dy))
    cov[0, 1] = cov[1, 0] = float(w @ (dx * dy))
    r = min(1.0, math.hypot(float(cs[0]), float(cs[1])))
    cov[2, 2] = -2.0 * math.log(max(r, 1e-300))
    return ClusterStats(best_mean, float(cw[best]), set_mean, cov, int(count))


def converged(particles: F64) -> bool:
    """nav2 ``pf_update_converged``: every particle within 0.5 m (x and y) of the mean."""
    m = particles[:, :2].mean(axis=0)
    return bool(np.all(np.abs(particles[:, :2] - m) <= _DIST_THRESHOLD))
