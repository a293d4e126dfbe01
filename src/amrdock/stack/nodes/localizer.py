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
    String,
    TFMessage,
    Time,
)
from amrdock.stack.node import NodeSpec, Outputs, Port
from amrdock.stack.tf import TfError, TransformLookup

__all__ = [
    "DEFAULT_POSE_TOPIC",
    "RELOCALIZE_TOPIC",
    "LocalizerInput",
    "LocalizerNode",
    "LocalizerNodeParams",
    "relocalize_request",
]

DEFAULT_POSE_TOPIC = "/localization_pose"  # a localizer's pose when nothing names it (not AMCL's)
# relocalization requests (std_msgs/String): "global", or "local <window_xy_m> <window_yaw_rad>"
RELOCALIZE_TOPIC = "/localization_monitor/relocalize"
NOMOTION_UPDATES = 25  # forced updates of a stopped particle filter after a request (1 s of clouds)


def relocalize_request(kind: str, window_xy_m: float = 0.0, window_yaw_rad: float = 0.0) -> String:
    """The request message: ``kind`` ``"global"`` (whole map) or ``"local"`` (the windows, m/rad)."""
    return String("global" if kind == "global" else f"local {window_xy_m:.6g} {window_yaw_rad:.6g}")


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
        inputs = [Port("/initialpose", PoseWithCovarianceStamped), Port(RELOCALIZE_TOPIC, String)]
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
        self.relocalizations: list[str] = []  # requests carried out, in order
        self._nomotion = 0  # forced updates left (particle filters, after a relocalization)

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

    def relocalize(self, request: str) -> None:
        """Carry out a relocalization request (see :data:`RELOCALIZE_TOPIC`).

        ``global``: the localizer's global initialization (AMCL: particles over the free
        map; the scan matcher: a whole-map search), else a local one. ``local``: the scan
        matcher searches the window around its pose; a localizer without ``relocalize``
        is re-initialized at its pose with the window as standard deviation. A stopped
        particle filter is then updated without motion for a while (nav2's
        ``request_nomotion_update``).
        """
        words = request.split()
        loc = self.localizer
        est = loc.last_estimate
        if words[:1] == ["global"] and loc.supports_global_initialization:
            loc.global_initialize()
            self.relocalizations.append("global")
        else:
            try:
                wxy, wyaw = float(words[1]), float(words[2])
            except (IndexError, ValueError):
                wxy, wyaw = 1.0, 0.5
            if not (math.isfinite(wxy) and math.isfinite(wyaw) and wxy > 0.0 and wyaw > 0.0):
                return
            reloc = getattr(loc, "relocalize", None)
            if callable(reloc):
                reloc(wxy, wyaw)
            elif est is not None:
                loc.set_initial_pose(est.pose, np.diag([(wxy / 2.0) ** 2] * 2 + [(wyaw / 2.0) ** 2]))
            else:
                return
            self.relocalizations.append("local")
        if callable(getattr(loc, "request_nomotion_update", None)):
            self._nomotion = NOMOTION_UPDATES

    def on_message(self, topic: str, msg: object, now_ns: int) -> Outputs:
        p = self.params
        if isinstance(msg, String):
            self.relocalize(msg.data)
            return []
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
        if self._nomotion > 0:
            self._nomotion -= 1
            self.localizer.request_nomotion_update()  # type: ignore[attr-defined]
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
