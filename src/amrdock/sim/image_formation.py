"""Image formation as a real camera does it, after the lens geometry (``camera_model``).

In order, on an ``(H, W, 3)`` uint8 RGB frame (the render, read as linear
intensity 0-1):

1. **lens blur**: a Gaussian point-spread function of ``blur_sigma_px``;
2. **exposure / gain**: intensity times ``exposure``, clipped at 1 (saturation);
3. **sensor noise**: Gaussian with variance ``pixel_std**2 + shot_noise * signal``
   (DN^2 on the 0-255 scale, signal in DN: read noise plus a Poisson-like shot
   noise), from a bank of pre-drawn standard-normal frames at random offsets
   (cheap and seeded);
4. **transfer curve**: ``out = in ** gamma`` (1 = the render's own, applied on a 0.25 DN
   grid), then 8-bit quantization;
5. **compression**: a JPEG round trip at ``jpeg_quality`` (0 = raw).

Everything is whole-array numpy / OpenCV (through ``amrdock.perception.image_ops``);
:attr:`ImageFormation.last_ms` holds the cost of the last frame.
"""

from __future__ import annotations

import time

import numpy as np
from numpy.typing import NDArray

from amrdock.config.scenario import CameraNoise
from amrdock.perception.image_ops import gaussian_blur, jpeg_roundtrip

__all__ = ["ImageFormation", "formation_active"]

U8 = NDArray[np.uint8]


def formation_active(noise: CameraNoise) -> bool:
    """Whether ``noise`` asks for more than the legacy read noise and blur (then
    :class:`ImageFormation` forms the image; otherwise the sensor's original path does)."""
    return noise.shot_noise > 0.0 or noise.exposure != 1.0 or noise.gamma != 1.0 or noise.jpeg_quality > 0


class ImageFormation:
    """Blur, exposure, noise, gamma and JPEG of one camera (see the module docstring)."""

    N_BANK = 4

    def __init__(self, noise: CameraNoise, shape: tuple[int, int, int], rng: np.random.Generator) -> None:
        """``shape``: ``(H, W, 3)`` of the frames; ``rng``: the camera's generator."""
        self.noise, self.rng = noise, rng
        self.shape = shape
        n = int(np.prod(shape))
        self._bank: NDArray[np.float32] | None = None
        if noise.pixel_std > 0.0 or noise.shot_noise > 0.0:
            self._bank = rng.standard_normal((self.N_BANK, n), dtype=np.float32)
        self._lut: U8 | None = None  # the transfer curve on a 0.25 DN grid (quantized after it)
        if noise.gamma != 1.0:
            grid = np.arange(4 * 255 + 1) / (4.0 * 255.0)
            self._lut = np.rint(255.0 * grid**noise.gamma).clip(0, 255).astype(np.uint8)
        self.last_ms = 0.0

    def _normal(self) -> NDArray[np.float32]:
        """One frame of standard-normal noise ``(H, W, 3)`` (a bank frame, rolled)."""
        assert self._bank is not None
        k = int(self.rng.integers(self.N_BANK))
        off = int(self.rng.integers(self._bank.shape[1]))
        return np.roll(self._bank[k], off).reshape(self.shape)

    def apply(self, image: U8) -> U8:
        """The formed frame ``(H, W, 3)`` uint8 of a rendered frame of the same shape."""
        t0 = time.perf_counter()
        nz = self.noise
        img = gaussian_blur(image, nz.blur_sigma_px)
        s = img.astype(np.float32)
        if nz.exposure != 1.0:
            s *= np.float32(nz.exposure)
            np.minimum(s, 255.0, out=s)
        if self._bank is not None:
            var = np.float32(nz.pixel_std**2) + np.float32(nz.shot_noise) * s
            s += np.sqrt(var) * self._normal()
        np.clip(s, 0.0, 255.0, out=s)
        if self._lut is not None:
            out = self._lut[np.rint(4.0 * s).astype(np.int32)]
        else:
            out = np.rint(s).astype(np.uint8)
        if nz.jpeg_quality > 0:
            out = jpeg_roundtrip(out, nz.jpeg_quality)
        self.last_ms = 1e3 * (time.perf_counter() - t0)
        return out
