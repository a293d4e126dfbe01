"""Localization health: is the localizer's pose still the robot's? (pure numpy/scipy)

Three pieces of evidence are scored at every localizer update:

* **scan agreement**: the fraction of the scan's points that land within
  ``inlier_distance_m`` of an occupied map cell when placed at the estimated
  pose (:class:`AgreementField`, an exact Euclidean distance transform of the
  map, nearest-cell lookup). A well localized robot sees its map; unmapped
  obstacles (people, pallets) lower the fraction somewhat, a wrong pose lowers
  it a lot.
* **innovation vs covariance**: the normalized innovation squared (NIS) of the
  step between two successive estimates against what the odometry predicted,
  ``d = est_k - (est_{k-1} (+) odom increment)``, ``NIS = d^T S^-1 d`` with
  ``S = P_{k-1} + P_k + Q(odometry) + floor`` (3 dof, ``x_m, y_m, yaw_rad`` in
  ``map``). A localizer that jumps further than its own covariance allows is
  not to be trusted until it settles.
* **spread**: the position standard deviation of the estimate's covariance
  (AMCL: the particle set's; the scan matcher: its growing ``P`` when nothing
  matches).

:func:`instant_level` turns one update's evidence into a level; the
:class:`HealthMonitor` state machine adds hysteresis in time (seconds of the
update stamps): ``OK -> DEGRADED`` once degraded evidence lasted
``degraded_after_s``, ``-> LOST`` once lost evidence lasted ``lost_after_s``
or degraded evidence ``degraded_to_lost_s``; back to ``OK`` only after
``ok_after_s`` of good evidence.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray
from scipy.ndimage import distance_transform_edt

from amrdock.config import rule
from amrdock.geometry.se2 import SE2, wrap_angle
from amrdock.maps.grid import OCCUPIED, OccupancyGrid

__all__ = [
    "AgreementField",
    "HealthEvidence",
    "HealthLevel",
    "HealthMonitor",
    "LocalizationMonitorParams",
    "innovation_nis",
    "instant_level",
]

F64 = NDArray[np.float64]


class HealthLevel(enum.IntEnum):
    """The monitor's state (ordered: higher is worse); values match ``DiagnosticStatus`` levels."""

    OK = 0
    DEGRADED = 1
    LOST = 2


@dataclass(frozen=True, slots=True, kw_only=True)
class LocalizationMonitorParams:
    """``localization_monitor: ros__parameters``.

    Evidence thresholds: ``inlier_distance_m`` (m) from an occupied cell makes a point
    agree; at least ``ok_fraction`` of the points agreeing is good, below
    ``degraded_fraction`` degraded, below ``lost_fraction`` lost. ``nis_gate``
    (default: chi-square 3 dof, 99.9 %) bounds the innovation; ``floor_xy_m`` /
    ``floor_yaw_rad`` are added to its covariance (map quantization), and
    ``odom_std_xy`` (per m) / ``odom_std_yaw`` (per rad) allow for odometry error
    between updates. A position standard deviation above ``degraded_std_xy_m`` /
    ``lost_std_xy_m`` (m) is degraded / lost evidence. ``min_points``: fewer scan
    points say nothing (degraded).

    Hysteresis (s): see the module docstring. ``stale_distance_m``: the odometry moved
    that far (m) without a localizer update: degraded evidence.

    Actions while LOST: ``stop`` publishes zero twists on ``cmd_vel_topic`` (a
    ``cmd_vel_mux`` source of priority ``cmd_vel_priority``, added by
    ``build_stack``) and pauses navigation; ``relocalize`` asks the localizer for a
    local search (``local_window_xy_m`` / ``local_window_yaw_rad`` around its pose)
    and, if still lost ``global_after_s`` later, a global one (whole map),
    repeated every ``retry_s``.
    """

    enabled: bool = False  # the thesis had none; amr-v1.yaml turns it on (benchmarks/notes/health.md)
    inlier_distance_m: float = field(default=0.1, metadata=rule(gt=0.0, le=1.0))
    ok_fraction: float = field(default=0.6, metadata=rule(gt=0.0, le=1.0))
    degraded_fraction: float = field(default=0.5, metadata=rule(gt=0.0, le=1.0))
    lost_fraction: float = field(default=0.3, metadata=rule(ge=0.0, le=1.0))
    nis_gate: float = field(default=16.27, metadata=rule(gt=0.0))
    floor_xy_m: float = field(default=0.02, metadata=rule(ge=0.0))
    floor_yaw_rad: float = field(default=0.02, metadata=rule(ge=0.0))
    odom_std_xy: float = field(default=0.05, metadata=rule(ge=0.0))
    odom_std_yaw: float = field(default=0.05, metadata=rule(ge=0.0))
    degraded_std_xy_m: float = field(default=0.3, metadata=rule(gt=0.0))
    lost_std_xy_m: float = field(default=1.0, metadata=rule(gt=0.0))
    min_points: int = field(default=20, metadata=rule(ge=1))
    degraded_after_s: float = field(default=0.2, metadata=rule(ge=0.0, le=60.0))
    lost_after_s: float = field(default=0.3, metadata=rule(ge=0.0, le=60.0))
    degraded_to_lost_s: float = field(default=1.0, metadata=rule(ge=0.0, le=600.0))
    ok_after_s: float = field(default=1.0, metadata=rule(ge=0.0, le=60.0))
    stale_distance_m: float = field(default=1.0, metadata=rule(gt=0.0, le=100.0))
    stop: bool = True
    relocalize: bool = True
    local_window_xy_m: float = field(default=1.2, metadata=rule(gt=0.0, le=5.0))
    local_window_yaw_rad: float = field(default=0.6, metadata=rule(gt=0.0, le=math.pi))
    global_after_s: float = field(default=4.0, metadata=rule(ge=0.0, le=600.0))
    retry_s: float = field(default=3.0, metadata=rule(gt=0.0, le=600.0))
    cmd_vel_topic: str = "/cmd_vel/localization"
    cmd_vel_priority: int = field(default=200, metadata=rule(ge=0, le=255))
    rate_hz: float = field(default=10.0, metadata=rule(gt=0.0, le=100.0))

    def __post_init__(self) -> None:
        if not self.lost_fraction < self.degraded_fraction <= self.ok_fraction:
            raise ValueError("lost_fraction: must be < degraded_fraction <= ok_fraction")
        if self.lost_std_xy_m < self.degraded_std_xy_m:
            raise ValueError("lost_std_xy_m: must be >= degraded_std_xy_m")


class AgreementField:
    """Distance (m) from every cell of ``grid`` to the nearest occupied cell centre (float32).

    :meth:`fraction` scores points ``(N, 2)`` in ``map``: off-map points never agree.
    """

    def __init__(self, grid: OccupancyGrid) -> None:
        occ = grid.data == OCCUPIED
        self.res = grid.resolution_m
        self.ox, self.oy = grid.origin_xy
        self.rows, self.cols = occ.shape
        dist = distance_transform_edt(~occ) * self.res if occ.any() else np.full(occ.shape, np.inf)
        self.dist: NDArray[np.float32] = dist.astype(np.float32)

    def distances(self, pts_map: F64) -> F64:
        """Distance (m) to the nearest occupied cell for points ``(N, 2)`` in ``map`` (inf off the map)."""
        col = np.floor((pts_map[:, 0] - self.ox) / self.res).astype(np.int64)
        row = np.floor((pts_map[:, 1] - self.oy) / self.res).astype(np.int64)
        inside = (col >= 0) & (col < self.cols) & (row >= 0) & (row < self.rows)
        out = np.full(pts_map.shape[0], np.inf)
        out[inside] = self.dist[row[inside], col[inside]]
        return out

    def fraction(self, pts_base: F64, pose: SE2, inlier_distance_m: float) -> float:
        """Fraction of points ``(N, 2)`` (``base_footprint``, m) within ``inlier_distance_m`` of an
        occupied cell when the base is at ``pose`` in ``map`` (NaN for no points)."""
        if pts_base.shape[0] == 0:
            return math.nan
        d = self.distances(pose.apply(pts_base))
        return float(np.mean(d <= inlier_distance_m))


def _delta(a: SE2, b: SE2) -> F64:
    """``b - a`` as ``(dx_m, dy_m, dyaw_rad)`` in ``map`` (yaw wrapped)."""
    return np.array([b.x - a.x, b.y - a.y, wrap_angle(b.yaw - a.yaw)])


def innovation_nis(
    prev: tuple[SE2, F64, SE2],
    pose: SE2,
    cov: F64,
    odom: SE2,
    params: LocalizationMonitorParams,
) -> float:
    """NIS of the estimate ``pose`` (``map``) against ``prev_pose`` moved by the odometry increment
    ``prev_odom^-1 odom`` (both ``base_footprint`` in ``odom``); covariances ``(3, 3)`` over
    ``(x_m, y_m, yaw_rad)`` (see the module docstring for ``S``); ``prev`` is
    ``(prev_pose, prev_cov, prev_odom)``."""
    prev_pose, prev_cov, prev_odom = prev
    inc = prev_odom.inverse() * odom
    pred = prev_pose * inc
    d = _delta(pred, pose)
    dist = math.hypot(inc.x, inc.y)
    p = params
    q = np.diag(
        [
            (p.odom_std_xy * dist) ** 2 + p.floor_xy_m**2,
            (p.odom_std_xy * dist) ** 2 + p.floor_xy_m**2,
            (p.odom_std_yaw * abs(inc.yaw)) ** 2 + p.floor_yaw_rad**2,
        ]
    )
    s = np.asarray(prev_cov, dtype=np.float64) + np.asarray(cov, dtype=np.float64) + q
    try:
        return float(d @ np.linalg.solve(s, d))
    except np.linalg.LinAlgError:
        return math.inf


@dataclass(frozen=True, slots=True)
class HealthEvidence:
    """One update's evidence: agreement ``fraction`` (NaN: no points), ``nis`` (NaN: no
    previous estimate), position ``std_xy_m``, point count, and the level and reason it gives."""

    fraction: float
    nis: float
    std_xy_m: float
    points: int
    level: HealthLevel
    reason: str


def instant_level(
    fraction: float, nis: float, std_xy_m: float, points: int, params: LocalizationMonitorParams
) -> HealthEvidence:
    """The level one update's evidence gives on its own (worst of the three tests)."""
    p = params
    level, reason = HealthLevel.OK, "scan matches the map"
    if points < p.min_points or not math.isfinite(fraction):
        level, reason = HealthLevel.DEGRADED, f"too few scan points ({points})"
    elif fraction < p.lost_fraction:
        level, reason = HealthLevel.LOST, f"scan does not match the map ({fraction:.0%} of points)"
    elif fraction < p.degraded_fraction:
        level, reason = HealthLevel.DEGRADED, f"scan matches the map poorly ({fraction:.0%} of points)"
    elif fraction < p.ok_fraction:
        level, reason = HealthLevel.DEGRADED, f"scan matches the map partly ({fraction:.0%} of points)"
    if std_xy_m > p.lost_std_xy_m and level < HealthLevel.LOST:
        level, reason = HealthLevel.LOST, f"pose spread {std_xy_m:.2f} m"
    elif std_xy_m > p.degraded_std_xy_m and level < HealthLevel.DEGRADED:
        level, reason = HealthLevel.DEGRADED, f"pose spread {std_xy_m:.2f} m"
    if math.isfinite(nis) and nis > p.nis_gate and level < HealthLevel.DEGRADED:
        level, reason = HealthLevel.DEGRADED, f"innovation outside the covariance (NIS {nis:.1f})"
    elif not math.isfinite(nis) and not math.isnan(nis) and level < HealthLevel.DEGRADED:
        level, reason = HealthLevel.DEGRADED, "innovation outside the covariance (NIS inf)"
    return HealthEvidence(fraction, nis, std_xy_m, points, level, reason)


class HealthMonitor:
    """OK / DEGRADED / LOST with hysteresis over evidence stamped in seconds.

    Starts ``DEGRADED`` ("not yet confirmed") and reaches ``OK`` after ``ok_after_s``
    of good evidence. ``since_s`` is when the current state began.
    """

    def __init__(self, params: LocalizationMonitorParams) -> None:
        self.params = params
        self.state = HealthLevel.DEGRADED
        self.reason = "waiting for the localizer"
        self.since_s: float | None = None
        self._good_since: float | None = None  # start of the current run of OK evidence
        self._bad_since: float | None = None  # start of the current run of >= DEGRADED evidence
        self._lost_since: float | None = None  # start of the current run of LOST evidence
        self.last: HealthEvidence | None = None

    def reset(self, t_s: float, reason: str) -> None:
        """Forget the evidence (a new initial pose or a relocalization): ``DEGRADED`` until confirmed."""
        self.state, self.reason, self.since_s = HealthLevel.DEGRADED, reason, t_s
        self._good_since = self._bad_since = self._lost_since = None

    def _set(self, state: HealthLevel, t_s: float, reason: str) -> None:
        if state is not self.state:
            self.state, self.since_s = state, t_s
        self.reason = reason

    def step(self, t_s: float, ev: HealthEvidence) -> HealthLevel:
        """Fold one update's evidence stamped ``t_s`` (s) in; returns the state."""
        p = self.params
        self.last = ev
        if ev.level is HealthLevel.OK:
            self._bad_since = self._lost_since = None
            self._good_since = t_s if self._good_since is None else self._good_since
            if self.state is not HealthLevel.OK and t_s - self._good_since >= p.ok_after_s - 1e-9:
                self._set(HealthLevel.OK, t_s, ev.reason)
            return self.state
        self._good_since = None
        self._bad_since = t_s if self._bad_since is None else self._bad_since
        if ev.level is HealthLevel.LOST:
            self._lost_since = t_s if self._lost_since is None else self._lost_since
        else:
            self._lost_since = None
        bad_for = t_s - self._bad_since
        lost_for = t_s - self._lost_since if self._lost_since is not None else -1.0
        if self.state is HealthLevel.LOST:
            self.reason = ev.reason
            return self.state
        if lost_for >= p.lost_after_s - 1e-9 or bad_for >= p.degraded_to_lost_s - 1e-9:
            self._set(HealthLevel.LOST, t_s, ev.reason)
        elif bad_for >= p.degraded_after_s - 1e-9:
            self._set(HealthLevel.DEGRADED, t_s, ev.reason)
        return self.state

    def stale(self, t_s: float, reason: str) -> HealthLevel:
        """No update when one was due: degraded evidence at ``t_s``."""
        return self.step(t_s, HealthEvidence(math.nan, math.nan, math.nan, 0, HealthLevel.DEGRADED, reason))
