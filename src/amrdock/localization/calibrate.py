"""Odometry calibration from a log: laser-odometry latency, scale errors and drift.

Consecutive scans are matched to each other (point-to-line ICP, seeded with the
odometry increment), which measures the robot's true motion between them
without a map. Against the odometry's own increments that gives:

* **latency** ``latency_s``: the shift ``tau`` (s) at which the odometry read at
  ``stamp + tau`` agrees best with the scans' rotation increments (the
  odometry-derived angular velocity against the scan-derived one; the rotation
  scale is fitted at every ``tau``, so a scale error does not bias it). The
  same convention as ``amrdock localize --odom-time-offset`` (the odometry
  that belongs to a scan stamped ``t`` is the one logged at ``t + tau``).
* **translation scale** ``trans_scale``: odometry distance per true metre,
  the regression of the odometry translation vectors on the matched ones
  (``1.03`` = odometry 3 % long);
* **rotation scale** ``rot_scale`` (odometry radians per true radian) and
  **yaw drift** ``yaw_drift_rad_per_m`` (odometry yaw error per metre driven),
  one joint regression of the odometry's yaw increments on the matched yaw
  increments and the distance;
* the **random** remainder after those: ``trans_noise_per_m`` (per axis, per
  metre of travel), ``yaw_noise_per_m`` (rad per metre) and
  ``rot_noise_per_rad`` (per radian turned), from a non-negative fit of the
  squared residuals on a constant (the scan matcher's own error), the squared
  rotation and the squared distance of each pair; the constant is
  ``match_noise_m``, the scan-to-scan matches' own error per axis.

Every figure comes with a bootstrap standard deviation over the scan pairs.
:func:`required_params` turns a calibration into the localizer noise it
implies and :func:`check_params` compares it with configured parameters,
returning warnings that name the parameter and the value to set.

Frames: scan points are ``(N, 2)`` in the robot (base) frame, metres;
odometry poses ``(x_m, y_m, yaw_rad)`` in ``odom``; an increment is
``pose_k^-1 * pose_{k+1}`` in the frame of the earlier pose.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import nnls
from scipy.spatial import cKDTree

from amrdock.geometry.se2 import SE2, wrap_angle
from amrdock.localization.carmen import CarmenLog
from amrdock.localization.params import AmclParams, NeoLocalizationParams

__all__ = [
    "Calibration",
    "Estimate",
    "ParamWarning",
    "calibrate",
    "calibrate_log",
    "check_min_score",
    "check_params",
    "match_scan_pair",
    "param_overrides",
    "required_params",
]

F64 = NDArray[np.float64]
_BOOT = 200  # bootstrap resamples


# ----------------------------------------------------------------------------- scan matching
def _normals(pts: F64, tree: cKDTree, k: int = 5) -> tuple[F64, F64]:
    """Unit normals ``(N, 2)`` of ``pts`` from their ``k`` neighbours and a flatness weight ``(N,)``
    (1 for a line, 0 for an isotropic blob)."""
    _, idx = tree.query(pts, k=min(k, pts.shape[0]))
    nb = pts[idx]  # (N, k, 2)
    c = nb - nb.mean(axis=1, keepdims=True)
    cov = np.einsum("nki,nkj->nij", c, c)
    w, v = np.linalg.eigh(cov)  # ascending
    normal = v[:, :, 0]
    flat = 1.0 - w[:, 0] / np.maximum(w[:, 1], 1e-12)
    return normal, np.clip(flat, 0.0, 1.0)


def match_scan_pair(
    ref: F64,
    cur: F64,
    init: SE2,
    *,
    iterations: int = 30,
    max_dist_m: float = 0.5,
    min_dist_m: float = 0.15,
    overlap_m: float = 0.3,
) -> tuple[SE2, float, float]:
    """Point-to-line ICP of the scan ``cur`` against ``ref`` (both ``(N, 2)``, m, own frames).

    Finds ``T`` (the pose of ``cur``'s frame in ``ref``'s frame, i.e. the increment
    ``pose_ref^-1 * pose_cur``) with ``T * cur ~ ref``, starting from ``init``. The
    correspondence gate (nearest-point distance) shrinks from ``max_dist_m`` to
    ``min_dist_m``; residuals are point-to-line, so the gate only has to exceed the
    beam spacing on far surfaces.

    Returns:
        ``(T, rms_m, overlap)``: the increment, the weighted RMS point-to-line distance
        of the final correspondences and the fraction of ``cur`` points within
        ``overlap_m`` of a ``ref`` point at ``T``.
    """
    if ref.shape[0] < 10 or cur.shape[0] < 10:
        return init, math.inf, 0.0
    tree = cKDTree(ref)
    nrm, flat = _normals(ref, tree)
    x, y, th = init.x, init.y, init.yaw
    gate = max_dist_m
    rms = math.inf
    for it in range(iterations):
        c, s = math.cos(th), math.sin(th)
        p = cur @ np.array([[c, s], [-s, c]]) + np.array([x, y])
        d, j = tree.query(p, distance_upper_bound=gate)
        ok = np.isfinite(d)
        if ok.sum() < 10:
            return SE2(x, y, th), math.inf, float(ok.mean())
        q, n, w = p[ok], nrm[j[ok]], flat[j[ok]]
        r = np.einsum("ni,ni->n", q - ref[j[ok]], n)  # signed point-to-line distance
        # d r / d(x, y, th): n and n . (R' cur) with R' the derivative of the rotation
        pc = cur[ok]
        dq = np.column_stack([-s * pc[:, 0] - c * pc[:, 1], c * pc[:, 0] - s * pc[:, 1]])
        jac = np.column_stack([n[:, 0], n[:, 1], np.einsum("ni,ni->n", dq, n)])
        wr = w / (1.0 + (r / (0.5 * gate)) ** 2)  # Cauchy-like robust weight
        h = jac.T @ (jac * wr[:, None]) + 1e-9 * np.eye(3)
        g = jac.T @ (wr * r)
        dx = -np.linalg.solve(h, g)
        x, y, th = x + float(dx[0]), y + float(dx[1]), th + float(dx[2])
        rms = float(np.sqrt(np.sum(w * r * r) / max(float(np.sum(w)), 1e-12)))
        small = abs(dx[0]) + abs(dx[1]) < 1e-4 and abs(dx[2]) < 1e-5
        if small:
            if gate <= min_dist_m:
                break
            gate = max(min_dist_m, 0.5 * gate)
        elif it > iterations // 2:
            gate = max(min_dist_m, 0.7 * gate)
    c, s = math.cos(th), math.sin(th)
    d, _ = tree.query(cur @ np.array([[c, s], [-s, c]]) + np.array([x, y]), distance_upper_bound=overlap_m)
    frac = float(np.isfinite(d).mean())
    return SE2(x, y, wrap_angle(th)), rms, frac


# ----------------------------------------------------------------------------- the estimate
@dataclass(frozen=True, slots=True)
class Estimate:
    """A value and its bootstrap standard deviation (``std`` is ``nan`` when not estimable)."""

    value: float
    std: float

    def as_dict(self) -> dict[str, float | None]:
        """JSON-ready (``None`` for ``nan``)."""
        return {
            "value": None if math.isnan(self.value) else self.value,
            "std": None if math.isnan(self.std) else self.std,
        }


_NAN = Estimate(math.nan, math.nan)


@dataclass(frozen=True, slots=True)
class Calibration:
    """What :func:`calibrate` measured (see the module docstring for each figure).

    ``latency_s`` is ``nan`` with ``latency_note`` saying why when it cannot be
    estimated (odometry sampled only at the scans, stamps not increasing).
    ``step_m`` / ``step_rad``: median odometry motion between consecutive scans.
    """

    pairs: int
    pairs_used: int
    latency_s: Estimate
    trans_scale: Estimate
    rot_scale: Estimate
    yaw_drift_rad_per_m: Estimate
    trans_noise_per_m: Estimate
    yaw_noise_per_m: Estimate
    rot_noise_per_rad: Estimate
    match_noise_m: Estimate
    step_m: float
    step_rad: float
    latency_applied_s: float = 0.0
    latency_note: str = ""
    notes: tuple[str, ...] = field(default_factory=tuple)

    @property
    def ok(self) -> bool:
        """Whether enough scan pairs matched for the scale and noise figures."""
        return not math.isnan(self.trans_scale.value)

    def as_dict(self) -> dict[str, object]:
        """JSON-ready."""
        return {
            "ok": self.ok,
            "pairs": self.pairs,
            "pairs_used": self.pairs_used,
            "latency_s": self.latency_s.as_dict(),
            "latency_note": self.latency_note,
            "latency_applied_s": self.latency_applied_s,
            "trans_scale": self.trans_scale.as_dict(),
            "rot_scale": self.rot_scale.as_dict(),
            "yaw_drift_rad_per_m": self.yaw_drift_rad_per_m.as_dict(),
            "trans_noise_per_m": self.trans_noise_per_m.as_dict(),
            "yaw_noise_per_m": self.yaw_noise_per_m.as_dict(),
            "rot_noise_per_rad": self.rot_noise_per_rad.as_dict(),
            "match_noise_m": self.match_noise_m.as_dict(),
            "step_m": self.step_m,
            "step_rad": self.step_rad,
            "notes": list(self.notes),
        }

    def summary(self) -> str:
        """Human lines: the figures with their standard deviations."""

        def pm(e: Estimate, scale: float = 1.0, fmt: str = ".2f") -> str:
            if math.isnan(e.value):
                return "n/a"
            return f"{scale * e.value:{fmt}} +- {scale * e.std:{fmt}}"

        lat = pm(self.latency_s, 1e3, ".0f") + " ms" if not math.isnan(self.latency_s.value) else "n/a"
        if self.latency_note:
            lat += f" ({self.latency_note})"
        ts = Estimate(self.trans_scale.value - 1.0, self.trans_scale.std)
        rs = Estimate(self.rot_scale.value - 1.0, self.rot_scale.std)
        notes = [f"  note: {n}" for n in self.notes]
        return "\n".join(
            [
                f"odometry calibration from {self.pairs_used} of {self.pairs} scan pairs"
                f" (median step {self.step_m:.2f} m / {math.degrees(self.step_rad):.1f} deg):",
                f"  laser-odometry latency (--odom-time-offset): {lat}",
                f"  translation scale error: {pm(ts, 100.0)} % (odometry per true metre - 1)",
                f"  rotation scale error: {pm(rs, 100.0)} %",
                f"  yaw drift: {pm(self.yaw_drift_rad_per_m, 180.0 / math.pi)} deg per metre",
                f"  random: translation {pm(self.trans_noise_per_m, 100.0)} % per axis,"
                f" yaw {pm(self.yaw_noise_per_m, 180.0 / math.pi)} deg per metre"
                f" and {pm(self.rot_noise_per_rad, 100.0)} % of the rotation;"
                f" scan-to-scan match {pm(self.match_noise_m, 100.0)} cm",
                *notes,
            ]
        )


def _interp_poses(t_q: F64, t: F64, xyth: F64) -> F64:
    """Poses ``(Q, 3)`` at ``t_q`` linearly interpolated in ``(t, xyth)`` (yaw unwrapped)."""
    return np.column_stack([np.interp(t_q, t, xyth[:, i]) for i in range(3)])


def _increments(a: F64, b: F64) -> F64:
    """``a_k^-1 * b_k`` for pose arrays ``(K, 3)``: ``(K, 3)`` (yaw not wrapped: b - a)."""
    d = b[:, :2] - a[:, :2]
    c, s = np.cos(a[:, 2]), np.sin(a[:, 2])
    return np.column_stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1], b[:, 2] - a[:, 2]])


def _boot_weights(n: int, rng: np.random.Generator) -> F64:
    """``(B, n)`` bootstrap multiplicities."""
    return rng.multinomial(n, np.full(n, 1.0 / n), size=_BOOT).astype(np.float64)


def _latency(
    t_scan: F64,
    m_yaw: F64,
    odom_t: F64,
    odom_xyth: F64,
    *,
    search_s: tuple[float, float],
    step_s: float,
    rng: np.random.Generator,
) -> Estimate:
    """The shift ``tau`` (s) minimizing ``sum (o(tau) - a m)^2`` over scan pairs, ``a`` fitted
    per shift; ``o(tau)`` the odometry yaw increments read at ``t + tau``, ``m`` the matched
    ones ``(K,)``; refined by a parabola, std by bootstrap over pairs."""
    taus = np.arange(search_s[0], search_s[1] + 0.5 * step_s, step_s)
    yaw = odom_xyth[:, 2]
    o = np.stack(
        [np.interp(t_scan[1:] + tau, odom_t, yaw) - np.interp(t_scan[:-1] + tau, odom_t, yaw) for tau in taus]
    )  # (T, K)
    keep = np.isfinite(m_yaw)
    o, m = o[:, keep], m_yaw[keep]
    if m.size < 10 or float(np.sum(m * m)) < math.radians(30.0) ** 2:
        return _NAN

    def best(w: F64) -> F64:
        s_oo = (o * o) @ w.T  # (T, B)
        s_om = (o * m) @ w.T
        s_mm = (m * m) @ w.T
        cost = s_oo - s_om**2 / np.maximum(s_mm, 1e-12)
        i = np.argmin(cost, axis=0)
        i = np.clip(i, 1, len(taus) - 2)
        cols = np.arange(cost.shape[1])
        c0, c1, c2 = cost[i - 1, cols], cost[i, cols], cost[i + 1, cols]
        den = c0 - 2.0 * c1 + c2
        frac = np.where(den > 1e-15, 0.5 * (c0 - c2) / np.where(den > 1e-15, den, 1.0), 0.0)
        out: F64 = taus[i] + np.clip(frac, -1.0, 1.0) * step_s
        return out

    value = float(best(np.ones((1, m.size)))[0])
    boot = best(_boot_weights(m.size, rng))
    return Estimate(value, float(np.std(boot)))


def calibrate(
    t_scan: F64,
    clouds: Sequence[F64],
    odom_t: F64,
    odom_xyth: F64,
    *,
    latency_search_s: tuple[float, float] = (-0.5, 0.5),
    latency_step_s: float = 0.005,
    estimate_latency: bool = True,
    min_inliers: float = 0.5,
    max_rms_m: float = 0.1,
    seed: int = 0,
) -> Calibration:
    """Calibrate odometry against scan-to-scan matches of consecutive scans.

    Args:
        t_scan: ``(K,)`` scan stamps (s), increasing.
        clouds: ``K`` point arrays ``(N_k, 2)`` in the robot frame (m).
        odom_t: ``(M,)`` odometry stamps (s), increasing; ``odom_xyth`` ``(M, 3)`` the
            odometry poses in ``odom`` (yaw in rad, unwrapped or not).
        latency_search_s / latency_step_s: the shifts tried (s).
        estimate_latency: ``False`` skips it (``latency_s`` is then ``nan``).
        min_inliers / max_rms_m: scan pairs whose match has fewer inliers or a larger
            RMS are left out of every regression.
        seed: of the bootstrap.

    The odometry is read at ``stamp + latency`` for the scale and noise figures
    (``latency_applied_s``), so that a latency does not pose as noise.
    """
    t_scan = np.asarray(t_scan, dtype=np.float64)
    odom_t = np.asarray(odom_t, dtype=np.float64)
    xyth = np.asarray(odom_xyth, dtype=np.float64).copy()
    xyth[:, 2] = np.unwrap(xyth[:, 2])
    k = t_scan.shape[0]
    if k < 3 or len(clouds) != k:
        raise ValueError(f"calibrate: need >= 3 scans with one cloud each (got {k}, {len(clouds)})")
    rng = np.random.default_rng(seed)
    notes: list[str] = []
    # 1. scan-to-scan matches seeded by the odometry at the scan stamps
    pose0 = _interp_poses(t_scan, odom_t, xyth)
    inc0 = _increments(pose0[:-1], pose0[1:])
    matched = np.full((k - 1, 3), np.nan)
    for i in range(k - 1):
        guess = SE2(float(inc0[i, 0]), float(inc0[i, 1]), float(inc0[i, 2]))
        tr, rms, frac = match_scan_pair(clouds[i], clouds[i + 1], guess)
        if frac >= min_inliers and rms <= max_rms_m:
            matched[i] = (tr.x, tr.y, float(inc0[i, 2]) + wrap_angle(tr.yaw - float(inc0[i, 2])))
    good = np.isfinite(matched[:, 0])
    # 2. latency from the rotation increments
    dt = np.diff(t_scan)
    lat_note = ""
    latency = _NAN
    if not estimate_latency:
        lat_note = "not estimated"
    elif np.any(dt <= 0.0):
        lat_note = "scan stamps not increasing"
    elif float(np.median(dt)) > 0.5:
        lat_note = f"scans {float(np.median(dt)):.1f} s apart: too sparse"
    else:
        latency = _latency(
            t_scan,
            np.where(good, matched[:, 2], np.nan),
            odom_t,
            xyth,
            search_s=latency_search_s,
            step_s=latency_step_s,
            rng=rng,
        )
        if math.isnan(latency.value):
            lat_note = "too little rotation"
    applied = 0.0 if math.isnan(latency.value) else latency.value
    pose = _interp_poses(t_scan + applied, odom_t, xyth)
    o = _increments(pose[:-1], pose[1:])
    m = matched
    step_m = float(np.median(np.hypot(o[:, 0], o[:, 1])))
    step_rad = float(np.median(np.abs(o[:, 2])))
    # 3. robust regressions (outliers: residuals beyond 4 scaled MADs, twice)
    use = good.copy()
    for _ in range(2 if int(good.sum()) >= 5 else 0):
        ts_v = _scale(o[use], m[use], np.ones((1, int(use.sum()))))[0]
        res = np.hypot(*(o[:, :2] - ts_v * m[:, :2]).T)
        res = np.where(good, res, np.inf)
        mad = float(np.median(res[use])) * 1.4826 + 1e-3
        use = good & (res <= 4.0 * mad + 0.02)
    n_used = int(use.sum())
    if n_used < 5:
        notes.append(f"only {n_used} scan pairs matched: no calibration")
        return Calibration(k - 1, n_used, latency, _NAN, _NAN, _NAN, _NAN, _NAN, _NAN, _NAN, step_m, step_rad,
                           applied, lat_note, tuple(notes))  # fmt: skip
    ou, mu = o[use], m[use]
    w1 = np.ones((1, n_used))
    wb = _boot_weights(n_used, rng)
    trans_scale = Estimate(float(_scale(ou, mu, w1)[0]), float(np.std(_scale(ou, mu, wb))))
    rot = _rotation(ou, mu, w1)[0]
    rot_b = _rotation(ou, mu, wb)
    rot_scale = Estimate(float(rot[0]), float(np.std(rot_b[:, 0])))
    drift = Estimate(float(rot[1]), float(np.std(rot_b[:, 1])))
    if float(np.sum(np.abs(mu[:, 2]))) < math.radians(90.0):
        notes.append("little rotation in the log: the rotation scale is poorly determined")
        rot_scale = Estimate(rot_scale.value, max(rot_scale.std, 1.0))
    # 4. random remainder: squared residuals = c0 + c1 dyaw^2 + c2 d^2 (non-negative; c0 is
    # the scan matcher's own error, which does not grow with the motion)
    d = np.hypot(mu[:, 0], mu[:, 1])
    e_xy2 = np.sum((ou[:, :2] - trans_scale.value * mu[:, :2]) ** 2, axis=1) / 2.0
    e_yaw2 = (ou[:, 2] - rot_scale.value * mu[:, 2] - drift.value * d) ** 2
    design = np.column_stack([np.ones_like(d), mu[:, 2] ** 2, d**2])
    cx = _noise_fit(design, e_xy2, w1)[0]
    cy = _noise_fit(design, e_yaw2, w1)[0]
    cx_b, cy_b = _noise_fit(design, e_xy2, wb), _noise_fit(design, e_yaw2, wb)
    trans_noise = Estimate(math.sqrt(cx[2]), float(np.std(np.sqrt(cx_b[:, 2]))))
    yaw_noise = Estimate(math.sqrt(cy[2]), float(np.std(np.sqrt(cy_b[:, 2]))))
    rot_noise = Estimate(math.sqrt(cy[1]), float(np.std(np.sqrt(cy_b[:, 1]))))
    match_noise = Estimate(math.sqrt(cx[0]), float(np.std(np.sqrt(cx_b[:, 0]))))
    return Calibration(
        pairs=k - 1,
        pairs_used=n_used,
        latency_s=latency,
        trans_scale=trans_scale,
        rot_scale=rot_scale,
        yaw_drift_rad_per_m=drift,
        trans_noise_per_m=trans_noise,
        yaw_noise_per_m=yaw_noise,
        rot_noise_per_rad=rot_noise,
        match_noise_m=match_noise,
        step_m=step_m,
        step_rad=step_rad,
        latency_applied_s=applied,
        latency_note=lat_note,
        notes=tuple(notes),
    )


def _scale(o: F64, m: F64, w: F64) -> F64:
    """Odometry distance per true metre ``(B,)``: weighted ``sum o.m / sum m.m`` over pairs
    (``o``, ``m``: ``(K, 3)`` odometry and matched increments; ``w``: ``(B, K)``)."""
    num = w @ np.einsum("ki,ki->k", o[:, :2], m[:, :2])
    den = w @ np.einsum("ki,ki->k", m[:, :2], m[:, :2])
    out: F64 = num / np.maximum(den, 1e-12)
    return out


def _noise_fit(design: F64, y: F64, w: F64) -> F64:
    """``(B, 3)`` non-negative least squares of ``y`` ``(K,)`` on ``design`` ``(K, 3)``
    with the pair weights ``w`` ``(B, K)``."""
    out = np.empty((w.shape[0], design.shape[1]))
    gram = np.einsum("bk,ki,kj->bij", w, design, design) + 1e-15 * np.eye(design.shape[1])
    rhs = (w * y) @ design  # (B, 3)
    for b in range(w.shape[0]):
        # min |X c - y|_W over c >= 0 is min |L^T c - L^-1 X^T W y| with X^T W X = L L^T
        chol = np.linalg.cholesky(gram[b])
        out[b] = nnls(chol.T, np.linalg.solve(chol, rhs[b]))[0]
    return out


def _rotation(o: F64, m: F64, w: F64) -> F64:
    """``(B, 2)``: rotation scale and yaw drift (rad/m) of ``o_yaw = a m_yaw + b |m_xy|``."""
    x = np.column_stack([m[:, 2], np.hypot(m[:, 0], m[:, 1])])  # (K, 2)
    y = o[:, 2]
    out = np.empty((w.shape[0], 2))
    for b in range(w.shape[0]):
        xw = x * w[b, :, None]
        a = x.T @ xw + 1e-9 * np.eye(2)
        out[b] = np.linalg.solve(a, xw.T @ y)
    return out


def calibrate_log(
    log: CarmenLog,
    *,
    max_range_m: float = 30.0,
    max_points: int = 360,
    indices: Sequence[int] | None = None,
    seed: int = 0,
) -> Calibration:
    """:func:`calibrate` on a CARMEN log: its laser records (``indices``, default all) in
    file order, each with the robot-frame points of its returns below ``max_range_m``
    (evenly subsampled to ``max_points``); odometry from the ``ODOM`` records when the log
    has at least as many as laser records, else the odometry pose of every laser record."""
    recs = [log.lasers[i] for i in indices] if indices is not None else list(log.lasers)
    t = np.array([r.stamp_s for r in recs])
    clouds: list[F64] = []
    for r in recs:
        b = r.beams()
        pts = b.endpoints_in_base(b.valid(0.05, min(max_range_m, b.range_max)))
        if pts.shape[0] > max_points:
            pts = pts[np.linspace(0, pts.shape[0] - 1, max_points).astype(np.int64)]
        clouds.append(pts)
    if len(log.odometry) >= len(log.lasers):
        ot = np.array([o.stamp_s for o in log.odometry])
        ox = np.array([o.pose.as_array() for o in log.odometry])
    else:
        all_recs = list(log.lasers)
        ot = np.array([r.stamp_s for r in all_recs])
        ox = np.array([r.odom_pose.as_array() for r in all_recs])
    order = np.argsort(ot, kind="stable")
    ot, ox = ot[order], ox[order]
    strictly = bool(np.all(np.diff(ot) > 0)) and bool(np.all(np.diff(t) > 0))
    if not strictly:
        # logs printed with few significant digits repeat stamps: the record order is the
        # clock, the odometry that of the laser records, and no latency can be estimated
        ot = np.arange(len(log.lasers), dtype=np.float64)
        ox = np.array([r.odom_pose.as_array() for r in log.lasers])
        t = np.asarray(indices if indices is not None else range(len(recs)), dtype=np.float64)
    return calibrate(t, clouds, ot, ox, estimate_latency=strictly, seed=seed)


# ----------------------------------------------------------------------------- parameters
@dataclass(frozen=True, slots=True)
class ParamWarning:
    """A configured parameter that does not fit the data: ``node.key`` is ``configured``,
    the data need ``required``; ``message`` says why and what to set."""

    node: str
    key: str
    configured: float
    required: float
    message: str


_BASIN_M = 0.08  # Gauss-Newton basin of the scan matcher at thesis smoothing on a 5 cm map (m)
_TYPICAL_RANGE_M = 5.0  # range at which a yaw error is turned into a displacement (m)
# Safety factor on measured errors: a 2-sigma bound of the random part plus the systematic
# part, chosen a priori (not tuned on the benchmark logs).
_K_SIGMA = 2.0


def _val(e: Estimate, default: float = 0.0) -> float:
    return default if math.isnan(e.value) else e.value


def _sd(e: Estimate) -> float:
    return 0.0 if math.isnan(e.std) else e.std


def required_params(cal: Calibration) -> dict[str, dict[str, float]]:
    """The localizer noise the calibration implies, per node section.

        * ``neo_localization2_node``: ``odometry_std_xy`` (per metre) >= the translation
          scale error plus 2 sigma of the random part; ``odometry_std_yaw`` (per radian)
          >= the rotation scale error plus 2 sigma; neo's covariance and seed spread have
          no yaw term per metre, so the yaw drift per update (drift x median step plus
          2 sigma of the random yaw) sets ``min_sample_std_yaw`` and the translation error
          per update ``min_sample_std_xy``; the correlative search windows cover 3x the
          per-update error.
          ``update_gain`` >= the steady-state gain ``e^2 / (e^2 + r^2)`` of the translation
      error of one update ``e`` against the scan matches' own error ``r``;
      ``search_every_update`` (1 = true) when 3x the error of one update exceeds the
      solver's basin (8 cm of position, or of yaw at 5 m range).
    * ``amcl``: nav2's alphas are variances per squared motion: ``alpha3`` (trans<-trans)
          = (translation error per metre)^2, ``alpha2`` (rot<-trans) = (yaw drift +
          2 sigma random, rad per metre)^2, ``alpha1`` (rot<-rot) = (rotation error)^2.
    """
    e_xy = abs(_val(cal.trans_scale, 1.0) - 1.0) + _K_SIGMA * _val(cal.trans_noise_per_m)
    e_xy = e_xy + _K_SIGMA * _sd(cal.trans_scale)
    e_rot = abs(_val(cal.rot_scale, 1.0) - 1.0) + _K_SIGMA * (
        _val(cal.rot_noise_per_rad) + _sd(cal.rot_scale)
    )
    e_rot = min(e_rot, 0.5)
    e_drift = abs(_val(cal.yaw_drift_rad_per_m)) + _K_SIGMA * (
        _val(cal.yaw_noise_per_m) + _sd(cal.yaw_drift_rad_per_m)
    )
    step = max(cal.step_m, 0.0)
    yaw_step = e_drift * step + e_rot * cal.step_rad
    xy_step = e_xy * step
    # a steady-state Kalman-like gain: odometry error of one update against the match's own
    r2 = _val(cal.match_noise_m, 0.01) ** 2
    gain = xy_step**2 / max(xy_step**2 + r2, 1e-12)
    # the solver's basin is about the field width (~8 cm at 5 cm cells, thesis smoothing):
    # beyond a third of it per update, search before every update
    every = 3.0 * xy_step > _BASIN_M or 3.0 * yaw_step * _TYPICAL_RANGE_M > _BASIN_M
    return {
        "neo_localization2_node": {
            "odometry_std_xy": round(e_xy, 4),
            "odometry_std_yaw": round(e_rot, 4),
            "min_sample_std_xy": round(xy_step, 4),
            "min_sample_std_yaw": round(yaw_step, 4),
            "search_window_xy_m": round(min(2.0, 3.0 * xy_step), 3),
            "search_window_yaw_rad": round(min(1.0, 3.0 * yaw_step), 3),
            "update_gain": round(min(1.0, gain), 3),
            "search_every_update": float(every),
        },
        "amcl": {
            "alpha1": round(e_rot**2, 6),
            "alpha2": round(e_drift**2, 6),
            "alpha3": round(e_xy**2, 6),
        },
    }


_WHY = {
    "odometry_std_xy": "the covariance grows too slowly with the distance driven",
    "odometry_std_yaw": "the covariance grows too slowly with the rotation",
    "min_sample_std_xy": "the solver's seeds do not cover the translation error of one update",
    "min_sample_std_yaw": "the solver's seeds do not cover the yaw drift of one update",
    "search_window_xy_m": "the correlative search cannot reach the translation error",
    "search_window_yaw_rad": "the correlative search cannot reach the yaw error",
    "update_gain": "the low pass keeps too little of each match for odometry this poor",
    "search_every_update": "the odometry error of one update exceeds the solver's basin",
    "alpha1": "the particles spread too little for the rotation error",
    "alpha2": "the particles spread too little in yaw for the drift per metre",
    "alpha3": "the particles spread too little for the translation error",
}


def param_overrides(
    cal: Calibration,
    *,
    neo: NeoLocalizationParams | None = None,
    amcl: AmclParams | None = None,
    start_score: float | None = None,
) -> dict[str, dict[str, float | bool]]:
    """The parameter changes the log asks for, per node section: every value of
    :func:`required_params` above the configured one (``neo`` / ``amcl``, default the
    thesis's values), ``max_sample_std_*`` raised to the new minima, and, given the
    scan matcher's ``start_score`` on the map (:func:`check_min_score`), ``min_score``."""
    neo = neo or NeoLocalizationParams()
    amcl = amcl or AmclParams()
    req = required_params(cal)
    out: dict[str, dict[str, float | bool]] = {}
    for node, params in (("neo_localization2_node", neo), ("amcl", amcl)):
        over: dict[str, float | bool] = {}
        for key, need in req[node].items():
            if cal.ok and float(getattr(params, key)) < need:
                over[key] = bool(need) if key == "search_every_update" else need
        out[node] = over
    n = out["neo_localization2_node"]
    if "min_sample_std_xy" in n:
        n["max_sample_std_xy"] = max(neo.max_sample_std_xy, float(n["min_sample_std_xy"]))
    if "min_sample_std_yaw" in n:
        n["max_sample_std_yaw"] = max(neo.max_sample_std_yaw, float(n["min_sample_std_yaw"]))
    if start_score is not None:
        w = check_min_score(neo.min_score, start_score)
        if w is not None:
            n["min_score"] = w.required
    return {k: v for k, v in out.items() if v}


def check_min_score(min_score: float, start_score: float) -> ParamWarning | None:
    """A warning when the scan matcher's ``min_score`` is above 80 % of ``start_score``, the
    median match score of the log's first scans at the known initial pose on this map
    (scores of real maps stay well below the thesis's simulated ones): the matcher would
    then reject correct matches and fall back to odometry. The value to set is half the
    start score."""
    if not (math.isfinite(start_score) and start_score > 0.0) or min_score <= 0.8 * start_score:
        return None
    need = round(0.5 * start_score, 3)
    return ParamWarning(
        "neo_localization2_node",
        "min_score",
        min_score,
        need,
        f"neo_localization2_node.min_score is {min_score:g} but the log's scans score only"
        f" {start_score:.3f} on this map at the initial pose: correct matches would be rejected"
        f" (set neo_localization2_node: ros__parameters: min_score: {need:g})",
    )


def check_params(
    cal: Calibration,
    *,
    neo: NeoLocalizationParams | None = None,
    amcl: AmclParams | None = None,
    odom_time_offset_s: float | None = None,
) -> list[ParamWarning]:
    """Warnings where the configured parameters do not fit ``cal``: a noise parameter
    below :func:`required_params` (only those of the localizers given), and a latency
    that is significant (over 20 ms and 2 sigma) but not what ``odom_time_offset_s``
    compensates (``None``: do not check it)."""
    out: list[ParamWarning] = []
    req = required_params(cal)
    for node, params in (("neo_localization2_node", neo), ("amcl", amcl)):
        if params is None or not cal.ok:
            continue
        for key, need in req[node].items():
            have = float(getattr(params, key))
            if have < need:
                shown = ("true" if need else "false") if key == "search_every_update" else f"{need:g}"
                out.append(
                    ParamWarning(
                        node,
                        key,
                        have,
                        need,
                        f"{node}.{key} is {have:g} but the log needs >= {shown}: {_WHY[key]}"
                        f" (set {node}: ros__parameters: {key}: {shown})",
                    )
                )
    lat = cal.latency_s
    if odom_time_offset_s is not None and not math.isnan(lat.value):
        tol = max(0.02, _K_SIGMA * lat.std)
        if abs(lat.value) > tol and abs(lat.value - odom_time_offset_s) > tol:
            out.append(
                ParamWarning(
                    "localize",
                    "odom_time_offset_s",
                    odom_time_offset_s,
                    lat.value,
                    f"laser-odometry latency {1e3 * lat.value:.0f} +- {1e3 * lat.std:.0f} ms is not"
                    f" compensated (offset in use {1e3 * odom_time_offset_s:.0f} ms):"
                    f" pass --odom-time-offset {lat.value:.3f} (or --apply)",
                )
            )
    return out
