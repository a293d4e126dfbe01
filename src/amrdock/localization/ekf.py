"""Planar odometry EKF in the style of robot_localization's ``ekf_node`` (``two_d_mode``).

State ``[x_m, y_m, yaw_rad, vx_mps, vy_mps, wz_radps, bias_radps]``: the
pose of ``base_footprint`` in ``odom``, its body twist (in
``base_footprint``) and the gyro bias (held at 0 unless
``imu0_gyro_bias_estimation``), with an omnidirectional constant-velocity
model

    x' = x + (vx cos yaw - vy sin yaw) dt,   y' = y + (vx sin yaw + vy cos yaw) dt,
    yaw' = yaw + wz dt,                     twist' = twist,

and process noise ``process_noise_covariance * dt`` (robot_localization
scales Q by the time step). Measurements are twists: wheel odometry
``(vx, vy, wz)`` (``nav_msgs/Odometry`` twist, in the base frame) and the IMU
yaw rate (``sensor_msgs/Imu`` ``angular_velocity.z = wz + bias``;
``imu_link`` is axis-aligned with the base), each with the covariance from
its message (the wheel twist applied at the middle of its period, see
:class:`~amrdock.localization.params.EkfParams`),
rejected when their Mahalanobis distance exceeds the sensor's
``*_twist_rejection_threshold``. A sensor that has been silent for longer than
``sensor_timeout`` is reported by :meth:`OdomEkf.timed_out`; the filter keeps
predicting without it (robot_localization behaviour).

Pure: time comes from the message stamps or the caller (seconds).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from amrdock.geometry.se2 import SE2, wrap_angle
from amrdock.localization.params import EkfParams
from amrdock.messages import (
    Header,
    Imu,
    Odometry,
    PoseWithCovariance,
    Time,
    TransformStamped,
    Twist,
    TwistWithCovariance,
    Vector3,
    pose_from_se2,
    transform_from_se2,
)

__all__ = ["EkfStats", "OdomEkf"]

F64 = NDArray[np.float64]
_PLANAR_15 = (0, 1, 5, 6, 7, 11)  # x, y, yaw, vx, vy, vyaw in robot_localization's order
_TWIST_IN_6x6 = (0, 1, 5)  # vx, vy, wz rows of a ROS 6x6 twist covariance
_MIN_VAR = 1e-9


@dataclass(slots=True)
class EkfStats:
    """Counters of accepted and rejected (gated) measurements per sensor."""

    odom_accepted: int = 0
    odom_rejected: int = 0
    imu_accepted: int = 0
    imu_rejected: int = 0


class OdomEkf:
    """The filter. Feed it with :meth:`update_odometry` / :meth:`update_imu` in time order.

    Args:
        params: ``ekf_filter_node`` parameters.
        start_s: time (s) of the initial state.
        initial_pose: initial ``base_footprint`` in ``odom`` (identity by default).
    """

    def __init__(self, params: EkfParams, *, start_s: float = 0.0, initial_pose: SE2 | None = None) -> None:
        self.params = params
        p0 = initial_pose or SE2()
        bias = params.imu0_gyro_bias_estimation
        self.x: F64 = np.array([p0.x, p0.y, p0.yaw, 0.0, 0.0, 0.0, 0.0])
        self.P: F64 = np.diag(
            [params.initial_estimate_covariance[i] for i in _PLANAR_15]
            + [params.imu0_gyro_bias_std**2 if bias else 0.0]
        ).astype(np.float64)
        self._q: F64 = np.diag(
            [params.process_noise_covariance[i] for i in _PLANAR_15]
            + [params.imu0_gyro_bias_walk**2 if bias else 0.0]
        ).astype(np.float64)
        self.t_s = start_s
        self.last_seen: dict[str, float] = {}
        self.stats = EkfStats()
        self._odom_idx = params.fused("odom0")
        self._imu_idx = params.fused("imu0")

    # ------------------------------------------------------------------ state
    @property
    def pose(self) -> SE2:
        """``base_footprint`` in ``odom`` at :attr:`t_s`."""
        return SE2(float(self.x[0]), float(self.x[1]), wrap_angle(float(self.x[2])))

    @property
    def twist(self) -> F64:
        """Body twist ``(vx_mps, vy_mps, wz_radps)`` in ``base_footprint``."""
        return self.x[3:6].copy()

    @property
    def gyro_bias(self) -> float:
        """Estimated gyro bias (rad/s; 0 without ``imu0_gyro_bias_estimation``)."""
        return float(self.x[6])

    def pose_at(self, t_s: float) -> SE2:
        """The predicted pose at ``t_s`` (>= :attr:`t_s`) without changing the filter."""
        x, _ = self._propagate(self.x, self.P, max(0.0, t_s - self.t_s), with_cov=False)
        return SE2(float(x[0]), float(x[1]), wrap_angle(float(x[2])))

    # ---------------------------------------------------------------- predict
    def _propagate(self, x: F64, p: F64, dt: float, *, with_cov: bool = True) -> tuple[F64, F64]:
        if dt <= 0.0:
            return x.copy(), p.copy()
        yaw, vx, vy, wz = float(x[2]), float(x[3]), float(x[4]), float(x[5])
        c, s = math.cos(yaw), math.sin(yaw)
        xn = x.copy()
        xn[0] += (vx * c - vy * s) * dt
        xn[1] += (vx * s + vy * c) * dt
        xn[2] = wrap_angle(yaw + wz * dt)
        if not with_cov:
            return xn, p
        f = np.eye(7)
        f[0, 2] = (-vx * s - vy * c) * dt
        f[1, 2] = (vx * c - vy * s) * dt
        f[0, 3], f[0, 4] = c * dt, -s * dt
        f[1, 3], f[1, 4] = s * dt, c * dt
        f[2, 5] = dt
        pn = f @ p @ f.T + self._q * dt
        return xn, pn

    def predict(self, t_s: float) -> None:
        """Advance the state to ``t_s``; earlier times are ignored (no history)."""
        if t_s <= self.t_s:
            return
        self.x, self.P = self._propagate(self.x, self.P, t_s - self.t_s)
        self.t_s = t_s

    # ---------------------------------------------------------------- correct
    def update_twist(
        self,
        z: F64,
        r: F64,
        indices: tuple[int, ...],
        *,
        t_s: float,
        threshold_sigma: float,
        gyro: bool = False,
    ) -> bool:
        """Fuse a measurement ``z`` ``(k,)`` of the twist components ``indices`` (0 vx, 1 vy,
        2 wz; plus the gyro bias for a ``gyro`` measurement of wz) with covariance ``r``
        ``(k, k)`` at ``t_s`` (earlier than the filter: applied now). Returns whether it was
        accepted (Mahalanobis distance below ``threshold_sigma``)."""
        self.predict(t_s)
        k = len(indices)
        if k == 0:
            return True
        h = np.zeros((k, 7))
        for row, i in enumerate(indices):
            h[row, 3 + i] = 1.0
            if gyro and i == 2:
                h[row, 6] = 1.0
        y = np.asarray(z, dtype=np.float64) - h @ self.x
        s = h @ self.P @ h.T + r
        s_inv = np.linalg.inv(s)
        d2 = float(y @ s_inv @ y)
        if d2 >= threshold_sigma * threshold_sigma:
            return False
        gain = self.P @ h.T @ s_inv
        self.x = self.x + gain @ y
        self.x[2] = wrap_angle(float(self.x[2]))
        ikh = np.eye(7) - gain @ h
        self.P = ikh @ self.P @ ikh.T + gain @ r @ gain.T  # Joseph form
        return True

    def update_odometry(self, msg: Odometry) -> bool:
        """Fuse the twist of a wheel ``Odometry`` (``odom0``); returns whether it was accepted."""
        t = msg.header.stamp.to_s()
        self.last_seen["odom0"] = t
        idx = self._odom_idx
        tw = msg.twist.twist
        full = np.array([tw.linear.x, tw.linear.y, tw.angular.z])
        cov6 = np.asarray(msg.twist.covariance, dtype=np.float64).reshape(6, 6)
        rows = [_TWIST_IN_6x6[i] for i in idx]
        r = cov6[np.ix_(rows, rows)].copy()
        r[np.diag_indices_from(r)] = np.maximum(np.diag(r), _MIN_VAR)
        t_mid = t - 0.5 * self.params.odom0_twist_period_s
        ok = self.update_twist(
            full[list(idx)], r, idx, t_s=t_mid, threshold_sigma=self.params.odom0_twist_rejection_threshold
        )
        if ok:
            self.stats.odom_accepted += 1
        else:
            self.stats.odom_rejected += 1
        return ok

    def update_imu(self, msg: Imu) -> bool:
        """Fuse the yaw rate of an ``Imu`` message (``imu0``); returns whether it was accepted."""
        t = msg.header.stamp.to_s()
        self.last_seen["imu0"] = t
        idx = self._imu_idx
        if idx != (2,):
            if not idx:
                return True
            raise ValueError("imu0_config: an IMU can only provide vyaw here")
        var = max(float(np.asarray(msg.angular_velocity_covariance)[8]), _MIN_VAR)
        ok = self.update_twist(
            np.array([msg.angular_velocity.z]),
            np.array([[var]]),
            idx,
            t_s=t,
            threshold_sigma=self.params.imu0_twist_rejection_threshold,
            gyro=True,
        )
        if ok:
            self.stats.imu_accepted += 1
        else:
            self.stats.imu_rejected += 1
        return ok

    def timed_out(self, now_s: float) -> tuple[str, ...]:
        """Sensors (``odom0``, ``imu0``) not heard from within ``sensor_timeout`` of ``now_s``."""
        out = []
        for name in ("odom0", "imu0"):
            if not (self._odom_idx if name == "odom0" else self._imu_idx):
                continue
            seen = self.last_seen.get(name)
            if seen is None or now_s - seen > self.params.sensor_timeout:
                out.append(name)
        return tuple(out)

    # --------------------------------------------------------------- messages
    def odometry_message(self) -> Odometry:
        """``odom``: pose in ``odom_frame``, twist in ``base_link_frame``, with covariances."""
        p = self.params
        pc = np.zeros((6, 6))
        tc = np.zeros((6, 6))
        for i, a in enumerate(_TWIST_IN_6x6):
            for j, b in enumerate(_TWIST_IN_6x6):
                pc[a, b] = self.P[i, j]
                tc[a, b] = self.P[3 + i, 3 + j]
        stamp = Time.from_ns(max(0, round(self.t_s * 1e9)))
        return Odometry(
            header=Header(stamp, p.odom_frame),
            child_frame_id=p.base_link_frame,
            pose=PoseWithCovariance(
                pose_from_se2(SE2(float(self.x[0]), float(self.x[1]), float(self.x[2]))), pc.reshape(-1)
            ),
            twist=TwistWithCovariance(
                Twist(Vector3(float(self.x[3]), float(self.x[4]), 0.0), Vector3(0.0, 0.0, float(self.x[5]))),
                tc.reshape(-1),
            ),
        )

    def transform_message(self) -> TransformStamped:
        """TF ``odom -> base_footprint`` at :attr:`t_s`."""
        p = self.params
        return TransformStamped(
            Header(Time.from_ns(max(0, round(self.t_s * 1e9))), p.odom_frame),
            p.base_link_frame,
            transform_from_se2(SE2(float(self.x[0]), float(self.x[1]), float(self.x[2]))),
        )
