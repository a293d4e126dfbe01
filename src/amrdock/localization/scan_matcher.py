"""Gauss-Newton scan-to-map localization with neo_localization2's behaviour and parameters.

Every ``loc_update_time`` (ms) :meth:`ScanMatcher.update`:

1. predicts the map pose from the odometry and the current ``map -> odom``;
2. solves the damped Gauss-Newton problem of neo_localization2 (maximize the
   mean squared map value under the scan points; ``solver_gain``,
   ``solver_damping``, ``solver_iterations``) from the prediction and from
   ``sample_rate`` seeds drawn around it with the current spread
   (``sample_std_xy``/``_yaw``), and keeps the best-scoring solution;
3. decides the constraint mode from the second-order map gradients under the
   points (``constrain_threshold``, ``constrain_threshold_yaw``, ``min_score``):
   2D (pose), 1D+yaw, 1D (one position direction) or 0D (odometry only), so
   that a featureless wall does not pull the pose along itself;
4. moves the estimate by ``update_gain`` of the correction in the constrained
   directions only (neo's exponential low pass);
5. shrinks the seed spread by ``confidence_gain`` when constrained, grows it
   with the distance travelled otherwise (``odometry_std_*``), clipped to
   ``[min_sample_std, max_sample_std]``.

Where this differs from neo_localization2, on purpose:

* **The map field.** neo blurs the occupancy grid with ``num_smooth`` 3x3
  Gaussian passes, whose maximum lies in the middle of a wall that is more
  than one cell thick and half a cell behind its face otherwise. Here the
  field is the profile that a one-cell surface line has after the same
  blurring (Gaussian of width ``sigma = sqrt(0.558 num_smooth)`` cells,
  amplitude ``1 / (sqrt(2 pi) sigma)``) but centred on the boundary between
  occupied and free cells (a signed distance field), which is where the lidar
  sees the surface. Values and gradients have neo's scale (and neo's
  gradient convention, half the metric gradient), so the solver parameters
  and ``min_score`` keep their meaning.
* **Constraint directions** come from the normals of the matched surfaces
  (``n n^T`` weighted by the second derivative), which distinguishes walls at
  +45 and -45 degrees (neo's ``(ddx, ddy)`` outer product does not).
* **The covariance** is not the spread of the seed solutions (which neo
  publishes) but an estimate of the actual error: a 3x3 covariance ``P`` of
  the map pose that grows with the odometry (``odometry_std_xy`` per metre,
  ``odometry_std_yaw`` per radian, lever arms included) and is reduced only
  in the constrained directions, with the gain actually applied
  (``K = update_gain`` in those directions, Joseph form). The covariance of
  one scan match is a cluster-robust sandwich of the point-to-surface
  problem: residuals are summed per surface patch (``correlation_length_m``
  x normal octant) because a patch shares its map error, leave-one-patch-out
  corrected, plus white range noise ``range_std_m`` as a conservative
  allowance for rigid errors (deskew, common map offsets) that leave no
  residual. Successive matches see the same patches,
  so their errors are correlated (``rho = exp(-distance / decorrelation_length_m)``;
  shorter than the patch size because beams sample a rasterized surface at
  other points after a few cells of travel);
  the low pass cannot average that away, and ``R`` enters with the
  steady-state weight of an AR(1) error, ``(1 + (1-g) rho) / (1 - (1-g) rho)``
  (so that standing still ``P`` converges to ``R`` itself). Along an
  unconstrained direction ``P`` keeps growing with the odometry: the
  covariance says what the robot does not know.
* **Weakly constrained directions** (``weak_constraints``, opt-in; off =
  neo): in the 1D modes neo leaves the second position direction to
  odometry. With the option the scan points whose own surface (normals from
  their scan neighbours) and map surface both face that direction measure
  it, with a Kalman gain from the match's variance along it, capped at
  ``update_gain`` — only when at least two such surfaces at different depths
  agree, within a 3-sigma gate. A featureless corridor is not pulled at all,
  also when it is not aligned with the grid (whose staircase would otherwise
  lock the pose to the raster); warehouse-v1's 24 m north corridor goes from
  2.4-2.6 to 1.2 cm p95 on held-out seeds. It is not the default because
  unmapped objects can still make it overconfident (see ``_weak_update``).
* **Solver damping of yaw** is ``solver_damping`` times the mean squared point
  range (neo adds the same number to all three rows), since a rotation moves
  points by their range; without it the yaw iteration oscillates by about
  +-2 mrad in a long corridor.
* **Speed**: ``max_points`` (default 300) evenly subsampled points, weighted
  so that the sums keep the full scan's scale; all seeds are solved at once.
* **No map tiles**: ``map_size`` and ``map_update_rate`` are accepted, but the
  field is computed once for the whole map (16 bytes per cell).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray
from scipy.ndimage import distance_transform_edt

from amrdock.geometry.se2 import SE2, wrap_angle
from amrdock.localization.correlative import correlative_search
from amrdock.localization.errors import LocalizationError
from amrdock.localization.global_search import global_search
from amrdock.localization.interfaces import ConstraintMode, PoseEstimate
from amrdock.localization.observation import Observation
from amrdock.localization.params import NeoLocalizationParams
from amrdock.maps.grid import OCCUPIED, OccupancyGrid

__all__ = ["ScanMatcher", "SurfaceField", "constraint_analysis"]

F64 = NDArray[np.float64]
_SMOOTH_VAR_CELLS2 = 0.558022  # variance (cells^2) of neo's 3x3 sigma-1 kernel, per pass
_SQRT_2PI = math.sqrt(2.0 * math.pi)


class SurfaceField:
    """The scan matcher's map field: neo-scaled Gaussian profile of the signed distance to surfaces.

    ``sdf`` (m) is positive in free or unknown cells and negative inside
    occupied ones, zero on their common boundary; it is stored at cell
    centres (float32) and bilinearly interpolated, its gradient being the
    interpolant's own (exact where the distance is linear, i.e. near a flat
    surface). ``map_downscale`` halvings coarsen the resolution as neo does.
    """

    def __init__(self, grid: OccupancyGrid, *, num_smooth: int, downscale: int = 0) -> None:
        occ = grid.data == OCCUPIED
        res = grid.resolution_m
        for _ in range(downscale):
            r2, c2 = occ.shape[0] // 2 * 2, occ.shape[1] // 2 * 2
            o = occ[:r2, :c2]
            occ = o[0::2, 0::2] | o[1::2, 0::2] | o[0::2, 1::2] | o[1::2, 1::2]
            res *= 2.0
        self.res = res
        self.ox, self.oy = grid.origin_xy
        # one cell of padding so that the four bilinear neighbours are always inside
        occ = np.pad(occ, 1, mode="edge")
        self.ox -= res
        self.oy -= res
        self.rows, self.cols = occ.shape
        if occ.any():
            d_out = distance_transform_edt(~occ)
            d_in = distance_transform_edt(occ)
            sdf = np.where(occ, -(d_in - 0.5), d_out - 0.5) * res
        else:
            sdf = np.full(occ.shape, 1e3)
        self.sdf: NDArray[np.float32] = np.ascontiguousarray(sdf.astype(np.float32))
        # per cell the bilinear corner data [v00, v10 - v00, v01, v11 - v01], 16 bytes that
        # one gather fetches (as complex128) instead of four scattered reads
        f = self.sdf.reshape(-1)
        c = self.cols
        nxt = np.concatenate([f[1:], f[-1:]])
        up = np.concatenate([f[c:], np.repeat(f[-1:], c)])
        upnxt = np.concatenate([up[1:], up[-1:]])
        quad = np.stack([f, nxt - f, up, upnxt - up], axis=1).astype(np.float32)
        self._quad = np.ascontiguousarray(quad).view(np.complex128).reshape(-1)
        self._gmax = np.array([self.cols - 1.001, self.rows - 1.001], dtype=np.float32)
        sigma_cells = max(0.5, math.sqrt(_SMOOTH_VAR_CELLS2 * num_smooth))
        self.sigma_m = sigma_cells * res
        self.amplitude = min(1.0, 1.0 / (_SQRT_2PI * sigma_cells))

    def lookup(self, x: F64, y: F64) -> tuple[F64, F64, F64]:
        """Bilinear ``(sdf_m, dsdf/dx, dsdf/dy)`` at map points ``x``, ``y`` (equal shapes);
        clamped at the map border as neo's ``bilinear_lookup``."""
        gx = np.clip((x - self.ox) * (1.0 / self.res) - 0.5, 0.0, self.cols - 1.001)
        gy = np.clip((y - self.oy) * (1.0 / self.res) - 0.5, 0.0, self.rows - 1.001)
        fx = np.floor(gx)
        fy = np.floor(gy)
        a = gx - fx
        b = gy - fy
        i = fy.astype(np.int32) * np.int32(self.cols) + fx.astype(np.int32)
        q = np.take(self._quad, i).view(np.float32).reshape(*i.shape, 4)
        v00, d0, v01, d1 = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
        top = v00 + d0 * a
        bot = v01 + d1 * a
        vert = bot - top
        inv = 1.0 / self.res
        return top + vert * b, (d0 + (d1 - d0) * b) * inv, vert * inv

    def lookup_complex(self, z: NDArray[np.complex64]) -> tuple[F64, F64, F64]:
        """:meth:`lookup` at map points given as ``x + i y`` (complex64, any shape); the
        solver's fast path (float32, one gather per point)."""
        off = np.complex64(complex(self.ox + 0.5 * self.res, self.oy + 0.5 * self.res))
        inv = np.float32(1.0 / self.res)
        g = (z - off) * inv
        gx = np.minimum(np.maximum(g.real, np.float32(0.0)), self._gmax[0])
        gy = np.minimum(np.maximum(g.imag, np.float32(0.0)), self._gmax[1])
        fx = np.floor(gx)
        fy = np.floor(gy)
        a = gx - fx
        b = gy - fy
        i = fy.astype(np.int32) * np.int32(self.cols) + fx.astype(np.int32)
        q = np.moveaxis(np.take(self._quad, i).view(np.float32).reshape(*i.shape, 4), -1, 0).copy()
        v00, d0, v01, d1 = q[0], q[1], q[2], q[3]
        top = v00 + d0 * a
        vert = v01 + d1 * a - top
        return top + vert * b, (d0 + (d1 - d0) * b) * inv, vert * inv

    def value(self, sdf: F64) -> F64:
        """Field value (neo scale) of signed distances ``sdf`` (m)."""
        out: F64 = self.amplitude * np.exp(-(sdf * sdf) / (2.0 * self.sigma_m**2))
        return out


def _solve(
    field: SurfaceField,
    pts: F64,
    wpt: F64,
    poses: F64,
    *,
    iterations: int,
    gain: float,
    damping: float,
    tol: float = 1e-6,
) -> tuple[F64, F64]:
    """neo's ``Solver::solve`` repeated ``iterations`` times for all seeds at once.

    ``G = sum w J v`` and ``H = sum w J J^T + damping I`` with ``J`` the
    derivative of the field value (neo's gradient convention, half the metric
    one) with respect to the pose; step ``gain H^-1 G``. A seed stops early
    once its step is below ``tol`` (m and rad), which changes the result by
    less than ``tol``.

    Args:
        pts: ``(P, 2)`` points in the base frame; ``wpt``: ``(P,)`` point weights.
        poses: ``(S, 3)`` start poses in ``map``.

    Returns:
        ``(S, 3)`` poses and ``(S,)`` scores ``sqrt(sum w v^2 / sum w)`` at them.
    """
    poses = poses.copy()
    # the per-point work runs in float32 / complex64 (map coordinates to ~2 um), poses in float64
    f32, c64 = np.float32, np.complex64
    pc = (pts[:, 0] + 1j * pts[:, 1]).astype(c64)[None, :]
    uniform = bool(np.all(wpt == wpt[0])) if wpt.size else True
    w_scalar = float(wpt[0]) if wpt.size else 1.0
    w32 = wpt.astype(f32)[None, :, None]
    inv2s2 = f32(1.0 / (2.0 * field.sigma_m**2))
    k_dv = f32(-0.5 / field.sigma_m**2)
    amp = f32(field.amplitude)
    # neo adds the same damping to all three rows; a rotation moves points by their range,
    # so yaw is damped per metre of point motion (x mean squared range) to keep its step stable
    lever2 = float(np.average(pts[:, 0] ** 2 + pts[:, 1] ** 2, weights=wpt)) if pts.size else 1.0
    eye = np.diag([damping, damping, damping * max(lever2, 1e-6)])
    active = np.arange(poses.shape[0])
    jac = np.empty((poses.shape[0], pts.shape[0], 3), dtype=f32)
    for _ in range(iterations):
        cur = poses[active]
        r = pc * np.exp(1j * cur[:, 2]).astype(c64)[:, None]  # rotated points (S, P)
        sdf, gx, gy = field.lookup_complex(r + (cur[:, 0] + 1j * cur[:, 1]).astype(c64)[:, None])
        v = amp * np.exp(-sdf * sdf * inv2s2)
        dv = (k_dv * sdf) * v
        j = jac[: active.size]
        jx, jy = j[:, :, 0], j[:, :, 1]
        np.multiply(dv, gx, out=jx)
        np.multiply(dv, gy, out=jy)
        np.subtract(r.real * jy, r.imag * jx, out=j[:, :, 2])
        if uniform:
            jt = j.transpose(0, 2, 1)
            h = w_scalar * (jt @ j).astype(np.float64) + eye
            g = w_scalar * (jt @ v[:, :, None]).astype(np.float64)
        else:
            jt = (j * w32).transpose(0, 2, 1)
            h = (jt @ j).astype(np.float64) + eye
            g = (jt @ v[:, :, None]).astype(np.float64)
        step = gain * np.linalg.solve(h, g)[:, :, 0]
        poses[active] = cur + step
        moving = np.abs(step).max(axis=1) > tol
        if not moving.all():
            active = active[moving]
            if active.size == 0:
                break
    z = (
        pc * np.exp(1j * poses[:, 2]).astype(c64)[:, None]
        + (poses[:, 0] + 1j * poses[:, 1]).astype(c64)[:, None]
    )
    sdf_end, _, _ = field.lookup_complex(z)
    v_end = field.value(np.asarray(sdf_end, dtype=np.float64))
    score = np.sqrt((wpt[None, :] * v_end * v_end).sum(1) / wpt.sum())
    poses[:, 2] = (poses[:, 2] + math.pi) % (2.0 * math.pi) - math.pi
    return poses, score


def constraint_analysis(
    field: SurfaceField, pts: F64, wpt: F64, pose: F64
) -> tuple[F64, F64, float, F64, F64, F64]:
    """Geometry of a match at ``pose`` ``(3,)`` for points ``pts`` ``(P, 2)`` (base) with weights ``wpt``.

    Returns:
        ``grad_std_uv`` ``(2,)`` (descending) and ``eigvecs`` ``(2, 2)`` (columns)
        of the mean second-order-gradient matrix of the position (neo scale),
        ``grad_std_yaw``, then the per-point map-frame points ``q`` ``(P, 2)``,
        unit surface normals ``n`` ``(P, 2)`` and signed distances ``(P,)`` (m).
    """
    c, s = math.cos(float(pose[2])), math.sin(float(pose[2]))
    rx = c * pts[:, 0] - s * pts[:, 1]
    ry = s * pts[:, 0] + c * pts[:, 1]
    qx, qy = float(pose[0]) + rx, float(pose[1]) + ry
    sdf, gx, gy = field.lookup(qx, qy)
    norm = np.maximum(np.hypot(gx, gy), 1e-9)
    nx, ny = gx / norm, gy / norm
    v = field.value(sdf)
    s2 = field.sigma_m**2
    v2 = v * (sdf * sdf / s2 - 1.0) / s2  # d2v/ds2 along the normal
    dd = v2 * field.res / 8.0  # neo's calc_gradient2 scale
    wsum = float(wpt.sum())
    m = np.empty((2, 2))
    m[0, 0] = float((wpt * dd * dd * nx * nx).sum()) / wsum
    m[1, 1] = float((wpt * dd * dd * ny * ny).sum()) / wsum
    m[0, 1] = m[1, 0] = float((wpt * dd * dd * nx * ny).sum()) / wsum
    evals, evecs = np.linalg.eigh(m)
    order = np.argsort(evals)[::-1]
    grad_uv = np.sqrt(np.maximum(evals[order], 0.0))
    arm = rx * ny - ry * nx
    grad_yaw = math.sqrt(float((wpt * (dd * arm) ** 2).sum()) / wsum)
    return (
        grad_uv,
        evecs[:, order],
        grad_yaw,
        np.stack([qx, qy], axis=1),
        np.stack([nx, ny], axis=1),
        np.asarray(sdf, dtype=np.float64),
    )


def scan_normals(
    cloud: F64,
    idx: NDArray[np.int64],
    *,
    half_window: int = 6,
    radius_m: float = 0.3,
    max_flatness: float = 0.15,
) -> F64:
    """Unit surface normals ``(P, 2)`` of the scan at the points ``cloud[idx]``, by principal
    components of their neighbours in scan order (``idx - half_window .. idx + half_window``
    within ``radius_m``); ``cloud`` ``(N, 2)`` in any one frame (m).

    Clouds and scans keep each lidar's beams in angular order, so index neighbours are
    the point's neighbours on its surface; across a depth jump or in a cloud that is
    not in scan order they fail the radius test. NaN where fewer than 3 neighbours
    remain or where they do not form a line (smaller / larger eigenvalue above
    ``max_flatness``: a corner, clutter, noise). The sign of a normal is arbitrary.
    """
    out = np.full((idx.shape[0], 2), np.nan)
    n_pts = cloud.shape[0]
    if n_pts < 3 or idx.shape[0] == 0:
        return out
    nb_idx = idx[:, None] + np.arange(-half_window, half_window + 1)[None, :]
    inside = (nb_idx >= 0) & (nb_idx < n_pts)
    nb = cloud[np.clip(nb_idx, 0, n_pts - 1)]  # (P, W, 2)
    near = inside & (((nb - cloud[idx][:, None, :]) ** 2).sum(axis=2) <= radius_m * radius_m)
    cnt = near.sum(axis=1)
    wn = near[:, :, None].astype(np.float64)
    mean = (nb * wn).sum(axis=1) / np.maximum(cnt, 1)[:, None]
    d = (nb - mean[:, None, :]) * wn
    sxx = (d[:, :, 0] ** 2).sum(axis=1)
    syy = (d[:, :, 1] ** 2).sum(axis=1)
    sxy = (d[:, :, 0] * d[:, :, 1]).sum(axis=1)
    half_tr = 0.5 * (sxx + syy)
    disc = np.sqrt(np.maximum(0.25 * (sxx - syy) ** 2 + sxy**2, 0.0))
    lo, hi = half_tr - disc, half_tr + disc
    # eigenvector of the smaller eigenvalue (the normal): (sxy, lo - sxx), or
    # (lo - syy, sxy) when that vanishes (axis-aligned neighbourhoods)
    nx, ny = sxy, lo - sxx
    alt = np.abs(nx) + np.abs(ny) <= 1e-12 * np.maximum(hi, 1e-300)
    nx = np.where(alt, lo - syy, nx)
    ny = np.where(alt, sxy, ny)
    norm = np.hypot(nx, ny)
    ok = (cnt >= 3) & (hi > 0.0) & (lo <= max_flatness * hi) & (norm > 0.0)
    out[ok, 0] = nx[ok] / norm[ok]
    out[ok, 1] = ny[ok] / norm[ok]
    return out


class _Match(NamedTuple):
    """Per-point geometry of the best match (:func:`constraint_analysis`), ``map`` frame."""

    q: F64  # (P, 2) scan points (m)
    normals: F64  # (P, 2) unit surface normals
    sdf: F64  # (P,) signed distances to the surface (m)


class ScanMatcher:
    """neo_localization2-style localizer (see the module docstring).

    Args:
        grid: the map.
        params: ``neo_localization2_node`` parameters; with ``set_initial_pose``
            it starts at ``initial_pose`` (spread at the maximum).
        rng: the only source of randomness (seed sampling).
    """

    name = "scan_matcher"
    supports_global_initialization = True  # a whole-map correlative search (:func:`global_search`)

    def __init__(self, grid: OccupancyGrid, params: NeoLocalizationParams, rng: np.random.Generator) -> None:
        self.params = params
        self.rng = rng
        self.field = SurfaceField(grid, num_smooth=params.num_smooth, downscale=params.map_downscale)
        self.sample_std_xy = params.max_sample_std_xy
        self.sample_std_yaw = params.max_sample_std_yaw
        self._pose_prior: SE2 | None = None  # pending initial pose (map)
        self._map_to_odom = SE2()
        self._initialized = False
        self._search_pending = False  # run a correlative search at the next update
        # a relocalization request for the next update: ("local", window_xy_m, window_yaw_rad)
        # or ("global", 0, 0); its match replaces the pose outright (gain 1)
        self._reloc: tuple[str, float, float] | None = None
        self._last_odom: SE2 | None = None
        self._last_update_s: float | None = None
        self._last: PoseEstimate | None = None
        self.P: F64 = np.diag([params.max_sample_std_xy**2] * 2 + [params.max_sample_std_yaw**2])
        self.updates = 0
        if params.set_initial_pose:
            ip = params.initial_pose
            self.set_initial_pose(SE2(ip.x, ip.y, ip.yaw))

    # ------------------------------------------------------------ protocol
    @property
    def map_to_odom(self) -> SE2:
        return self._map_to_odom

    @property
    def last_estimate(self) -> PoseEstimate | None:
        return self._last

    def set_initial_pose(self, pose: SE2, covariance: F64 | None = None) -> None:
        """neo ``pose_callback``: jump to ``pose``, seed spread back to its maximum.
        ``covariance`` ``(3, 3)`` initializes ``P`` (default: the maximum spread squared)."""
        p = self.params
        self._pose_prior = pose
        self.sample_std_xy = p.max_sample_std_xy
        self.sample_std_yaw = p.max_sample_std_yaw
        self.P = (
            np.diag([p.max_sample_std_xy**2] * 2 + [p.max_sample_std_yaw**2])
            if covariance is None
            else np.asarray(covariance, dtype=np.float64).reshape(3, 3).copy()
        )
        self._initialized = True
        self._last_update_s = None
        self._search_pending = True

    def global_initialize(self) -> None:
        """Forget the pose: the next update searches the whole map (:func:`global_search`) and
        takes the best match outright; ``P`` and the seed spread go back to their maximum."""
        if not self._initialized:
            self.set_initial_pose(SE2())
        self._reset_spread()
        self._reloc = ("global", 0.0, 0.0)

    def relocalize(self, window_xy_m: float, window_yaw_rad: float) -> None:
        """Search ``+-window_xy_m`` (m) / ``+-window_yaw_rad`` (rad) around the current pose at the
        next update (a widened correlative search) and take the best match outright."""
        self._reset_spread()
        self._reloc = ("local", float(window_xy_m), float(window_yaw_rad))

    def _reset_spread(self) -> None:
        p = self.params
        self.sample_std_xy = p.max_sample_std_xy
        self.sample_std_yaw = p.max_sample_std_yaw
        self.P = np.diag([p.max_sample_std_xy**2] * 2 + [p.max_sample_std_yaw**2])
        self._last_update_s = None

    # -------------------------------------------------------------- update
    def _points(self, observation: Observation) -> tuple[F64, F64, F64]:
        """``(used points (P, 2), their weights (P,), all points (N, 2))``, base frame (m)."""
        pts = observation.points_in_base()
        n = pts.shape[0]
        k = self.params.max_points
        if k and n > k:
            idx = np.round(np.linspace(0, n - 1, k)).astype(np.int64)
            return pts[idx], np.full(k, n / k), pts
        return pts, np.ones(n), pts

    def _predict_cov(self, odom_pose: SE2) -> None:
        """Grow ``P`` by the odometry increment since the last update (lever arms included)."""
        p = self.params
        if self._last_odom is None:
            return
        inc = self._last_odom.inverse() * odom_pose
        d = math.hypot(inc.x, inc.y)
        r = abs(inc.yaw)
        if d == 0.0 and r == 0.0:
            return
        yaw_map = (self._map_to_odom * self._last_odom).yaw
        c, s = math.cos(yaw_map), math.sin(yaw_map)
        dxm, dym = c * inc.x - s * inc.y, s * inc.x + c * inc.y
        f = np.array([[1.0, 0.0, -dym], [0.0, 1.0, dxm], [0.0, 0.0, 1.0]])
        q = np.diag(
            [(p.odometry_std_xy * d) ** 2, (p.odometry_std_xy * d) ** 2, (p.odometry_std_yaw * r) ** 2]
        )
        rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        self.P = f @ self.P @ f.T + rot @ q @ rot.T

    def _match_covariance(self, q: F64, n: F64, sdf: F64, pose: F64, basis: F64) -> F64:
        """Covariance ``(k, k)`` of the match in the measured directions ``basis`` ``(3, k)``.

        Cluster-robust sandwich ``A^-1 M A^-1`` of the point-to-surface problem at the
        solution: ``A = sum w a a^T`` with ``a = [n, (q - t) x n]`` projected on ``basis``
        and inlier weights ``w = exp(-sdf^2 / (2 sigma^2))``; ``M`` sums the residual
        scores ``w sdf a`` per surface patch (``correlation_length_m`` cells x normal
        octant) before taking outer products, so errors shared by a patch (map
        quantization, unmapped objects) count once per patch; each patch's score is
        mapped through ``(A - A_g)^-1`` (leave-one-patch-out jackknife, "CR3"), so a
        dominant patch cannot hide its own error. ``range_std_m^2 A^-1`` (white range
        noise) is added on top, a conservative allowance for rigid errors that leave
        no residual.
        """
        p = self.params
        w = np.exp(-(sdf * sdf) / (2.0 * self.field.sigma_m**2))
        rel = q - pose[None, :2]
        a = np.column_stack([n[:, 0], n[:, 1], rel[:, 0] * n[:, 1] - rel[:, 1] * n[:, 0]])
        au = a @ basis  # (P, k)
        k = au.shape[1]
        info = (au * w[:, None]).T @ au
        length = p.correlation_length_m
        octant = np.floor((np.arctan2(n[:, 1], n[:, 0]) + math.pi) / (math.pi / 4.0)).astype(np.int64) % 8
        cell = np.floor(q / length).astype(np.int64)
        cell -= cell.min(axis=0)
        key = (cell[:, 0] * (int(cell[:, 1].max()) + 1) + cell[:, 1]) * 8 + octant
        _, grp = np.unique(key, return_inverse=True)
        groups = int(grp.max()) + 1 if grp.size else 0
        score = au * (w * sdf)[:, None]
        sums = np.stack([np.bincount(grp, weights=score[:, j], minlength=groups) for j in range(k)], axis=1)
        # leave-one-patch-out (jackknife, "CR3"): a patch that carries much of the
        # information pulls the fit towards itself and hides its own error; its score is
        # scaled back up by (A - A_g)^-1 instead of A^-1
        wa = au * w[:, None]
        a_g = np.zeros((groups, k, k))
        for i in range(k):
            for j in range(i, k):
                a_g[:, i, j] = a_g[:, j, i] = np.bincount(grp, weights=wa[:, i] * au[:, j], minlength=groups)
        ridge = 1e-9 * np.trace(info) * np.eye(k)
        loo = np.linalg.solve((info - a_g) + ridge, sums[:, :, None])[:, :, 0]  # (G, k)
        inv = np.linalg.pinv(info)
        # + white range noise: the residuals already contain it, so this is deliberately
        # conservative; it stands in for what residuals cannot show (deskew errors and map
        # errors that move the whole scan rigidly). Without it the corridor and standing
        # still come out over-confident (NEES 2.1-2.5 per dof on warehouse-v1).
        out: F64 = loo.T @ loo * ((groups - 1) / max(groups, 1)) + p.range_std_m**2 * inv
        return out

    def _weak_update(self, new: F64, v: F64, cloud: F64, *, u: float, rho: float) -> F64:
        """Kalman update along the weakly constrained direction ``v`` ``(2,)`` (1D modes).

        neo leaves the direction below ``constrain_threshold`` to odometry. Here the
        points of ``cloud`` ``(N, 2)`` (base, m; all of them, such points are few)
        that are inliers at ``new`` (``|sdf| < 2 sigma``) and whose map surface *and*
        scan surface face ``v`` (``|n . v| > 0.5`` for both; scan normals from the
        point's neighbours in scan order, :func:`scan_normals`) measure the position
        along ``v``: the least-squares optimum of their point-to-surface residuals
        along ``v`` from the pose ``new`` ``(3,)`` (one Newton step, at most
        ``sigma``), with the cluster-robust variance ``R_v`` looked up at that
        optimum and at least ``res^2 / 12`` per surface (the map's own representation
        error, which no residual shows). The scan decides which points may speak
        because a straight wall that is not aligned with the grid has a staircase in
        the map whose steps face ``v`` (a featureless corridor 5 deg off the grid was
        pulled 29 cm); a straight wall's scan normals never face ``v``. Nothing
        happens unless at least two surfaces at different depths along ``v`` speak
        (one alone may be an unmapped object in front of a mapped one) and the
        innovation is within 3 sigma of ``P_v + R_v``. Gain ``g = P_v / (P_v + R_v)``,
        at most ``update_gain``; ``P`` is updated with the AR(1) weight of ``g`` (so
        repeated matches of one view bring ``P_v`` down to ``R_v``, not to zero) and
        ``P`` is left alone where the update would let ``P_v`` grow. Returns the new
        pose ``(3,)``; updates ``P``.

        Known limits (why it is opt-in): agreement is judged by depth clusters and
        1 m patches with equal point weights, so an unmapped object in front of the
        surface that carries most of the points, two unmapped objects with the same
        offset, an occluder that splits one mapped surface in two, or pillars on a
        regular pitch (which share their sub-cell offset) can still pull the pose by
        4-10 times its claimed deviation along ``v`` (adversarial review); and the
        3-sigma gate can lock the update out once odometry has drifted more than
        ``odometry_std_xy`` says. neo's behaviour (off) never claims to know ``v``.
        """
        sigma = self.field.sigma_m
        ones = np.ones(cloud.shape[0])
        _, _, _, q, n, sdf = constraint_analysis(self.field, cloud, ones, new)
        cand = np.flatnonzero((np.abs(n @ v) > 0.5) & (np.abs(sdf) < 2.0 * sigma))
        if cand.size < 3:
            return new
        ns = scan_normals(cloud, cand)
        c, s_ = math.cos(float(new[2])), math.sin(float(new[2]))
        ns_v = (c * ns[:, 0] - s_ * ns[:, 1]) * v[0] + (s_ * ns[:, 0] + c * ns[:, 1]) * v[1]
        sel = cand[np.abs(ns_v) > 0.5]  # NaN normals compare False
        if sel.size < 3:
            return new
        q, n, sdf = q[sel], n[sel], sdf[sel]
        w = np.exp(-(sdf * sdf) / (2.0 * sigma**2))
        av = n @ v  # d(sdf) / d(shift along v) per point
        info = float((w * av * av).sum())
        if not info > 1e-6 * float(w.sum()):
            return new
        step = -float((w * av * sdf).sum()) / info
        if not (math.isfinite(step) and abs(step) <= sigma):  # beyond the linear range of the field
            return new
        e = np.array([v[0], v[1], 0.0])
        at = new + step * e
        q_at = q + step * v
        sdf_at, _, _ = self.field.lookup(q_at[:, 0], q_at[:, 1])
        r_v = float(
            self._match_covariance(q_at, n, np.asarray(sdf_at, dtype=np.float64), at, e[:, None])[0, 0]
        )
        # surfaces facing v at different depths along v are independent witnesses; one
        # alone cannot tell a position error from an unmapped object in front of it
        depth = np.sort(q_at @ v)
        surfaces = 1 + int((np.diff(depth) > 2.0 * sigma).sum())
        if surfaces < 2:
            return new
        # and each may be off by the map's own representation error, which no residual
        # shows: at least res^2 / 12 per surface
        r_v = max(r_v, self.field.res**2 / 12.0 / surfaces)
        s_p = float(e @ self.P @ e)
        if not (math.isfinite(r_v) and r_v > 0.0 and s_p > 0.0):
            return new
        if step * step > 9.0 * (s_p + r_v):  # 3-sigma innovation gate
            return new
        g = min(s_p / (s_p + r_v), u)
        f = (1.0 + (1.0 - g) * rho) / max(1.0 - (1.0 - g) * rho, 1e-9)
        kv = g * np.outer(e, e)
        ikv = np.eye(3) - kv
        p_new = ikv @ self.P @ ikv.T + f * g * g * r_v * np.outer(e, e)
        if float(e @ p_new @ e) <= s_p:  # else: nothing new to learn (standing still), P stays
            self.P = p_new
        out: F64 = new + g * step * e
        return out

    def update(self, observation: Observation, odom_pose: SE2) -> PoseEstimate | None:
        """Run one neo localization update if ``loc_update_time`` has passed since the last one.

        ``odom_pose`` is the base pose in ``odom`` at ``observation.stamp_s``.
        Returns ``None`` when no update is due or the scan has fewer than
        ``min_points`` points.
        """
        if not self._initialized:
            raise LocalizationError("scan_matcher: no initial pose (call set_initial_pose)")
        p = self.params
        t = observation.stamp_s
        if self._last_update_s is not None and t - self._last_update_s < p.update_period_s - 1e-6:
            return None
        if self._pose_prior is not None:
            self._map_to_odom = self._pose_prior * odom_pose.inverse()
            self._pose_prior = None
            self._last_odom = odom_pose
        pts, wpt, pts_all = self._points(observation)
        n_all = pts_all.shape[0]
        if n_all < p.min_points:
            return None
        self._last_update_s = t
        last_odom = self._last_odom if self._last_odom is not None else odom_pose
        self._predict_cov(odom_pose)
        inc = last_odom.inverse() * odom_pose
        dist_moved = math.hypot(inc.x, inc.y)
        rad_rotated = abs(inc.yaw)

        pred_a = (self._map_to_odom * odom_pose).as_array()
        seeds = self._seeds(pred_a)
        reloc, self._reloc = self._reloc, None
        if reloc is not None:
            seeds = np.vstack([seeds, self._relocalization_seeds(reloc, pred_a, pts)])
        elif (self._search_pending or p.search_every_update) and p.correlative_search:
            seeds = np.vstack([seeds, self._search(pred_a, pts)])
        sols, scores = _solve(
            self.field,
            pts,
            wpt,
            seeds,
            iterations=p.solver_iterations,
            gain=p.solver_gain,
            damping=p.solver_damping,
        )
        best = int(np.argmax(scores))
        best_score = float(scores[best])
        best_pose = sols[best]
        grad_uv, evecs, grad_yaw, q, nrm, sdf_best = constraint_analysis(self.field, pts, wpt, best_pose)
        mode = self._constraint_mode(best_score, grad_uv, grad_yaw)
        self._search_pending = mode is ConstraintMode.NONE  # search again while lost

        new = pred_a.copy()
        if mode is not ConstraintMode.NONE:
            new = self._correct(
                pred_a,
                best_pose,
                mode,
                evecs,
                match=_Match(q=q, normals=nrm, sdf=sdf_best),
                cloud=pts_all,
                dist_moved=dist_moved,
                gain=1.0 if reloc is not None else None,
            )
        self.P = 0.5 * (self.P + self.P.T)
        new_pose = SE2(float(new[0]), float(new[1]), wrap_angle(float(new[2])))
        self._map_to_odom = new_pose * odom_pose.inverse()
        self._adapt_spread(mode, dist_moved=dist_moved, rad_rotated=rad_rotated)

        self._last_odom = odom_pose
        self.updates += 1
        self._last = self._estimate(
            t,
            new_pose,
            odom_pose,
            mode=mode,
            score=best_score,
            grad_uv=grad_uv,
            grad_yaw=grad_yaw,
            n_points=n_all,
            sols=sols,
        )
        return self._last

    def _search(self, pred: F64, pts: F64) -> F64:
        """A correlative-search seed ``(1, 3)`` within 3 sigma of ``P`` around ``pred``
        (with ``search_every_update`` at least 3 seed spreads; capped at the search windows;
        at least 5 cm and 1 deg)."""
        p = self.params
        sd = np.sqrt(np.maximum(np.diag(self.P), 0.0))
        sxy, syaw = max(sd[0], sd[1]), sd[2]
        if p.search_every_update:
            sxy, syaw = max(sxy, self.sample_std_xy), max(syaw, self.sample_std_yaw)
        wxy = float(np.clip(3.0 * sxy, 0.05, p.search_window_xy_m))
        wyaw = float(np.clip(3.0 * syaw, math.radians(1.0), p.search_window_yaw_rad))
        f = self.field
        best, _ = correlative_search(
            f.sdf, (f.ox, f.oy), f.res, pts, pred, window_xy_m=wxy, window_yaw_rad=wyaw
        )
        return best[None, :]

    def _relocalization_seeds(self, reloc: tuple[str, float, float], pred: F64, pts: F64) -> F64:
        """Seeds ``(K, 3)`` of a relocalization request: the whole map's best candidates
        (``"global"``) or one correlative search over the request's window (``"local"``)."""
        kind, wxy, wyaw = reloc
        f = self.field
        if kind == "global":
            poses, _ = global_search(f.sdf, (f.ox, f.oy), f.res, pts)
            return poses if poses.shape[0] else pred[None, :]
        best, _ = correlative_search(
            f.sdf, (f.ox, f.oy), f.res, pts, pred, window_xy_m=wxy, window_yaw_rad=wyaw
        )
        return best[None, :]

    def _seeds(self, pred: F64) -> F64:
        """Solver start poses ``(sample_rate + 1, 3)`` ``(x_m, y_m, yaw_rad)`` in ``map``:
        the prediction ``pred`` ``(3,)`` first, then ``sample_rate`` draws around it with
        the current spread (``sample_std_xy``, ``sample_std_yaw``) from ``rng``."""
        p = self.params
        seeds = np.empty((p.sample_rate + 1, 3))
        seeds[0] = pred
        if p.sample_rate:
            e = self.rng.standard_normal((p.sample_rate, 3))
            seeds[1:, :2] = pred[:2] + e[:, :2] * self.sample_std_xy
            seeds[1:, 2] = pred[2] + e[:, 2] * self.sample_std_yaw
        return seeds

    def _constraint_mode(self, score: float, grad_uv: F64, grad_yaw: float) -> ConstraintMode:
        """neo's constraint decision from the best solution's ``score`` and the second-order
        map gradients under the points (``grad_uv`` ``(2,)``, strongest first; ``grad_yaw``)."""
        p = self.params
        if not (score > p.min_score and grad_uv[0] > p.constrain_threshold):
            return ConstraintMode.NONE
        if grad_uv[1] > p.constrain_threshold:
            return ConstraintMode.TWO_D
        if grad_yaw > p.constrain_threshold_yaw:
            return ConstraintMode.ONE_D_YAW
        return ConstraintMode.ONE_D

    def _correct(
        self,
        pred: F64,
        best: F64,
        mode: ConstraintMode,
        evecs: F64,
        *,
        match: _Match,
        cloud: F64,
        dist_moved: float,
        gain: float | None = None,
    ) -> F64:
        """Low-pass correction of the predicted map pose ``pred`` ``(3,)`` towards the match
        ``best`` ``(3,)`` in the directions ``mode`` constrains; updates ``P``.

        ``evecs`` ``(2, 2)``: the position eigen-directions (columns, strongest first) of
        the constraint analysis; ``match``: its surface points, normals and signed
        distances at ``best``; ``cloud`` ``(N, 2)``: all scan points (base, m) for the
        optional weak-direction update; ``dist_moved`` (m) since the last update.
        ``gain``: the low pass's gain for this update (default ``update_gain``; 1 after a
        relocalization, whose match replaces the pose).
        Returns the corrected pose ``(3,)`` (yaw not wrapped). ``mode`` is not ``NONE``.
        """
        p = self.params
        u = p.update_gain if gain is None else gain
        delta = best - pred
        delta[2] = wrap_angle(float(delta[2]))
        if mode is ConstraintMode.TWO_D:
            basis = np.eye(3)
        else:
            e0 = evecs[:, 0]
            cols = [np.array([e0[0], e0[1], 0.0])]
            if mode is ConstraintMode.ONE_D_YAW:
                cols.append(np.array([0.0, 0.0, 1.0]))
            basis = np.column_stack(cols)
        proj = basis @ basis.T
        # the match error is correlated with the previous one by rho (patches still in
        # view); a low pass of gain u passes an AR(1) error of correlation rho with the
        # steady-state weight (1 + (1-u) rho) / (1 - (1-u) rho) times the white one
        rho = math.exp(-dist_moved / p.decorrelation_length_m)
        f = (1.0 + (1.0 - u) * rho) / max(1.0 - (1.0 - u) * rho, 1e-9)
        new: F64 = pred + u * (proj @ delta)
        r_u = self._match_covariance(match.q, match.normals, match.sdf, best, basis)
        k = u * proj
        ik = np.eye(3) - k
        self.P = ik @ self.P @ ik.T + f * (k @ basis @ r_u @ basis.T @ k.T)
        if mode is not ConstraintMode.TWO_D and p.weak_constraints:
            new = self._weak_update(new, evecs[:, 1], cloud, u=u, rho=rho)
        return new

    def _adapt_spread(self, mode: ConstraintMode, *, dist_moved: float, rad_rotated: float) -> None:
        """neo's seed spread: shrink by ``confidence_gain`` in constrained directions, grow
        with the motion (m, rad) since the last update otherwise, clip to the min/max."""
        p = self.params
        if mode is ConstraintMode.TWO_D:
            self.sample_std_xy *= 1.0 - p.confidence_gain
        else:
            self.sample_std_xy += dist_moved * p.odometry_std_xy
        if mode in (ConstraintMode.TWO_D, ConstraintMode.ONE_D_YAW):
            self.sample_std_yaw *= 1.0 - p.confidence_gain
        else:
            self.sample_std_yaw += rad_rotated * p.odometry_std_yaw
        self.sample_std_xy = min(max(self.sample_std_xy, p.min_sample_std_xy), p.max_sample_std_xy)
        self.sample_std_yaw = min(max(self.sample_std_yaw, p.min_sample_std_yaw), p.max_sample_std_yaw)

    def _estimate(
        self,
        stamp_s: float,
        pose: SE2,
        odom_pose: SE2,
        *,
        mode: ConstraintMode,
        score: float,
        grad_uv: F64,
        grad_yaw: float,
        n_points: int,
        sols: F64,
    ) -> PoseEstimate:
        """The published estimate: ``pose`` (base in ``map``) with ``P``, the current
        ``map -> odom``, ``odom_pose`` (base in ``odom``) and diagnostics in ``info``
        (match ``score``, constraint gradients, scan point count, seed spread and the
        variance of the seed solutions ``sols`` ``(S, 3)``)."""
        spread = np.cov(sols.T) if sols.shape[0] > 1 else np.zeros((3, 3))
        return PoseEstimate(
            stamp_s=stamp_s,
            pose=pose,
            covariance=self.P.copy(),
            map_to_odom=self._map_to_odom,
            odom_pose=odom_pose,
            mode=mode,
            info={
                "score": score,
                "grad_u": float(grad_uv[0]),
                "grad_v": float(grad_uv[1]),
                "grad_yaw": grad_yaw,
                "points": float(n_points),
                "sample_std_xy": self.sample_std_xy,
                "sample_std_yaw": self.sample_std_yaw,
                "seed_var_x": float(spread[0, 0]),
                "seed_var_y": float(spread[1, 1]),
                "seed_var_yaw": float(spread[2, 2]),
            },
        )
