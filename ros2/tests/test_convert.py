"""amrdock dataclasses <-> real rclpy messages (generated setters check every field here)."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("rclpy", reason="ROS 2 venv absent: run `make ros`")

from amrdock_ros.convert import from_ros, ros_type_name, to_ros
from rclpy.serialization import deserialize_message, serialize_message

from amrdock import messages as m

HDR = m.Header(m.Time(12, 345), "lidar_fl")


def _wire(msg: object) -> object:
    """Through CDR and back, as another process would see it."""
    return deserialize_message(serialize_message(msg), type(msg))


def test_laser_scan_to_ros_keeps_every_field_and_rep117_values() -> None:
    ranges = np.array([0.5, np.inf, np.nan, -np.inf, 3.25], dtype=np.float32)
    scan = m.LaserScan(HDR, -1.0, 1.0, 0.5, 1e-4, 0.04, 0.05, 25.0, ranges)
    ros = _wire(to_ros(scan))
    assert type(ros).__module__.startswith("sensor_msgs.msg")
    assert (ros.header.stamp.sec, ros.header.stamp.nanosec, ros.header.frame_id) == (12, 345, "lidar_fl")
    assert ros.angle_increment == pytest.approx(0.5)
    got = np.array(ros.ranges, dtype=np.float32)
    np.testing.assert_array_equal(got[[0, 1, 3, 4]], ranges[[0, 1, 3, 4]])
    assert np.isnan(got[2])
    back = from_ros(ros, m.LaserScan)
    assert back.header == HDR
    assert back.ranges.dtype == np.float32
    np.testing.assert_array_equal(back.ranges[[0, 4]], ranges[[0, 4]])


def test_odometry_image_camera_info_and_tf_convert() -> None:
    cov = np.arange(36, dtype=np.float64)
    pose = m.Pose(m.Point(1.0, 2.0, 0.0), m.Quaternion(0.0, 0.0, 0.6, 0.8))
    odom = m.Odometry(
        m.Header(m.Time(1, 2), "odom"),
        "base_footprint",
        m.PoseWithCovariance(pose, cov),
        m.TwistWithCovariance(m.Twist(m.Vector3(0.1, 0.0, 0.0), m.Vector3(0.0, 0.0, 0.2)), cov),
    )
    ros = _wire(to_ros(odom))
    assert ros.child_frame_id == "base_footprint"
    np.testing.assert_array_equal(ros.pose.covariance, cov)
    assert ros.pose.pose.orientation.z == pytest.approx(0.6)
    back = from_ros(ros, m.Odometry)
    assert back.pose.pose == pose
    np.testing.assert_array_equal(back.twist.covariance, cov)

    px = np.random.default_rng(0).integers(0, 256, size=(4, 6, 3), dtype=np.uint8)
    img = m.Image(m.Header(m.Time(3, 0), "camera_optical"), 4, 6, "rgb8", 0, 18, px)
    ros_img = _wire(to_ros(img))
    assert bytes(ros_img.data) == px.tobytes()
    np.testing.assert_array_equal(from_ros(ros_img, m.Image).data, px)

    k = np.array([500.0, 0, 319.5, 0, 500.0, 239.5, 0, 0, 1])
    info = m.CameraInfo(
        m.Header(m.Time(3, 0), "camera_optical"),
        480,
        640,
        "plumb_bob",
        np.zeros(5),
        k,
        np.eye(3),
        np.zeros(12),
    )
    ros_info = _wire(to_ros(info))
    np.testing.assert_array_equal(ros_info.k, k)
    assert ros_info.roi.width == 0  # a field we do not have keeps its ROS default
    assert len(ros_info.d) == 5

    tf = m.TFMessage(
        (m.TransformStamped(m.Header(m.Time(0, 5), "base_footprint"), "lidar_fl", m.Transform()),)
    )
    ros_tf = _wire(to_ros(tf))
    assert type(ros_tf).__module__.startswith("tf2_msgs.msg")
    assert ros_tf.transforms[0].child_frame_id == "lidar_fl"
    assert ros_tf.transforms[0].transform.rotation.w == 1.0


@pytest.mark.parametrize("type_name", [None, "amrdock_interfaces/msg/ArucoMarkers"])
def test_aruco_markers_convert_to_either_package(type_name: str | None) -> None:
    pose = m.Pose(m.Point(0.1, -0.2, 1.5))
    msg = m.ArucoMarkers(m.Header(m.Time(7, 0), "camera_optical"), (3, 9), (pose, pose))
    ros = _wire(to_ros(msg, type_name))
    expected = type_name or ros_type_name(m.ArucoMarkers)
    assert f"{type(ros).__module__.split('.')[0]}/msg/{type(ros).__name__}" == expected
    assert list(ros.marker_ids) == [3, 9]
    back = from_ros(ros, m.ArucoMarkers)
    assert back == msg


def test_twist_from_ros() -> None:
    from geometry_msgs.msg import Twist

    t = Twist()
    t.linear.x, t.linear.y, t.angular.z = 0.3, -0.1, 0.5
    assert from_ros(t, m.Twist) == m.Twist(m.Vector3(0.3, -0.1, 0.0), m.Vector3(0.0, 0.0, 0.5))


def test_unknown_type_is_a_clear_error() -> None:
    with pytest.raises(TypeError, match="not installed"):
        to_ros(m.Time(), "no_such_pkg/msg/Nothing")
