"""A tiny DockRobot + UndockRobot action server for the tests (the real docking server comes later).

``dock_server.py PACKAGE`` serves ``PACKAGE/action/DockRobot`` on ``dock_robot`` and
``UndockRobot`` on ``undock_robot`` (PACKAGE: nav2_msgs or amrdock_interfaces). Goals by dock id:
``dock_1`` -> feedback NAV_TO_STAGING_POSE, INITIAL_PERCEPTION, CONTROLLING, then success;
``slow`` -> CONTROLLING feedback every 0.1 s until canceled; anything else -> aborted with
DOCK_NOT_IN_DB. A SingleThreadedExecutor in the main thread runs the execute callbacks as
coroutines, so cancel requests are served while a goal runs. Ends on SIGINT or after --timeout.
"""

from __future__ import annotations

import argparse
import importlib
import signal
import sys
import time
from typing import Any

import rclpy
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Future


async def sleep(node: Node, seconds: float) -> None:
    """Yield to the executor for ``seconds`` (a coroutine, unlike time.sleep)."""
    fut = Future()

    def fire() -> None:
        if not fut.done():
            fut.set_result(True)

    timer = node.create_timer(seconds, fire)
    await fut
    timer.cancel()
    node.destroy_timer(timer)


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("package", choices=["nav2_msgs", "amrdock_interfaces"])
    ap.add_argument("--timeout", type=float, default=60.0)
    a = ap.parse_args()
    actions = importlib.import_module(f"{a.package}.action")
    dock, undock = actions.DockRobot, actions.UndockRobot
    stop = {"flag": False}
    signal.signal(signal.SIGINT, lambda *_: stop.update(flag=True))
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = Node("test_dock_server")

    async def execute_dock(goal_handle: Any) -> Any:
        req = goal_handle.request
        fb = dock.Feedback()
        t0 = node.get_clock().now()

        def feedback(state: int) -> None:
            fb.state = state
            fb.docking_time = (node.get_clock().now() - t0).to_msg()
            goal_handle.publish_feedback(fb)

        result = dock.Result()
        if req.dock_id == "dock_1":
            for state in (fb.NAV_TO_STAGING_POSE, fb.INITIAL_PERCEPTION, fb.CONTROLLING):
                feedback(state)
                await sleep(node, 0.1)
            goal_handle.succeed()
            result.success, result.error_code = True, result.NONE
            return result
        if req.dock_id == "slow":
            while not goal_handle.is_cancel_requested:
                feedback(fb.CONTROLLING)
                await sleep(node, 0.1)
            goal_handle.canceled()
            result.success, result.error_code, result.error_msg = False, result.UNKNOWN, "canceled"
            return result
        goal_handle.abort()
        result.success, result.error_code = False, result.DOCK_NOT_IN_DB
        result.error_msg = f"dock {req.dock_id!r} is not in the database"
        return result

    async def execute_undock(goal_handle: Any) -> Any:
        await sleep(node, 0.1)
        goal_handle.succeed()
        result = undock.Result()
        result.success = goal_handle.request.dock_type == "charging_dock"
        return result

    servers = [
        ActionServer(
            node,
            dock,
            "dock_robot",
            execute_callback=execute_dock,
            goal_callback=lambda _g: GoalResponse.ACCEPT,
            cancel_callback=lambda _g: CancelResponse.ACCEPT,
        ),
        ActionServer(node, undock, "undock_robot", execute_callback=execute_undock),
    ]
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    print(f"[dock_server] ready: {a.package}", flush=True)
    deadline = time.monotonic() + a.timeout
    while not stop["flag"] and time.monotonic() < deadline:
        ex.spin_once(timeout_sec=0.05)
    ex.shutdown()
    for s in servers:
        s.destroy()
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
