"""``amrdock_ros stack``: the amrdock stack as ROS 2 nodes in one process (or some of them).

Builds the stack with :func:`amrdock.stack.build.build_stack` from one ROS 2 parameter
file (``--params``, default the built-in ``amr-v1``), a map (``--map`` map_server YAML, or
the scenario's lidar-plane map at 5 cm) and a dock database (``--docks`` YAML, or the
scenario's), and hosts its nodes with :class:`~amrdock_ros.host.RclpyHost`: laser merger,
EKF, localizer, dock perception (``/aruco_markers``, ``/dock_pose``), navigation (plus its
``navigate_to_pose`` action server), docking server (``dock_robot`` / ``undock_robot``),
safety and the cmd_vel mux.

``--nodes a,b`` hosts only those nodes (one process per node, as launch files do). The
docking server reaches navigation in-process when both run here; with
``--navigate-action NAME`` (or when navigation is not hosted here) it sends NavigateToPose
goals to the action server ``NAME`` instead: Nav2's ``navigate_to_pose``, or amrdock's
navigation in another process.

The stack is built once the ROS clock runs (``/clock`` under ``use_sim_time``), so the
EKF starts at the current time. The robot's initial pose is given as on any ROS 2 robot:
``/initialpose`` (RViz's "2D Pose Estimate"). SIGINT/SIGTERM end the run cleanly.
"""

from __future__ import annotations

import argparse
import copy
import os
import signal
import sys
import tempfile
import time
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from types import FrameType
from typing import Any

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np
import rclpy
import yaml
from rclpy.signals import SignalHandlerOptions
from rclpy.utilities import remove_ros_args

from amrdock.config import read_builtin_or_file
from amrdock.config.scenario import load_scenario
from amrdock.description.robot import load_robot
from amrdock.errors import AmrdockError, ConfigError
from amrdock.maps.io import load_map
from amrdock.perception.docks import dock_database_from_scenario, load_dock_database
from amrdock.sim.mapping import world_map
from amrdock.sim.world import build_world
from amrdock.stack.build import Stack, build_stack
from amrdock.stack.config import StackConfig, load_stack_config
from amrdock.stack.nodes.docking import DockingNode
from amrdock.stack.nodes.navigation import NavigateToPoseGoal
from amrdock_ros.actions import DockingActions, NavHandle, NavigateToPoseClient, NavigationActions
from amrdock_ros.host import RclpyHost
from amrdock_ros.params import node_parameters

__all__ = ["StackProcess", "main"]


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="amrdock_ros stack", description=__doc__.split("\n\n")[0])
    ap.add_argument("--params", default="amr-v1", help="ROS 2 parameter file of the stack (or a built-in id)")
    ap.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="NODE.KEY=VALUE",
        help="override one parameter of --params (YAML value), e.g. navigator.transform_tolerance_s=1.0",
    )
    ap.add_argument("--scenario", default=None, help="scenario id or YAML: its map, docks and robot")
    ap.add_argument("--map", default=None, help="map_server YAML (overrides the scenario's map)")
    ap.add_argument("--docks", default=None, help="dock database YAML (overrides the scenario's docks)")
    ap.add_argument("--robot", default=None, help="robot description id or YAML (default: the scenario's)")
    ap.add_argument("--nodes", default="", help="comma-separated node names to host (default: all)")
    ap.add_argument(
        "--navigate-action",
        default=None,
        metavar="NAME",
        help="docking server: approach through this NavigateToPose action (e.g. Nav2's navigate_to_pose)",
    )
    ap.add_argument("--seed", type=int, default=0, help="the localizer's randomness")
    ap.add_argument("--no-sim-time", action="store_true", help="use_sim_time false (a real robot's clock)")
    ap.add_argument("--clock-timeout", type=float, default=60.0, help="wait this long (wall s) for /clock")
    return ap


class StackProcess:
    """The stack hosted on an :class:`RclpyHost`, its action servers, and what a test inspects."""

    def __init__(self, a: argparse.Namespace, host: RclpyHost, start_s: float) -> None:
        if a.scenario is None and (a.map is None or a.docks is None or a.robot is None):
            raise AmrdockError("give --scenario, or all of --map, --docks and --robot")
        scenario = load_scenario(a.scenario) if a.scenario is not None else None
        robot = load_robot(a.robot if a.robot is not None else scenario.robot)  # type: ignore[union-attr]
        if a.map is not None:
            grid = load_map(a.map)
        else:
            assert scenario is not None
            grid = world_map(build_world(scenario, robot), scenario.world.size)
        docks = load_dock_database(a.docks) if a.docks is not None else dock_database_from_scenario(scenario)  # type: ignore[arg-type]
        config = load_config(a.params, a.set)
        self.stack: Stack = build_stack(
            config, robot=robot, grid=grid, rng=np.random.default_rng(a.seed), docks=docks, start_s=start_s
        )
        wanted = [n for n in a.nodes.split(",") if n] or list(self.stack.nodes)
        unknown = sorted(set(wanted) - set(self.stack.nodes))
        if unknown:
            raise AmrdockError(
                f"--nodes: no node {', '.join(unknown)} (known: {', '.join(self.stack.nodes)})"
            )
        self.nav_client: NavigateToPoseClient | None = None
        action_name = a.navigate_action
        use_action = "docking_server" in wanted and (action_name is not None or "navigation" not in wanted)
        self.navigate_action = (action_name or "navigate_to_pose") if use_action else ""
        box: list[NavigateToPoseClient] = []
        if use_action:
            # the docking server approaches through a NavigateToPose action server over ROS
            def client(goal: NavigateToPoseGoal, now_ns: int) -> NavHandle:
                return box[0](goal, now_ns)  # the client exists once the node is hosted

            old = self.stack.docking
            self.stack.nodes["docking_server"] = DockingNode(
                docks, self.stack.tf, client, self.stack.config.docking_server, fixed_frame=old.fixed_frame
            )
        self.stack = replace(self.stack, nodes={k: v for k, v in self.stack.nodes.items() if k in wanted})
        self.host = host
        for topic, static in self.stack.tf_sources():
            host.feed_tf(self.stack.tf, topic, static=static)
        self.dock_actions: DockingActions | None = None
        self.nav_actions: NavigationActions | None = None
        for name, node in self.stack.nodes.items():
            hosted = host.add(node, parameters=node_parameters(self.stack.config, name))
            if name == "docking_server":
                # "" : amrdock's navigation in this process
                hosted.ros.declare_parameter("navigate_action", self.navigate_action)
                if use_action:
                    self.nav_client = NavigateToPoseClient(hosted.ros, self.navigate_action)
                    box.append(self.nav_client)
                    hosted.after_tick.append(self.nav_client.poll)
                self.dock_actions = DockingActions(hosted.ros, self.stack.docking, hosted.now_ns)
                hosted.after_tick.append(self.dock_actions.poll)
            elif name == "navigation":
                self.nav_actions = NavigationActions(hosted.ros, self.stack.navigation, hosted.now_ns)
                hosted.after_tick.append(self.nav_actions.poll)


def load_config(params: str, overrides: Sequence[str]) -> StackConfig:
    """The stack configuration of ``params`` (file or built-in id) with ``NODE.KEY=VALUE``
    overrides (nested keys joined by ``.``, values parsed as YAML), validated by the core's
    loader like any parameter file (``ros2 run ... --ros-args -p`` is the ROS 2 equivalent)."""
    if not overrides:
        return load_stack_config(params)
    data, source = read_builtin_or_file(params, "params", "parameter")
    raw: dict[str, Any] = copy.deepcopy(data) if isinstance(data, dict) else {}
    for item in overrides:
        name, sep, value = item.partition("=")
        node, *keys = name.split(".")
        if not sep or not node or not keys:
            raise ConfigError("--set", item, "expected NODE.KEY=VALUE")
        section = raw.setdefault(node, {}).setdefault("ros__parameters", {})
        for k in keys[:-1]:
            section = section.setdefault(k, {})
        section[keys[-1]] = yaml.safe_load(value)
    stem = Path(source).stem if Path(source).is_file() else params
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / f"{stem}+set.yaml"  # errors name "<stem>+set.yaml: node.key: rule"
        path.write_text(yaml.safe_dump(raw))
        return load_stack_config(path)


def _wait_for_clock(host: RclpyHost, timeout_s: float, stop: dict[str, bool]) -> float | None:
    """The ROS clock once it runs (``None`` after ``timeout_s`` wall seconds or a signal)."""
    deadline = time.monotonic() + timeout_s
    while not stop["flag"] and time.monotonic() < deadline:
        now = host.base.get_clock().now().nanoseconds
        if now > 0:
            return float(now) * 1e-9
        host.spin_once(0.05)
    return None


def run(a: argparse.Namespace) -> int:
    stop = {"flag": False}

    def on_signal(_signum: int, _frame: FrameType | None) -> None:
        stop["flag"] = True

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    rclpy.init(args=sys.argv, signal_handler_options=SignalHandlerOptions.NO)  # --ros-args, if any
    host = RclpyHost(use_sim_time=not a.no_sim_time)
    try:
        start_s = _wait_for_clock(host, a.clock_timeout, stop)
        if start_s is None:
            print(
                "amrdock_ros stack: error: no /clock (is the simulator running? --no-sim-time on a robot)",
                file=sys.stderr,
            )
            return 1
        try:
            proc = StackProcess(a, host, start_s)
        except AmrdockError as exc:
            print(f"amrdock_ros stack: error: {exc}", file=sys.stderr)
            return 1
        print(
            f"[amrdock stack] ready: nodes {', '.join(proc.stack.nodes)}; clock {start_s:.2f} s; "
            f"navigation {'action ' + proc.navigate_action if proc.navigate_action else 'in-process'}",
            flush=True,
        )
        report_at = time.monotonic() + 10.0
        while not stop["flag"] and rclpy.ok():
            host.spin_once(0.05)
            if time.monotonic() > report_at:
                report_at += 10.0
                ticks = {k: h.ticks for k, h in host.hosted.items()}
                print(f"[amrdock stack] ticks {ticks}", flush=True)
    finally:
        counts = {k: (h.received, sum(h.published.values())) for k, h in host.hosted.items()}
        print(f"[amrdock stack] stopped; (received, published) per node: {counts}", flush=True)
        host.close()
        rclpy.try_shutdown()
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; ``--ros-args ...`` (what ``ros2 run`` / ``ros2 launch`` append) is left to rclpy."""
    args = list(sys.argv[1:] if argv is None else argv)
    return run(_parser().parse_args(remove_ros_args(args=["prog", *args])[1:]))


if __name__ == "__main__":
    raise SystemExit(main())
