"""nav2_amcl's likelihood-field laser models, vectorized over particles x beams.

:class:`LikelihoodField` is nav2's ``map_update_cspace``: for every cell the
distance (m) from its centre to the nearest occupied cell centre, capped at
``laser_likelihood_max_dist`` (exact Euclidean distance transform, where nav2
grows the field by a brushfire). Off-map endpoints count as the maximum
distance. :func:`beam_log_likelihoods` scores particles ``(N, 3)`` against
beam endpoints ``(M, 2)`` in ``base_footprint``:

* ``likelihood_field``: ``w *= 1 + sum_i pz_i^3`` (nav2's ad-hoc combination);
* ``likelihood_field_prob``: ``w *= prod_i pz_i`` with optional beam skipping
  (beams on which fewer than ``beam_skip_threshold`` of the particles agree
  with the map are ignored once the filter has converged, unless more than
  ``beam_skip_error_threshold`` of the beams would be skipped),

with ``pz = z_hit exp(-d^2 / (2 sigma_hit^2)) + z_rand / range_max``.
Results are returned as log-weights so that callers can normalize safely.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.ndimage import distance_transform_edt

from amrdock.maps.grid import FREE, OCCUPIED, OccupancyGrid

__all__ = ["BeamSkip", "LikelihoodField", "beam_log_likelihoods", "subsample_beams"]

F64 = NDArray[np.float64]


class LikelihoodField:
    """Distance to the nearest obstacle for every cell of ``grid`` (float32, m), capped at ``max_dist_m``.

    Also keeps the centres of the free cells ``(K, 2)`` (m, map) for uniform
    sampling (global initialization and recovery).
    """

    def __init__(self, grid: OccupancyGrid, max_dist_m: float, *, interpolate: bool = False) -> None:
        self.grid = grid
        self.max_dist_m = float(max_dist_m)
        self.interpolate = interpolate
        occ = grid.data == OCCUPIED
        res = grid.resolution_m
        dist = distance_transform_edt(~occ) * res if occ.any() else np.full(grid.data.shape, np.inf)
        self.dist: NDArray[np.float32] = np.minimum(dist, self.max_dist_m).astype(np.float32)
        self._flat = self.dist.reshape(-1)
        self.rows, self.cols = grid.shape
        self.res = res
        self.ox, self.oy = grid.origin_xy
        if interpolate:
            # signed distance to the occupied cells' boundary at cell centres (negative inside)
            inside = distance_transform_edt(occ) if occ.any() else np.zeros(occ.shape)
            sdf = np.where(occ, -(inside - 0.5) * res, dist - 0.5 * res)
            self._sdf = np.minimum(sdf, self.max_dist_m).astype(np.float32)
        xs, ys = grid.cell_centers()
        rr, cc = np.nonzero(grid.data == FREE)
        self.free_xy: F64 = np.stack([xs[cc], ys[rr]], axis=1)

    def lookup(self, x: F64, y: F64) -> NDArray[np.float32]:
        """Distances (m) at map points ``x``, ``y`` (any equal shapes); off-map gives ``max_dist_m``.

        nav2: the distance stored for the cell containing the point (centre to
        nearest occupied centre). With ``interpolate``: the bilinearly interpolated
        signed distance to the occupied cells' boundary, clipped at 0 (sub-cell
        accurate near flat surfaces).
        """
        if self.interpolate:
            return self._lookup_interpolated(x, y)
        col = np.floor((x - self.ox) / self.res).astype(np.int64)
        row = np.floor((y - self.oy) / self.res).astype(np.int64)
        ok = (col >= 0) & (col < self.cols) & (row >= 0) & (row < self.rows)
        idx = np.where(ok, row * self.cols + col, 0)
        d = self._flat[idx]
        return np.where(ok, d, np.float32(self.max_dist_m))

    def _lookup_interpolated(self, x: F64, y: F64) -> NDArray[np.float32]:
        gx = (x - self.ox) / self.res - 0.5
        gy = (y - self.oy) / self.res - 0.5
        ok = (gx >= 0) & (gx < self.cols - 1) & (gy >= 0) & (gy < self.rows - 1)
        fx = np.floor(np.where(ok, gx, 0.0))
        fy = np.floor(np.where(ok, gy, 0.0))
        a = np.where(ok, gx, 0.0) - fx
        b = np.where(ok, gy, 0.0) - fy
        i = fy.astype(np.int64) * self.cols + fx.astype(np.int64)
        f = self._sdf.reshape(-1)
        top = f[i] + (f[i + 1] - f[i]) * a
        bot = f[i + self.cols] + (f[i + self.cols + 1] - f[i + self.cols]) * a
        d = np.maximum(top + (bot - top) * b, 0.0)
        return np.where(ok, d, np.float32(self.max_dist_m)).astype(np.float32)


@dataclass(frozen=True, slots=True)
class BeamSkip:
    """nav2 beam skipping (``likelihood_field_prob`` only)."""

    distance_m: float
    threshold: float
    error_threshold: float


def subsample_beams(n_beams: int, max_beams: int, *, prob_model: bool) -> NDArray[np.int64]:
    """Indices of the beams nav2 evaluates out of ``n_beams``: every ``step``-th, with
    ``step = (n - 1) // (max_beams - 1)`` (likelihood_field) or ``ceil(n / max_beams)``
    (likelihood_field_prob), at least 1."""
    if n_beams <= 0:
        return np.zeros(0, dtype=np.int64)
    ceil_step = -(-n_beams // max_beams)
    step = max(1, ceil_step) if prob_model else max(1, (n_beams - 1) // max(1, max_beams - 1))
    return np.arange(0, n_beams, step, dtype=np.int64)


def beam_log_likelihoods(
    field: LikelihoodField,
    particles: F64,
    endpoints_base: F64,
    *,
    z_hit: float,
    z_rand: float,
    sigma_hit: float,
    range_max: float,
    prob_model: bool,
    beam_skip: BeamSkip | None = None,
) -> F64:
    """Log of the factor each particle's weight is multiplied by, shape ``(N,)``.

    Args:
        field: the likelihood field of the map.
        particles: ``(N, 3)`` poses ``(x, y, yaw)`` of ``base_footprint`` in ``map``.
        endpoints_base: ``(M, 2)`` endpoints (m) of the valid, subsampled beams in
            ``base_footprint``.
        range_max: the laser's maximum range (m), for ``z_rand / range_max``.
        prob_model: ``likelihood_field_prob`` (product) instead of ``likelihood_field``.
        beam_skip: beam-skipping settings when enabled *and* the filter has converged.
    """
    n = particles.shape[0]
    if endpoints_base.shape[0] == 0:
        return np.zeros(n)
    c = np.cos(particles[:, 2])[:, None]
    s = np.sin(particles[:, 2])[:, None]
    ex = endpoints_base[None, :, 0]
    ey = endpoints_base[None, :, 1]
    hx = particles[:, 0:1] + c * ex - s * ey
    hy = particles[:, 1:2] + s * ex + c * ey
    d = field.lookup(hx, hy).astype(np.float64)
    pz = z_hit * np.exp(-(d * d) / (2.0 * sigma_hit * sigma_hit)) + z_rand / range_max
    if not prob_model:
        return np.asarray(np.log1p(np.sum(pz * pz * pz, axis=1)), dtype=np.float64)
    logpz = np.log(np.maximum(pz, 1e-300))
    if beam_skip is not None:
        agree = np.mean(d < beam_skip.distance_m, axis=0)  # (M,) fraction of particles
        use = agree > beam_skip.threshold
        skipped = int((~use).sum())
        if skipped < d.shape[1] * beam_skip.error_threshold:
            logpz = logpz[:, use]
    return np.asarray(np.sum(logpz, axis=1), dtype=np.float64)
