"""Pinhole camera model (plumb_bob distortion) in the OpenCV pixel-centre convention."""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np
from numpy.typing import NDArray

from amrdock.messages import CameraInfo
from amrdock.perception.errors import PerceptionError

__all__ = ["PinholeCamera"]

F64 = NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class PinholeCamera:
    """Intrinsics ``k`` ``(3, 3)`` and plumb_bob distortion ``d`` ``(5,)`` (k1, k2, p1, p2, k3).

    Points are in the camera optical frame (z forward, x right, y down, m);
    pixels in the OpenCV convention (centre of the top-left pixel at ``(0, 0)``).
    """

    k: F64
    d: F64 = field(default_factory=lambda: np.zeros(5))
    width: int = 640
    height: int = 480

    def __post_init__(self) -> None:
        k = np.asarray(self.k, dtype=np.float64)
        if k.shape != (3, 3) or not np.isfinite(k).all() or k[0, 0] <= 0 or k[1, 1] <= 0:
            raise PerceptionError(f"camera matrix must be a finite 3x3 with fx, fy > 0, got {k!r}")
        d = np.zeros(5)
        raw = np.asarray(self.d, dtype=np.float64).reshape(-1)
        d[: min(5, raw.size)] = raw[:5]
        object.__setattr__(self, "k", k)
        object.__setattr__(self, "d", d)

    @staticmethod
    def from_camera_info(info: CameraInfo) -> PinholeCamera:
        return PinholeCamera(
            np.asarray(info.k, dtype=np.float64).reshape(3, 3), info.d, info.width, info.height
        )

    @property
    def distorted(self) -> bool:
        return bool(np.any(self.d != 0.0))

    def project(self, points_cam: F64) -> F64:
        """Pixels ``(N, 2)`` of points ``(N, 3)`` in the optical frame (with distortion)."""
        p = np.asarray(points_cam, dtype=np.float64).reshape(-1, 3)
        x = p[:, 0] / p[:, 2]
        y = p[:, 1] / p[:, 2]
        if self.distorted:
            k1, k2, p1, p2, k3 = self.d
            r2 = x * x + y * y
            radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
            x, y = (
                x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x),
                y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y,
            )
        k = self.k
        out: F64 = np.stack([k[0, 0] * x + k[0, 1] * y + k[0, 2], k[1, 1] * y + k[1, 2]], axis=1)
        return out

    def undistort_px(self, pixels: F64) -> F64:
        """Ideal (distortion-free) pixels ``(N, 2)`` of measured pixels ``(N, 2)``."""
        px = np.asarray(pixels, dtype=np.float64).reshape(-1, 2)
        if not self.distorted:
            return px.copy()
        out = cv2.undistortPoints(px.reshape(-1, 1, 2), self.k, self.d, P=self.k)
        return np.asarray(out, dtype=np.float64).reshape(-1, 2)

    def ideal(self) -> PinholeCamera:
        """The same intrinsics without distortion (for undistorted pixels)."""
        return PinholeCamera(self.k, np.zeros(5), self.width, self.height)
