"""The onboard camera's geometry as a real one has it: lens distortion, a rolling shutter and
a calibration that is slightly wrong.

**Distortion.** MuJoCo renders a pinhole image. The distorted image (true
intrinsics ``k`` of the description, true plumb_bob ``d``) is made by
remapping: every output pixel is undistorted once (exact Newton inversion,
:func:`~amrdock.perception.camera.undistort_normalized`) to its ideal ray
``(x, y, 1)`` in the optical frame, and sampled bilinearly from a pinhole
render of the same focal length, larger than the output so that a barrel
lens's corners (which see further out than the pinhole's) have no black
border. The maps are computed once.

**Rolling shutter** (an approximation, stated): row ``v`` is exposed at
``tau_v = (v - (H - 1) / 2) * line_s`` relative to the render (the middle
row is the render's instant, which is the image stamp). The camera then has
moved by its true twist times ``tau_v`` (first order: rotation ``tau w x``,
translation ``tau v``); a ray of row ``v`` is re-aimed by that motion for a
scene point at depth ``depth_m`` along the optical axis. The rotation part is
exact to first order whatever the depth; the translation part is exact only
at ``depth_m`` (closer objects shear more, further ones less). One remap per
frame while moving, the static maps when still.

**Calibration.** :func:`calibrated_intrinsics` gives the intrinsics a good
checkerboard calibration would publish: focal length off by a relative error,
principal point off by some pixels, distortion coefficients scaled by ``1 +
residual``. The stack sees only these; rendering and ground truth use the true ones.

Frames: optical (z forward, x right, y down); pixels in the OpenCV
pixel-centre convention.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from amrdock.config.scenario import CameraNoise
from amrdock.description.robot import CameraSpec
from amrdock.errors import ConfigError
from amrdock.perception.camera import distort_normalized, undistort_normalized

__all__ = ["LensModel", "calibrated_intrinsics", "camera_twist_in_optical"]

F64 = NDArray[np.float64]
F32 = NDArray[np.float32]


def calibrated_intrinsics(k_true: F64, d_true: F64, noise: CameraNoise) -> tuple[F64, F64]:
    """``(k, d)`` as the calibration publishes them: ``fx, fy * (1 + calibration_focal_error)``,
    ``cx, cy + calibration_principal_error_px``, ``d * (1 + calibration_distortion_residual)``."""
    k = np.array(k_true, dtype=np.float64).reshape(3, 3)
    k[0, 0] *= 1.0 + noise.calibration_focal_error
    k[1, 1] *= 1.0 + noise.calibration_focal_error
    k[0, 2] += noise.calibration_principal_error_px[0]
    k[1, 2] += noise.calibration_principal_error_px[1]
    d = np.asarray(d_true, dtype=np.float64).reshape(5) * (1.0 + noise.calibration_distortion_residual)
    return k, d


def camera_twist_in_optical(
    twist_base: F64, optical_in_base_rot: F64, optical_in_base_xyz: F64
) -> tuple[F64, F64]:
    """Linear ``(3,)`` (m/s) and angular ``(3,)`` (rad/s) velocity of the optical frame, in the
    optical frame, from the base's planar body twist ``(vx, vy, wz)`` and the camera mount."""
    vx, vy, wz = (float(v) for v in twist_base)
    t = np.asarray(optical_in_base_xyz, dtype=np.float64)
    v_base = np.array([vx - wz * t[1], vy + wz * t[0], 0.0])  # v + w x r at the camera
    rt = np.asarray(optical_in_base_rot, dtype=np.float64).T
    return rt @ v_base, rt @ np.array([0.0, 0.0, wz])


@dataclass(frozen=True, slots=True)
class LensModel:
    """The true lens: output size and intrinsics, the pinhole render behind it and the maps.

    ``ray_x``, ``ray_y`` ``(H, W)``: the ideal normalized ray of every output pixel (and as
    float32, ``ray_x32``, ``ray_y32``, for the per-frame rolling-shutter maps);
    ``map_x``, ``map_y`` ``(H, W)`` float32: where it samples the render (``None`` when the
    lens has no distortion and the render is the output). ``render_*``: the pinhole render's
    size and vertical field of view (same focal length, principal point at its centre).
    """

    k: F64
    d: F64
    width: int
    height: int
    render_width: int
    render_height: int
    render_fovy_deg: float
    ray_x: F64
    ray_y: F64
    map_x: F32 | None
    map_y: F32 | None
    ray_x32: F32
    ray_y32: F32

    @property
    def distorted(self) -> bool:
        return bool(np.any(self.d != 0.0))

    @property
    def render_k(self) -> F64:
        f = self.k[1, 1]
        return np.array(
            [
                [f, 0.0, (self.render_width - 1) / 2.0],
                [0.0, f, (self.render_height - 1) / 2.0],
                [0.0, 0.0, 1.0],
            ]
        )

    @staticmethod
    def build(
        spec: CameraSpec, d: tuple[float, ...] | F64, *, margin_px: int = 3, scenario: str = "<scenario>"
    ) -> LensModel:
        """The lens of camera ``spec`` with true distortion ``d`` (k1, k2, p1, p2, k3).

        Raises:
            ConfigError: the distortion cannot be inverted over the image.
        """
        k = spec.camera_matrix()
        dd = np.asarray(d, dtype=np.float64).reshape(5)
        w, h = spec.width, spec.height
        f = float(k[1, 1])
        u, v = np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64))
        xd = (u - k[0, 2]) / k[0, 0]
        yd = (v - k[1, 2]) / k[1, 1]
        if not np.any(dd != 0.0):
            return LensModel(
                k,
                dd,
                w,
                h,
                w,
                h,
                spec.fovy_deg,
                xd,
                yd,
                None,
                None,
                xd.astype(np.float32),
                yd.astype(np.float32),
            )
        x, y = undistort_normalized(xd, yd, dd)
        bx, by = distort_normalized(x, y, dd)
        worst = float(np.max(np.hypot(bx - xd, by - yd))) * f if np.isfinite(x).all() else math.inf
        if not worst < 1e-6:
            raise ConfigError(
                scenario,
                "noise.camera.distortion",
                f"not invertible over the image (round trip {worst:.3g} px)",
            )
        half_w = math.ceil(f * float(np.abs(x).max())) + margin_px
        half_h = math.ceil(f * float(np.abs(y).max())) + margin_px
        rw, rh = 2 * half_w + 1, 2 * half_h + 1  # odd: the centre is a pixel centre
        fovy = math.degrees(2.0 * math.atan(rh / (2.0 * f)))
        map_x = (f * x + half_w).astype(np.float32)
        map_y = (f * y + half_h).astype(np.float32)
        return LensModel(
            k, dd, w, h, rw, rh, fovy, x, y, map_x, map_y, x.astype(np.float32), y.astype(np.float32)
        )

    def rolling_maps(self, v_opt: F64, w_opt: F64, line_s: float, depth_m: float) -> tuple[F32, F32]:
        """Maps into the render for a rolling shutter (module docstring): the camera moving at
        ``v_opt`` (m/s) and ``w_opt`` (rad/s) in the optical frame, ``line_s`` per row."""
        rows = np.arange(self.height, dtype=np.float32) - np.float32((self.height - 1) / 2.0)
        tau = (rows * np.float32(line_s))[:, None]  # (H, 1) s
        x, y = self.ray_x32, self.ray_y32
        wx, wy, wz = (np.float32(a) for a in w_opt)
        vx, vy, vz = (np.float32(a / depth_m) for a in v_opt)
        # p / depth = d + tau (w x d) + tau v / depth, with d = (x, y, 1)
        pz = 1.0 + tau * ((wx * y - wy * x) + vz)
        f = np.float32(self.k[1, 1])
        px = x + tau * ((wy - wz * y) + vx)
        px *= f
        px /= pz
        px += np.float32((self.render_width - 1) / 2.0)
        py = y + tau * ((wz * x - wx) + vy)
        py *= f
        py /= pz
        py += np.float32((self.render_height - 1) / 2.0)
        return px, py
