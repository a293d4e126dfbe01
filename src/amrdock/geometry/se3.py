"""Rigid transforms of space and quaternion helpers (``(x, y, z, w)`` order)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

Vec3 = NDArray[np.float64]  # (3,)
Quat = NDArray[np.float64]  # (4,) x, y, z, w
Mat3 = NDArray[np.float64]  # (3, 3)


def quat_from_yaw(yaw_rad: float) -> Quat:
    """Quaternion ``(x, y, z, w)`` of a rotation about +z."""
    return np.array([0.0, 0.0, math.sin(yaw_rad / 2.0), math.cos(yaw_rad / 2.0)])


def yaw_from_quat(q: Quat) -> float:
    """Yaw (rotation about +z, radians) of a quaternion ``(x, y, z, w)``."""
    x, y, z, w = (float(v) for v in q)
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def quat_to_matrix(q: Quat) -> Mat3:
    """Rotation matrix of a unit quaternion ``(x, y, z, w)``."""
    x, y, z, w = (float(v) for v in np.asarray(q, dtype=np.float64) / np.linalg.norm(q))
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def quat_from_matrix(m: Mat3) -> Quat:
    """Unit quaternion ``(x, y, z, w)`` with ``w >= 0`` of a rotation matrix (Shepperd's method)."""
    m = np.asarray(m, dtype=np.float64)
    tr = m[0, 0] + m[1, 1] + m[2, 2]
    if tr > 0.0:
        s = 2.0 * math.sqrt(tr + 1.0)
        q = np.array([(m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, s / 4])
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        q = np.array([s / 4, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s, (m[2, 1] - m[1, 2]) / s])
    elif m[1, 1] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        q = np.array([(m[0, 1] + m[1, 0]) / s, s / 4, (m[1, 2] + m[2, 1]) / s, (m[0, 2] - m[2, 0]) / s])
    else:
        s = 2.0 * math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        q = np.array([(m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, s / 4, (m[1, 0] - m[0, 1]) / s])
    q /= np.linalg.norm(q)
    return -q if q[3] < 0 else q


def rpy_to_matrix(roll_rad: float, pitch_rad: float, yaw_rad: float) -> Mat3:
    """URDF ``rpy``: fixed-axis roll about x, then pitch about y, then yaw about z."""
    cr, sr = math.cos(roll_rad), math.sin(roll_rad)
    cp, sp = math.cos(pitch_rad), math.sin(pitch_rad)
    cy, sy = math.cos(yaw_rad), math.sin(yaw_rad)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    out: Mat3 = rz @ ry @ rx
    return out


def matrix_to_rpy(m: Mat3) -> tuple[float, float, float]:
    """Inverse of :func:`rpy_to_matrix` (away from pitch = +-90 deg)."""
    pitch = math.asin(max(-1.0, min(1.0, -float(m[2, 0]))))
    roll = math.atan2(float(m[2, 1]), float(m[2, 2]))
    yaw = math.atan2(float(m[1, 0]), float(m[0, 0]))
    return roll, pitch, yaw


@dataclass(frozen=True)
class SE3:
    """A spatial pose: ``rotation`` (3x3) and ``translation`` (3,) of the child in the parent."""

    rotation: Mat3 = field(default_factory=lambda: np.eye(3))
    translation: Vec3 = field(default_factory=lambda: np.zeros(3))

    def __mul__(self, other: SE3) -> SE3:
        return SE3(self.rotation @ other.rotation, self.rotation @ other.translation + self.translation)

    def inverse(self) -> SE3:
        rt = self.rotation.T
        return SE3(rt, -rt @ self.translation)

    def apply(self, points: NDArray[np.float64]) -> NDArray[np.float64]:
        """Map points ``(N, 3)`` (or one ``(3,)``) from the child into the parent frame."""
        return np.asarray(points, dtype=np.float64) @ self.rotation.T + self.translation

    @property
    def quat(self) -> Quat:
        return quat_from_matrix(self.rotation)

    @staticmethod
    def from_xyz_rpy(xyz: tuple[float, float, float], rpy: tuple[float, float, float]) -> SE3:
        return SE3(rpy_to_matrix(*rpy), np.asarray(xyz, dtype=np.float64))

    @staticmethod
    def from_quat(xyz: Vec3 | tuple[float, float, float], q: Quat) -> SE3:
        return SE3(quat_to_matrix(q), np.asarray(xyz, dtype=np.float64))
