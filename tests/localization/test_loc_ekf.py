"""The planar EKF on known trajectories, its gating, timeouts and gyro-bias estimation."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from amrdock.geometry.se2 import SE2, wrap_angle
from amrdock.localization import EkfParams, OdomEkf
from amrdock.messages import (
    Header,
    Imu,
    Odometry,
    Time,
    Twist,
    TwistWithCovariance,
    Vector3,
)

ODOM_DT, IMU_DT = 0.02, 0.01


def odom_msg(t: float, vx: float, vy: float, wz: float, var: float = 1e-4) -> Odometry:
    cov = np.zeros((6, 6))
    cov[0, 0] = cov[1, 1] = cov[5, 5] = var
    cov[2, 2] = cov[3, 3] = cov[4, 4] = 1e6
    tw = Twist(Vector3(vx, vy, 0.0), Vector3(0.0, 0.0, wz))
    return Odometry(
        Header(Time.from_ns(round(t * 1e9)), "odom"),
        "base_footprint",
        twist=TwistWithCovariance(tw, cov.reshape(-1)),
    )


def imu_msg(t: float, wz: float, var: float = 4e-6) -> Imu:
    cov = np.zeros(9)
    cov[8] = var
    return Imu(Header(Time.from_ns(round(t * 1e9)), "imu_link"), angular_velocity=Vector3(0.0, 0.0, wz),
               angular_velocity_covariance=cov)  # fmt: skip


def drive(ekf: OdomEkf, twist_of_t, t_end: float, *, gyro_bias: float = 0.0, odom_fn=None) -> None:
    """Feed exact period-mean twists at 50 Hz and instantaneous yaw rates at 100 Hz, in time order."""
    n = round(t_end / IMU_DT)
    for k in range(1, n + 1):
        t = k * IMU_DT
        if k % 2 == 0:
            # the wheel odometry reports the mean twist of its last period
            vx, vy, wz = np.mean([twist_of_t(t - ODOM_DT + s) for s in np.linspace(0, ODOM_DT, 21)], axis=0)
            msg = odom_msg(t, vx, vy, wz) if odom_fn is None else odom_fn(t, vx, vy, wz)
            ekf.update_odometry(msg)
        ekf.update_imu(imu_msg(t, twist_of_t(t)[2] + gyro_bias))


def ramped(twist: tuple[float, float, float], ramp_s: float = 2.0):
    """``twist`` reached linearly in ``ramp_s`` (the robot's acceleration limits allow no step)."""
    return lambda t: tuple(v * min(1.0, t / ramp_s) for v in twist)


def integrate(twist_of_t, t_end: float, dt: float = 1e-4) -> SE2:
    """Ground truth: the body twist integrated with the exact SE(2) exponential per step."""
    pose = SE2()
    for k in range(round(t_end / dt)):
        vx, vy, wz = twist_of_t((k + 0.5) * dt)
        th = wz * dt
        if abs(th) < 1e-12:
            inc = SE2(vx * dt, vy * dt, 0.0)
        else:
            s, c = math.sin(th), math.cos(th)
            inc = SE2((s * vx - (1 - c) * vy) / wz, ((1 - c) * vx + s * vy) / wz, th)
        pose = pose * inc
    return pose


@pytest.mark.parametrize("twist", [(0.8, 0.0, 0.0), (0.5, 0.3, 0.0), (0.6, -0.2, 0.4)])
def test_known_trajectory_is_integrated_exactly(twist) -> None:
    prof = ramped(twist)
    ekf = OdomEkf(EkfParams())
    drive(ekf, prof, 10.0)
    ekf.predict(10.0)
    truth = integrate(prof, 10.0)
    err = truth.inverse() * ekf.pose
    # after 10 s and up to 7 m of arc; what remains is the ~5 ms velocity lag of the ramp
    assert math.hypot(err.x, err.y) < 1.2e-2
    assert abs(err.yaw) < 3e-3
    np.testing.assert_allclose(ekf.twist, twist, atol=1e-3)
    assert ekf.stats.odom_rejected == 0 and ekf.stats.imu_rejected == 0


def test_accelerating_robot_has_no_period_lag() -> None:
    """The wheel twist is a period mean: stamped at the period's middle there is no lag."""

    def ramp(t: float) -> tuple[float, float, float]:
        return (min(0.5 * t, 1.0), 0.0, 0.0)  # 0.5 m/s^2 to 1 m/s, then cruise

    lag = {}
    for period in (0.02, 0.0):
        ekf = OdomEkf(replace(EkfParams(), odom0_twist_period_s=period))
        drive(ekf, ramp, 6.0)
        ekf.predict(6.0)
        lag[period] = (1.0 + 4.0) - ekf.pose.x  # 1 m while accelerating for 2 s, then 4 s at 1 m/s
    assert abs(lag[0.02]) < 7e-3
    assert lag[0.0] > 1.2e-2  # robot_localization behaviour: a period's mean is not "now"


def test_gyro_bias_is_estimated_against_the_wheels() -> None:
    bias = 0.003
    ekf = OdomEkf(EkfParams())
    drive(ekf, lambda t: (0.0, 0.0, 0.0), 5.0, gyro_bias=bias)  # standing still: wheels say 0
    assert ekf.gyro_bias == pytest.approx(bias, abs=2e-4)
    plain = OdomEkf(replace(EkfParams(), imu0_gyro_bias_estimation=False))
    drive(plain, ramped((0.6, 0.0, 0.0)), 30.0, gyro_bias=bias)
    drive(ekf, ramped((0.6, 0.0, 0.0)), 30.0, gyro_bias=bias)
    assert abs(wrap_angle(ekf.pose.yaw)) < 0.2 * abs(wrap_angle(plain.pose.yaw))


def test_mahalanobis_gating_rejects_outliers_only() -> None:
    ekf = OdomEkf(EkfParams())
    drive(ekf, ramped((0.5, 0.0, 0.0)), 3.0)
    assert ekf.stats.odom_rejected == 0 and ekf.stats.imu_rejected == 0
    before = ekf.twist.copy()
    assert not ekf.update_odometry(odom_msg(3.02, 5.0, 0.0, 0.0))  # a 4.5 m/s jump, ~200 sigma
    assert ekf.stats.odom_rejected == 1
    np.testing.assert_allclose(ekf.twist, before, atol=1e-9)
    assert ekf.update_odometry(odom_msg(3.04, 0.5, 0.0, 0.0))
    ungated = OdomEkf(replace(EkfParams(), odom0_twist_rejection_threshold=1e9))
    drive(ungated, ramped((0.5, 0.0, 0.0)), 3.0)
    assert ungated.update_odometry(odom_msg(3.02, 5.0, 0.0, 0.0))
    assert ungated.twist[0] > 2.0


def test_timeouts_are_reported_and_the_filter_keeps_predicting() -> None:
    ekf = OdomEkf(EkfParams())
    drive(ekf, ramped((0.5, 0.0, 0.0), 1.0), 2.0)
    assert ekf.timed_out(2.0) == ()
    x0, p0 = ekf.pose.x, ekf.P[0, 0]
    ekf.predict(2.5)
    assert ekf.timed_out(2.5) == ("odom0", "imu0")
    assert ekf.pose.x - x0 == pytest.approx(0.25, abs=2e-3)  # constant-velocity prediction
    assert ekf.P[0, 0] > p0
    assert OdomEkf(EkfParams()).timed_out(0.0) == ("odom0", "imu0")  # never heard


def test_messages_carry_frames_and_covariance() -> None:
    ekf = OdomEkf(EkfParams())
    drive(ekf, ramped((0.5, 0.1, 0.2)), 1.0)
    odom = ekf.odometry_message()
    assert (odom.header.frame_id, odom.child_frame_id) == ("odom", "base_footprint")
    assert odom.pose.pose.position.x == pytest.approx(ekf.pose.x)
    cov = np.asarray(odom.pose.covariance).reshape(6, 6)
    assert cov[0, 0] > 0 and cov[5, 5] > 0 and np.allclose(cov, cov.T)
    tf = ekf.transform_message()
    assert (tf.header.frame_id, tf.child_frame_id) == ("odom", "base_footprint")
    assert tf.header.stamp.to_s() == pytest.approx(1.0)
