"""Message types carry their ROS names and convert generically (``amrdock.messages``)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from amrdock import messages as m
from amrdock.config.scenario import Scenario
from amrdock.description import RobotDescription
from amrdock.geometry import SE2, SE3
from amrdock.localization import default_registry
from amrdock.perception.docks import dock_database_from_scenario
from amrdock.runtime.nodes import (
    DockPerceptionBusNode,
    EkfNode,
    LocalizerNode,
    ObservationSource,
    ScanMergerNode,
)
from amrdock.runtime.recorder import bag_typestore, to_ros
from amrdock.sim.mapping import world_map
from amrdock.sim.session import make_session
from amrdock.sim.simulator import SimOptions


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
    session = make_session(room, seed=1, options=SimOptions(camera=True, start="center"))
    bus, sched = session.bus, session.scheduler
    seen: dict[str, object] = {}
    for topic, latched in bus.latched().items():
        for msg in latched if isinstance(latched, list) else [latched]:
            seen.setdefault(topic, msg)
    bus.tap(lambda topic, msg, _now_ns: seen.setdefault(topic, msg))
    merger = ScanMergerNode(bus, robot)
    ekf = EkfNode(bus)
    grid = world_map(session.sim.world, room.world.size)
    loc = default_registry().create("scan_matcher", grid, None, np.random.default_rng(1))
    LocalizerNode(bus, loc, ekf.ekf, source=ObservationSource.CLOUD).set_initial_pose(session.sim.true_pose())
    _, dock_type = dock_database_from_scenario(room).dock(room.docks[0].id)
    DockPerceptionBusNode(bus, dock_type, robot, ekf.ekf)
    sched.add(ekf, period_ns=ekf.period_ns)
    sched.add(merger, period_ns=merger.period_ns, offset_ns=merger.period_ns // 2)
    sched.run_for(1.0)

    topics = bus.topics
    for info in topics.values():
        assert info.msgtype in m.MESSAGE_TYPES, f"{info.name}: {info.msgtype.__name__} is not a message type"
    assert {"/scan", "/cloud", "/odom", "/amcl_pose", "/aruco_markers", "/tf", "/tf_static"} <= set(seen)
    ts = bag_typestore()
    for topic, msg in seen.items():
        name, ros = to_ros(msg)
        assert name == m.ros_type_name(topics[topic].msgtype)
        back = ts.deserialize_cdr(ts.serialize_cdr(ros, name), name)
        assert back.__msgtype__ == name
