"""A tiny NavigateToPose action server standing in for Nav2 in the tests (real rclpy, not a mock).

Serves ``nav2_msgs/action/NavigateToPose`` on ``navigate_to_pose``. By the goal's x (m):
``x >= 0`` -> two feedback messages, then succeeded; ``-100 < x < 0`` -> aborted with error
code 208 (NO_VALID_PATH) and a message; ``x <= -100`` -> feedback every 0.1 s until canceled.
Every goal it receives is echoed on ``/nav2_server/goals`` (geometry_msgs/PoseStamped, transient
local: the last 10), so a test sees the pose the client sent. Ends on SIGINT or after --timeout.
"""

from __future__ import annotations

import argparse
import signal
import time
from typing import Any

import rclpy
from geometry_msgs.msg import PoseStamped
from nav2_msgs.action import NavigateToPose
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Future


async def sleep(node: Node, seconds: float) -> None:
    """Yield to the executor for ``seconds`` (a coroutine, unlike time.sleep)."""
    fut = Future()
    timer = node.create_timer(seconds, lambda: fut.done() or fut.set_result(True))
    await fut
    timer.cancel()
    node.destroy_timer(timer)


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--timeout", type=float, default=60.0)
    a = ap.parse_args()
    stop = {"flag": False}
    signal.signal(signal.SIGINT, lambda *_: stop.update(flag=True))
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = Node("test_nav2_server")
    latched = QoSProfile(depth=10, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    echo = node.create_publisher(PoseStamped, "/nav2_server/goals", latched)  # late joiners get them

    async def execute(goal_handle: Any) -> Any:
        pose = goal_handle.request.pose
        echo.publish(pose)
        x = pose.pose.position.x
        fb = NavigateToPose.Feedback()
        fb.current_pose = pose
        result = NavigateToPose.Result()
        if x <= -100.0:
            while not goal_handle.is_cancel_requested:
                goal_handle.publish_feedback(fb)
                await sleep(node, 0.1)
            goal_handle.canceled()
            return result
        if x < 0.0:
            result.error_code, result.error_msg = 208, "no valid path (test server)"
            goal_handle.abort()
            return result
        for remaining in (1.0, 0.0):
            fb.distance_remaining = remaining
            goal_handle.publish_feedback(fb)
            await sleep(node, 0.1)
        goal_handle.succeed()
        return result

    server = ActionServer(
        node,
        NavigateToPose,
        "navigate_to_pose",
        execute_callback=execute,
        goal_callback=lambda _req: GoalResponse.ACCEPT,
        cancel_callback=lambda _gh: CancelResponse.ACCEPT,
    )
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    print("[nav2_server] ready", flush=True)
    deadline = time.monotonic() + a.timeout
    while not stop["flag"] and time.monotonic() < deadline:
        ex.spin_once(timeout_sec=0.05)
    server.destroy()
    ex.shutdown()
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
