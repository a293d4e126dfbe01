"""A ready-to-run simulation: simulator, bus, scheduler and every sensor, seeded."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from amrdock.config.scenario import Scenario
from amrdock.description.robot import RobotDescription, load_robot
from amrdock.runtime.bus import Bus
from amrdock.runtime.scheduler import Scheduler
from amrdock.sim.sensors import (
    Battery,
    CameraSensor,
    CmdVelSink,
    GroundTruth,
    ImuSensor,
    LidarSensor,
    Mannequins,
    WheelOdometry,
    publish_static,
)
from amrdock.sim.simulator import SimOptions, Simulator
from amrdock.sim.world import BuiltWorld

__all__ = ["SimSession", "make_session"]


@dataclass
class SimSession:
    """Everything of one simulated run; ``scheduler.run_for(seconds)`` drives it."""

    sim: Simulator
    bus: Bus
    scheduler: Scheduler
    lidars: list[LidarSensor]
    camera: CameraSensor | None
    imu: ImuSensor
    odom: WheelOdometry
    seed: int

    def close(self) -> None:
        self.sim.close()


def make_session(
    scenario: Scenario,
    *,
    robot: RobotDescription | None = None,
    seed: int | None = None,
    options: SimOptions | None = None,
    world: BuiltWorld | None = None,
) -> SimSession:
    """Build a seeded session. Each sensor gets its own child generator of ``seed``
    (default: the scenario's), so adding a component never shifts another's noise."""
    robot = robot or load_robot(scenario.robot)
    options = options or SimOptions()
    seed = scenario.seed if seed is None else seed
    streams = np.random.SeedSequence(seed).spawn(8)
    # the drive's gain errors and lip slips: stream 4
    sim = Simulator(scenario, robot, options, world=world, base_rng=np.random.default_rng(streams[4]))
    bus = Bus()
    sched = Scheduler(bus, sim)
    rngs = [np.random.default_rng(s) for s in streams]
    noise = scenario.noise
    publish_static(sim, bus)
    CmdVelSink(sim, bus)
    gt = GroundTruth(sim, bus, robot.odom_rate_hz)
    odom = WheelOdometry(sim, bus, noise.odom, rngs[0], gain_std=noise.base.wheel_gain_std)
    imu = ImuSensor(sim, bus, noise.imu, rngs[1])
    walkers = Mannequins(sim)
    lidars = [
        LidarSensor(sim, bus, i, noise.lidar, np.random.default_rng(streams[2].spawn(len(robot.lidars))[i]))
        for i in range(len(robot.lidars))
    ]
    sched.add(walkers, period_ns=walkers.period_ns)
    battery = Battery(sim, bus)
    sched.add(battery, period_ns=battery.period_ns)
    sched.add(gt, period_ns=gt.period_ns)
    sched.add(odom, period_ns=odom.period_ns)
    sched.add(imu, period_ns=imu.period_ns)
    for i, lidar in enumerate(lidars):
        # real lidars are not synchronized: spread their phases over one period
        sched.add(
            lidar,
            period_ns=lidar.period_ns,
            offset_ns=lidar.period_ns * (i + 1) // (len(lidars) + 1),
        )
    camera = None
    if options.camera:
        camera = CameraSensor(sim, bus, noise.camera, rngs[3])
        sched.add(camera, period_ns=camera.period_ns)
    return SimSession(sim, bus, sched, lidars, camera, imu, odom, seed)
