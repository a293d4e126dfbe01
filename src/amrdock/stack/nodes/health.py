"""``localization_monitor``: the localization health monitor as a node.

It scores every localizer update (:mod:`amrdock.localization.health`): the
observation the localizer used (``/cloud`` or ``/scan``, matched by stamp, placed
in ``base_footprint`` through TF) at the published pose against the map, the
innovation against the covariance, the spread. It publishes its state on
``/diagnostics`` (``DiagnosticStatus`` level 0 OK, 1 DEGRADED as WARN, 2 LOST as
ERROR) and on ``/localization_monitor/state`` (``std_msgs/String``: ``OK``,
``DEGRADED``, ``LOST``). While LOST it stops the robot (zero twists on its
``cmd_vel_mux`` input, above docking and navigation; navigation pauses on the
state topic) and asks the localizer to relocalize (``RELOCALIZE_TOPIC``): a
local search first, the whole map after ``global_after_s``; it moves on only
once the evidence is good again for ``ok_after_s``.
"""

from __future__ import annotations

import math

import numpy as np

from amrdock.geometry.se2 import SE2
from amrdock.geometry.se3 import yaw_from_quat
from amrdock.localization import Observation, beams_from_cloud, beams_from_scan
from amrdock.localization.health import (
    AgreementField,
    HealthLevel,
    HealthMonitor,
    LocalizationMonitorParams,
    innovation_nis,
    instant_level,
)
from amrdock.maps.grid import OccupancyGrid
from amrdock.messages import (
    DiagnosticArray,
    DiagnosticStatus,
    Header,
    KeyValue,
    LaserScan,
    PointCloud2,
    PoseWithCovarianceStamped,
    String,
    Time,
    Twist,
)
from amrdock.stack.node import NodeSpec, Outputs, Port
from amrdock.stack.nodes.localizer import RELOCALIZE_TOPIC, relocalize_request
from amrdock.stack.tf import TfError, TransformLookup

__all__ = ["STATE_TOPIC", "LocalizationMonitorNode"]

STATE_TOPIC = "/localization_monitor/state"  # std_msgs/String: OK / DEGRADED / LOST
_KEEP = 12  # observations kept to pair with the poses (the localizer publishes within a few)


def _se2(msg: PoseWithCovarianceStamped) -> SE2:
    q = msg.pose.pose.orientation
    return SE2(
        msg.pose.pose.position.x, msg.pose.pose.position.y, yaw_from_quat(np.array([q.x, q.y, q.z, q.w]))
    )


def _cov3(msg: PoseWithCovarianceStamped) -> np.ndarray:
    c = np.asarray(msg.pose.covariance, dtype=np.float64).reshape(6, 6)
    idx = np.array([0, 1, 5])
    out: np.ndarray = c[np.ix_(idx, idx)]
    return out


class LocalizationMonitorNode:
    """Inputs: ``pose_topic`` (the localizer's PoseWithCovarianceStamped in ``map``),
    ``observation_topic`` (``/cloud`` PointCloud2 or ``/scan`` LaserScan, what the
    localizer reads), ``/initialpose``. Outputs: ``/diagnostics``, :data:`STATE_TOPIC`,
    ``params.cmd_vel_topic`` (Twist, zero while LOST), :data:`RELOCALIZE_TOPIC`.
    Ticks at ``rate_hz``.

    ``history`` keeps ``(t_s, state)`` at every change; ``evidence`` counts updates
    scored.
    """

    def __init__(
        self,
        grid: OccupancyGrid,
        tf: TransformLookup,
        params: LocalizationMonitorParams | None = None,
        *,
        pose_topic: str = "/localization_pose",
        observation_topic: str = "/cloud",
        range_min_m: float = 0.0,
        range_max_m: float = math.inf,
        base_frame: str = "base_footprint",
        odom_frame: str = "odom",
        name: str = "localization_monitor",
    ) -> None:
        self.params = p = params or LocalizationMonitorParams()
        self.tf = tf
        self.field = AgreementField(grid)
        self.monitor = HealthMonitor(p)
        self.pose_topic, self.observation_topic = pose_topic, observation_topic
        self._range = (range_min_m, range_max_m)
        self._base, self._odom = base_frame, odom_frame
        obs_type: type = LaserScan if observation_topic.endswith("scan") else PointCloud2
        self.spec = NodeSpec(
            name,
            inputs=(
                Port(pose_topic, PoseWithCovarianceStamped),
                Port(observation_topic, obs_type),
                Port("/initialpose", PoseWithCovarianceStamped),
            ),
            outputs=(
                Port("/diagnostics", DiagnosticArray),
                Port(STATE_TOPIC, String),
                Port(p.cmd_vel_topic, Twist),
                Port(RELOCALIZE_TOPIC, String),
            ),
            period_ns=round(1e9 / p.rate_hz),
        )
        self._obs: dict[int, np.ndarray] = {}  # stamp -> points (N, 2) in base
        self._pending: dict[int, PoseWithCovarianceStamped] = {}  # poses waiting for their observation
        self._prev: tuple[SE2, np.ndarray, SE2] | None = None  # pose, cov, odom pose of the last update
        self._last_odom: SE2 | None = None
        self._requests: list[tuple[float, str]] = []  # (t_s, kind) sent in the current LOST episode
        self.history: list[tuple[float, HealthLevel]] = []
        self.evidence = 0

    @property
    def state(self) -> HealthLevel:
        return self.monitor.state

    # ---------------------------------------------------------------- inputs
    def _points(self, msg: PointCloud2 | LaserScan) -> np.ndarray | None:
        try:
            mount = self.tf.lookup_se2(self._base, msg.header.frame_id)
        except TfError:
            return None
        lo, hi = self._range
        if isinstance(msg, LaserScan):
            beams = beams_from_scan(msg, mount)
        else:
            beams = beams_from_cloud(msg, range_min=lo, range_max=hi, cloud_in_base=mount)
        return Observation(msg.header.stamp.to_s(), (beams,)).points_in_base()

    def on_message(self, topic: str, msg: object, now_ns: int) -> Outputs:
        if topic == "/initialpose":
            self.monitor.reset(now_ns * 1e-9, "initial pose given")
            self._prev = None
            self._requests = []
            return self._publish(now_ns)
        if isinstance(msg, PointCloud2 | LaserScan):
            pts = self._points(msg)
            stamp = msg.header.stamp.to_ns()
            if pts is not None:
                self._obs[stamp] = pts
                while len(self._obs) > _KEEP:
                    del self._obs[next(iter(self._obs))]
            pending = self._pending.pop(stamp, None)  # the pose came first (delivery order)
            return self._score(pending, now_ns) if pending is not None else []
        if isinstance(msg, PoseWithCovarianceStamped):
            stamp = msg.header.stamp.to_ns()
            if stamp not in self._obs and (not self._obs or stamp > max(self._obs)):
                self._pending[stamp] = msg  # its observation is still on the way
                while len(self._pending) > _KEEP:
                    del self._pending[next(iter(self._pending))]
                return []
            return self._score(msg, now_ns)
        return []

    def _score(self, msg: PoseWithCovarianceStamped, now_ns: int) -> Outputs:
        p = self.params
        stamp = msg.header.stamp.to_ns()
        pose, cov = _se2(msg), _cov3(msg)
        if not all(math.isfinite(v) for v in (pose.x, pose.y, pose.yaw)) or not np.all(np.isfinite(cov)):
            ev = instant_level(math.nan, math.inf, math.inf, 0, p)
            self.monitor.step(stamp * 1e-9, ev)
            return self._publish(now_ns)
        pts = self._obs.get(stamp)
        try:
            odom = self.tf.lookup_se2(self._odom, self._base, stamp, tolerance_ns=round(0.1e9))
        except TfError:
            odom = None
        fraction = self.field.fraction(pts, pose, p.inlier_distance_m) if pts is not None else math.nan
        nis = math.nan
        if self._prev is not None and odom is not None:
            nis = innovation_nis(self._prev, pose, cov, odom, p)
        evals = np.linalg.eigvalsh(0.5 * (cov[:2, :2] + cov[:2, :2].T))
        std_xy = math.sqrt(max(float(evals[-1]), 0.0))
        ev = instant_level(fraction, nis, std_xy, 0 if pts is None else int(pts.shape[0]), p)
        self.monitor.step(stamp * 1e-9, ev)
        self.evidence += 1
        if odom is not None:
            self._prev = (pose, cov, odom)
            self._last_odom = odom
        if self.monitor.state is HealthLevel.LOST and p.stop:  # stop at once, not at the next tick
            return [(p.cmd_vel_topic, Twist()), *self._publish(now_ns)]
        return self._publish(now_ns)

    # ----------------------------------------------------------------- ticks
    def on_tick(self, now_ns: int) -> Outputs:
        p = self.params
        t = now_ns * 1e-9
        out: Outputs = []
        if self._last_odom is not None and self.monitor.state is not HealthLevel.LOST:
            try:
                now_odom = self.tf.lookup_se2(self._odom, self._base, now_ns, tolerance_ns=round(0.2e9))
                moved = math.hypot(now_odom.x - self._last_odom.x, now_odom.y - self._last_odom.y)
                if moved > p.stale_distance_m:
                    self.monitor.stale(t, f"no localizer update over {moved:.1f} m of odometry")
                    out += self._publish(now_ns)
            except TfError:
                pass
        if self.monitor.state is not HealthLevel.LOST:
            self._requests = []
            return out
        if p.stop:
            out.append((p.cmd_vel_topic, Twist()))
        if p.relocalize:
            out += self._maybe_request(t)
        return out + self._publish(now_ns, diagnostics=False)

    def _maybe_request(self, t: float) -> Outputs:
        p = self.params
        since = self.monitor.since_s if self.monitor.since_s is not None else t
        if self._requests and t - self._requests[-1][0] < p.retry_s - 1e-9:
            return []
        kind = "global" if t - since >= p.global_after_s - 1e-9 else "local"
        self._requests.append((t, kind))
        self._prev = None  # the relocalization's jump is not an innovation
        req = relocalize_request(kind, p.local_window_xy_m, p.local_window_yaw_rad)
        return [(RELOCALIZE_TOPIC, req)]

    def _publish(self, now_ns: int, *, diagnostics: bool = True) -> Outputs:
        m = self.monitor
        if not self.history or self.history[-1][1] is not m.state:
            self.history.append((now_ns * 1e-9, m.state))
        out: Outputs = [(STATE_TOPIC, String(m.state.name))]
        if diagnostics:
            ev = m.last
            values = [KeyValue("state", m.state.name), KeyValue("relocalizations", str(len(self._requests)))]
            if ev is not None:
                values += [
                    KeyValue("scan_agreement", f"{ev.fraction:.4g}"),
                    KeyValue("nis", f"{ev.nis:.4g}"),
                    KeyValue("std_xy_m", f"{ev.std_xy_m:.4g}"),
                    KeyValue("points", str(ev.points)),
                    KeyValue("evidence", ev.level.name),
                ]
            status = DiagnosticStatus(int(m.state), self.spec.name, m.reason, values=tuple(values))
            out.append(("/diagnostics", DiagnosticArray(Header(Time.from_ns(now_ns), ""), (status,))))
        return out
