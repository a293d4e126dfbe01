"""Pinhole camera model (plumb_bob distortion) in the OpenCV pixel-centre convention."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from amrdock.messages import CameraInfo
from amrdock.perception.errors import PerceptionError

__all__ = ["PinholeCamera", "distort_normalized", "undistort_normalized"]

F64 = NDArray[np.float64]


def distort_normalized(x: F64, y: F64, d: F64) -> tuple[F64, F64]:
    """Plumb-bob distortion of normalized image coordinates ``x = X/Z``, ``y = Y/Z`` (any equal
    shapes): ``d`` = (k1, k2, p1, p2, k3), OpenCV's model. Returns the distorted ``(x, y)``."""
    dd = np.zeros(5)
    raw = np.asarray(d, dtype=np.float64).reshape(-1)[:5]
    dd[: raw.size] = raw
    k1, k2, p1, p2, k3 = (float(v) for v in dd)
    if k1 == k2 == p1 == p2 == k3 == 0.0:
        return x, y
    r2 = x * x + y * y
    radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
    return (
        x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x),
        y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y,
    )


def undistort_normalized(xd: F64, yd: F64, d: F64, *, iterations: int = 30) -> tuple[F64, F64]:
    """Inverse of :func:`distort_normalized` by vectorized Newton steps (any equal shapes).

    OpenCV's ``undistortPoints`` runs a fixed 5 fixed-point iterations, which
    leaves tenths of a pixel at the edges of a k1 = -0.3 lens; Newton on the
    exact 2x2 Jacobian converges to ~1e-12 wherever the model is invertible
    (stops early once every point moved less than 1e-13)."""
    dd = np.zeros(5)
    raw = np.asarray(d, dtype=np.float64).reshape(-1)[:5]
    dd[: raw.size] = raw
    k1, k2, p1, p2, k3 = (float(v) for v in dd)
    xd = np.asarray(xd, dtype=np.float64)
    yd = np.asarray(yd, dtype=np.float64)
    if k1 == k2 == p1 == p2 == k3 == 0.0:
        return xd.copy(), yd.copy()
    x, y = xd.copy(), yd.copy()
    for _ in range(iterations):
        r2 = x * x + y * y
        rad = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
        drad = k1 + r2 * (2.0 * k2 + 3.0 * k3 * r2)  # d(rad)/d(r2)
        fx = x * rad + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x) - xd
        fy = y * rad + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y - yd
        a = rad + 2.0 * x * x * drad + 2.0 * p1 * y + 6.0 * p2 * x
        b = 2.0 * x * y * drad + 2.0 * p1 * x + 2.0 * p2 * y  # the Jacobian is symmetric
        e = rad + 2.0 * y * y * drad + 6.0 * p1 * y + 2.0 * p2 * x
        det = a * e - b * b
        det = np.where(np.abs(det) > 1e-12, det, 1e-12)
        dx = (e * fx - b * fy) / det
        dy = (a * fy - b * fx) / det
        x = x - dx
        y = y - dy
        if float(np.max(np.abs(dx), initial=0.0)) < 1e-13 and float(np.max(np.abs(dy), initial=0.0)) < 1e-13:
            break
    return x, y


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
        return self._to_px(*distort_normalized(p[:, 0] / p[:, 2], p[:, 1] / p[:, 2], self.d))

    def _to_px(self, x: F64, y: F64) -> F64:
        k = self.k
        out: F64 = np.stack([k[0, 0] * x + k[0, 1] * y + k[0, 2], k[1, 1] * y + k[1, 2]], axis=-1)
        return out

    def distort_px(self, ideal_px: F64) -> F64:
        """Measured (distorted) pixels ``(..., 2)`` of ideal pixels ``(..., 2)`` (the inverse of
        :meth:`undistort_px`, same ``k``): the pixel where the lens puts the point that a
        distortion-free camera with these intrinsics would see at ``ideal_px``."""
        q = np.asarray(ideal_px, dtype=np.float64)
        if not self.distorted:
            return q.copy()
        k = self.k
        y = (q[..., 1] - k[1, 2]) / k[1, 1]
        x = (q[..., 0] - k[0, 2] - k[0, 1] * y) / k[0, 0]
        return self._to_px(*distort_normalized(x, y, self.d))

    def undistort_px(self, pixels: F64) -> F64:
        """Ideal (distortion-free) pixels ``(N, 2)`` of measured pixels ``(N, 2)``."""
        px = np.asarray(pixels, dtype=np.float64).reshape(-1, 2)
        if not self.distorted:
            return px.copy()
        k = self.k
        y = (px[:, 1] - k[1, 2]) / k[1, 1]
        x = (px[:, 0] - k[0, 2] - k[0, 1] * y) / k[0, 0]
        return self._to_px(*undistort_normalized(x, y, self.d))

    def ideal(self) -> PinholeCamera:
        """The same intrinsics without distortion (for undistorted pixels)."""
        return PinholeCamera(self.k, np.zeros(5), self.width, self.height)
