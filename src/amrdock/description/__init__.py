"""The robot description: one source for the URDF (ROS tools) and the MuJoCo model.

:class:`RobotDescription` is loaded from a robot YAML (built-in ``amr-v1``);
:func:`to_urdf` writes the URDF and :mod:`amrdock.sim` builds the MuJoCo body
from the same object, so the two cannot drift apart.
"""

from __future__ import annotations

from amrdock.description.robot import (
    CameraSpec,
    ChargingPads,
    ImuSpec,
    LidarSpec,
    Limits,
    MecanumWheels,
    RobotDescription,
    load_robot,
)
from amrdock.description.urdf import to_urdf

__all__ = [
    "CameraSpec",
    "ChargingPads",
    "ImuSpec",
    "LidarSpec",
    "Limits",
    "MecanumWheels",
    "RobotDescription",
    "load_robot",
    "to_urdf",
]
