"""``ekf_filter_node``: wheel odometry + IMU into ``/odom`` and TF ``odom -> base_footprint``."""

from __future__ import annotations

from amrdock.localization import EkfParams, OdomEkf
from amrdock.messages import DiagnosticArray, DiagnosticStatus, Header, Imu, Odometry, TFMessage, Time
from amrdock.stack.node import NodeSpec, Outputs, Port

__all__ = ["EkfNode"]


class EkfNode:
    """robot_localization-style filter node (see :class:`~amrdock.localization.OdomEkf`).

    Inputs: ``params.odom0`` (Odometry, wheel twist), ``params.imu0`` (Imu, yaw rate).
    Outputs at ``params.frequency``: ``/odom`` (Odometry in ``odom``), ``/tf``
    (``odom -> base_footprint`` when ``publish_tf``), and ``/diagnostics`` when the set of
    timed-out sensors changes.
    """

    def __init__(
        self, params: EkfParams, *, start_s: float = 0.0, phase_s: float = 0.0, name: str = "ekf_filter_node"
    ) -> None:
        self.params = params
        self.ekf = OdomEkf(params, start_s=start_s)
        self.spec = NodeSpec(
            name,
            inputs=(Port(params.odom0, Odometry), Port(params.imu0, Imu)),
            outputs=(Port("/odom", Odometry), Port("/tf", TFMessage), Port("/diagnostics", DiagnosticArray)),
            period_ns=round(1e9 / params.frequency),
            phase_ns=round(phase_s * 1e9),
        )
        self._timed_out: tuple[str, ...] = ()

    def on_message(self, topic: str, msg: object, now_ns: int) -> Outputs:
        if isinstance(msg, Odometry):
            self.ekf.update_odometry(msg)
        elif isinstance(msg, Imu):
            self.ekf.update_imu(msg)
        return []

    def on_tick(self, now_ns: int) -> Outputs:
        now_s = now_ns * 1e-9
        self.ekf.predict(now_s)
        out: Outputs = [("/odom", self.ekf.odometry_message())]
        if self.params.publish_tf:
            out.append(("/tf", TFMessage((self.ekf.transform_message(),))))
        late = self.ekf.timed_out(now_s)
        if late != self._timed_out:
            self._timed_out = late
            status = DiagnosticStatus(
                level=1 if late else 0,
                name=self.spec.name,
                message=f"sensor timeout: {', '.join(late)}" if late else "all sensors fresh",
            )
            out.append(("/diagnostics", DiagnosticArray(Header(Time.from_ns(now_ns), ""), (status,))))
        return out
