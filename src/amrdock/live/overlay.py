"""The camera with the markers the stack detected drawn on it, JPEG-compressed for the live view.

:class:`MarkerOverlay` keeps the last few ``/camera/image_raw`` frames; each time the dock
perception has processed one (it publishes ``/aruco_markers`` for it, possibly some
frames later: it waits for TF), the overlay draws that frame's detections
(:func:`amrdock.perception.draw.draw_detections`: outline, first corner, id) and hands a
``sensor_msgs/CompressedImage`` (JPEG) to ``log``. Nothing is drawn or encoded unless
``wanted()`` says a viewer watches.
"""

from __future__ import annotations

import dataclasses
from collections import deque
from collections.abc import Callable

from amrdock.messages import Image
from amrdock.perception.draw import draw_detections
from amrdock.perception.image_codec import ImageCodec, compress_image
from amrdock.runtime.bus import Bus
from amrdock.stack.build import Stack

__all__ = ["OVERLAY_TOPIC", "MarkerOverlay"]

OVERLAY_TOPIC = "/camera/image_markers/compressed"


class MarkerOverlay:
    """Draws the perception's detections on the frame they came from (see the module docstring).

    ``log(msg, now_ns)`` receives each annotated ``CompressedImage`` (same header as the frame);
    ``wanted()`` gates the work; ``depth`` frames are kept to match the perception's stamps.
    """

    def __init__(
        self,
        bus: Bus,
        stack: Stack,
        log: Callable[[object, int], None],
        wanted: Callable[[], bool],
        *,
        depth: int = 8,
        jpeg_quality: int = 85,
    ) -> None:
        self.bus, self.stack = bus, stack
        self._log, self._wanted = log, wanted
        self._frames: deque[Image] = deque(maxlen=depth)
        self._jpeg_quality = jpeg_quality
        self._last_stamp: int | None = None
        self.published = 0
        bus.subscribe("/camera/image_raw", self._on_image)
        bus.subscribe(stack.topic("/aruco_markers"), self._on_markers)

    def _on_image(self, msg: object) -> None:
        assert isinstance(msg, Image)
        self._frames.append(msg)

    def _on_markers(self, _msg: object) -> None:
        perception = self.stack.perception
        if perception is None or perception.last_detections is None:
            return
        stamp, detections = perception.last_detections
        if stamp == self._last_stamp or not self._wanted():
            return
        frame = next((f for f in reversed(self._frames) if f.header.stamp.to_ns() == stamp), None)
        if frame is None:
            return
        self._last_stamp = stamp
        drawn = dataclasses.replace(frame, data=draw_detections(frame.data, detections))
        self._log(compress_image(drawn, ImageCodec.JPEG, jpeg_quality=self._jpeg_quality), self.bus.now_ns)
        self.published += 1
