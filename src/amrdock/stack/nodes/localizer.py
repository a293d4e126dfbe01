"""``localizer``: a map-based :class:`~amrdock.localization.Localizer` as a node.

It places each observation through TF (the cloud's or scan's frame in
``base_footprint``, and ``base_footprint`` in ``odom`` at the observation's
stamp) and publishes the pose and ``map -> odom``, as nav2_amcl and
neo_localization2 do.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field

import numpy as np

from amrdock.config import rule
from amrdock.geometry.se2 import SE2
from amrdock.geometry.se3 import yaw_from_quat
from amrdock.localization import (
    BeamSet,
    Localizer,
    Observation,
    PoseEstimate,
    beams_from_cloud,
    beams_from_scan,
    pose_message,
    transform_message,
)
from amrdock.messages import (
    DiagnosticArray,
    DiagnosticStatus,
    Header,
    KeyValue,
    LaserScan,
    PointCloud2,
    PoseWithCovarianceStamped,
    TFMessage,
    Time,
)
from amrdock.stack.node import NodeSpec, Outputs, Port
from amrdock.stack.tf import TfError, TransformLookup

__all__ = ["DEFAULT_POSE_TOPIC", "LocalizerInput", "LocalizerNode", "LocalizerNodeParams"]

DEFAULT_POSE_TOPIC = "/localization_pose"  # a localizer's pose when nothing names it (not AMCL's)


class LocalizerInput(enum.Enum):
    """What the localizer is fed (the thesis's variants A, B, C)."""

    SCAN = "scan"  # the merged virtual LaserScan /scan
    CLOUD = "cloud"  # the merged PointCloud2 /cloud
    BOTH = "both"  # both in one update


@dataclass(frozen=True, slots=True, kw_only=True)
class LocalizerNodeParams:
    """The node's own parameters (the localizer's are in its section).

    ``range_min_m``/``range_max_m`` and the height band (m, in the cloud's frame)
    select the cloud points used (``None``: the merger's values, which
    :func:`~amrdock.stack.build.build_stack` fills in); ``transform_tolerance_s`` is
    how far past the newest ``odom -> base_footprint`` an observation may be placed.
    ``pose_topic`` names the pose output honestly per localizer (``None``: what
    :func:`~amrdock.stack.build.build_stack` picks for the localizer kind, ``/amcl_pose``
    for AMCL and ``/localization_pose`` for the scan matcher; a node built directly
    without one publishes on ``/localization_pose``).
    """

    input: LocalizerInput = LocalizerInput.CLOUD
    range_min_m: float | None = field(default=None, metadata=rule(ge=0.0))
    range_max_m: float | None = field(default=None, metadata=rule(gt=0.0))
    min_height_m: float | None = None
    max_height_m: float | None = None
    transform_tolerance_s: float = field(default=0.1, metadata=rule(ge=0.0, le=5.0))
    pose_topic: str | None = None
    odom_frame: str = "odom"
    base_frame: str = "base_footprint"
    map_frame: str = "map"


def _cov3(msg: PoseWithCovarianceStamped) -> np.ndarray | None:
    c = np.asarray(msg.pose.covariance, dtype=np.float64).reshape(6, 6)
    idx = np.array([0, 1, 5])
    cov = c[np.ix_(idx, idx)]
    return cov if np.any(cov) else None


class LocalizerNode:
    """Inputs: ``/cloud`` and/or ``/scan`` (per ``params.input``), ``/initialpose``
    (PoseWithCovarianceStamped in ``map``). Outputs: ``params.pose_topic``
    (PoseWithCovarianceStamped in ``map``) after each filter update, ``/tf``
    (``map -> odom``, stamped at the observation) at every placed observation, and
    ``/diagnostics`` (mode, particle count, score) with each update."""

    def __init__(
        self,
        localizer: Localizer,
        tf: TransformLookup,
        params: LocalizerNodeParams | None = None,
        *,
        name: str = "localizer",
    ) -> None:
        self.localizer, self.tf = localizer, tf
        self.params = p = params or LocalizerNodeParams()
        self.pose_topic: str = p.pose_topic or DEFAULT_POSE_TOPIC
        inputs = [Port("/initialpose", PoseWithCovarianceStamped)]
        if p.input in (LocalizerInput.SCAN, LocalizerInput.BOTH):
            inputs.append(Port("/scan", LaserScan))
        if p.input in (LocalizerInput.CLOUD, LocalizerInput.BOTH):
            inputs.append(Port("/cloud", PointCloud2))
        self.spec = NodeSpec(
            name,
            inputs=tuple(inputs),
            outputs=(
                Port(self.pose_topic, PoseWithCovarianceStamped),
                Port("/tf", TFMessage),
                Port("/diagnostics", DiagnosticArray),
            ),
        )
        self._tol_ns = round(p.transform_tolerance_s * 1e9)
        self._scan: LaserScan | None = None
        self.last: PoseEstimate | None = None
        self.updates = 0
        self.unplaced = 0  # observations dropped because TF could not place them

    def _frame_in_base(self, frame: str) -> SE2:
        return self.tf.lookup_se2(self.params.base_frame, frame)

    def _scan_beams(self, scan: LaserScan) -> BeamSet:
        return beams_from_scan(scan, self._frame_in_base(scan.header.frame_id))

    def _cloud_beams(self, cloud: PointCloud2) -> BeamSet:
        p = self.params
        return beams_from_cloud(
            cloud,
            range_min=0.0 if p.range_min_m is None else p.range_min_m,
            range_max=math.inf if p.range_max_m is None else p.range_max_m,
            cloud_in_base=self._frame_in_base(cloud.header.frame_id),
            min_height_m=-math.inf if p.min_height_m is None else p.min_height_m,
            max_height_m=math.inf if p.max_height_m is None else p.max_height_m,
        )

    def on_message(self, topic: str, msg: object, now_ns: int) -> Outputs:
        p = self.params
        if isinstance(msg, PoseWithCovarianceStamped):
            q = msg.pose.pose.orientation
            yaw = yaw_from_quat(np.array([q.x, q.y, q.z, q.w]))
            pose = SE2(msg.pose.pose.position.x, msg.pose.pose.position.y, yaw)
            if not all(math.isfinite(v) for v in (pose.x, pose.y, pose.yaw)):
                return []
            self.localizer.set_initial_pose(pose, _cov3(msg))
            return []
        if isinstance(msg, LaserScan) and p.input is LocalizerInput.BOTH:
            self._scan = msg
            return []
        stamp_ns: int
        try:
            if isinstance(msg, LaserScan):
                stamp_ns = msg.header.stamp.to_ns()
                beams: tuple[BeamSet, ...] = (self._scan_beams(msg),)
            elif isinstance(msg, PointCloud2):
                stamp_ns = msg.header.stamp.to_ns()
                cloud = self._cloud_beams(msg)
                beams = (cloud,) if self._scan is None else (self._scan_beams(self._scan), cloud)
            else:
                return []
            odom_pose = self.tf.lookup_se2(p.odom_frame, p.base_frame, stamp_ns, tolerance_ns=self._tol_ns)
        except TfError:
            self.unplaced += 1
            return []
        return self._update(Observation(stamp_ns * 1e-9, beams), odom_pose, stamp_ns)

    def _update(self, obs: Observation, odom_pose: SE2, stamp_ns: int) -> Outputs:
        p = self.params
        out: Outputs = []
        est = self.localizer.update(obs, odom_pose)
        if est is not None:
            self.last = est
            self.updates += 1
            out.append((self.pose_topic, pose_message(est, p.map_frame)))
            values = (
                KeyValue("mode", est.mode.value),
                *(KeyValue(k, f"{v:.6g}") for k, v in est.info.items()),
            )
            status = DiagnosticStatus(0, self.spec.name, "updated", values=values)
            out.append(("/diagnostics", DiagnosticArray(Header(Time.from_ns(stamp_ns), ""), (status,))))
        current = self.localizer.last_estimate
        if current is not None:
            tf = transform_message(current, parent=p.map_frame, child=p.odom_frame)
            tf = type(tf)(Header(Time.from_ns(stamp_ns), p.map_frame), tf.child_frame_id, tf.transform)
            out.append(("/tf", TFMessage((tf,))))
        return out

    def on_tick(self, now_ns: int) -> Outputs:
        return []
