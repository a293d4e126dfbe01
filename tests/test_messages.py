"""Message types carry their ROS names and convert generically (``amrdock.messages``)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from amrdock import messages as m
from amrdock.config.scenario import Scenario
from amrdock.description import RobotDescription
from amrdock.eval.stackrun import publish_initial_pose, start_stack_run
from amrdock.geometry import SE2, SE3
from amrdock.runtime.recorder import bag_typestore, to_ros
from amrdock.sim.simulator import SimOptions
from amrdock.stack.config import StackConfig


@pytest.mark.parametrize("cls", m.MESSAGE_TYPES, ids=lambda c: c.__name__)
def test_every_message_type_names_a_ros_type_with_its_fields(cls: type) -> None:
    name = m.ros_type_name(cls)
    assert m.ROS_MESSAGE_TYPES[name] is cls
    _, ros_fields = bag_typestore().fielddefs[name]
    ours = {f.name for f in dataclasses.fields(cls)}
    assert ours <= {f for f, _ in ros_fields}, f"{cls.__name__}: fields not in {name}"


def test_ros_type_name_and_to_ros_dict_refuse_other_types() -> None:
    with pytest.raises(TypeError, match="no ROS type for SE2"):
        m.ros_type_name(SE2())
    with pytest.raises(TypeError, match="no ROS type for dict"):
        m.to_ros_dict({"x": 1.0})
    with pytest.raises(TypeError, match="expected a message instance, got the class Header"):
        m.to_ros_dict(m.Header)


def test_to_ros_dict_is_plain_nested_data() -> None:
    cov = np.arange(36.0)
    msg = m.PoseWithCovarianceStamped(
        m.Header(m.Time(3, 4), "map"), m.PoseWithCovariance(m.pose_from_se2(SE2(1.0, 2.0, 0.0)), cov)
    )
    d = m.to_ros_dict(msg)
    assert d["header"] == {"stamp": {"sec": 3, "nanosec": 4}, "frame_id": "map"}
    assert d["pose"]["pose"] == {
        "position": {"x": 1.0, "y": 2.0, "z": 0.0},
        "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0},
    }
    assert d["pose"]["covariance"] is cov  # arrays pass through
    markers = m.to_ros_dict(m.ArucoMarkers(m.Header(), (7, 8), (m.Pose(), m.Pose())))
    assert markers["marker_ids"] == [7, 8] and len(markers["poses"]) == 2


def test_pose_helpers_match_the_geometry() -> None:
    p = SE3.from_xyz_rpy((1.0, -2.0, 0.5), (0.1, -0.2, 0.3))
    pose = m.pose_from_se3(p)
    assert (pose.position.x, pose.position.y, pose.position.z) == (1.0, -2.0, 0.5)
    np.testing.assert_array_equal(pose.orientation.as_array(), p.quat)
    tf = m.transform_from_se3(p)
    assert (tf.translation.x, tf.translation.y, tf.translation.z) == (1.0, -2.0, 0.5)
    planar = SE2(0.5, 0.25, np.pi / 2)
    q = m.pose_from_se2(planar).orientation
    np.testing.assert_allclose([q.x, q.y, q.z, q.w], [0.0, 0.0, np.sqrt(0.5), np.sqrt(0.5)])
    assert m.transform_from_se2(planar).rotation == q


def test_every_message_on_the_bus_has_a_ros_type_and_converts(
    room: Scenario, robot: RobotDescription
) -> None:
    run = start_stack_run(room, StackConfig(), seed=1, options=SimOptions(camera=True, start="center"))
    bus, sched = run.session.bus, run.session.scheduler
    seen: dict[str, object] = {}
    for topic, latched in bus.latched().items():
        for msg in latched:
            seen.setdefault(topic, msg)
    bus.tap(lambda topic, msg, _now_ns: seen.setdefault(topic, msg))
    publish_initial_pose(bus, run.stack, room.start_pose("center"), std_xy_m=0.05, std_yaw_rad=0.02)
    sched.run_for(1.0)
    run.close()

    topics = bus.topics
    for info in topics.values():
        assert info.msgtype in m.MESSAGE_TYPES, f"{info.name}: {info.msgtype.__name__} is not a message type"
    assert {"/scan", "/cloud", "/odom", "/localization_pose", "/aruco_markers", "/tf", "/tf_static"} <= set(
        seen
    )
    ts = bag_typestore()
    for topic, msg in seen.items():
        name, ros = to_ros(msg)
        assert name == m.ros_type_name(topics[topic].msgtype)
        back = ts.deserialize_cdr(ts.serialize_cdr(ros, name), name)
        assert back.__msgtype__ == name
