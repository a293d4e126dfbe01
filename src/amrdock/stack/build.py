"""``build_stack``: the one assembly of the robot's software from a :class:`StackConfig`.

The demo, every benchmark, the tests and the ROS 2 adapters build the stack
here and nowhere else. The result is a plain object graph (nodes + TF buffer);
a host runs it (:class:`amrdock.runtime.host.BusHost` on the sim-time bus).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass, field, replace

import numpy as np

from amrdock.description.robot import RobotDescription
from amrdock.errors import ConfigError
from amrdock.localization import default_registry
from amrdock.maps.grid import OccupancyGrid
from amrdock.perception.docks import DockDatabase, DockTypeEntry
from amrdock.stack.config import LocalizerKind, StackConfig
from amrdock.stack.node import Node
from amrdock.stack.nodes.docking import DockingNode
from amrdock.stack.nodes.ekf import EkfNode
from amrdock.stack.nodes.health import STATE_TOPIC, LocalizationMonitorNode
from amrdock.stack.nodes.localizer import DEFAULT_POSE_TOPIC, LocalizerInput, LocalizerNode
from amrdock.stack.nodes.merger import ScanMergerNode
from amrdock.stack.nodes.mux import CmdVelMux, MuxSource
from amrdock.stack.nodes.navigation import NavigationNode
from amrdock.stack.nodes.perception import DockPerceptionStackNode
from amrdock.stack.nodes.safety import SafetyNode
from amrdock.stack.tf import TfBuffer

__all__ = ["POSE_TOPICS", "ROBOT_TOPICS", "Stack", "build_stack"]

# the robot's own topics (its drivers' sensors and its base command), never namespaced with the stack
ROBOT_TOPICS = frozenset({"/wheel/odom", "/imu/data", "/camera/image_raw", "/camera/camera_info", "/cmd_vel"})
ROBOT_STATIC_TF = "/tf_static"  # the robot's mounts (robot_state_publisher)
# the localizer's pose topic by kind when the parameters name none: AMCL's is /amcl_pose, others
# must not pretend to be AMCL
POSE_TOPICS = {LocalizerKind.AMCL: "/amcl_pose", LocalizerKind.SCAN_MATCHER: DEFAULT_POSE_TOPIC}


@dataclass
class Stack:
    """The robot's software: its nodes in start order and the TF buffer they share.

    ``namespace`` prefixes every stack topic except the robot's (its sensors and
    ``/cmd_vel``: ROS remapping), so several stacks can run side by side on one
    robot's data; only the stack whose mux receives commands drives the base.
    """

    config: StackConfig
    tf: TfBuffer
    nodes: dict[str, Node]
    namespace: str = ""
    robot_topics: frozenset[str] = field(default_factory=frozenset)

    def topic(self, name: str) -> str:
        """The bus name of the stack topic ``name`` (e.g. ``/cloud`` -> ``/A/cloud``)."""
        if not self.namespace or name in self.robot_topics:
            return name
        return self.namespace + name

    @property
    def pose_topic(self) -> str:
        """The localizer's pose topic before the namespace (``/amcl_pose`` for AMCL,
        ``/localization_pose`` for the scan matcher unless configured)."""
        return self.localizer.pose_topic

    @property
    def remap(self) -> Callable[[str], str]:
        return self.topic

    def tf_sources(self) -> Iterator[tuple[str, bool]]:
        """``(topic, static)`` the TF buffer is fed from."""
        seen: set[str] = set()
        for t, static in (
            (ROBOT_STATIC_TF, True),
            (self.topic("/tf_static"), True),
            (self.topic("/tf"), False),
        ):
            if t not in seen:
                seen.add(t)
                yield t, static

    def graph(self) -> tuple[tuple[str, str, tuple[str, ...], tuple[str, ...]], ...]:
        """``(name, class, input ports, output ports)`` per node: the object graph's shape
        (port names before the namespace is applied)."""
        return tuple(
            (
                n.spec.name,
                type(n).__qualname__,
                tuple(p.topic for p in n.spec.inputs),
                tuple(p.topic for p in n.spec.outputs),
            )
            for n in self.nodes.values()
        )

    # typed access to the nodes a probe or a test looks at
    @property
    def ekf(self) -> EkfNode:
        node = self.nodes["ekf_filter_node"]
        assert isinstance(node, EkfNode)
        return node

    @property
    def merger(self) -> ScanMergerNode:
        node = self.nodes["scan_merger"]
        assert isinstance(node, ScanMergerNode)
        return node

    @property
    def localizer(self) -> LocalizerNode:
        node = self.nodes["localizer"]
        assert isinstance(node, LocalizerNode)
        return node

    @property
    def perception(self) -> DockPerceptionStackNode | None:
        node = self.nodes.get("dock_perception")
        assert node is None or isinstance(node, DockPerceptionStackNode)
        return node

    @property
    def navigation(self) -> NavigationNode:
        node = self.nodes["navigation"]
        assert isinstance(node, NavigationNode)
        return node

    @property
    def docking(self) -> DockingNode:
        node = self.nodes["docking_server"]
        assert isinstance(node, DockingNode)
        return node

    @property
    def safety(self) -> SafetyNode | None:
        node = self.nodes.get("safety")
        assert node is None or isinstance(node, SafetyNode)
        return node

    @property
    def monitor(self) -> LocalizationMonitorNode | None:
        node = self.nodes.get("localization_monitor")
        assert node is None or isinstance(node, LocalizationMonitorNode)
        return node

    @property
    def mux(self) -> CmdVelMux:
        node = self.nodes["cmd_vel_mux"]
        assert isinstance(node, CmdVelMux)
        return node


def build_stack(
    config: StackConfig,
    *,
    robot: RobotDescription,
    grid: OccupancyGrid,
    rng: np.random.Generator,
    docks: DockDatabase | None = None,
    namespace: str = "",
    start_s: float = 0.0,
    timer: Callable[[], float] | None = None,
    drives_base: bool = True,
) -> Stack:
    """Build the stack for ``robot`` on the map ``grid`` (``map`` frame).

    Args:
        config: the parameters (:func:`~amrdock.stack.config.load_stack_config`).
        robot: the robot description (lidar names and mounts, footprint).
        grid: the occupancy grid the localizer matches against.
        rng: the localizer's randomness (particle filters).
        docks: the dock database (needed when ``config.stack.perception``).
        namespace: prefix of the stack's topics (``""`` or ``/name``).
        start_s: the clock at start (the EKF's initial time).
        timer: a wall clock for the planner's timing figures (benchmarks); ``None``: untimed.
        drives_base: the mux's output is the robot's ``/cmd_vel`` (else it stays in the
            namespace: a stack that runs beside the one in control).
    """
    if namespace and (not namespace.startswith("/") or namespace.endswith("/")):
        raise ConfigError(config.source, "namespace", f"must look like /name (got {namespace!r})")
    sp = config.stack
    m = config.scan_merger
    lidar_topics = [f"/{lidar.name}/scan" for lidar in robot.lidars]
    tf = TfBuffer()
    ekf = EkfNode(config.ekf_filter_node, start_s=start_s, phase_s=sp.ekf_phase_s)
    merger = ScanMergerNode(
        robot,
        m,
        rate_hz=sp.merger_rate_hz,
        phase_s=sp.merger_phase_s,
        odom_topic="/odom",
        lidar_topics=lidar_topics,
    )
    lp = config.localizer
    lp = replace(
        lp,
        range_min_m=m.range_min_m if lp.range_min_m is None else lp.range_min_m,
        range_max_m=m.range_max_m if lp.range_max_m is None else lp.range_max_m,
        min_height_m=m.min_height_m if lp.min_height_m is None else lp.min_height_m,
        max_height_m=m.max_height_m if lp.max_height_m is None else lp.max_height_m,
        pose_topic=POSE_TOPICS[sp.localizer] if lp.pose_topic is None else lp.pose_topic,
    )
    config = replace(config, localizer=lp)  # the stack carries the resolved values
    loc_params: object = config.amcl if sp.localizer is LocalizerKind.AMCL else config.neo_localization2_node
    localizer = default_registry().create(sp.localizer.value, grid, loc_params, rng)
    nodes: list[Node] = [ekf, merger, LocalizerNode(localizer, tf, lp)]
    hm = config.localization_monitor
    if hm.enabled:
        nodes.append(
            LocalizationMonitorNode(
                grid,
                tf,
                hm,
                pose_topic=lp.pose_topic or DEFAULT_POSE_TOPIC,
                observation_topic="/scan" if lp.input is LocalizerInput.SCAN else "/cloud",
                range_min_m=lp.range_min_m or 0.0,
                range_max_m=lp.range_max_m if lp.range_max_m is not None else float("inf"),
                base_frame=lp.base_frame,
                odom_frame=lp.odom_frame,
            )
        )
    if sp.perception:
        if docks is None:
            raise ConfigError(config.source, "stack.ros__parameters.perception", "needs a dock database")
        nodes.append(DockPerceptionStackNode(_dock_type(config, docks), tf, config.dock_perception))
    footprint = robot.footprint()
    if sp.navigation:
        nodes.append(
            NavigationNode(
                grid,
                footprint,
                tf,
                navigator=config.navigator,
                controller=config.controller_server,
                planner=config.planner_server,
                global_costmap=config.global_costmap,
                local_costmap=config.local_costmap,
                timer=timer,
                pause_topic=STATE_TOPIC if hm.enabled and hm.stop else None,
            )
        )
    if sp.docking and sp.navigation and sp.perception and docks is not None:
        nav = nodes[-1]
        assert isinstance(nav, NavigationNode)
        nodes.append(DockingNode(docks, tf, nav.send_goal, config.docking_server))
    if sp.safety:
        fp = tuple((float(x), float(y)) for x, y in footprint)
        nodes.append(SafetyNode(tf, replace(config.safety, footprint=fp)))
    mux = config.cmd_vel_mux
    if hm.enabled and hm.stop and all(s.topic != hm.cmd_vel_topic for s in mux.sources):
        # the monitor's stop: above docking and navigation (and below the protective fields)
        source = MuxSource(
            name="localization", topic=hm.cmd_vel_topic, priority=hm.cmd_vel_priority, timeout_s=0.25
        )
        mux = replace(mux, sources=(*mux.sources, source))
    nodes.append(CmdVelMux(mux))
    by_name: dict[str, Node] = {}
    for n in nodes:
        if n.spec.name in by_name:
            raise ConfigError(config.source, n.spec.name, "node names must be unique")
        by_name[n.spec.name] = n
    robot_topics = (
        ROBOT_TOPICS | set(lidar_topics) | {config.ekf_filter_node.odom0, config.ekf_filter_node.imu0}
    )
    if not drives_base:
        robot_topics -= {"/cmd_vel"}
    return Stack(config, tf, by_name, namespace, frozenset(robot_topics))


def _dock_type(config: StackConfig, docks: DockDatabase) -> DockTypeEntry:
    name = config.stack.dock_type
    if not name:
        if len(docks.types) != 1:
            raise ConfigError(
                config.source,
                "stack.ros__parameters.dock_type",
                f"the dock database has {len(docks.types)} types ({', '.join(docks.types)}): name one",
            )
        name = next(iter(docks.types))
    if name not in docks.types:
        raise ConfigError(
            config.source,
            "stack.ros__parameters.dock_type",
            f"no dock type {name!r} (known: {', '.join(docks.types)})",
        )
    return docks.types[name]
