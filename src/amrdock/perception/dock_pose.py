"""Dock contact pose from marker detections: flip resolution, gating, temporal filter, timeout.

Per frame (:meth:`DockPoseEstimator.update`):

1. **Pose**: the dock's markers are fitted jointly (planar 3-DOF fit of the
   contact frame on the floor with the calibrated camera mount, or 6-DOF
   joint PnP), giving up to two distinct minima with their reprojection
   errors. The measurement covariance is ``sigma^2 (J^T J)^-1`` with ``sigma``
   the larger of the corner-noise prior and the fit's own residual.
2. **Ambiguity**: if the second minimum's error is within
   ``ambiguity_ratio`` of the best (both regularised by the corner-noise
   prior), both are kept as candidates; a rig of markers at an angle to each
   other is never ambiguous in practice (its wrong minima reproject badly).
3. **Hypotheses** (the self-checking temporal consistency): the dock is
   static in the fixed frame, so each hypothesis is a filtered dock contact
   pose there. Each frame every hypothesis takes its nearest candidate if it
   passes the Mahalanobis gate (``gate_chi2``) and adds ``d^2`` plus the
   candidate's reprojection chi-square to a decaying score; a hypothesis
   with no candidate in its gate adds ``miss_cost`` (an outlier rejected for
   that hypothesis). Candidates no hypothesis takes start a new hypothesis
   (scored as if it had missed every earlier frame). Hypotheses that miss
   ``reject_reset`` frames in a row are dropped, so a wrong initial choice
   (a flip), a moved dock or a run of outliers is re-decided from the data
   rather than locked in. The reported pose is the lowest-score hypothesis,
   with hysteresis: another hypothesis takes over only with ``min_support``
   updates and a score lower by ``switch_margin``.
4. **Filter**: ``KALMAN`` (default): a static-pose Kalman filter on
   ``(x, y, yaw)`` in the fixed frame with random-walk process noise (a
   little per second plus the fixed frame's odometry drift per metre and
   radian the base moved, ``odom_*``), which
   weights each frame by its own covariance (near frames count more than far
   ones, frontal single markers less in yaw); ``EMA``: Nav2's exponential
   filter (``filter_coef``, yaw interpolated on the circle); ``NONE``: raw.
5. **Timeout**: with no accepted measurement for ``timeout_s`` the estimator
   forgets everything and reports nothing.

Frames: ``base_in_fixed`` is ``base_footprint`` in the fixed frame (``odom``
or ``map``) at the image stamp; the contact pose is reported in the fixed
frame, in ``base_footprint`` and in the camera optical frame. Time is passed
in (``now_s``); nothing reads a clock.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from amrdock.config._validate import rule
from amrdock.geometry.se2 import SE2, wrap_angle
from amrdock.geometry.se3 import SE3
from amrdock.perception.camera import PinholeCamera
from amrdock.perception.detector import Detection
from amrdock.perception.pose import (
    Rig,
    marker_object_points,
    planar_information,
    se2_of,
    se3_of,
    solve_rig,
    solve_rig_planar,
)

__all__ = ["DockPoseEstimate", "DockPoseEstimator", "DockPoseParams", "FilterKind", "Measurement"]

F64 = NDArray[np.float64]


class FilterKind(enum.Enum):
    """Temporal filter of the dock pose in the fixed frame."""

    KALMAN = "kalman"
    EMA = "ema"  # Nav2 opennav_docking's exponential filter
    NONE = "none"


@dataclass(frozen=True, slots=True, kw_only=True)
class DockPoseParams:
    """Parameters of :class:`DockPoseEstimator` (units in the names).

    ``corner_sigma_px`` is the corner noise prior of the measurement
    covariance: rendered corners are within 0.03 px (median) / 0.075 px (p95)
    but their errors are correlated from frame to frame, and 0.12 px keeps the
    filtered covariance consistent in ``amrdock bench markers`` (NEES 1-5 for
    3 DOF). ``ambiguity_ratio``: the second minimum is a candidate if its
    (prior-regularised) RMS error is within this factor of the best.
    ``gate_chi2``: Mahalanobis gate (3 DOF). ``miss_cost``, ``score_decay``,
    ``reject_reset``, ``switch_margin``, ``min_support``: hypothesis scoring
    (see the module docstring). ``timeout_s``: forget the dock after this long
    without a measurement. ``filter`` / ``ema_coef``: the temporal filter
    (``ema_coef`` is Nav2's ``filter_coef``). ``process_noise_*`` and
    ``odom_*``: the Kalman filter's random walk per second and the fixed
    frame's odometry drift per metre / radian of base motion.
    """

    planar: bool = True
    corner_sigma_px: float = field(default=0.12, metadata=rule(gt=0.0, le=5.0))
    ambiguity_ratio: float = field(default=2.0, metadata=rule(gt=1.0))
    gate_chi2: float = field(default=16.27, metadata=rule(gt=0.0))  # 3 dof, 99.9 %
    miss_cost: float = field(default=40.0, metadata=rule(gt=0.0))
    score_decay: float = field(default=0.8, metadata=rule(gt=0.0, lt=1.0))
    max_hypotheses: int = field(default=3, metadata=rule(ge=1, le=10))
    switch_margin: float = field(default=20.0, metadata=rule(ge=0.0))
    min_support: int = field(default=2, metadata=rule(ge=1))
    reject_reset: int = field(default=5, metadata=rule(ge=1))
    timeout_s: float = field(default=1.0, metadata=rule(gt=0.0))
    filter: FilterKind = FilterKind.KALMAN
    ema_coef: float = field(default=0.1, metadata=rule(gt=0.0, le=1.0))
    process_noise_pos_m2ps: float = field(default=1e-8, metadata=rule(ge=0.0))
    process_noise_yaw_rad2ps: float = field(default=1e-9, metadata=rule(ge=0.0))
    odom_drift_per_m: float = field(default=0.005, metadata=rule(ge=0.0))
    odom_yaw_drift_rad_per_m: float = field(default=0.001, metadata=rule(ge=0.0))
    odom_yaw_drift_per_rad: float = field(default=0.005, metadata=rule(ge=0.0))


@dataclass(frozen=True, slots=True)
class Measurement:
    """One candidate dock pose from one frame.

    ``contact_in_base`` (base_footprint), ``z`` ``(3,)`` = contact ``(x, y, yaw)``
    in the fixed frame with covariance ``r`` ``(3, 3)``; ``rig_in_camera`` is
    the fitted contact frame in the camera optical frame; ``chi2`` the
    reprojection chi-square under the corner-noise prior.
    """

    contact_in_base: SE2
    rig_in_camera: SE3
    z: F64
    r: F64
    rms_px: float
    chi2: float
    n_markers: int


@dataclass(frozen=True, slots=True)
class DockPoseEstimate:
    """The filtered ``dock_contact`` at ``stamp_s``.

    ``covariance`` ``(3, 3)`` over ``(x, y, yaw)`` in the fixed frame (m^2,
    rad^2). ``measurement`` is this frame's accepted candidate of the reported
    hypothesis (``None`` if this frame gave none: the pose is then predicted).
    """

    stamp_s: float
    contact_in_fixed: SE2
    covariance: F64
    contact_in_base: SE2
    contact_in_camera: SE3
    measurement: Measurement | None
    ambiguous: bool
    hypotheses: int
    age_s: float


@dataclass
class _Hypothesis:
    x: F64
    p: F64
    score: float
    last_s: float
    n: int = 1
    misses: int = 0
    last: Measurement | None = None
    uid: int = 0
    base: SE2 | None = None  # base_footprint in the fixed frame at the last prediction


def _diff(z: F64, x: F64) -> F64:
    d = z - x
    d[2] = wrap_angle(float(d[2]))
    return d


class DockPoseEstimator:
    """Estimates one dock's contact pose from its markers (state: the hypotheses)."""

    def __init__(
        self, rig: Rig, camera: PinholeCamera, optical_in_base: SE3, params: DockPoseParams | None = None
    ) -> None:
        """``rig``: the dock's markers in the ``dock_contact`` frame; ``camera``: intrinsics;
        ``optical_in_base``: the camera optical frame in ``base_footprint``."""
        self.rig = rig
        self.camera = camera
        self.optical_in_base = optical_in_base
        self.params = params or DockPoseParams()
        self._hyps: list[_Hypothesis] = []
        self._last_update_s: float | None = None
        self._last_ambiguous = False
        self._reported: int | None = None  # uid of the hypothesis reported last
        self._next_uid = 0

    # ------------------------------------------------------------ measurement
    def measure(self, detections: Sequence[Detection], base_in_fixed: SE2) -> list[Measurement]:
        """Candidate contact poses of one frame, best first (one, or two if ambiguous)."""
        prm = self.params
        out: list[Measurement] = []
        if prm.planar:
            sols = [
                (s.rig_in_base, s.rig_in_camera, s.reproj_rms_px, s.information, s.n_markers)
                for s in solve_rig_planar(detections, self.rig, self.camera, self.optical_in_base)
            ]
        else:
            sols = []
            for sol in solve_rig(detections, self.rig, self.camera):
                in_base = se2_of(self.optical_in_base * sol.rig_in_camera)
                info, _, _ = planar_information(
                    detections, self.rig, self.camera, self.optical_in_base, in_base
                )
                sols.append((in_base, sol.rig_in_camera, sol.reproj_rms_px, info, sol.n_markers))
        if not sols:
            return out
        n_corners = 4 * sols[0][4]
        s0 = prm.corner_sigma_px
        c, s = math.cos(base_in_fixed.yaw), math.sin(base_in_fixed.yaw)
        g = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        for in_base, in_cam, rms, info, n_mk in sols:
            dof = max(1, 2 * n_corners - 3)
            sigma2 = max(s0 * s0, rms * rms * n_corners / dof)
            try:
                r_base = sigma2 * np.linalg.inv(info + 1e-12 * np.eye(3))
            except np.linalg.LinAlgError:
                continue
            fixed = base_in_fixed * in_base
            out.append(
                Measurement(
                    contact_in_base=in_base,
                    rig_in_camera=in_cam,
                    z=fixed.as_array(),
                    r=g @ r_base @ g.T,
                    rms_px=rms,
                    chi2=n_corners * rms * rms / (s0 * s0),
                    n_markers=n_mk,
                )
            )
        if len(out) >= 2:
            a, b = out[0].rms_px, out[1].rms_px
            ratio = math.sqrt((b * b + s0 * s0) / (a * a + s0 * s0))
            if ratio >= prm.ambiguity_ratio:
                out = out[:1]
        return out[:2]

    # ------------------------------------------------------------ filtering
    def _predict(self, h: _Hypothesis, now_s: float, base_in_fixed: SE2) -> None:
        """Random walk of the dock in the fixed frame: a little per second, and the fixed
        frame's own drift (odometry) per metre and radian the base moved since the last frame."""
        dt = max(0.0, now_s - h.last_s)
        prm = self.params
        q_pos = prm.process_noise_pos_m2ps * dt
        q_yaw = prm.process_noise_yaw_rad2ps * dt
        if h.base is not None:
            step = h.base.inverse() * base_in_fixed
            d = math.hypot(step.x, step.y)
            s_yaw = prm.odom_yaw_drift_rad_per_m * d + prm.odom_yaw_drift_per_rad * abs(step.yaw)
            lever = math.hypot(float(h.x[0]) - base_in_fixed.x, float(h.x[1]) - base_in_fixed.y)
            q_pos += (prm.odom_drift_per_m * d) ** 2 + (lever * s_yaw) ** 2
            q_yaw += s_yaw**2
        h.base = base_in_fixed
        h.p = h.p + np.diag([q_pos, q_pos, q_yaw])

    def _correct(self, h: _Hypothesis, m: Measurement) -> None:
        prm = self.params
        y = _diff(m.z, h.x)
        if prm.filter is FilterKind.KALMAN:
            s = h.p + m.r
            k = h.p @ np.linalg.inv(s)
            ik = np.eye(3) - k
            h.x = h.x + k @ y
            h.p = ik @ h.p @ ik.T + k @ m.r @ k.T
        elif prm.filter is FilterKind.EMA:
            a = prm.ema_coef
            h.x = h.x + a * y
            h.p = (a / (2.0 - a)) * m.r
        else:
            h.x = m.z.copy()
            h.p = m.r.copy()
        h.x[2] = wrap_angle(float(h.x[2]))

    def _d2(self, h: _Hypothesis, m: Measurement) -> float:
        y = _diff(m.z, h.x)
        s = (h.p if self.params.filter is FilterKind.KALMAN else np.zeros((3, 3))) + m.r
        try:
            return float(y @ np.linalg.solve(s, y))
        except np.linalg.LinAlgError:
            return math.inf

    def update(
        self, detections: Sequence[Detection], *, now_s: float, base_in_fixed: SE2
    ) -> DockPoseEstimate | None:
        """Process one frame's detections (image stamp ``now_s``, ``base_in_fixed`` at that stamp)."""
        prm = self.params
        if self._last_update_s is not None and now_s - self._last_update_s > prm.timeout_s:
            self.reset()
        meas = self.measure(detections, base_in_fixed)
        self._last_ambiguous = len(meas) > 1
        if meas:
            self._associate(meas, now_s, base_in_fixed)
        return self.estimate(now_s, base_in_fixed)

    def _associate(self, meas: list[Measurement], now_s: float, base_in_fixed: SE2) -> None:
        prm = self.params
        taken: set[int] = set()
        accepted = False
        for h in self._hyps:
            self._predict(h, now_s, base_in_fixed)
            d2s = [self._d2(h, m) for m in meas]
            j = int(np.argmin(d2s))
            if d2s[j] <= prm.gate_chi2:
                self._correct(h, meas[j])
                h.score = prm.score_decay * h.score + d2s[j] + meas[j].chi2
                h.n += 1
                h.misses = 0
                h.last = meas[j]
                h.last_s = now_s
                taken.add(j)
                accepted = True
            else:
                h.score = prm.score_decay * h.score + prm.miss_cost
                h.misses += 1
                h.last = None
                h.last_s = now_s
        prior = prm.miss_cost * prm.score_decay / (1.0 - prm.score_decay)
        for j, m in enumerate(meas):
            if j not in taken:
                self._next_uid += 1
                self._hyps.append(
                    _Hypothesis(
                        m.z.copy(),
                        m.r.copy(),
                        prior + m.chi2,
                        now_s,
                        last=m,
                        uid=self._next_uid,
                        base=base_in_fixed,
                    )
                )
                accepted = True
        self._hyps = [h for h in self._hyps if h.misses < prm.reject_reset]
        self._hyps.sort(key=lambda h: h.score)
        self._hyps = self._merge(self._hyps)[: prm.max_hypotheses]
        self._reported = self._choose().uid if self._hyps else None
        if accepted:
            self._last_update_s = now_s

    def _choose(self) -> _Hypothesis:
        """The hypothesis to report: the lowest score, but the one reported before stays until
        another with at least ``min_support`` updates beats it by ``switch_margin``."""
        prm = self.params
        best = self._hyps[0]
        current = next((h for h in self._hyps if h.uid == self._reported), None)
        if current is None or current is best:
            return best
        if best.n >= prm.min_support and best.score < current.score - prm.switch_margin:
            return best
        return current

    def _merge(self, hyps: list[_Hypothesis]) -> list[_Hypothesis]:
        """Drop hypotheses that coincide with a better one (both within each other's 1-sigma)."""
        out: list[_Hypothesis] = []
        for h in hyps:
            dup = False
            for o in out:
                y = _diff(h.x, o.x)
                try:
                    dup = float(y @ np.linalg.solve(h.p + o.p, y)) < 1.0
                except np.linalg.LinAlgError:
                    dup = False
                if dup:
                    break
            if not dup:
                out.append(h)
        return out

    # ------------------------------------------------------------ outputs
    def reset(self) -> None:
        """Forget all hypotheses (detection timeout, or a new docking attempt)."""
        self._hyps = []
        self._last_update_s = None
        self._reported = None

    def estimate(self, now_s: float, base_in_fixed: SE2) -> DockPoseEstimate | None:
        """The reported hypothesis at ``now_s`` seen from ``base_in_fixed``; ``None`` if none or timed out."""
        if not self._hyps or self._last_update_s is None:
            return None
        if now_s - self._last_update_s > self.params.timeout_s:
            return None
        h = next((h for h in self._hyps if h.uid == self._reported), self._hyps[0])
        fixed = SE2(float(h.x[0]), float(h.x[1]), float(h.x[2]))
        in_base = base_in_fixed.inverse() * fixed
        in_cam = self.optical_in_base.inverse() * se3_of(in_base)
        return DockPoseEstimate(
            stamp_s=now_s,
            contact_in_fixed=fixed,
            covariance=h.p.copy(),
            contact_in_base=in_base,
            contact_in_camera=in_cam,
            measurement=h.last if h.last_s == now_s else None,
            ambiguous=self._last_ambiguous,
            hypotheses=len(self._hyps),
            age_s=now_s - self._last_update_s,
        )

    def predicted_corners(self, base_in_fixed: SE2) -> list[tuple[int, F64]] | None:
        """``(marker id, corner pixels (4, 2))`` of the rig markers that face the camera and lie
        inside the image, at the reported hypothesis seen from ``base_in_fixed`` (for ROI tracking)."""
        if not self._hyps:
            return None
        h = next((h for h in self._hyps if h.uid == self._reported), self._hyps[0])
        in_base = base_in_fixed.inverse() * SE2(float(h.x[0]), float(h.x[1]), float(h.x[2]))
        rig_in_cam = self.optical_in_base.inverse() * se3_of(in_base)
        out: list[tuple[int, F64]] = []
        cam = self.camera
        for mk in self.rig.markers:
            m_in_cam = rig_in_cam * mk.in_rig
            pc = m_in_cam.apply(marker_object_points(mk.size_m))
            facing = float(m_in_cam.rotation[:, 2] @ m_in_cam.translation) < 0.0
            if not facing or (pc[:, 2] <= 0.05).any():
                continue
            uv = cam.project(pc)
            inside = (
                (uv[:, 0] >= 0) & (uv[:, 0] <= cam.width - 1) & (uv[:, 1] >= 0) & (uv[:, 1] <= cam.height - 1)
            )
            if inside.all():
                out.append((mk.marker_id, uv))
        return out or None
