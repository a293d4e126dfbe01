"""Image compression for ``sensor_msgs/CompressedImage`` (OpenCV lives in perception only).

:func:`compress_image` turns an rgb8 :class:`~amrdock.messages.Image` into a
CompressedImage (``format`` ``"jpeg"`` or ``"png"``, as image_transport's
``compressed`` plugin names them); :func:`decompress_image` reads one back.
"""

from __future__ import annotations

import enum

import cv2
import numpy as np
from numpy.typing import NDArray

from amrdock.messages import CompressedImage, Image
from amrdock.perception.errors import PerceptionError

__all__ = ["ImageCodec", "compress_image", "decompress_image"]


class ImageCodec(enum.Enum):
    """The CompressedImage formats we write."""

    JPEG = "jpeg"
    PNG = "png"


def compress_image(image: Image, codec: ImageCodec, *, jpeg_quality: int = 90) -> CompressedImage:
    """``image`` (rgb8 or mono8, ``(H, W, 3)`` / ``(H, W)`` uint8) as a CompressedImage with the
    same header; JPEG at ``jpeg_quality`` (0-100), PNG lossless at level 1 (fast).

    Raises:
        PerceptionError: an encoding other than rgb8/mono8, or OpenCV failed.
    """
    if image.encoding not in ("rgb8", "mono8"):
        raise PerceptionError(f"compress_image: encoding {image.encoding!r} (only rgb8 and mono8)")
    px: NDArray[np.uint8] = np.asarray(image.data, dtype=np.uint8).reshape(image.height, image.width, -1)
    if image.encoding == "rgb8":
        px = np.asarray(cv2.cvtColor(px, cv2.COLOR_RGB2BGR), dtype=np.uint8)
    if codec is ImageCodec.JPEG:
        ok, buf = cv2.imencode(".jpg", px, [cv2.IMWRITE_JPEG_QUALITY, int(jpeg_quality)])
    else:
        ok, buf = cv2.imencode(".png", px, [cv2.IMWRITE_PNG_COMPRESSION, 1])
    if not ok:
        raise PerceptionError(f"compress_image: OpenCV could not encode {codec.value}")
    return CompressedImage(image.header, codec.value, np.asarray(buf, dtype=np.uint8).reshape(-1))


def decompress_image(data: NDArray[np.uint8] | bytes) -> NDArray[np.uint8]:
    """The rgb8 pixels ``(H, W, 3)`` uint8 of CompressedImage ``data`` (jpeg or png).

    Raises:
        PerceptionError: the data is not an image OpenCV can decode.
    """
    buf = (
        np.frombuffer(bytes(data), dtype=np.uint8) if isinstance(data, bytes) else np.asarray(data, np.uint8)
    )
    px = cv2.imdecode(buf, cv2.IMREAD_COLOR)
    if px is None:
        raise PerceptionError("decompress_image: not a jpeg or png image")
    return np.asarray(cv2.cvtColor(px, cv2.COLOR_BGR2RGB), dtype=np.uint8)
