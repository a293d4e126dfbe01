"""Adaptive Monte Carlo localization with nav2_amcl's behaviour and parameters.

One :meth:`Amcl.update` is nav2's ``laserReceived``:

1. The first observation after (re)initialization updates the filter without
   motion; afterwards an update runs only when the odometry moved more than
   ``update_min_d`` in x or y or ``update_min_a`` in yaw (component-wise, in
   ``odom``) since the last filter update.
2. Motion model (omni or differential, alpha1..alpha5) with that delta.
3. Sensor model for every beam set of the observation (``max_beams`` per set,
   ``laser_min_range``/``laser_max_range`` limits), weights multiplied.
4. Every ``resample_interval`` updates: KLD-adaptive low-variance resampling
   between ``min_particles`` and ``max_particles`` (:mod:`.pf`), with
   recovery particles drawn uniformly from free space when
   ``recovery_alpha_slow/fast`` are set and ``w_fast < w_slow``.
5. The estimate is the mean of the heaviest cluster; its covariance is that
   of the whole particle set; ``map -> odom`` follows from it.

Randomness comes only from the generator given at construction.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from amrdock.geometry.se2 import SE2, wrap_angle
from amrdock.localization.errors import LocalizationError
from amrdock.localization.interfaces import ConstraintMode, PoseEstimate, se2_delta
from amrdock.localization.likelihood import BeamSkip, LikelihoodField, beam_log_likelihoods, subsample_beams
from amrdock.localization.motion import Alphas, sample_differential, sample_omni
from amrdock.localization.observation import BeamSet, Observation
from amrdock.localization.params import AmclParams, LaserModelType, RobotModelType
from amrdock.localization.pf import cluster_stats, converged, kld_sample_count, systematic_resample
from amrdock.maps.grid import OccupancyGrid

__all__ = ["Amcl"]

F64 = NDArray[np.float64]


class Amcl:
    """nav2_amcl on an :class:`~amrdock.maps.grid.OccupancyGrid`.

    Args:
        grid: the map (``map`` frame).
        params: ``amcl`` parameters; with ``set_initial_pose`` the filter starts
            at ``initial_pose`` with nav2's ``initial_cov_*`` spread.
        rng: the only source of randomness.
    """

    name = "amcl"
    supports_global_initialization = True

    def __init__(self, grid: OccupancyGrid, params: AmclParams, rng: np.random.Generator) -> None:
        self.params = params
        self.rng = rng
        self.field = LikelihoodField(
            grid, params.laser_likelihood_max_dist, interpolate=params.field_interpolation
        )
        self.particles: F64 = np.zeros((0, 3))
        self.weights: F64 = np.zeros(0)
        self._odom_ref: SE2 | None = None  # odom pose at the last filter update
        self._force = False
        self._resample_count = 0
        self.w_slow = 0.0
        self.w_fast = 0.0
        self._map_to_odom = SE2()
        self._last: PoseEstimate | None = None
        self._initialized = False
        self.updates = 0
        p = params
        self._alphas: Alphas = (p.alpha1, p.alpha2, p.alpha3, p.alpha4, p.alpha5)
        if p.set_initial_pose:
            ip = p.initial_pose
            self.set_initial_pose(SE2(ip.x, ip.y, ip.yaw))

    # ------------------------------------------------------------ protocol
    @property
    def map_to_odom(self) -> SE2:
        return self._map_to_odom

    @property
    def last_estimate(self) -> PoseEstimate | None:
        return self._last

    @property
    def initialized(self) -> bool:
        return self._initialized

    def set_initial_pose(self, pose: SE2, covariance: F64 | None = None) -> None:
        """nav2 ``initialPoseReceived``: ``max_particles`` drawn from N(pose, covariance)
        (default: ``initial_cov_xx``, ``initial_cov_yy``, ``initial_cov_aa``)."""
        p = self.params
        cov = (
            np.diag([p.initial_cov_xx, p.initial_cov_yy, p.initial_cov_aa])
            if covariance is None
            else np.asarray(covariance, dtype=np.float64).reshape(3, 3)
        )
        n = p.max_particles
        e = self.rng.multivariate_normal(np.zeros(3), cov, size=n, method="cholesky")
        parts = np.array([pose.x, pose.y, pose.yaw]) + e
        parts[:, 2] = (parts[:, 2] + math.pi) % (2.0 * math.pi) - math.pi
        self._reset(parts)

    def global_initialize(self) -> None:
        """nav2 ``reinitGlobalLocalization``: ``max_particles`` uniform over free cells and yaw."""
        free = self.field.free_xy
        if free.shape[0] == 0:
            raise LocalizationError("global initialization: the map has no free cell")
        n = self.params.max_particles
        idx = self.rng.integers(0, free.shape[0], size=n)
        self._reset(self._uniform(idx))

    def request_nomotion_update(self) -> None:
        """nav2 ``request_nomotion_update``: run the next update although the robot has not
        moved (a stopped robot relocalizing)."""
        self._force = True

    def _uniform(self, idx: NDArray[np.int64]) -> F64:
        free = self.field.free_xy
        res = self.field.res
        n = idx.shape[0]
        jitter = self.rng.uniform(-0.5 * res, 0.5 * res, size=(n, 2))
        yaw = self.rng.uniform(-math.pi, math.pi, size=n)
        return np.column_stack([free[idx] + jitter, yaw])

    def _reset(self, particles: F64) -> None:
        self.particles = particles
        self.weights = np.full(particles.shape[0], 1.0 / particles.shape[0])
        self.w_slow = self.w_fast = 0.0
        self._odom_ref = None
        self._force = True
        self._resample_count = 0
        self._initialized = True

    # -------------------------------------------------------------- update
    def _ranges(self, beams: BeamSet) -> tuple[float, float]:
        p = self.params
        lo = max(beams.range_min, p.laser_min_range) if p.laser_min_range > 0 else beams.range_min
        hi = min(beams.range_max, p.laser_max_range) if p.laser_max_range > 0 else beams.range_max
        return lo, hi

    def _sensor(self, beams: BeamSet, conv: bool) -> F64:
        p = self.params
        prob = p.laser_model_type is LaserModelType.LIKELIHOOD_FIELD_PROB
        lo, hi = self._ranges(beams)
        sub = subsample_beams(len(beams), p.max_beams, prob_model=prob)
        mask = np.zeros(len(beams), dtype=bool)
        mask[sub] = True
        mask &= beams.valid(lo, hi)
        ends = beams.endpoints_in_base(mask)
        skip = (
            BeamSkip(p.beam_skip_distance, p.beam_skip_threshold, p.beam_skip_error_threshold)
            if prob and p.do_beamskip and conv
            else None
        )
        return beam_log_likelihoods(
            self.field,
            self.particles,
            ends,
            z_hit=p.z_hit,
            z_rand=p.z_rand,
            sigma_hit=p.sigma_hit,
            range_max=hi,
            prob_model=prob,
            beam_skip=skip,
        )

    def _resample(self) -> None:
        p = self.params
        w = self.weights
        n_max = p.max_particles
        w_diff = max(0.0, 1.0 - self.w_fast / self.w_slow) if self.w_slow > 0.0 else 0.0
        # KLD: how many samples the sequential loop would draw, judged on a
        # random-order low-variance sample of the current posterior.
        cand = self.particles[systematic_resample(w, n_max, self.rng)]
        cand = cand[self.rng.permutation(cand.shape[0])]
        n = kld_sample_count(
            cand, pf_err=p.pf_err, pf_z=p.pf_z, min_particles=p.min_particles, max_particles=n_max
        )
        new = self.particles[systematic_resample(w, n, self.rng)]
        if w_diff > 0.0:
            rand = self.rng.random(n) < w_diff
            k = int(rand.sum())
            if k:
                new[rand] = self._uniform(self.rng.integers(0, self.field.free_xy.shape[0], size=k))
            self.w_slow = self.w_fast = 0.0
        self.particles = new
        self.weights = np.full(n, 1.0 / n)

    def update(self, observation: Observation, odom_pose: SE2) -> PoseEstimate | None:
        """Run nav2's laser update for ``observation`` taken at ``odom_pose`` (base in odom)."""
        if not self._initialized:
            raise LocalizationError("amcl: no initial pose (call set_initial_pose or global_initialize)")
        p = self.params
        if self._odom_ref is None:
            self._odom_ref = odom_pose
            self._force = True
        dx, dy, dyaw = se2_delta(self._odom_ref, odom_pose)
        moved = abs(dx) > p.update_min_d or abs(dy) > p.update_min_d or abs(dyaw) > p.update_min_a
        if not (moved or self._force):
            return None
        if moved:
            sampler = sample_omni if p.robot_model_type is RobotModelType.OMNI else sample_differential
            self.particles = sampler(
                self.particles, (dx, dy, dyaw), self._odom_ref.yaw, self._alphas, self.rng
            )
        self._odom_ref = odom_pose
        conv = converged(self.particles)
        logw = np.log(np.maximum(self.weights, 1e-300))
        for beams in observation.beams:
            logw = logw + self._sensor(beams, conv)
        # pf_update_sensor: w_avg of the unnormalized weights drives w_slow / w_fast
        shift = float(logw.max())
        unnorm = np.exp(logw - shift)
        total = float(unnorm.sum())
        w_avg = total / unnorm.size * math.exp(shift) if shift < 700.0 else math.inf
        if math.isfinite(w_avg) and w_avg > 0.0:
            self.w_slow = (
                w_avg if self.w_slow == 0.0 else self.w_slow + p.recovery_alpha_slow * (w_avg - self.w_slow)
            )
            self.w_fast = (
                w_avg if self.w_fast == 0.0 else self.w_fast + p.recovery_alpha_fast * (w_avg - self.w_fast)
            )
        self.weights = unnorm / total
        self._resample_count += 1
        resampled = self._resample_count % p.resample_interval == 0
        if resampled:
            self._resample()
        self._force = False
        self.updates += 1
        st = cluster_stats(self.particles, self.weights)
        pose = SE2(float(st.best_mean[0]), float(st.best_mean[1]), wrap_angle(float(st.best_mean[2])))
        self._map_to_odom = pose * odom_pose.inverse()
        est = PoseEstimate(
            stamp_s=observation.stamp_s,
            pose=pose,
            covariance=st.set_cov,
            map_to_odom=self._map_to_odom,
            odom_pose=odom_pose,
            mode=ConstraintMode.PARTICLES,
            info={
                "particles": float(self.particles.shape[0]),
                "clusters": float(st.clusters),
                "best_cluster_weight": st.best_weight,
                "resampled": float(resampled),
                "converged": float(converged(self.particles)),
            },
        )
        self._last = est
        return est
