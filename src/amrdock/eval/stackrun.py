"""A simulated run with the stack in the loop: the one way the demo, benchmarks and tests
put :func:`~amrdock.stack.build.build_stack`'s stacks on a simulated robot.

The simulator publishes the sensors; each stack is hosted on the same bus
(namespaced when there are several, sharing the robot's sensor topics); the
initial pose is given the way a user gives it, as ``/initialpose`` with a
covariance; ground truth is read only by the probes.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace

import numpy as np

from amrdock.config.scenario import Scenario
from amrdock.geometry.se2 import SE2
from amrdock.geometry.se3 import quat_from_yaw
from amrdock.localization.interfaces import covariance_6x6
from amrdock.maps.grid import OccupancyGrid
from amrdock.maps.msg import grid_to_msg
from amrdock.messages import (
    Header,
    OccupancyGridMsg,
    Point,
    Pose,
    PoseWithCovariance,
    PoseWithCovarianceStamped,
    Quaternion,
    Time,
)
from amrdock.perception.docks import dock_database_from_scenario
from amrdock.runtime.bus import Bus
from amrdock.runtime.host import BusHost
from amrdock.sim.mapping import world_map
from amrdock.sim.session import SimSession, make_session
from amrdock.sim.simulator import SimOptions
from amrdock.stack.build import Stack, build_stack
from amrdock.stack.config import StackConfig

__all__ = ["StackRun", "initial_pose_message", "publish_initial_pose", "start_stack_run"]


def initial_pose_message(
    pose: SE2, std_xy_m: float, std_yaw_rad: float, now_ns: int
) -> PoseWithCovarianceStamped:
    """``/initialpose``: ``pose`` (``base_footprint`` in ``map``) with a diagonal covariance."""
    cov = np.diag([std_xy_m**2, std_xy_m**2, std_yaw_rad**2])
    p = Pose(Point(pose.x, pose.y, 0.0), Quaternion.from_array(quat_from_yaw(pose.yaw)))
    return PoseWithCovarianceStamped(
        Header(Time.from_ns(now_ns), "map"), PoseWithCovariance(p, covariance_6x6(cov))
    )


def publish_initial_pose(bus: Bus, stack: Stack, pose: SE2, *, std_xy_m: float, std_yaw_rad: float) -> None:
    """Publish ``/initialpose`` to ``stack`` as RViz's "2D Pose Estimate" does."""
    topic = stack.topic("/initialpose")
    bus.advertise(topic, PoseWithCovarianceStamped)
    bus.publish(topic, initial_pose_message(pose, std_xy_m, std_yaw_rad, bus.now_ns), publisher="user")


@dataclass
class StackRun:
    """A simulation with stacks hosted on its bus."""

    session: SimSession
    host: BusHost
    stacks: dict[str, Stack]
    grid: OccupancyGrid

    @property
    def stack(self) -> Stack:
        """The only (or first) stack."""
        return next(iter(self.stacks.values()))

    def close(self) -> None:
        self.session.close()


def start_stack_run(
    scenario: Scenario,
    configs: Mapping[str, StackConfig] | StackConfig,
    *,
    seed: int,
    options: SimOptions,
    grid: OccupancyGrid | None = None,
    rngs: Mapping[str, np.random.Generator] | None = None,
    timer: Callable[[], float] | None = None,
    sim_scenario: Scenario | None = None,
) -> StackRun:
    """Build the simulation and host one stack per config.

    ``configs``: one config (hosted without a namespace), or name -> config (each
    hosted under ``/<name>``; the first one's mux drives the base). ``grid``: the
    map (default: the scenario's lidar-plane map at 5 cm, what ``amrdock map
    export`` writes; latched on ``/map``). ``rngs``: each stack's
    randomness (default: children of ``seed``). ``timer``: a wall clock for the
    stacks' planner timings (benchmarks). ``sim_scenario``: the world the simulator builds
    when it is not the one the stack is told about (injected faults,
    :func:`amrdock.sim.faults.faulted_world`); the dock database is always ``scenario``'s.
    """
    session = make_session(sim_scenario or scenario, seed=seed, options=options)
    robot = session.sim.robot
    grid = grid if grid is not None else world_map(session.sim.world, scenario.world.size)
    session.bus.advertise("/map", OccupancyGridMsg, latched=True)  # map_server's latched map
    session.bus.publish("/map", grid_to_msg(grid, Time.from_ns(session.bus.now_ns)), publisher="map_server")
    docks = dock_database_from_scenario(scenario)
    named = {"": configs} if isinstance(configs, StackConfig) else dict(configs)
    streams = np.random.SeedSequence(seed).spawn(len(named) + 1)[1:]
    host = BusHost(session.bus, session.scheduler)
    stacks: dict[str, Stack] = {}
    for i, (name, given) in enumerate(named.items()):
        cfg = given
        if not options.camera and cfg.stack.perception:  # nothing to perceive with
            cfg = replace(cfg, stack=replace(cfg.stack, perception=False))
        rng = rngs[name] if rngs is not None else np.random.default_rng(streams[i])
        stack = build_stack(
            cfg,
            robot=robot,
            grid=grid,
            rng=rng,
            docks=docks if options.camera else None,
            namespace=f"/{name}" if name else "",
            start_s=session.scheduler.now_ns * 1e-9,
            timer=timer,
            drives_base=i == 0,  # the first stack is in control; the others run beside it
        )
        host.add_stack(stack)
        stacks[name] = stack
    return StackRun(session, host, stacks, grid)
