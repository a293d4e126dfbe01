"""Image formation as a real camera does it, after the lens geometry (``camera_model``).

The render is read as a display-encoded image (transfer curve ``v = L ** (1 /
2.2)``, ``L`` linear intensity 0-1, as sRGB roughly is). In order, on an
``(H, W, 3)`` uint8 RGB frame:

1. decode to linear light ``L = (v / 255) ** 2.2``;
2. **lens blur** in linear light: a Gaussian point-spread function of ``blur_sigma_px``;
3. **exposure / gain**: ``L * exposure``, clipped at 1 (saturation);
4. **sensor noise** in linear DN (``255 L``): Gaussian with variance ``pixel_std**2 +
   shot_noise * signal`` (read noise plus a Poisson-like shot noise), from a bank of
   pre-drawn standard-normal frames at random offsets (cheap and seeded);
5. **transfer curve** of the camera: ``v = L ** (1 / gamma)`` (``gamma`` 2.2 gives back
   the render's tones, 1 a linear camera), on a 0.25 DN grid, then 8-bit quantization;
6. **compression**: a JPEG round trip at ``jpeg_quality`` (0 = raw).

Blurring in linear light and encoding afterwards is what makes a real camera's black
square on white look smaller than it is (the encoded edge profile is lifted on its
dark side), an error that a chessboard's X-corners do not have (by symmetry).
Everything is whole-array numpy / OpenCV (through ``amrdock.perception.image_ops``);
:attr:`ImageFormation.last_ms` holds the cost of the last frame.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from types import MappingProxyType

import numpy as np
from numpy.typing import NDArray

from amrdock.config.scenario import CameraNoise
from amrdock.perception.image_ops import gaussian_blur, jpeg_roundtrip, lookup

__all__ = ["DISPLAY_GAMMA", "REAL_FORMATION", "ImageFormation", "formation_active"]

U8 = NDArray[np.uint8]
F32 = NDArray[np.float32]

DISPLAY_GAMMA = 2.2  # the render's transfer curve as this model reads it
_GRID = 4  # output LUT steps per DN

# The image formation matched to real photos (``amrdock bench corners``, condition ``dataset``:
# OpenCV's ChArUco photos, opencv_edge's board-fit residual p50 0.36 px; in the sim with these
# values 0.35 px, see benchmarks/notes/camera.md). Blur is what moves the edges (in linear light); noise
# and JPEG add little to a fitted edge. Keys of ``noise.camera``.
REAL_FORMATION: Mapping[str, float] = MappingProxyType(
    {
        "pixel_std": 2.0,
        "shot_noise": 0.5,
        "blur_sigma_px": 0.8,
        "exposure": 1.0,
        "gamma": DISPLAY_GAMMA,
        "jpeg_quality": 90,
        "rolling_shutter_line_s": 3.0e-5,  # 14 ms to read 480 rows
    }
)


def formation_active(noise: CameraNoise) -> bool:
    """Whether ``noise`` asks for more than the legacy read noise and blur on the render
    (then :class:`ImageFormation` forms the image; otherwise the sensor's original path does)."""
    return (
        noise.shot_noise > 0.0
        or noise.exposure != 1.0
        or noise.gamma != DISPLAY_GAMMA
        or noise.jpeg_quality > 0
    )


class ImageFormation:
    """Linear-light blur, exposure, noise, transfer curve and JPEG of one camera (module docstring)."""

    N_BANK = 2

    def __init__(self, noise: CameraNoise, shape: tuple[int, int, int], rng: np.random.Generator) -> None:
        """``shape``: ``(H, W, 3)`` of the frames; ``rng``: the camera's generator."""
        self.noise, self.rng = noise, rng
        self.shape = shape
        n = int(np.prod(shape))
        self._n = n
        self._bank: F32 | None = None  # frames of twice the length: a frame is a slice (no copy)
        if noise.pixel_std > 0.0 or noise.shot_noise > 0.0:
            self._bank = rng.standard_normal((self.N_BANK, 2 * n), dtype=np.float32)
        self._decode = (255.0 * (np.arange(256) / 255.0) ** DISPLAY_GAMMA).astype(np.float32)  # v -> DN
        grid = np.arange(_GRID * 255 + 1) / (_GRID * 255.0)
        self._encode = np.rint(255.0 * grid ** (1.0 / noise.gamma)).clip(0, 255).astype(np.uint8)
        self.last_ms = 0.0

    def _normal(self) -> F32:
        """One frame of standard-normal noise ``(H, W, 3)`` (a bank frame, rolled)."""
        assert self._bank is not None
        k = int(self.rng.integers(self.N_BANK))
        off = int(self.rng.integers(self._n))
        frame: F32 = self._bank[k, off : off + self._n].reshape(self.shape)
        return frame

    def apply(self, image: U8) -> U8:
        """The formed frame ``(H, W, 3)`` uint8 of a rendered frame of the same shape."""
        t0 = time.perf_counter()
        nz = self.noise
        s = gaussian_blur(lookup(image, self._decode), nz.blur_sigma_px)  # linear DN, 0-255
        if nz.exposure != 1.0:
            s *= np.float32(nz.exposure)
            np.minimum(s, 255.0, out=s)
        if self._bank is not None:
            std = s * np.float32(nz.shot_noise)  # variance, then standard deviation, then noise
            std += np.float32(nz.pixel_std**2)
            np.sqrt(std, out=std)
            std *= self._normal()
            s += std
        np.clip(s, 0.0, 255.0, out=s)
        s *= np.float32(_GRID)
        s += np.float32(0.5)
        out = self._encode.take(s.astype(np.uint16))
        if nz.jpeg_quality > 0:
            out = jpeg_roundtrip(out, nz.jpeg_quality)
        self.last_ms = 1e3 * (time.perf_counter() - t0)
        return out
