"""The docking server's Nav2 option: :class:`amrdock_ros.actions.NavigateToPoseClient` against a
real rclpy NavigateToPose server in another process (``helpers/nav2_server.py``): status,
result and cancel mapped onto amrdock's goal handles; then ``amrdock_ros.stack_node --nodes
docking_server --navigate-action navigate_to_pose`` (wall clock, no simulator) sending the
staging pose of a DockRobot goal to that server, with the robot's TF given by this test.
"""

from __future__ import annotations

import math
from typing import Any

import pytest

pytest.importorskip("rclpy", reason="ROS 2 venv absent: run `make ros`")

from amrdock_ros.actions import NavigateToPoseClient
from geometry_msgs.msg import PoseStamped
from rclpy.qos import DurabilityPolicy, QoSProfile

from amrdock.geometry.se2 import SE2
from amrdock.stack.action import GoalStatus
from amrdock.stack.nodes.navigation import NavErrorCode, NavigateToPoseGoal

ECHO_QOS = QoSProfile(depth=10, durability=DurabilityPolicy.TRANSIENT_LOCAL)  # as the server's echo


@pytest.fixture
def nav2(spawn: Any, ros: Any) -> NavigateToPoseClient:
    server = spawn.helper("nav2_server.py")
    assert server.wait_for_line("[nav2_server] ready", 60), server.output()
    client = NavigateToPoseClient(ros.node)
    assert ros.spin_until(client.client.server_is_ready, 30), "navigate_to_pose not discovered"
    return client


def test_goal_succeeds_with_the_pose_in_map(nav2: NavigateToPoseClient, ros: Any) -> None:
    echoed: list[Any] = []
    ros.node.create_subscription(PoseStamped, "/nav2_server/goals", echoed.append, ECHO_QOS)
    handle = nav2(NavigateToPoseGoal(SE2(20.0, 2.2, -1.5)), 0)
    assert handle.status is GoalStatus.ACCEPTED and handle.goal_id == 1
    assert ros.spin_until(lambda: handle.done, 20), handle.status
    assert handle.status is GoalStatus.SUCCEEDED
    assert handle.result is not None and handle.result.error_code is NavErrorCode.NONE
    assert ros.spin_until(lambda: bool(echoed), 10)
    sent = echoed[-1]
    assert sent.header.frame_id == "map"
    assert (sent.pose.position.x, sent.pose.position.y) == pytest.approx((20.0, 2.2))
    assert sent.pose.orientation.z == pytest.approx(math.sin(-0.75), abs=1e-9)
    assert sent.pose.orientation.w == pytest.approx(math.cos(-0.75), abs=1e-9)


def test_abort_keeps_nav2_error_code_and_message(nav2: NavigateToPoseClient, ros: Any) -> None:
    handle = nav2(NavigateToPoseGoal(SE2(-1.0, 0.0, 0.0)), 0)
    assert ros.spin_until(lambda: handle.done, 20)
    assert handle.status is GoalStatus.ABORTED
    assert handle.result is not None
    assert handle.result.error_code is NavErrorCode.NO_VALID_PATH
    assert "no valid path" in handle.result.error_msg


def test_cancel_from_the_docking_server_reaches_nav2(nav2: NavigateToPoseClient, ros: Any) -> None:
    handle = nav2(NavigateToPoseGoal(SE2(-200.0, 0.0, 0.0)), 0)  # the server runs until canceled
    assert ros.spin_until(lambda: handle.status is GoalStatus.EXECUTING, 20)
    ros.spin_for(0.3)
    assert not handle.done
    handle.cancel()  # what DockingNode does on a DockRobot cancel
    nav2.poll()
    assert ros.spin_until(lambda: handle.done, 20), handle.status
    assert handle.status is GoalStatus.CANCELED


def test_no_server_aborts_after_the_server_timeout(ros: Any) -> None:
    client = NavigateToPoseClient(ros.node, "no_such_navigate_to_pose", server_timeout_s=0.5)
    handle = client(NavigateToPoseGoal(SE2(1.0, 0.0, 0.0)), 0)
    assert handle.status is GoalStatus.ACCEPTED  # held while discovery may be under way

    def polled() -> bool:
        client.poll()
        return handle.done

    assert ros.spin_until(polled, 10)
    assert handle.status is GoalStatus.ABORTED
    assert handle.result is not None and "no action server within 0.5 s" in handle.result.error_msg


def _tf_publisher(ros: Any, pose: SE2) -> None:
    """Publish ``map -> odom`` (identity) and ``odom -> base_footprint`` at ``pose`` at 20 Hz
    (what the localizer and the EKF would), stamped with the wall clock."""
    from geometry_msgs.msg import TransformStamped
    from tf2_msgs.msg import TFMessage

    pub = ros.node.create_publisher(TFMessage, "/tf", 10)

    def tick() -> None:
        stamp = ros.node.get_clock().now().to_msg()
        a, b = TransformStamped(), TransformStamped()
        a.header.stamp = b.header.stamp = stamp
        a.header.frame_id, a.child_frame_id = "map", "odom"
        a.transform.rotation.w = 1.0
        b.header.frame_id, b.child_frame_id = "odom", "base_footprint"
        b.transform.translation.x, b.transform.translation.y = pose.x, pose.y
        b.transform.rotation.z, b.transform.rotation.w = math.sin(pose.yaw / 2), math.cos(pose.yaw / 2)
        msg = TFMessage()
        msg.transforms = [a, b]
        pub.publish(msg)

    ros.node.create_timer(0.05, tick)


def test_docking_server_approaches_through_nav2(spawn: Any, ros: Any) -> None:
    from action_msgs.msg import GoalStatus as RosGoalStatus
    from nav2_msgs.action import DockRobot
    from rclpy.action import ActionClient

    from amrdock.config.scenario import load_scenario

    sc = load_scenario("warehouse-v1")
    staging = sc.staging_in_map(sc.dock().id)
    server = spawn.helper("nav2_server.py")
    stack = spawn.module(
        "amrdock_ros.stack_node",
        "--scenario", "warehouse-v1",
        "--nodes", "docking_server",
        "--navigate-action", "navigate_to_pose",
        "--no-sim-time",
    )  # fmt: skip
    assert server.wait_for_line("[nav2_server] ready", 60), server.output()
    assert stack.wait_for_line("[amrdock stack] ready", 120), stack.output()
    assert "navigation action navigate_to_pose" in stack.output()
    echoed: list[Any] = []
    ros.node.create_subscription(PoseStamped, "/nav2_server/goals", echoed.append, ECHO_QOS)
    _tf_publisher(ros, SE2(staging.x + 1.0, staging.y, staging.yaw))  # 1 m from the staging pose
    client = ActionClient(ros.node, DockRobot, "dock_robot")
    assert ros.spin_until(client.server_is_ready, 30)
    goal = DockRobot.Goal()
    goal.dock_id = sc.dock().id  # navigate_to_staging_pose: true (Nav2's default)
    feedback: list[Any] = []
    fut = client.send_goal_async(goal, feedback_callback=lambda f: feedback.append(f.feedback.state))
    assert ros.spin_until(fut.done, 20) and fut.result().accepted
    assert ros.spin_until(lambda: bool(echoed), 30), (
        f"no NavigateToPose goal reached Nav2; feedback {feedback}"
    )
    sent = echoed[0]
    assert sent.header.frame_id == "map"
    assert (sent.pose.position.x, sent.pose.position.y) == pytest.approx((staging.x, staging.y), abs=1e-6)
    assert ros.spin_until(lambda: DockRobot.Feedback.NAV_TO_STAGING_POSE in feedback, 10), feedback
    cancel = fut.result().cancel_goal_async()
    assert ros.spin_until(cancel.done, 20)
    res = fut.result().get_result_async()
    assert ros.spin_until(res.done, 30)
    assert res.result().status == RosGoalStatus.STATUS_CANCELED
