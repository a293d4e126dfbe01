"""Whole-image operations on OpenCV for the simulator's camera model (OpenCV lives in
perception only): bilinear remapping, Gaussian blur, a JPEG round trip and image reading.

All images are ``(H, W)`` or ``(H, W, C)`` uint8 (RGB order for colour), row 0 at the top.
"""

from __future__ import annotations

from pathlib import Path
from typing import TypeVar

import cv2
import numpy as np
from numpy.typing import NDArray

from amrdock.perception.errors import PerceptionError

__all__ = ["gaussian_blur", "jpeg_roundtrip", "lookup", "read_gray", "remap_linear"]

U8 = NDArray[np.uint8]
T = TypeVar("T", np.uint8, np.float32)


def remap_linear(image: U8, map_x: NDArray[np.float32], map_y: NDArray[np.float32]) -> U8:
    """``out[v, u] = image(map_y[v, u], map_x[v, u])`` by bilinear interpolation (OpenCV pixel
    centres; samples outside the image replicate its border). Maps ``(H', W')`` float32."""
    out = cv2.remap(image, map_x, map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    return np.asarray(out, dtype=np.uint8)


def lookup(image: U8, table: NDArray[np.float32]) -> NDArray[np.float32]:
    """``table[image]`` for a uint8 image and a ``(256,)`` float32 table (``cv2.LUT``, about
    10x faster than numpy's fancy indexing)."""
    return np.asarray(cv2.LUT(image, table.reshape(256)), dtype=np.float32)


def gaussian_blur(image: NDArray[T], sigma_px: float) -> NDArray[T]:
    """Isotropic Gaussian blur of standard deviation ``sigma_px`` (kernel +-3 sigma, border
    reflected) of a uint8 or float32 image; ``sigma_px <= 0`` returns the image unchanged."""
    if sigma_px <= 0.0:
        return image
    r = max(1, int(np.ceil(3.0 * sigma_px)))
    out = cv2.GaussianBlur(image, (2 * r + 1, 2 * r + 1), sigmaX=sigma_px, sigmaY=sigma_px)
    return np.asarray(out, dtype=image.dtype)


def jpeg_roundtrip(image: U8, quality: int) -> U8:
    """``image`` encoded as JPEG at ``quality`` (1-100, 4:2:0 chroma as libjpeg's default) and
    decoded again: the compression artefacts a camera's MJPEG stream has."""
    colour = image.ndim == 3
    src = cv2.cvtColor(image, cv2.COLOR_RGB2BGR) if colour else image
    ok, buf = cv2.imencode(".jpg", src, [cv2.IMWRITE_JPEG_QUALITY, int(quality)])
    if not ok:
        raise PerceptionError("jpeg_roundtrip: OpenCV could not encode the image")
    out = cv2.imdecode(buf, cv2.IMREAD_COLOR if colour else cv2.IMREAD_GRAYSCALE)
    if out is None:
        raise PerceptionError("jpeg_roundtrip: OpenCV could not decode its own JPEG")
    if colour:
        out = cv2.cvtColor(out, cv2.COLOR_BGR2RGB)
    return np.asarray(out, dtype=np.uint8).reshape(image.shape)


def read_gray(path: str | Path) -> U8:
    """An image file as ``(H, W)`` uint8 grey.

    Raises:
        PerceptionError: the file is missing or not an image.
    """
    img = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
    if img is None:
        raise PerceptionError(f"read_gray: {path}: not a readable image")
    return np.asarray(img, dtype=np.uint8)
