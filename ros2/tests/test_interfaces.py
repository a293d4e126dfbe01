"""Our interface packages over real ROS 2: ArucoMarkers between two processes, and the
DockRobot / UndockRobot actions (goal, feedback, result, abort, cancel) against a tiny server."""

from __future__ import annotations

import importlib
from typing import Any

import pytest

pytest.importorskip("rclpy", reason="ROS 2 venv absent: run `make ros`")

from action_msgs.msg import GoalStatus
from geometry_msgs.msg import Pose
from rclpy.action import ActionClient

NAV2_DOCK_RESULT_CODES = {
    "NONE": 0,
    "DOCK_NOT_IN_DB": 901,
    "DOCK_NOT_VALID": 902,
    "FAILED_TO_STAGE": 903,
    "FAILED_TO_DETECT_DOCK": 904,
    "FAILED_TO_CONTROL": 905,
    "FAILED_TO_CHARGE": 906,
    "UNKNOWN": 999,
}
NAV2_DOCK_FEEDBACK_STATES = {
    "NONE": 0,
    "NAV_TO_STAGING_POSE": 1,
    "INITIAL_PERCEPTION": 2,
    "CONTROLLING": 3,
    "WAIT_FOR_CHARGE": 4,
    "RETRY": 5,
}
NAV2_UNDOCK_RESULT_CODES = {"NONE": 0, "DOCK_NOT_VALID": 902, "FAILED_TO_CONTROL": 905, "UNKNOWN": 999}
ACTION_PACKAGES = ["nav2_msgs", "amrdock_interfaces"]


def _fields(cls: type) -> dict[str, str]:
    return dict(cls.get_fields_and_field_types())  # type: ignore[attr-defined]


@pytest.mark.parametrize("package", ACTION_PACKAGES)
def test_dock_actions_are_nav2_jazzy_field_for_field_and_code_for_code(package: str) -> None:
    actions = importlib.import_module(f"{package}.action")
    dock, undock = actions.DockRobot, actions.UndockRobot
    assert _fields(dock.Goal) == {
        "use_dock_id": "boolean",
        "dock_id": "string",
        "dock_pose": "geometry_msgs/PoseStamped",
        "dock_type": "string",
        "max_staging_time": "float",
        "navigate_to_staging_pose": "boolean",
    }
    assert _fields(dock.Result) == {
        "success": "boolean",
        "error_code": "uint16",
        "num_retries": "uint16",
        "error_msg": "string",
    }
    assert _fields(dock.Feedback) == {
        "state": "uint16",
        "docking_time": "builtin_interfaces/Duration",
        "num_retries": "uint16",
    }
    assert _fields(undock.Goal) == {"dock_type": "string", "max_undocking_time": "float"}
    assert _fields(undock.Result) == {"success": "boolean", "error_code": "uint16", "error_msg": "string"}
    assert _fields(undock.Feedback) == {}
    for name, code in NAV2_DOCK_RESULT_CODES.items():
        assert getattr(dock.Result, name) == code, name
    for name, code in NAV2_DOCK_FEEDBACK_STATES.items():
        assert getattr(dock.Feedback, name) == code, name
    for name, code in NAV2_UNDOCK_RESULT_CODES.items():
        assert getattr(undock.Result, name) == code, name
    goal = dock.Goal()  # nav2's defaults
    assert goal.use_dock_id is True
    assert goal.navigate_to_staging_pose is True
    assert goal.max_staging_time == pytest.approx(1000.0)
    assert dock.Result().success is True
    assert undock.Goal().max_undocking_time == pytest.approx(30.0)


def test_navigate_to_pose_and_planar_move_declarations() -> None:
    from amrdock_interfaces.action import PlanarMove
    from nav2_msgs.action import NavigateToPose

    assert _fields(NavigateToPose.Goal) == {"pose": "geometry_msgs/PoseStamped", "behavior_tree": "string"}
    assert _fields(NavigateToPose.Result) == {"error_code": "uint16", "error_msg": "string"}
    assert _fields(NavigateToPose.Feedback) == {
        "current_pose": "geometry_msgs/PoseStamped",
        "navigation_time": "builtin_interfaces/Duration",
        "estimated_time_remaining": "builtin_interfaces/Duration",
        "number_of_recoveries": "int16",
        "distance_remaining": "float",
    }
    assert _fields(PlanarMove.Goal) == {"topic_name": "string"}
    assert _fields(PlanarMove.Result) == {"target_reached": "boolean"}
    assert _fields(PlanarMove.Feedback) == {"distance": "float"}


@pytest.mark.parametrize("package", ["amrdock_interfaces", "ros2_aruco_interfaces"])
def test_aruco_markers_round_trip_between_two_processes(package: str, ros: Any, spawn: Any) -> None:
    markers_cls = importlib.import_module(f"{package}.msg").ArucoMarkers
    assert _fields(markers_cls) == {
        "header": "std_msgs/Header",
        "marker_ids": "sequence<int64>",
        "poses": "sequence<geometry_msgs/Pose>",
    }
    echo = spawn.helper("aruco_echo.py", package)
    assert echo.wait_for_line("ready", 30), echo.output()
    received: list[Any] = []
    ros.node.create_subscription(markers_cls, "/aruco_out", received.append, 10)
    pub = ros.node.create_publisher(markers_cls, "/aruco_in", 10)
    msg = markers_cls()
    msg.header.frame_id = "camera_optical"
    msg.header.stamp.sec = 42
    msg.marker_ids = [7, 2**40]  # int64 on the wire
    poses = [Pose(), Pose()]
    poses[0].position.x, poses[0].position.z, poses[0].orientation.w = -0.1, 1.5, 1.0
    poses[1].position.z, poses[1].orientation.w = 2.0, 1.0
    msg.poses = poses

    def got_one() -> bool:
        pub.publish(msg)
        return bool(received)

    assert ros.spin_until(got_one, 20), echo.output()
    out = received[0]
    assert type(out) is markers_cls
    assert out.header.frame_id == "camera_optical"
    assert out.header.stamp.sec == 42
    assert list(out.marker_ids) == [1007, 2**40 + 1000]
    assert [p.position.z for p in out.poses] == pytest.approx([2.5, 3.0])
    assert out.poses[0].position.x == pytest.approx(-0.1)
    infos = ros.node.get_publishers_info_by_topic("/aruco_out")
    assert [i.topic_type for i in infos] == [f"{package}/msg/ArucoMarkers"]


@pytest.fixture(params=ACTION_PACKAGES)
def dock_server(request: pytest.FixtureRequest, spawn: Any) -> tuple[str, Any]:
    server = spawn.helper("dock_server.py", request.param)
    assert server.wait_for_line("ready", 30), server.output()
    return request.param, server


def _send(ros: Any, client: ActionClient, goal: Any, feedback: list[Any]) -> Any:
    fut = client.send_goal_async(goal, feedback_callback=lambda m: feedback.append(m.feedback))
    assert ros.spin_until(fut.done, 15)
    handle = fut.result()
    assert handle.accepted
    return handle


def test_dock_robot_action_feedback_result_abort_and_cancel(dock_server: tuple[str, Any], ros: Any) -> None:
    package, server = dock_server
    actions = importlib.import_module(f"{package}.action")
    dock, undock = actions.DockRobot, actions.UndockRobot
    client = ActionClient(ros.node, dock, "dock_robot")
    assert ros.spin_until(client.server_is_ready, 20), server.output()

    # 1. success, with the docking states as feedback
    goal = dock.Goal()
    goal.dock_id = "dock_1"
    goal.dock_pose.header.frame_id = "map"
    feedback: list[Any] = []
    res_fut = _send(ros, client, goal, feedback).get_result_async()
    assert ros.spin_until(res_fut.done, 15)
    ros.spin_for(0.2)  # feedback is a separate topic: let the last one land
    assert res_fut.result().status == GoalStatus.STATUS_SUCCEEDED
    result = res_fut.result().result
    assert result.success is True
    assert result.error_code == dock.Result.NONE
    states = [f.state for f in feedback]
    fb = dock.Feedback
    assert states == [fb.NAV_TO_STAGING_POSE, fb.INITIAL_PERCEPTION, fb.CONTROLLING]
    times = [f.docking_time.sec + f.docking_time.nanosec * 1e-9 for f in feedback]
    assert times == sorted(times)

    # 2. a dock that is not in the database: aborted with nav2's code
    goal.dock_id = "dock_404"
    res_fut = _send(ros, client, goal, []).get_result_async()
    assert ros.spin_until(res_fut.done, 15)
    assert res_fut.result().status == GoalStatus.STATUS_ABORTED
    assert res_fut.result().result.error_code == dock.Result.DOCK_NOT_IN_DB == 901
    assert "dock_404" in res_fut.result().result.error_msg

    # 3. cancel while it runs
    goal.dock_id = "slow"
    feedback = []
    handle = _send(ros, client, goal, feedback)
    assert ros.spin_until(lambda: len(feedback) >= 2, 15)
    cancel_fut = handle.cancel_goal_async()
    assert ros.spin_until(cancel_fut.done, 15)
    assert len(cancel_fut.result().goals_canceling) == 1
    res_fut = handle.get_result_async()
    assert ros.spin_until(res_fut.done, 15)
    assert res_fut.result().status == GoalStatus.STATUS_CANCELED
    assert res_fut.result().result.success is False

    # 4. undock
    uclient = ActionClient(ros.node, undock, "undock_robot")
    assert ros.spin_until(uclient.server_is_ready, 20)
    ugoal = undock.Goal()
    ugoal.dock_type = "charging_dock"
    res_fut = _send(ros, uclient, ugoal, []).get_result_async()
    assert ros.spin_until(res_fut.done, 15)
    assert res_fut.result().status == GoalStatus.STATUS_SUCCEEDED
    assert res_fut.result().result.success is True
    infos = ros.node.get_publishers_info_by_topic("/dock_robot/_action/feedback")
    assert [i.topic_type for i in infos] == [f"{package}/action/DockRobot_FeedbackMessage"]
    client.destroy()
    uclient.destroy()
