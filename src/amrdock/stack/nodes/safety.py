"""``safety``: protective fields on the merged scan, as safety lidars have them.

Every merged scan is checked against a stop field and a slow-down field around
the footprint that grow with the speed (:class:`~amrdock.control.ProtectiveField`).
While the stop field is violated the node commands zero on ``/cmd_vel/safety``
(the mux's top priority) at scan rate; it publishes the allowed fraction of
the speed limits on ``/speed_limit`` (nav2's SpeedLimit, in percent) whenever it
changes, and a ``/diagnostics`` status on each change of field.
"""

from __future__ import annotations

import numpy as np

from amrdock.control import FieldKind, ProtectiveField, ProtectiveFieldParams, ProtectiveFieldResult, Twist2D
from amrdock.messages import (
    DiagnosticArray,
    DiagnosticStatus,
    Header,
    KeyValue,
    LaserScan,
    Odometry,
    SpeedLimit,
    Time,
    Twist,
)
from amrdock.stack.node import NodeSpec, Outputs, Port
from amrdock.stack.tf import TfError, TransformLookup

__all__ = ["SafetyNode"]


class SafetyNode:
    """Protective fields (see the module docstring). Inputs: ``/scan`` (merged virtual
    LaserScan, placed in ``base_footprint`` through TF), ``/odom`` (twist: the fields grow
    with it) and ``/cmd_vel`` (what the base is about to do)."""

    def __init__(
        self, tf: TransformLookup, params: ProtectiveFieldParams | None = None, *, name: str = "safety"
    ) -> None:
        self.tf = tf
        self.field = ProtectiveField(params)
        self.spec = NodeSpec(
            name,
            inputs=(Port("/scan", LaserScan), Port("/odom", Odometry), Port("/cmd_vel", Twist)),
            outputs=(
                Port("/cmd_vel/safety", Twist),
                Port("/speed_limit", SpeedLimit),
                Port("/diagnostics", DiagnosticArray),
            ),
        )
        self._measured = Twist2D()
        self._commanded = Twist2D()
        self._last_kind: FieldKind | None = None
        self._last_scale: float | None = None
        self.last: ProtectiveFieldResult | None = None
        self.stops = 0  # times the stop field went active

    def _twist(self) -> Twist2D:
        """The larger of the measured and the commanded twist, per axis (the zones must cover
        where the base is about to go)."""
        m, c = self._measured, self._commanded
        pick = [a if abs(a) >= abs(b) else b for a, b in zip(m.as_array(), c.as_array(), strict=True)]
        return Twist2D.from_array((pick[0], pick[1], pick[2]))

    def on_message(self, topic: str, msg: object, now_ns: int) -> Outputs:
        if isinstance(msg, Odometry):
            t = msg.twist.twist
            self._measured = Twist2D(t.linear.x, t.linear.y, t.angular.z)
            return []
        if isinstance(msg, Twist):
            self._commanded = Twist2D(msg.linear.x, msg.linear.y, msg.angular.z)
            return []
        if not isinstance(msg, LaserScan) or not self.field.params.enabled:
            return []
        try:
            sensor = self.tf.lookup_se2("base_footprint", msg.header.frame_id)
        except TfError:
            return []
        r = msg.ranges.astype(np.float64)
        a = msg.angles()
        ok = np.isfinite(r)
        pts = sensor.apply(np.stack([r[ok] * np.cos(a[ok]), r[ok] * np.sin(a[ok])], axis=1))
        res = self.field.update(pts, self._twist(), now_ns * 1e-9)
        self.last = res
        out: Outputs = []
        header = Header(Time.from_ns(now_ns), "base_footprint")
        if res.stop:
            out.append(("/cmd_vel/safety", Twist()))
        if res.speed_scale != self._last_scale:
            self._last_scale = res.speed_scale
            out.append(("/speed_limit", SpeedLimit(header, True, 100.0 * res.speed_scale)))
        if res.violated is not self._last_kind:
            if res.violated is FieldKind.STOP:
                self.stops += 1
            self._last_kind = res.violated
            status = DiagnosticStatus(
                level=1 if res.violated is not FieldKind.NONE else 0,
                name=self.spec.name,
                message=f"protective field: {res.violated.value}",
                values=(
                    KeyValue("field", res.violated.value),
                    KeyValue("points_in_stop", str(res.points_in_stop)),
                    KeyValue("points_in_slow", str(res.points_in_slow)),
                ),
            )
            out.append(("/diagnostics", DiagnosticArray(header, (status,))))
        return out

    def on_tick(self, now_ns: int) -> Outputs:
        return []
