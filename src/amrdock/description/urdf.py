"""URDF of a :class:`RobotDescription` (the same object the simulator builds from)."""

from __future__ import annotations

import math
from xml.etree import ElementTree as ET

from amrdock.description.robot import RobotDescription
from amrdock.geometry.se3 import SE3, matrix_to_rpy

__all__ = ["static_transforms", "to_urdf"]


def _fmt(values: tuple[float, ...] | list[float]) -> str:
    return " ".join(f"{v + 0.0:.10g}" for v in values)  # + 0.0: no "-0"


def _body_height_m(robot: RobotDescription) -> float:
    return robot.height_m - robot.ground_clearance_m


def static_transforms(robot: RobotDescription) -> list[tuple[str, str, SE3]]:
    """``(parent, child, child_in_parent)`` for every fixed frame of the robot (REP 105 names):
    ``base_link`` (the body's centre) and the sensor mounts, all under ``base_footprint``."""
    body_z = robot.ground_clearance_m + _body_height_m(robot) / 2
    out: list[tuple[str, str, SE3]] = [
        ("base_footprint", "base_link", SE3.from_xyz_rpy((0.0, 0.0, body_z), (0.0, 0.0, 0.0)))
    ]
    for lidar in robot.lidars:
        out.append(("base_footprint", lidar.name, lidar.mount))
    cam = robot.camera
    out.append(("base_footprint", "camera_link", cam.link_in_base))
    out.append(("camera_link", "camera_optical", cam.link_in_base.inverse() * cam.optical_in_base))
    out.append(("base_footprint", "imu_link", SE3.from_xyz_rpy(robot.imu.xyz, (0.0, 0.0, 0.0))))
    return out


def _box_link(
    parent: ET.Element, name: str, size: tuple[float, float, float], z: float, mass: float | None
) -> None:
    link = ET.SubElement(parent, "link", name=name)
    for tag in ("visual", "collision"):
        el = ET.SubElement(link, tag)
        ET.SubElement(el, "origin", xyz=_fmt([0.0, 0.0, z]), rpy="0 0 0")
        geo = ET.SubElement(el, "geometry")
        ET.SubElement(geo, "box", size=_fmt(list(size)))
    if mass is not None:
        sx, sy, sz = size
        inertial = ET.SubElement(link, "inertial")
        ET.SubElement(inertial, "origin", xyz=_fmt([0.0, 0.0, z]), rpy="0 0 0")
        ET.SubElement(inertial, "mass", value=f"{mass:.6g}")
        ET.SubElement(
            inertial,
            "inertia",
            ixx=f"{mass * (sy * sy + sz * sz) / 12:.6g}",
            iyy=f"{mass * (sx * sx + sz * sz) / 12:.6g}",
            izz=f"{mass * (sx * sx + sy * sy) / 12:.6g}",
            ixy="0",
            ixz="0",
            iyz="0",
        )


def to_urdf(robot: RobotDescription) -> str:
    """URDF XML text: ``base_footprint`` with the body and every sensor frame as fixed joints."""
    root = ET.Element("robot", name=robot.name)
    ET.SubElement(root, "link", name="base_footprint")
    body_h = _body_height_m(robot)
    _box_link(
        root,
        "base_link",
        (robot.length_m, robot.width_m, body_h),
        z=0.0,
        mass=robot.mass_kg,
    )
    for parent, child, pose in static_transforms(robot):
        if child != "base_link":  # the body link above has its box
            ET.SubElement(root, "link", name=child)
        joint = ET.SubElement(root, "joint", name=f"{child}_joint", type="fixed")
        ET.SubElement(joint, "parent", link=parent)
        ET.SubElement(joint, "child", link=child)
        ET.SubElement(
            joint,
            "origin",
            xyz=_fmt([float(v) for v in pose.translation]),
            rpy=_fmt(list(matrix_to_rpy(pose.rotation))),
        )
    # sensor parameters for ROS tools that read them (gazebo-style <sensor> is not standard URDF)
    for lidar in robot.lidars:
        root.append(
            ET.Comment(
                f" {lidar.name}: {lidar.beams} beams {lidar.angle_min_deg:g}..{lidar.angle_max_deg:g} deg,"
                f" {lidar.range_min_m:g}..{lidar.range_max_m:g} m, {lidar.rate_hz:g} Hz "
            )
        )
    cam = robot.camera
    root.append(
        ET.Comment(
            f" {cam.name}: {cam.width}x{cam.height}, vertical fov {cam.fovy_deg:g} deg"
            f" (hfov {math.degrees(2 * math.atan(cam.width / 2 / cam.fy_px)):.1f}), {cam.rate_hz:g} Hz "
        )
    )
    ET.indent(root)
    return '<?xml version="1.0"?>\n' + ET.tostring(root, encoding="unicode") + "\n"
