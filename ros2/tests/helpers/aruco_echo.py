"""ArucoMarkers echo for the tests: ``aruco_echo.py PACKAGE`` subscribes ``/aruco_in``
(``PACKAGE/msg/ArucoMarkers``) and publishes each message on ``/aruco_out`` with every
marker id + 1000 and every pose's z + 1 m: proof that the other process decoded it.
"""

from __future__ import annotations

import argparse
import importlib
import signal
import sys
import time
from typing import Any

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("package", choices=["ros2_aruco_interfaces", "amrdock_interfaces"])
    ap.add_argument("--timeout", type=float, default=60.0)
    a = ap.parse_args()
    markers_cls = importlib.import_module(f"{a.package}.msg").ArucoMarkers
    stop = {"flag": False}
    signal.signal(signal.SIGINT, lambda *_: stop.update(flag=True))
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = Node("test_aruco_echo")
    pub = node.create_publisher(markers_cls, "/aruco_out", 10)

    def on_markers(msg: Any) -> None:
        msg.marker_ids = [i + 1000 for i in msg.marker_ids]
        for p in msg.poses:
            p.position.z += 1.0
        pub.publish(msg)

    node.create_subscription(markers_cls, "/aruco_in", on_markers, 10)
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    print(f"[aruco_echo] ready: {a.package}", flush=True)
    deadline = time.monotonic() + a.timeout
    while not stop["flag"] and time.monotonic() < deadline:
        ex.spin_once(timeout_sec=0.05)
    ex.shutdown()
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
