"""Launch the amrdock stack on a ROS 2 Jazzy robot: one process per node, or all in one.

UNTESTED HERE: ``launch`` / ``launch_ros`` are not on PyPI, so this file is only
syntax-checked by amrdock's tests (``ros2/tests/test_launch_files.py``). On a Jazzy machine::

    ros2 launch amrdock_ros amrdock_stack.launch.py map:=/maps/site.yaml docks:=/maps/docks.yaml
    ros2 launch amrdock_ros amrdock_stack.launch.py one_process:=true use_sim_time:=true \
        scenario:=warehouse-v1

Arguments: ``params`` (the stack's ROS 2 parameter file, default amrdock's ``amr-v1``),
``map`` (map_server YAML), ``docks`` (dock database YAML), ``robot`` (robot description id or
YAML), ``scenario`` (a simulated scenario instead of map/docks/robot), ``use_sim_time``,
``navigate_action`` (the docking server approaches through this NavigateToPose action, e.g.
Nav2's ``navigate_to_pose``; empty: amrdock's navigation), ``one_process``.

Every node runs ``amrdock_ros stack --nodes NAME`` with the same parameter file, so the
parameter names are the core's. With ``navigate_action`` set, amrdock's ``navigation`` node is
not started (Nav2 navigates) and the docking server calls Nav2's action.
"""

from __future__ import annotations

from launch import LaunchContext, LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

# No ``name=`` on the Nodes: launch_ros would pass ``-r __node:=NAME``, which renames every
# rclpy node of the process (a stack process holds several), not just one.

NODES = (
    "ekf_filter_node",
    "scan_merger",
    "localizer",
    "localization_monitor",
    "dock_perception",
    "navigation",
    "docking_server",
    "safety",
    "cmd_vel_mux",
)
ARGS = {
    "params": "amr-v1",
    "map": "",
    "docks": "",
    "robot": "amr-v1",
    "scenario": "",
    "use_sim_time": "false",
    "navigate_action": "",
    "one_process": "false",
}


def _stack_args(ctx: LaunchContext) -> list[str]:
    get = {k: LaunchConfiguration(k).perform(ctx) for k in ARGS}
    args = ["--params", get["params"], "--robot", get["robot"]]
    if get["scenario"]:
        args += ["--scenario", get["scenario"]]
    if get["map"]:
        args += ["--map", get["map"]]
    if get["docks"]:
        args += ["--docks", get["docks"]]
    if get["navigate_action"]:
        args += ["--navigate-action", get["navigate_action"]]
    if get["use_sim_time"].lower() not in ("true", "1"):
        args += ["--no-sim-time"]
    return args


def _nodes(ctx: LaunchContext) -> list[Node]:
    args = _stack_args(ctx)
    if LaunchConfiguration("one_process").perform(ctx).lower() in ("true", "1"):
        return [Node(package="amrdock_ros", executable="stack", arguments=args, output="screen")]
    nodes = [
        n for n in NODES if not (n == "navigation" and LaunchConfiguration("navigate_action").perform(ctx))
    ]
    return [
        Node(
            package="amrdock_ros",
            executable="stack",
            arguments=[*args, "--nodes", name],
            output="screen",
        )
        for name in nodes
    ]


def generate_launch_description() -> LaunchDescription:
    return LaunchDescription(
        [
            *(DeclareLaunchArgument(k, default_value=v) for k, v in ARGS.items()),
            OpaqueFunction(function=_nodes),
        ]
    )
