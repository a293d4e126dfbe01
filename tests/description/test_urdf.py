"""The URDF and the MuJoCo model come from one description and agree."""

from __future__ import annotations

import math
from pathlib import Path
from xml.etree import ElementTree as ET

import mujoco
import numpy as np

from amrdock.config.scenario import Scenario
from amrdock.description import to_urdf
from amrdock.geometry.se3 import SE3, rpy_to_matrix
from amrdock.sim.world import MJ_CAMERA_IN_OPTICAL, build_world

SHIPPED = Path(__file__).resolve().parents[2] / "src/amrdock/data/robots/amr-v1.urdf"


def _joints(text: str) -> dict[str, tuple[str, SE3]]:
    root = ET.fromstring(text)
    out = {}
    for j in root.iter("joint"):
        child = j.find("child").get("link")  # type: ignore[union-attr]
        parent = j.find("parent").get("link")  # type: ignore[union-attr]
        o = j.find("origin")
        xyz = tuple(float(v) for v in o.get("xyz").split())  # type: ignore[union-attr]
        rpy = tuple(float(v) for v in o.get("rpy").split())  # type: ignore[union-attr]
        out[child] = (parent, SE3(rpy_to_matrix(*rpy), np.array(xyz)))
    return out


def test_urdf_frames_match_the_mujoco_model(robot, room: Scenario) -> None:
    joints = _joints(to_urdf(robot))
    assert {
        "base_link",
        "lidar_fl",
        "lidar_fr",
        "lidar_rear",
        "camera_link",
        "camera_optical",
        "imu_link",
    } <= set(joints)
    m = build_world(room, robot).model
    for lidar in robot.lidars:
        parent, pose = joints[lidar.name]
        assert parent == "base_footprint"
        sid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, lidar.name)
        assert np.allclose(m.site_pos[sid], pose.translation, atol=1e-6)
        q = m.site_quat[sid]  # w x y z
        yaw = 2 * math.atan2(q[3], q[0])
        assert math.isclose(math.cos(yaw - math.radians(lidar.yaw_deg)), 1.0, abs_tol=1e-9)
    # camera_optical = camera_link * link->optical; MuJoCo camera = optical * diag(1, -1, -1)
    _, link = joints["camera_link"]
    _, optical = joints["camera_optical"]
    opt_in_base = link * optical
    cid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_CAMERA, robot.camera.name)
    q = m.cam_quat[cid]
    mj_rot = np.zeros(9)
    mujoco.mju_quat2Mat(mj_rot, q)
    assert np.allclose(mj_rot.reshape(3, 3), opt_in_base.rotation @ MJ_CAMERA_IN_OPTICAL, atol=1e-5)
    assert np.allclose(m.cam_pos[cid], opt_in_base.translation, atol=1e-6)
    # optical frame: z forward (= base x), x right (= -base y), y down (= -base z)
    assert np.allclose(opt_in_base.rotation[:, 2], [1, 0, 0], atol=1e-9)
    assert np.allclose(opt_in_base.rotation[:, 0], [0, -1, 0], atol=1e-9)


def test_shipped_urdf_is_current(robot) -> None:
    assert SHIPPED.read_text(encoding="utf-8") == to_urdf(robot), (
        "run: amrdock urdf src/amrdock/data/robots/amr-v1.urdf"
    )
