"""Scenario + robot description -> compiled MuJoCo model (via ``MjSpec``).

Frames: the MuJoCo world frame is ``map``. The robot body is
``base_footprint`` (on the floor, at the body centre) driven by two world-frame
slide joints and one hinge, so ``qpos[x, y, yaw]`` is the true planar pose.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import NDArray

from amrdock.config.scenario import Box, ObstacleKind, Scenario
from amrdock.description.robot import OPTICAL_IN_CAMERA_LINK, RobotDescription
from amrdock.errors import SimError
from amrdock.geometry.se2 import SE2
from amrdock.geometry.se3 import SE3, quat_from_matrix
from amrdock.perception.markers import marker_texture

__all__ = [
    "CHARGE_PRELOAD_M",
    "CHARGE_STROKE_M",
    "BuiltWorld",
    "build_spec",
    "build_world",
    "compile_world",
    "mj_quat",
]

GROUP_STATIC = 0
GROUP_ROBOT = 1
GROUP_SENSOR_VIS = 2
GROUP_DYNAMIC = 2
GROUP_NOT_IN_LIDAR_PLANE = 4  # rendered, but skipped by lidar rays (cannot cross the lidar plane)

COLORS: dict[ObstacleKind, list[float]] = {
    ObstacleKind.WALL: [0.75, 0.75, 0.72, 1.0],
    ObstacleKind.RACK: [0.15, 0.3, 0.7, 1.0],
    ObstacleKind.PALLET: [0.65, 0.5, 0.3, 1.0],
    ObstacleKind.BUILDING: [0.6, 0.55, 0.5, 1.0],
    ObstacleKind.CLUTTER: [0.5, 0.5, 0.45, 1.0],
}


def mj_quat(rotation: NDArray[np.float64]) -> list[float]:
    """MuJoCo ``(w, x, y, z)`` quaternion of a rotation matrix."""
    q = quat_from_matrix(rotation)
    return [float(q[3]), float(q[0]), float(q[1]), float(q[2])]


def _yaw_quat(yaw_rad: float) -> list[float]:
    return [math.cos(yaw_rad / 2.0), 0.0, 0.0, math.sin(yaw_rad / 2.0)]


# The dock's charging contacts are spring-loaded plungers facing the robot's plates: at the
# nominal contact pose a plate is pressed CHARGE_PRELOAD_M into its plunger's stroke, and a
# contact is closed while the plate is within the stroke (a plunger box of depth
# CHARGE_STROKE_M): from CHARGE_PRELOAD_M short of the contact pose to CHARGE_PRELOAD_M past
# it (deeper, the charger's over-travel switch opens). Plates and plungers are MuJoCo geoms
# that exert no force (contype 0); closure is their geom distance (amrdock.sim.sensors.Battery).
CHARGE_PRELOAD_M = 0.010
ROBOT_PLATE_THICKNESS_M = 0.004
CHARGE_STROKE_M = 2 * CHARGE_PRELOAD_M - ROBOT_PLATE_THICKNESS_M
CHARGE_PLUNGER_SIZE_M = (CHARGE_STROKE_M, 0.010, 0.012)  # depth (along the dock axis), width, height

# MuJoCo cameras look along -z with +y up; the ROS optical frame looks along +z with +y down.
MJ_CAMERA_IN_OPTICAL = np.diag([1.0, -1.0, -1.0])


@dataclass(frozen=True)
class BuiltWorld:
    """A compiled scene and the indices the simulator needs."""

    model: mujoco.MjModel
    robot_body: int
    qpos_adr: tuple[int, int, int]  # x, y, yaw
    qvel_adr: tuple[int, int, int]
    robot_geoms: frozenset[int]
    lidar_sites: tuple[int, ...]
    camera: int
    mannequin_mocap: tuple[int, ...]
    dock_bodies: tuple[int, ...]
    # per dock, the (robot plate, dock plunger) geom pairs of its charging contacts
    charge_pads: tuple[tuple[tuple[int, int], ...], ...] = ()


def _add_box(parent: mujoco.MjsBody, box: Box, lidar_band: tuple[float, float]) -> None:
    sx, sy, sz = box.size
    in_band = box.z_m <= lidar_band[1] and box.z_m + sz >= lidar_band[0]
    parent.add_geom(
        name=box.name,
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[sx / 2.0, sy / 2.0, sz / 2.0],
        pos=[box.center[0], box.center[1], box.z_m + sz / 2.0],
        quat=_yaw_quat(math.radians(box.yaw_deg)),
        rgba=COLORS[box.kind],
        group=GROUP_STATIC if in_band else GROUP_NOT_IN_LIDAR_PLANE,
    )


def expand_static_boxes(sc: Scenario) -> list[Box]:
    """Every static box of the world: outer walls, scenario boxes, rack uprights and pallets."""
    w = sc.world
    sx, sy = w.size
    t, h = w.wall_thickness_m, w.wall_height_m
    boxes = [
        Box(
            name="wall_south",
            center=(sx / 2, -t / 2),
            size=(sx + 2 * t, t, h),
            kind=ObstacleKind.WALL,
        ),
        Box(
            name="wall_north",
            center=(sx / 2, sy + t / 2),
            size=(sx + 2 * t, t, h),
            kind=ObstacleKind.WALL,
        ),
        Box(name="wall_west", center=(-t / 2, sy / 2), size=(t, sy, h), kind=ObstacleKind.WALL),
        Box(name="wall_east", center=(sx + t / 2, sy / 2), size=(t, sy, h), kind=ObstacleKind.WALL),
    ]
    boxes.extend(w.boxes)
    for row in w.rack_rows:
        x0, y0 = row.start
        up = 0.1
        for i in range(row.bays + 1):
            x = x0 + i * row.bay_m
            for j, y in enumerate((y0 + up / 2, y0 + row.depth_m - up / 2)):
                boxes.append(
                    Box(
                        name=f"{row.name}_up{i}_{j}",
                        center=(x, y),
                        size=(up, up, row.height_m),
                        kind=ObstacleKind.RACK,
                    )
                )
        for level in (1.5, 3.0):
            if level < row.height_m:
                boxes.append(
                    Box(
                        name=f"{row.name}_shelf{level:.0f}",
                        center=(x0 + row.bays * row.bay_m / 2, y0 + row.depth_m / 2),
                        size=(row.bays * row.bay_m, row.depth_m, 0.08),
                        z_m=level,
                        kind=ObstacleKind.RACK,
                    )
                )
        if row.pallets:
            for i in range(row.bays):
                cx = x0 + (i + 0.5) * row.bay_m
                cy = y0 + row.depth_m / 2
                boxes.append(
                    Box(
                        name=f"{row.name}_pal{i}",
                        center=(cx, cy),
                        size=(1.2, 0.8, 0.15),
                        kind=ObstacleKind.PALLET,
                    )
                )
                boxes.append(
                    Box(
                        name=f"{row.name}_load{i}",
                        center=(cx, cy),
                        size=(1.1, 0.75, 1.0),
                        z_m=0.15,
                        kind=ObstacleKind.CLUTTER,
                    )
                )
    return boxes


def _add_robot(spec: mujoco.MjSpec, robot: RobotDescription, camera_mount_error: SE3 | None = None) -> None:
    """The robot body, its sensors and drive; ``camera_mount_error``: the camera's true
    ``camera_link`` in its nominal one (the scenario's ``noise.camera.mount_error``)."""
    base = spec.worldbody.add_body(name="base_footprint")
    base.add_joint(name="base_x", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[1, 0, 0])
    base.add_joint(name="base_y", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[0, 1, 0])
    base.add_joint(name="base_yaw", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 0, 1])
    body_h = robot.height_m - robot.ground_clearance_m
    base.add_geom(
        name="robot_body",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[robot.length_m / 2, robot.width_m / 2, body_h / 2],
        pos=[0, 0, robot.ground_clearance_m + body_h / 2],
        rgba=[0.95, 0.6, 0.1, 1.0],
        mass=robot.mass_kg,
        group=GROUP_ROBOT,
    )
    for lidar in robot.lidars:
        x, y, z = lidar.xyz
        base.add_site(name=lidar.name, pos=[x, y, z], quat=_yaw_quat(math.radians(lidar.yaw_deg)))
        base.add_geom(
            name=f"{lidar.name}_vis",
            type=mujoco.mjtGeom.mjGEOM_CYLINDER,
            size=[0.05, 0.04, 0],
            pos=[x, y, robot.height_m + 0.04],
            rgba=[0.1, 0.1, 0.1, 1],
            contype=0,
            conaffinity=0,
            mass=0.0,
            group=GROUP_SENSOR_VIS,
        )
    pads = robot.charging_pads
    for side, y in (("left", pads.y_m), ("right", -pads.y_m)):
        base.add_geom(
            name=f"charge_plate_{side}",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[ROBOT_PLATE_THICKNESS_M / 2, pads.width_m / 2, pads.height_m / 2],
            pos=[robot.length_m / 2 + ROBOT_PLATE_THICKNESS_M / 2, y, pads.z_m],
            rgba=[0.8, 0.6, 0.2, 1.0],
            contype=0,
            conaffinity=0,
            mass=0.0,
            group=GROUP_ROBOT,
        )
    cam = robot.camera
    optical = cam.optical_in_base
    if camera_mount_error is not None:  # rendered from the true mount; the stack keeps the nominal one
        optical = cam.link_in_base * camera_mount_error * OPTICAL_IN_CAMERA_LINK
    mj_rot = optical.rotation @ MJ_CAMERA_IN_OPTICAL
    base.add_camera(
        name=cam.name, pos=[float(v) for v in optical.translation], quat=mj_quat(mj_rot), fovy=cam.fovy_deg
    )
    base.add_site(name="imu_link", pos=list(robot.imu.xyz))
    for i, name in enumerate(("base_x", "base_y", "base_yaw")):
        act = spec.add_actuator(name=f"drive_{i}", target=name)
        act.trntype = mujoco.mjtTrn.mjTRN_JOINT
        # Stiff velocity servo; lag and acceleration limits are shaped by the drive model.
        kv = 40.0 * (robot.mass_kg if i < 2 else robot.mass_kg * 0.1)
        act.set_to_velocity(kv=kv)
        act.forcelimited = True
        lim = 4.0 * robot.mass_kg if i < 2 else 2.0 * robot.mass_kg * 0.1
        act.forcerange = [-lim, lim]


def _add_charger(body: mujoco.MjsBody, sc: Scenario, index: int, robot: RobotDescription) -> None:
    """The dock's charging contacts: two plungers (``dock_<id>_charge_{left,right}``) facing the
    robot's plates at the contact pose, preloaded by ``CHARGE_PRELOAD_M``, on a low housing."""
    dock = sc.docks[index]
    contact = sc.dock_types[dock.type].contact  # base_footprint at the contact pose, dock frame
    pads = robot.charging_pads
    depth, width, height = CHARGE_PLUNGER_SIZE_M
    face_x = robot.length_m / 2 + ROBOT_PLATE_THICKNESS_M  # the plates' face, base_footprint x
    for side, y in (("left", pads.y_m), ("right", -pads.y_m)):
        centre = contact * SE2(face_x - CHARGE_PRELOAD_M + depth / 2, y, 0.0)
        body.add_geom(
            name=f"dock_{dock.id}_charge_{side}",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[depth / 2, width / 2, height / 2],
            pos=[centre.x, centre.y, pads.z_m],
            quat=_yaw_quat(centre.yaw),
            rgba=[0.8, 0.6, 0.2, 1.0],
            contype=0,
            conaffinity=0,
            group=GROUP_NOT_IN_LIDAR_PLANE,
        )
    # the housing the plungers slide in: from the backboard to behind the plungers
    back = contact * SE2(face_x - CHARGE_PRELOAD_M + depth, 0.0, 0.0)
    length = abs(back.x)
    if length > 0.0:
        body.add_geom(
            name=f"dock_{dock.id}_charger",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[length / 2, pads.y_m + 0.03, 0.03],
            pos=[back.x / 2, back.y, pads.z_m],
            quat=_yaw_quat(contact.yaw),
            rgba=[0.35, 0.35, 0.38, 1.0],
            contype=0,
            conaffinity=0,
            group=GROUP_NOT_IN_LIDAR_PLANE,
        )


def _add_dock(spec: mujoco.MjSpec, sc: Scenario, index: int) -> mujoco.MjsBody:
    dock = sc.docks[index]
    dtype = sc.dock_types[dock.type]
    x, y, yaw_deg = dock.pose
    body = spec.worldbody.add_body(
        name=f"dock_{dock.id}", pos=[x, y, 0], quat=_yaw_quat(math.radians(yaw_deg))
    )
    body.add_geom(
        name=f"dock_{dock.id}_backboard",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[0.025, dtype.width_m / 2, dtype.backboard_height_m / 2],
        pos=[-0.025, 0, dtype.backboard_height_m / 2],
        rgba=[0.85, 0.85, 0.85, 1],
        group=GROUP_STATIC,
    )
    if dtype.lip_length_m > 0 and dtype.lip_height_m > 0:
        body.add_geom(
            name=f"dock_{dock.id}_lip",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[dtype.lip_length_m / 2, dtype.width_m / 2, dtype.lip_height_m / 2],
            pos=[dtype.lip_length_m / 2, 0, dtype.lip_height_m / 2],
            rgba=[0.3, 0.3, 0.3, 1],
            group=GROUP_NOT_IN_LIDAR_PLANE,
        )
    for k, mk in enumerate(dtype.markers):
        img, side = marker_texture(mk.dictionary, mk.id, size_m=mk.size_m, quiet_zone_m=mk.quiet_zone_m)
        name = f"dock_{dock.id}_marker{k}"
        tex = spec.add_texture(
            name=f"{name}_tex",
            type=mujoco.mjtTexture.mjTEXTURE_2D,
            width=img.shape[1],
            height=img.shape[0],
            nchannel=3,
        )
        tex.data = img.tobytes()
        mat = spec.add_material(name=f"{name}_mat")
        mat.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = f"{name}_tex"
        mat.texrepeat = [1, 1]
        mat.texuniform = False
        mat.specular = 0.0
        mat.shininess = 0.0
        mat.reflectance = 0.0
        pose: SE3 = mk.in_dock
        # a plane's normal is its local +z, the marker frame's z out of the face
        body.add_geom(
            name=name,
            type=mujoco.mjtGeom.mjGEOM_PLANE,
            size=[side / 2, side / 2, side / 4],
            pos=[float(v) for v in pose.translation],
            quat=mj_quat(pose.rotation),
            material=f"{name}_mat",
            contype=0,
            conaffinity=0,
            group=GROUP_NOT_IN_LIDAR_PLANE,
        )
        # a thin plate behind every marker holds it (angled wings would float otherwise);
        # inset so that its edges never show beside the marker's quiet zone
        plate = pose * SE3(np.eye(3), np.array([0.0, 0.0, -0.006]))
        inset = min(0.01, mk.quiet_zone_m / 2)
        body.add_geom(
            name=f"{name}_plate",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[side / 2 - inset, side / 2 - inset, 0.005],
            pos=[float(v) for v in plate.translation],
            quat=mj_quat(plate.rotation),
            rgba=[0.9, 0.9, 0.9, 1],
            contype=0,
            conaffinity=0,
            group=GROUP_NOT_IN_LIDAR_PLANE,
        )
    return body


def build_world(sc: Scenario, robot: RobotDescription, *, shadows: bool | None = None) -> BuiltWorld:
    """Compile the MuJoCo model of scenario ``sc`` with ``robot`` in it."""
    return compile_world(build_spec(sc, robot, shadows=shadows), sc, robot)


def build_spec(sc: Scenario, robot: RobotDescription, *, shadows: bool | None = None) -> mujoco.MjSpec:
    """The uncompiled ``MjSpec`` of a scenario (tests and tools may add to it)."""
    spec = mujoco.MjSpec()
    spec.modelname = sc.id
    spec.option.timestep = 0.002
    spec.option.gravity = [0, 0, -9.81]
    use_shadows = sc.noise.camera.shadows if shadows is None else shadows
    spec.visual.quality.offsamples = 0
    spec.visual.quality.shadowsize = 1024 if use_shadows else 0
    spec.visual.headlight.ambient = [0.35, 0.35, 0.35]
    spec.visual.headlight.diffuse = [0.3, 0.3, 0.3]
    spec.visual.map.znear = 0.01
    spec.visual.global_.offwidth = max(640, robot.camera.width)
    spec.visual.global_.offheight = max(480, robot.camera.height)
    spec.stat.extent = float(max(sc.world.size))
    sx, sy = sc.world.size
    spec.worldbody.add_light(
        name="sun",
        pos=[sx / 2, sy / 2, 12.0],
        dir=[0.2, 0.3, -1.0],
        castshadow=use_shadows,
        diffuse=[0.6, 0.6, 0.6],
    )
    spec.worldbody.add_geom(
        name="floor",
        type=mujoco.mjtGeom.mjGEOM_PLANE,
        # size[2] is the spacing of the plane's render grid: a fine grid halves the frame rate
        size=[sx / 2 + 1, sy / 2 + 1, 5.0],
        pos=[sx / 2, sy / 2, 0],
        rgba=[0.55, 0.55, 0.55, 1],
        contype=0,
        conaffinity=0,
        group=GROUP_NOT_IN_LIDAR_PLANE,
    )
    heights = [lidar.xyz[2] for lidar in robot.lidars]
    band = (min(heights) - 0.05, max(heights) + 0.05)
    for box in expand_static_boxes(sc):
        _add_box(spec.worldbody, box, band)
    for mq in sc.world.mannequins:
        body = spec.worldbody.add_body(
            name=f"mannequin_{mq.name}", mocap=True, pos=[mq.center[0], mq.center[1], 0]
        )
        body.add_geom(
            name=f"mannequin_{mq.name}_geom",
            type=mujoco.mjtGeom.mjGEOM_CYLINDER,
            size=[mq.radius_m, mq.height_m / 2, 0],
            pos=[0, 0, mq.height_m / 2],
            rgba=[0.2, 0.6, 0.3, 1],
            group=GROUP_DYNAMIC,
        )
    _add_robot(spec, robot, sc.noise.camera.mount_error.true_in_nominal)
    for i in range(len(sc.docks)):
        _add_charger(_add_dock(spec, sc, i), sc, i, robot)
    return spec


def _geom_id(model: mujoco.MjModel, name: str) -> int:
    return int(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name))


def compile_world(spec: mujoco.MjSpec, sc: Scenario, robot: RobotDescription) -> BuiltWorld:
    """Compile a spec from :func:`build_spec` and look up the indices the simulator needs."""
    try:
        model = spec.compile()
    except ValueError as exc:  # MjSpec reports compile errors as ValueError
        raise SimError(f"scenario {sc.id}: MuJoCo compile failed: {exc}") from exc
    robot_body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "base_footprint")
    jid = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n) for n in ("base_x", "base_y", "base_yaw")]
    qpos_adr = tuple(int(model.jnt_qposadr[j]) for j in jid)
    qvel_adr = tuple(int(model.jnt_dofadr[j]) for j in jid)
    robot_geoms = frozenset(int(g) for g in np.flatnonzero(model.geom_bodyid == robot_body))
    lidar_sites = tuple(
        mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, lidar.name) for lidar in robot.lidars
    )
    camera = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, robot.camera.name)
    mocap = tuple(
        int(model.body_mocapid[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"mannequin_{m.name}")])
        for m in sc.world.mannequins
    )
    docks = tuple(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"dock_{d.id}") for d in sc.docks)
    charge = tuple(
        tuple(
            (_geom_id(model, f"charge_plate_{s}"), _geom_id(model, f"dock_{d.id}_charge_{s}"))
            for s in ("left", "right")
        )
        for d in sc.docks
    )
    return BuiltWorld(
        model=model,
        robot_body=robot_body,
        qpos_adr=(qpos_adr[0], qpos_adr[1], qpos_adr[2]),
        qvel_adr=(qvel_adr[0], qvel_adr[1], qvel_adr[2]),
        robot_geoms=robot_geoms,
        lidar_sites=lidar_sites,
        camera=camera,
        mannequin_mocap=mocap,
        dock_bodies=docks,
        charge_pads=charge,
    )
