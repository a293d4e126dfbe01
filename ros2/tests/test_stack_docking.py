"""The stack as ROS 2 nodes (``amrdock_ros.stack_node``) docking the simulator (``amrdock ros sim``).

Two real processes talk over Fast DDS only: the simulator starts the robot at the dock's
staging pose, the stack hosts every node with :class:`amrdock_ros.host.RclpyHost`. The
clients here are real rclpy: one gives ``/initialpose`` and checks ``/scan`` and
``/aruco_markers`` against the scenario and ground truth; one sends a DockRobot goal (a full
dock checked against the true contact pose), an UndockRobot goal, then a DockRobot goal that
it cancels.

The tests of this module share the two processes and run in file order (the robot's state
carries over: dock, undock back to the staging pose, cancel), to keep the ROS suite within
minutes on two cores.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest

pytest.importorskip("rclpy", reason="ROS 2 venv absent: run `make ros`")

from action_msgs.msg import GoalStatus
from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped
from nav2_msgs.action import DockRobot, UndockRobot
from nav_msgs.msg import Odometry
from rclpy.action import ActionClient
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from ros2_aruco_interfaces.msg import ArucoMarkers
from sensor_msgs.msg import LaserScan

from amrdock.config.scenario import load_scenario
from amrdock.geometry.se2 import SE2
from amrdock.geometry.se3 import SE3, quat_from_yaw, yaw_from_quat

SCENARIO = "warehouse-v1"
RATE = "0.25"  # real-time factor: slack for the stack process on a loaded two-core machine (see notes)
SC = load_scenario(SCENARIO)
DOCK = SC.dock()
LATCHED = QoSProfile(
    depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE
)
STATE = DockRobot.Feedback


def _t(stamp: Any) -> float:
    return float(stamp.sec + stamp.nanosec * 1e-9)


def _se2(pose: Any) -> SE2:
    q = pose.orientation
    return SE2(pose.position.x, pose.position.y, yaw_from_quat(np.array([q.x, q.y, q.z, q.w])))


def _se3(pose: Any) -> SE3:
    q, p = pose.orientation, pose.position
    return SE3.from_quat((p.x, p.y, p.z), np.array([q.x, q.y, q.z, q.w]))


@pytest.fixture(scope="module")
def robot(spawn_module: Any) -> Iterator[tuple[Any, Any]]:
    sim = spawn_module.cli("ros", "sim", "--scenario", SCENARIO, "--start-pose", "staging", "--rate", RATE)
    assert sim.wait_for_line("[amrdock sim] ready", 120), sim.output()
    # the localizer stamps map -> odom with its cloud's time (AMCL future-dates it by its
    # transform tolerance): across processes on a loaded machine that TF can be 0.3 s old
    tol = "navigator.transform_tolerance_s=1.0"
    stack = spawn_module.cli("ros", "stack", "--scenario", SCENARIO, "--set", tol)
    assert stack.wait_for_line("[amrdock stack] ready", 120), stack.output() + sim.output()
    yield sim, stack
    assert stack.stop() == 0, stack.output()
    assert sim.stop() == 0, sim.output()


_localized: list[bool] = []


def _localize(ros: Any) -> None:
    """Give ``/initialpose`` at the staging pose (RViz's 2D Pose Estimate) once per module and
    wait for the localizer's pose."""
    poses: list[Any] = []
    ros.node.create_subscription(PoseWithCovarianceStamped, "/localization_pose", poses.append, 10)
    first = not _localized
    if first:
        pub = ros.node.create_publisher(PoseWithCovarianceStamped, "/initialpose", 10)
        assert ros.spin_until(lambda: pub.get_subscription_count() > 0, 30), "no localizer on /initialpose"
        staging = SC.staging_in_map(DOCK.id)
        msg = PoseWithCovarianceStamped()
        msg.header.frame_id = "map"
        msg.pose.pose.position.x, msg.pose.pose.position.y = staging.x, staging.y
        q = quat_from_yaw(staging.yaw)
        o = msg.pose.pose.orientation
        o.x, o.y, o.z, o.w = (float(v) for v in q)
        cov = np.zeros(36)
        cov[0] = cov[7] = 0.05**2
        cov[35] = math.radians(2.0) ** 2
        msg.pose.covariance = cov
        pub.publish(msg)
        _localized.append(True)
    assert ros.spin_until(lambda: len(poses) >= 3, 60), "the localizer published no pose"
    assert poses[-1].header.frame_id == "map"
    if first:  # later tests start wherever the previous one left the robot
        est = _se2(poses[-1].pose.pose)
        staging = SC.staging_in_map(DOCK.id)
        assert math.hypot(est.x - staging.x, est.y - staging.y) < 0.15, (est, staging)


def test_scan_and_aruco_markers_match_the_scenario(robot: Any, ros: Any) -> None:
    _localize(ros)
    scans: list[Any] = []
    markers: list[Any] = []
    cams: list[Any] = []
    ros.node.create_subscription(LaserScan, "/scan", scans.append, 20)
    ros.node.create_subscription(ArucoMarkers, "/aruco_markers", markers.append, 20)
    ros.node.create_subscription(PoseStamped, "/ground_truth/camera_pose", cams.append, 50)
    assert ros.spin_until(lambda: len(scans) >= 5 and len(markers) >= 3, 60), (len(scans), len(markers))
    for s in scans:
        assert s.header.frame_id == "base_footprint"  # the merged virtual scan (REP 105 base frame)
        n = round((s.angle_max - s.angle_min) / s.angle_increment) + 1
        assert len(s.ranges) == n > 100
        r = np.asarray(s.ranges)
        finite = r[np.isfinite(r)]
        assert finite.size > n // 4
        assert np.all((finite >= s.range_min) & (finite <= s.range_max))
        assert _t(s.header.stamp) < 1e6  # sim time
    dock_types = SC.dock_types[DOCK.type]
    expected_ids = {mk.id for mk in dock_types.markers}
    dock_in_map = SE3.from_quat((DOCK.pose[0], DOCK.pose[1], 0.0), quat_from_yaw(math.radians(DOCK.pose[2])))
    cam_by_stamp = {_t(c.header.stamp): c for c in cams}
    checked = 0
    # /aruco_markers carries the markers of the dock's joint fit: a frame whose fit the pose
    # filter gates out is published empty (seen now and then on a loaded machine)
    seen = [msg for msg in markers if len(msg.marker_ids)]
    assert len(seen) >= len(markers) / 2, [list(msg.marker_ids) for msg in markers]
    for msg in markers:
        assert msg.header.frame_id == "camera_optical"
        assert set(msg.marker_ids) <= expected_ids
        assert len(msg.poses) == len(msg.marker_ids)
        cam = cam_by_stamp.get(_t(msg.header.stamp))
        if cam is None:  # the truth of that frame came before this subscription
            continue
        cam_in_map = _se3(cam.pose)
        for mid, pose in zip(msg.marker_ids, msg.poses, strict=True):
            spec = next(mk for mk in dock_types.markers if mk.id == mid)
            truth = cam_in_map.inverse() * dock_in_map * spec.in_dock
            got = _se3(pose)
            err = np.linalg.norm(got.translation - truth.translation)
            assert err < 0.05, (mid, got.translation, truth.translation)
            z_dot = float(got.rotation[:, 2] @ truth.rotation[:, 2])
            assert z_dot > math.cos(math.radians(10.0)), (mid, z_dot)  # marker normal within 10 deg
            checked += 1
    assert checked >= 1, "no marker message had its frame's ground truth"


def _dock_client(ros: Any) -> Any:
    client = ActionClient(ros.node, DockRobot, "dock_robot")
    assert ros.spin_until(client.server_is_ready, 30), "no dock_robot action server"
    return client


def _dock_goal() -> Any:
    goal = DockRobot.Goal()
    goal.use_dock_id = True
    goal.dock_id = DOCK.id
    goal.navigate_to_staging_pose = False  # the simulator starts the robot at the staging pose
    return goal


def _send(ros: Any, client: Any, goal: Any, feedback: list[Any]) -> Any:
    fut = client.send_goal_async(goal, feedback_callback=lambda f: feedback.append(f.feedback))
    assert ros.spin_until(fut.done, 30), "goal not answered"
    gh = fut.result()
    assert gh.accepted
    return gh


def test_dock_robot_over_ros_docks_at_the_contact_pose(robot: Any, ros: Any) -> None:
    _localize(ros)
    truth: list[Any] = []
    ros.node.create_subscription(Odometry, "/ground_truth/odom", truth.append, 10)
    client = _dock_client(ros)
    feedback: list[Any] = []
    gh = _send(ros, client, _dock_goal(), feedback)
    res = gh.get_result_async()
    assert ros.spin_until(res.done, 150), f"no result; last feedback {feedback[-1:]}"
    out = res.result()
    assert out.status == GoalStatus.STATUS_SUCCEEDED, (
        out.status,
        out.result.error_code,
        out.result.error_msg,
    )
    assert out.result.success and out.result.error_code == 0
    states = [f.state for f in feedback]
    assert STATE.CONTROLLING in states and STATE.WAIT_FOR_CHARGE in states, states
    assert STATE.NAV_TO_STAGING_POSE not in states  # navigate_to_staging_pose: false
    times = [_t(f.docking_time) for f in feedback]
    assert times == sorted(times) and times[-1] > 1.0  # sim-time seconds since the goal
    assert ros.spin_until(lambda: bool(truth), 10)
    e = SC.contact_in_map(DOCK.id).inverse() * _se2(truth[-1].pose.pose)
    assert math.hypot(e.x, e.y) < 0.02, f"docked {1000 * e.x:.1f}, {1000 * e.y:.1f} mm off the contact"
    assert abs(math.degrees(e.yaw)) < 2.0


def test_undock_robot_over_ros(robot: Any, ros: Any) -> None:
    truth: list[Any] = []
    ros.node.create_subscription(Odometry, "/ground_truth/odom", truth.append, 10)
    client = ActionClient(ros.node, UndockRobot, "undock_robot")
    assert ros.spin_until(client.server_is_ready, 30)
    fut = client.send_goal_async(UndockRobot.Goal())
    assert ros.spin_until(fut.done, 30)
    gh = fut.result()
    assert gh.accepted
    res = gh.get_result_async()
    assert ros.spin_until(res.done, 90), "no undock result"
    out = res.result()
    assert out.status == GoalStatus.STATUS_SUCCEEDED, (out.result.error_code, out.result.error_msg)
    assert ros.spin_until(lambda: bool(truth), 10)
    e = SC.contact_in_map(DOCK.id).inverse() * _se2(truth[-1].pose.pose)
    assert math.hypot(e.x, e.y) > 0.5, "the robot backed out to the staging pose"


def test_parameters_are_declared_with_the_core_names(robot: Any, ros: Any) -> None:
    from amrdock_ros.params import node_parameters
    from rcl_interfaces.srv import GetParameters, ListParameters

    from amrdock.stack.config import load_stack_config

    config = load_stack_config("amr-v1")  # what the stack process loaded (its --params default)
    want = node_parameters(config, "ekf_filter_node")
    names = sorted(want)[:5]
    get = ros.node.create_client(GetParameters, "/ekf_filter_node/get_parameters")
    assert ros.spin_until(get.service_is_ready, 30)
    fut = get.call_async(GetParameters.Request(names=names))
    assert ros.spin_until(fut.done, 20)
    values = fut.result().values
    for name, v in zip(names, values, strict=True):
        got = {1: v.bool_value, 2: v.integer_value, 3: v.double_value, 4: v.string_value}.get(v.type)
        if v.type in (1, 2, 3, 4):
            assert got == pytest.approx(want[name]) if v.type == 3 else got == want[name], name
    lst = ros.node.create_client(ListParameters, "/navigation/list_parameters")
    assert ros.spin_until(lst.service_is_ready, 30)
    fut2 = lst.call_async(ListParameters.Request())
    assert ros.spin_until(fut2.done, 20)
    listed = set(fut2.result().result.names)
    assert {n for n in listed if n.startswith("planner_server.")}, sorted(listed)[:20]
    assert set(node_parameters(config, "navigation")) <= listed


def test_navigate_to_pose_over_ros(robot: Any, ros: Any) -> None:
    """amrdock's navigation serves Nav2's navigate_to_pose: a goal 0.3 m sideways of the staging pose."""
    from nav2_msgs.action import NavigateToPose

    client = ActionClient(ros.node, NavigateToPose, "navigate_to_pose")
    assert ros.spin_until(client.server_is_ready, 30)
    staging = SC.staging_in_map(DOCK.id)
    target = staging * SE2(0.0, 0.3, 0.0)
    goal = NavigateToPose.Goal()
    goal.pose.header.frame_id = "map"
    goal.pose.pose.position.x, goal.pose.pose.position.y = target.x, target.y
    q = quat_from_yaw(target.yaw)
    o = goal.pose.pose.orientation
    o.x, o.y, o.z, o.w = (float(v) for v in q)
    feedback: list[Any] = []
    fut = client.send_goal_async(goal, feedback_callback=lambda f: feedback.append(f.feedback))
    assert ros.spin_until(fut.done, 30) and fut.result().accepted
    res = fut.result().get_result_async()
    assert ros.spin_until(res.done, 120), f"no result; feedback {len(feedback)}"
    out = res.result()
    assert out.status == GoalStatus.STATUS_SUCCEEDED, (out.result.error_code, out.result.error_msg)
    assert feedback and feedback[-1].current_pose.header.frame_id == "map"


def test_dock_robot_cancel_over_ros(robot: Any, ros: Any) -> None:
    _localize(ros)
    client = _dock_client(ros)
    feedback: list[Any] = []
    gh = _send(ros, client, _dock_goal(), feedback)
    assert ros.spin_until(lambda: len(feedback) >= 3, 60), "no feedback"
    cancel = gh.cancel_goal_async()
    assert ros.spin_until(cancel.done, 20)
    assert len(cancel.result().goals_canceling) == 1
    res = gh.get_result_async()
    assert ros.spin_until(res.done, 30), "no result after cancel"
    assert res.result().status == GoalStatus.STATUS_CANCELED
    assert not res.result().result.success
