"""The MuJoCo plant: physics, drive, contacts, ray casting and rendering.

The simulator owns ``MjModel``/``MjData`` and answers ground-truth queries;
:mod:`amrdock.sim.sensors` turns those into noisy, typed sensor messages.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import mujoco
import numpy as np
from numpy.typing import NDArray

from amrdock.config.scenario import Scenario
from amrdock.description.robot import RobotDescription
from amrdock.geometry.se2 import SE2, wrap_angle
from amrdock.geometry.se3 import SE3
from amrdock.sim.plant import DriveModel, LipEdge, se2_log
from amrdock.sim.world import (
    GROUP_NOT_IN_LIDAR_PLANE,
    MJ_CAMERA_IN_OPTICAL,
    BuiltWorld,
    build_world,
)

__all__ = ["SimOptions", "SimTiming", "Simulator"]

DRIVE_PERIOD_STEPS = 5  # drive model and servo targets updated every 10 ms of physics
LIDAR_GEOMGROUP = np.array([1, 0, 1, 0, 0, 0], dtype=np.uint8)  # static + dynamic, not robot


@dataclass(slots=True)
class SimTiming:
    """Wall-clock accounting of the simulator's own work (for ``amrdock bench sim``)."""

    physics_s: float = 0.0
    physics_steps: int = 0
    ray_s: float = 0.0
    rays: int = 0
    render_s: list[float] = field(default_factory=list)


@dataclass(frozen=True, slots=True, kw_only=True)
class SimOptions:
    """Simulator switches that are not part of the scenario."""

    camera: bool = True
    start: str | None = None  # a start name of the scenario; default: the first one
    start_pose: SE2 | None = None  # overrides ``start``: base_footprint in map
    shadows: bool | None = None  # default: the scenario's camera noise setting
    cmd_timeout_s: float = 0.5


def _lip_edges(sc: Scenario) -> list[LipEdge]:
    """The outer edges of the docks' lips (where wheels slip), from the dock types."""
    out: list[LipEdge] = []
    for dock in sc.docks:
        dt = sc.dock_types[dock.type]
        if dt.lip_length_m > 0.0 and dt.lip_height_m > 0.0:
            out.append(LipEdge(dock.pose_se2, dt.lip_length_m, dt.width_m / 2.0, sc.noise.base.lip_zone_m))
    return out


class Simulator:
    """One MuJoCo scene with the robot in it, advanced in integer-nanosecond sim time."""

    def __init__(
        self,
        scenario: Scenario,
        robot: RobotDescription,
        options: SimOptions | None = None,
        *,
        world: BuiltWorld | None = None,
        base_rng: np.random.Generator | None = None,
    ) -> None:
        self.scenario = scenario
        self.robot = robot
        self.options = options or SimOptions()
        self.world: BuiltWorld = world or build_world(scenario, robot, shadows=self.options.shadows)
        self.model = self.world.model
        self.data = mujoco.MjData(self.model)
        self.dt_ns: int = round(float(self.model.opt.timestep) * 1e9)
        self.step_count = 0
        # the drive as the scenario's noise.base has it; its gains and slips from base_rng
        # (default: a stream of the scenario's seed)
        rng = (
            base_rng
            if base_rng is not None
            else np.random.default_rng(np.random.SeedSequence(scenario.seed, spawn_key=(10,)))
        )
        self.drive = DriveModel(robot.limits, scenario.noise.base, robot.wheels, rng)
        self._lips = _lip_edges(scenario)
        self._wheel_xy = robot.wheels.positions()
        self._encoders_m = np.zeros(4)  # wheel rotations since the start (m of rim, nominal radius)
        self._drive_pose: SE2 | None = None
        self.collisions = 0
        self._contact_pairs: set[tuple[int, int]] = set()
        self._last_cmd_ns: int | None = None
        self._robot_geoms = np.array(sorted(self.world.robot_geoms), dtype=np.int64)
        if self.options.start_pose is not None:
            self.set_pose(self.options.start_pose)
        else:
            self.set_pose(scenario.start_pose(self.options.start or next(iter(scenario.starts))))
        self._renderer: mujoco.Renderer | None = None
        self._scene_option = mujoco.MjvOption()
        self._scene_option.geomgroup[1] = 0  # the onboard camera does not see the robot itself
        self._scene_option.geomgroup[GROUP_NOT_IN_LIDAR_PLANE] = 1
        self.timing = SimTiming()

    # ------------------------------------------------------------------ time
    @property
    def now_ns(self) -> int:
        return self.step_count * self.dt_ns

    def advance_to(self, t_ns: int) -> None:
        """Step physics until sim time reaches ``t_ns`` (rounded down to the physics step)."""
        n = (t_ns - self.now_ns) // self.dt_ns
        m, d = self.model, self.data
        qa = self.world.qpos_adr
        dt_s = self.model.opt.timestep
        while n > 0:
            k = DRIVE_PERIOD_STEPS - (self.step_count % DRIVE_PERIOD_STEPS)
            k = min(k, n)
            if self.step_count % DRIVE_PERIOD_STEPS == 0:
                if (
                    self._last_cmd_ns is not None
                    and self.now_ns - self._last_cmd_ns > self.options.cmd_timeout_s * 1e9
                ):
                    self.drive.command(np.zeros(3), self.now_ns)
                    self._last_cmd_ns = None
                self._integrate_encoders()
                v = self.drive.update(DRIVE_PERIOD_STEPS * dt_s, self.now_ns, self._wheels_on_lip())
                yaw = d.qpos[qa[2]]
                c, s = math.cos(yaw), math.sin(yaw)
                d.ctrl[0] = c * v[0] - s * v[1]
                d.ctrl[1] = s * v[0] + c * v[1]
                d.ctrl[2] = v[2]
            t0 = time.perf_counter()
            mujoco.mj_step(m, d, nstep=int(k))
            self.timing.physics_s += time.perf_counter() - t0
            self.timing.physics_steps += int(k)
            self.step_count += int(k)
            n -= k
            if d.ncon:
                self._count_contacts()
            elif self._contact_pairs:
                self._contact_pairs.clear()

    def _integrate_encoders(self) -> None:
        """Add the wheels' rotations since the last drive update (the true motion, as
        :meth:`DriveModel.encoder_increment` turns it into rotations)."""
        pose = self.true_pose()
        if self._drive_pose is not None:
            self._encoders_m += self.drive.encoder_increment(se2_log(self._drive_pose.inverse() * pose))
        self._drive_pose = pose

    def wheel_encoders(self) -> NDArray[np.float64]:
        """The wheels' rotations since the start ``(4,)`` (m of rim at the nominal radius; fl, fr,
        rl, rr), up to now: what the robot's encoders count."""
        self._integrate_encoders()
        return self._encoders_m.copy()

    def _wheels_on_lip(self) -> NDArray[np.bool_] | None:
        if not self._lips:
            return None
        pts = self.true_pose().apply(self._wheel_xy)
        on = np.zeros(4, dtype=bool)
        for lip in self._lips:
            on |= lip.contains(pts)
        return on

    def _count_contacts(self) -> None:
        geoms = self.data.contact.geom[: self.data.ncon]
        mine = np.isin(geoms, self._robot_geoms)
        hit = mine[:, 0] ^ mine[:, 1]
        pairs = {(int(a), int(b)) for a, b in geoms[hit]}
        self.collisions += len(pairs - self._contact_pairs)
        self._contact_pairs = pairs

    # --------------------------------------------------------------- control
    def set_cmd_vel(self, vx_mps: float, vy_mps: float, wz_rps: float) -> None:
        """Command a body twist; it times out after ``cmd_timeout_s`` without a new one."""
        self.drive.command(np.array([vx_mps, vy_mps, wz_rps]), self.now_ns)
        self._last_cmd_ns = self.now_ns

    def set_pose(self, pose: SE2) -> None:
        """Teleport the robot (map frame) and stop it."""
        qa = self.world.qpos_adr
        self.data.qpos[qa[0]] = pose.x
        self.data.qpos[qa[1]] = pose.y
        self.data.qpos[qa[2]] = pose.yaw
        self.data.qvel[:] = 0.0
        self.drive.reset()
        self._drive_pose = None  # a teleport turns no wheel
        mujoco.mj_forward(self.model, self.data)

    # ---------------------------------------------------------- ground truth
    def true_pose(self) -> SE2:
        """``base_footprint`` in ``map``."""
        q, qa = self.data.qpos, self.world.qpos_adr
        return SE2(float(q[qa[0]]), float(q[qa[1]]), wrap_angle(float(q[qa[2]])))

    def true_twist(self) -> NDArray[np.float64]:
        """Body twist ``(vx_mps, vy_mps, wz_rps)`` in ``base_footprint``."""
        v, va = self.data.qvel, self.world.qvel_adr
        yaw = self.data.qpos[self.world.qpos_adr[2]]
        c, s = math.cos(yaw), math.sin(yaw)
        vxw, vyw = v[va[0]], v[va[1]]
        return np.array([c * vxw + s * vyw, -s * vxw + c * vyw, v[va[2]]])

    def true_accel(self) -> NDArray[np.float64]:
        """Linear acceleration of the base origin in ``base_footprint`` ``(ax, ay)`` (m/s^2)."""
        a, va = self.data.qacc, self.world.qvel_adr
        yaw = self.data.qpos[self.world.qpos_adr[2]]
        c, s = math.cos(yaw), math.sin(yaw)
        axw, ayw = a[va[0]], a[va[1]]
        return np.array([c * axw + s * ayw, -s * axw + c * ayw])

    def camera_optical_in_map(self) -> SE3:
        """Ground truth ``camera_optical`` in ``map`` (from MuJoCo's own camera frame)."""
        cid = self.world.camera
        rot = self.data.cam_xmat[cid].reshape(3, 3) @ MJ_CAMERA_IN_OPTICAL
        return SE3(rot, self.data.cam_xpos[cid].copy())

    # --------------------------------------------------------------- sensors
    def cast_rays(
        self, origin: NDArray[np.float64], dirs: NDArray[np.float64], cutoff_m: float
    ) -> NDArray[np.float64]:
        """Distances (m) along unit world-frame ``dirs`` ``(N, 3)`` from ``origin`` ``(3,)``.

        The robot's own body is excluded; no hit within ``cutoff_m`` gives ``inf``.
        """
        t0 = time.perf_counter()
        n = dirs.shape[0]
        dist = np.empty(n, dtype=np.float64)
        geomid = np.empty(n, dtype=np.int32)
        mujoco.mj_multiRay(
            self.model,
            self.data,
            np.ascontiguousarray(origin, dtype=np.float64),
            np.ascontiguousarray(dirs, dtype=np.float64).reshape(-1),
            LIDAR_GEOMGROUP,
            1,
            self.world.robot_body,
            geomid,
            dist,
            None,
            n,
            cutoff_m,
        )
        dist[geomid < 0] = np.inf
        self.timing.ray_s += time.perf_counter() - t0
        self.timing.rays += n
        return dist

    def site_pose(self, site_id: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """World position ``(3,)`` and rotation ``(3, 3)`` of a site."""
        return self.data.site_xpos[site_id].copy(), self.data.site_xmat[site_id].reshape(3, 3).copy()

    def render_camera(
        self, *, height: int | None = None, width: int | None = None, fovy_deg: float | None = None
    ) -> NDArray[np.uint8]:
        """Render the onboard camera: ``(H, W, 3)`` uint8 RGB, row 0 at the top.

        By default at the description's size and field of view; ``height``, ``width``
        and ``fovy_deg`` render the same camera (same pose, square pixels, principal
        point at the image centre) larger or wider, e.g. as the pinhole source of a
        distorted image (``amrdock.sim.camera_model``).
        """
        cam = self.robot.camera
        h, w = height or cam.height, width or cam.width
        if self._renderer is None or (self._renderer.height, self._renderer.width) != (h, w):
            if self._renderer is not None:
                self._renderer.close()
            vis = self.model.vis.global_
            vis.offwidth, vis.offheight = max(int(vis.offwidth), w), max(int(vis.offheight), h)
            self._renderer = mujoco.Renderer(self.model, h, w)
            # passes this world never needs (no reflective materials, no skybox): ~10 % of a frame
            for flag in (
                mujoco.mjtRndFlag.mjRND_REFLECTION,
                mujoco.mjtRndFlag.mjRND_SKYBOX,
                mujoco.mjtRndFlag.mjRND_HAZE,
                mujoco.mjtRndFlag.mjRND_FOG,
            ):
                self._renderer.scene.flags[flag] = 0
        t0 = time.perf_counter()
        cid = self.world.camera
        fovy0 = float(self.model.cam_fovy[cid])
        if fovy_deg is not None:
            self.model.cam_fovy[cid] = fovy_deg
        try:
            self._renderer.update_scene(self.data, camera=cid, scene_option=self._scene_option)
        finally:
            self.model.cam_fovy[cid] = fovy0
        img: NDArray[np.uint8] = self._renderer.render()
        self.timing.render_s.append(time.perf_counter() - t0)
        return img

    def mannequin_positions(self) -> NDArray[np.float64]:
        """Ground truth: the mannequins' centres ``(M, 2)`` in ``map``, scenario order."""
        ids = list(self.world.mannequin_mocap)
        return np.asarray(self.data.mocap_pos[ids, :2], dtype=np.float64).reshape(-1, 2)

    def set_mocap(self, index: int, x: float, y: float) -> None:
        mid = self.world.mannequin_mocap[index]
        self.data.mocap_pos[mid, 0] = x
        self.data.mocap_pos[mid, 1] = y

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
