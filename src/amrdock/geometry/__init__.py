"""Planar and spatial transforms (numpy only).

Conventions: REP 103 (x forward, y left, z up), radians, metres. Quaternions
are ``(x, y, z, w)`` as in ROS ``geometry_msgs/Quaternion``.
"""

from __future__ import annotations

from amrdock.geometry.se2 import SE2, wrap_angle
from amrdock.geometry.se3 import (
    SE3,
    quat_from_matrix,
    quat_from_yaw,
    quat_to_matrix,
    yaw_from_quat,
)

__all__ = [
    "SE2",
    "SE3",
    "quat_from_matrix",
    "quat_from_yaw",
    "quat_to_matrix",
    "wrap_angle",
    "yaw_from_quat",
]
