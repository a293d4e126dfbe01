"""Scoring probes: the only readers of ground truth besides the simulator.

A probe subscribes to ``/ground_truth/*`` through the bus's privileged
subscription and compares it with what the stack believes: its TF
(``map -> base_footprint``), its published pose with covariance, its dock
pose. Probes never feed anything back into the stack.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from amrdock.geometry.se2 import SE2, wrap_angle
from amrdock.geometry.se3 import yaw_from_quat
from amrdock.maps.grid import OCCUPIED
from amrdock.messages import Odometry, Pose, PoseStamped, PoseWithCovarianceStamped
from amrdock.runtime.bus import Bus
from amrdock.sim.mapping import world_map
from amrdock.sim.simulator import Simulator
from amrdock.stack.build import Stack
from amrdock.stack.tf import TfError

__all__ = ["ClearanceProbe", "DockProbe", "PoseProbe", "TruthTrack", "se2_of_pose"]

F64 = NDArray[np.float64]


def se2_of_pose(p: Pose) -> SE2:
    q = p.orientation
    return SE2(p.position.x, p.position.y, yaw_from_quat(np.array([q.x, q.y, q.z, q.w])))


class TruthTrack:
    """The true ``base_footprint`` in ``map`` (``/ground_truth/odom``), with ``keep_s`` of history."""

    def __init__(self, bus: Bus, *, keep_s: float = 5.0) -> None:
        self._t: list[int] = []
        self._p: list[SE2] = []
        self._keep_ns = round(keep_s * 1e9)
        self.path: list[tuple[float, float, float]] = []  # every sample (x, y, yaw)
        self.log: list[tuple[float, float, float, float, float, float, float]] = []  # t_s, pose, body twist
        bus.subscribe("/ground_truth/odom", self._on_truth, privileged=True)

    def _on_truth(self, msg: object) -> None:
        assert isinstance(msg, Odometry)
        t = msg.header.stamp.to_ns()
        p = se2_of_pose(msg.pose.pose)
        self._t.append(t)
        self._p.append(p)
        self.path.append((p.x, p.y, p.yaw))
        tw = msg.twist.twist
        self.log.append((t * 1e-9, p.x, p.y, p.yaw, tw.linear.x, tw.linear.y, tw.angular.z))
        cut = bisect.bisect_left(self._t, t - self._keep_ns)
        if cut:
            del self._t[:cut], self._p[:cut]

    @property
    def latest(self) -> SE2 | None:
        return self._p[-1] if self._p else None

    def at(self, t_ns: int) -> SE2 | None:
        """The true pose at ``t_ns`` (interpolated; ``None`` outside the kept history)."""
        ts = self._t
        if not ts or t_ns < ts[0] or t_ns > ts[-1]:
            return None
        i = bisect.bisect_left(ts, t_ns)
        if ts[i] == t_ns:
            return self._p[i]
        a, b = self._p[i - 1], self._p[i]
        u = (t_ns - ts[i - 1]) / (ts[i] - ts[i - 1])
        return SE2(
            a.x + u * (b.x - a.x), a.y + u * (b.y - a.y), wrap_angle(a.yaw + u * wrap_angle(b.yaw - a.yaw))
        )


def _nees(err: F64, cov: F64) -> float:
    try:
        return float(err @ np.linalg.solve(cov, err)) / 3.0
    except np.linalg.LinAlgError:
        return math.inf


@dataclass
class PoseSamples:
    """What a :class:`PoseProbe` measured (lists of samples, units in the names)."""

    pos_err_cm: list[float] = field(default_factory=list)
    yaw_err_deg: list[float] = field(default_factory=list)  # signed
    cov_xx: list[float] = field(default_factory=list)
    cov_yy: list[float] = field(default_factory=list)
    cov_yawyaw: list[float] = field(default_factory=list)
    nees: list[float] = field(default_factory=list)  # per degree of freedom
    believed: list[tuple[float, float, float]] = field(default_factory=list)


class PoseProbe:
    """Scores a stack's localization against ground truth.

    * every ``period_ns`` (from ``phase_ns``): the pose the stack would use now,
      ``map -> base_footprint`` from its TF (``map -> odom`` held up to
      ``tolerance_s``), against the true pose at the same instant;
    * every published pose (``localizer.pose_topic``): its covariance, and its NEES
      against the true pose at its stamp.

    Samples before ``score_from_s`` are not kept. Register it with the scheduler
    after the stack, so that it runs after the stack at equal times.
    """

    def __init__(
        self,
        bus: Bus,
        stack: Stack,
        truth: TruthTrack,
        *,
        period_ns: int,
        phase_ns: int = 0,
        tolerance_s: float = 0.5,
        score_from_s: float = 0.0,
        name: str = "pose_probe",
    ) -> None:
        self.name = name
        self.stack, self.truth = stack, truth
        self.period_ns, self.phase_ns = period_ns, phase_ns
        self._tol_ns = round(tolerance_s * 1e9)
        self._from_ns = round(score_from_s * 1e9)
        self.samples = PoseSamples()
        bus.subscribe(stack.topic(stack.pose_topic), self._on_pose)

    def _on_pose(self, msg: object) -> None:
        assert isinstance(msg, PoseWithCovarianceStamped)
        t = msg.header.stamp.to_ns()
        truth = self.truth.at(t)
        if truth is None or t < self._from_ns:
            return
        est = se2_of_pose(msg.pose.pose)
        c6 = np.asarray(msg.pose.covariance, dtype=np.float64).reshape(6, 6)
        idx = np.array([0, 1, 5])
        cov = c6[np.ix_(idx, idx)]
        s = self.samples
        s.cov_xx.append(float(cov[0, 0]))
        s.cov_yy.append(float(cov[1, 1]))
        s.cov_yawyaw.append(float(cov[2, 2]))
        err = np.array([est.x - truth.x, est.y - truth.y, wrap_angle(est.yaw - truth.yaw)])
        s.nees.append(_nees(err, cov))

    def tick(self, now_ns: int) -> None:
        if now_ns < self._from_ns:
            return
        truth = self.truth.at(now_ns)
        if truth is None:
            return
        try:
            est = self.stack.tf.lookup_se2("map", "base_footprint", now_ns, tolerance_ns=self._tol_ns)
        except TfError:
            return
        s = self.samples
        s.pos_err_cm.append(100.0 * math.hypot(est.x - truth.x, est.y - truth.y))
        s.yaw_err_deg.append(math.degrees(wrap_angle(est.yaw - truth.yaw)))
        s.believed.append((est.x, est.y, est.yaw))


class DockProbe:
    """The stack's filtered dock contact (``/dock_pose`` in ``odom``, placed in ``map`` with
    the stack's own TF) against the dock's true contact (``/ground_truth/dock/<id>/contact``)."""

    def __init__(self, bus: Bus, stack: Stack, dock_id: str, *, tolerance_s: float = 0.5) -> None:
        self.stack = stack
        self._tol_ns = round(tolerance_s * 1e9)
        self.truth: SE2 | None = None
        self.believed: SE2 | None = None
        self.in_odom: SE2 | None = None
        bus.subscribe(f"/ground_truth/dock/{dock_id}/contact", self._on_truth, privileged=True)
        bus.subscribe(stack.topic("/dock_pose"), self._on_dock)

    def _on_truth(self, msg: object) -> None:
        assert isinstance(msg, PoseStamped)
        self.truth = se2_of_pose(msg.pose)

    def _on_dock(self, msg: object) -> None:
        assert isinstance(msg, PoseWithCovarianceStamped)
        pose = se2_of_pose(msg.pose.pose)
        self.in_odom = pose
        try:
            m2o = self.stack.tf.lookup_se2(
                "map", msg.header.frame_id, msg.header.stamp.to_ns(), tolerance_ns=self._tol_ns
            )
        except TfError:
            return
        self.believed = m2o * pose

    def error(self) -> tuple[float, float] | None:
        """(position mm, |yaw| deg) of the last believed contact in ``map``, or ``None``."""
        if self.truth is None or self.believed is None:
            return None
        b, t = self.believed, self.truth
        return 1000.0 * math.hypot(b.x - t.x, b.y - t.y), abs(math.degrees(wrap_angle(b.yaw - t.yaw)))


class ClearanceProbe:
    """Ground truth: the smallest distance (m) from the true footprint to any static obstacle of
    the world (2.5 cm grid over the robot's body height) or mannequin, sampled at 10 Hz."""

    def __init__(self, sim: Simulator, truth: TruthTrack, footprint: F64) -> None:
        self.name = "clearance_probe"
        self.sim, self.truth = sim, truth
        res = 0.025
        g = world_map(sim.world, sim.scenario.world.size, resolution_m=res, z_min_m=0.06, z_max_m=0.45)
        self.grid = g
        free = g.data != OCCUPIED
        self._edt = ndimage.distance_transform_edt(free) * res
        edges = []
        for i in range(len(footprint)):
            a, b = footprint[i], footprint[(i + 1) % len(footprint)]
            n = max(2, math.ceil(float(np.linalg.norm(b - a)) / 0.02))
            edges.append(a + np.linspace(0.0, 1.0, n, endpoint=False)[:, None] * (b - a))
        self._outline = np.vstack(edges)
        self._radius = [m.radius_m for m in sim.scenario.world.mannequins]
        self.min_m = math.inf

    def tick(self, now_ns: int) -> None:
        pose = self.truth.latest
        if pose is None:
            return
        pts = pose.apply(self._outline)
        rc = self.grid.world_to_cell(pts)
        rows, cols = self.grid.shape
        ok = (rc[:, 0] >= 0) & (rc[:, 0] < rows) & (rc[:, 1] >= 0) & (rc[:, 1] < cols)
        d = float(self._edt[rc[ok, 0], rc[ok, 1]].min()) if ok.any() else 0.0
        people = self.sim.mannequin_positions()
        if len(people):
            dist = np.linalg.norm(pts[None, :, :] - people[:, None, :], axis=2).min(axis=1)
            d = min(d, float((dist - np.asarray(self._radius)).min()))
        self.min_m = min(self.min_m, max(d, 0.0))
