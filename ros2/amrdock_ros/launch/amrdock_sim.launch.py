"""Launch amrdock's MuJoCo simulator as a ROS 2 robot plus the stack on it (sim time).

UNTESTED HERE: ``launch`` / ``launch_ros`` are not on PyPI, so this file is only
syntax-checked by amrdock's tests; the same two processes are started by hand in
``ros2/tests/test_stack_docking.py``. On a Jazzy machine with amrdock installed::

    ros2 launch amrdock_ros amrdock_sim.launch.py scenario:=warehouse-v1 start_pose:=staging

Arguments: ``scenario``, ``start_pose`` (``x,y,yaw_deg`` or ``staging``; empty: the scenario's
first start), ``rate`` (real-time factor), ``params``, ``navigate_action`` (see
amrdock_stack.launch.py), ``record`` (a bag directory; empty: no recording).
"""

from __future__ import annotations

from launch import LaunchContext, LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

# No ``name=`` on the Nodes: launch_ros would pass ``-r __node:=NAME``, which renames every
# rclpy node of the process (a stack process holds several), not just one.

ARGS = {
    "scenario": "warehouse-v1",
    "start_pose": "",
    "rate": "1.0",
    "params": "amr-v1",
    "navigate_action": "",
    "record": "",
}


def _nodes(ctx: LaunchContext) -> list[Node]:
    get = {k: LaunchConfiguration(k).perform(ctx) for k in ARGS}
    sim_args = ["--scenario", get["scenario"], "--rate", get["rate"]]
    if get["start_pose"]:
        sim_args += ["--start-pose", get["start_pose"]]
    if get["record"]:
        sim_args += ["--record", get["record"]]
    stack_args = ["--scenario", get["scenario"], "--params", get["params"]]
    if get["navigate_action"]:
        stack_args += ["--navigate-action", get["navigate_action"]]
    return [
        Node(package="amrdock_ros", executable="sim_node", arguments=sim_args, output="screen"),
        Node(package="amrdock_ros", executable="stack", arguments=stack_args, output="screen"),
    ]


def generate_launch_description() -> LaunchDescription:
    return LaunchDescription(
        [
            *(DeclareLaunchArgument(k, default_value=v) for k, v in ARGS.items()),
            OpaqueFunction(function=_nodes),
        ]
    )
