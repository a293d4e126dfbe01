"""Square fiducial detectors behind one Protocol, chosen by name from a registry.

Every detector returns :class:`Detection` values in one convention, whatever
its backend:

* corners in **pixels, OpenCV pixel-centre convention** (the centre of the
  top-left pixel is ``(0, 0)``), in the *original* image even when a region
  of interest was searched;
* corner order **TL, TR, BR, BL** of the marker as OpenCV's dictionary draws
  it (:func:`amrdock.perception.markers.marker_texture`), i.e. the images of
  the object points ``(-L/2, +L/2, 0)``, ``(+L/2, +L/2, 0)``, ``(+L/2, -L/2, 0)``,
  ``(-L/2, -L/2, 0)`` of the marker frame (x right, y up, z out of the face).

Built-in detectors (see :data:`BUILTIN_DETECTORS`):

``opencv_none``
    ``cv2.aruco.ArucoDetector`` without corner refinement (OpenCV's default;
    corners biased about 0.7 px inward).
``ros2_aruco_baseline``
    The same detector as ros2_aruco runs it (default parameters).
``opencv_subpix``
    ``CORNER_REFINE_SUBPIX`` with the window tuned by ``amrdock.eval.corner_study``
    (0.8 of a cell: median corner error 0.15 px, against 0.18-0.27 px for 0.3-0.5).
``opencv_contour``
    ``CORNER_REFINE_CONTOUR``.
``opencv_apriltag``
    ``CORNER_REFINE_APRILTAG`` (OpenCV's port of the AprilTag quad fit).
``apriltag3``
    The AprilTag 3 library (pupil-apriltags) for AprilTag families: its corners
    are in the pixel-corner convention and in the official tag layout, which
    OpenCV 5 draws rotated by 180 deg; both are converted here.
``opencv_edge`` (amrdock's default)
    ``opencv_none``'s detection plus edge-line refinement
    (:mod:`amrdock.perception.refine`): median corner error 0.03 px on
    rendered frames, no measurable bias, any dictionary.
"""

from __future__ import annotations

import enum
import functools
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Protocol, runtime_checkable

import cv2
import numpy as np
import pupil_apriltags
from numpy.typing import NDArray

from amrdock.perception.camera import PinholeCamera
from amrdock.perception.errors import DetectorError, RegistryError
from amrdock.perception.markers import aruco_dictionary, marker_bits
from amrdock.perception.refine import refine_corners_edges

__all__ = [
    "BUILTIN_DETECTORS",
    "AprilTag3Detector",
    "CornerRefinement",
    "Detection",
    "DetectorFactory",
    "DetectorRegistry",
    "EdgeRefinedDetector",
    "MarkerDetector",
    "OpenCVDetector",
    "Roi",
    "for_camera",
    "make_detector",
    "to_gray",
]

Corners = NDArray[np.float64]  # (4, 2) px, TL, TR, BR, BL
GrayImage = NDArray[np.uint8]  # (H, W)

# pupil-apriltags families by OpenCV dictionary name. tag16h5 is left out on
# purpose: freeing a tag16h5 detector corrupts the heap in pupil-apriltags 1.0.4.
APRILTAG3_FAMILIES: Mapping[str, str] = MappingProxyType(
    {
        "DICT_APRILTAG_36h11": "tag36h11",
        "DICT_APRILTAG_36H11": "tag36h11",
        "DICT_APRILTAG_25h9": "tag25h9",
        "DICT_APRILTAG_25H9": "tag25h9",
    }
)
# pupil corner k (pixel-corner convention, official layout) -> OpenCV corner order
_APRILTAG3_TO_OPENCV = np.array([1, 0, 3, 2])


@dataclass(frozen=True, slots=True)
class Roi:
    """A rectangular region of interest in pixel indices, half-open: ``[x0, x1) x [y0, y1)``."""

    x0: int
    y0: int
    x1: int
    y1: int

    @property
    def width(self) -> int:
        return self.x1 - self.x0

    @property
    def height(self) -> int:
        return self.y1 - self.y0

    def clip(self, width: int, height: int) -> Roi | None:
        """This ROI clipped to a ``width x height`` image; ``None`` if nothing is left."""
        r = Roi(max(0, self.x0), max(0, self.y0), min(width, self.x1), min(height, self.y1))
        return r if r.x1 > r.x0 and r.y1 > r.y0 else None


@dataclass(frozen=True, slots=True)
class Detection:
    """One decoded marker: ``corners_px`` ``(4, 2)`` (see the module docstring for the convention)."""

    marker_id: int
    corners_px: Corners
    dictionary: str

    def shifted(self, dx: float, dy: float) -> Detection:
        return Detection(self.marker_id, self.corners_px + np.array([dx, dy]), self.dictionary)


class _KeptDetector(pupil_apriltags.Detector):  # type: ignore[misc]
    """A pupil-apriltags detector that is never destroyed: the binding's ``__del__``
    (``apriltag_detector_destroy``) segfaults intermittently (seen in the test suite, from
    ``bindings.py`` line 450); detectors are cached per configuration instead."""

    def __del__(self) -> None:
        return


@functools.cache
def _apriltag_detector(
    family: str, threads: int, decimate: float, sigma: float, sharpening: float
) -> pupil_apriltags.Detector:
    """The one AprilTag 3 detector of a configuration (detection keeps no state between calls)."""
    return _KeptDetector(
        families=family,
        nthreads=threads,
        quad_decimate=decimate,
        quad_sigma=sigma,
        refine_edges=1,
        decode_sharpening=sharpening,
    )


@runtime_checkable
class MarkerDetector(Protocol):
    """Finds the markers of one dictionary in a grey image."""

    @property
    def name(self) -> str: ...

    @property
    def dictionary(self) -> str: ...

    def detect(self, gray: GrayImage, roi: Roi | None = None) -> tuple[Detection, ...]:
        """Markers in ``gray`` ``(H, W)`` uint8, searching only ``roi`` if given."""
        ...


def to_gray(image: NDArray[np.uint8]) -> GrayImage:
    """``(H, W, 3)`` RGB or ``(H, W)`` grey uint8 -> contiguous ``(H, W)`` grey uint8."""
    if image.ndim == 2:
        return np.ascontiguousarray(image)
    if image.ndim == 3 and image.shape[2] == 3:
        return np.asarray(cv2.cvtColor(np.ascontiguousarray(image), cv2.COLOR_RGB2GRAY), dtype=np.uint8)
    raise DetectorError(f"expected an (H, W) or (H, W, 3) uint8 image, got shape {image.shape}")


def _crop(gray: GrayImage, roi: Roi | None) -> tuple[GrayImage, int, int] | None:
    if gray.ndim != 2 or gray.dtype != np.uint8:
        raise DetectorError(f"expected an (H, W) uint8 image, got {gray.dtype} {gray.shape}")
    if roi is None:
        return gray, 0, 0
    r = roi.clip(gray.shape[1], gray.shape[0])
    if r is None:
        return None
    return np.ascontiguousarray(gray[r.y0 : r.y1, r.x0 : r.x1]), r.x0, r.y0


class CornerRefinement(enum.Enum):
    """OpenCV's ``cornerRefinementMethod`` choices."""

    NONE = "none"
    SUBPIX = "subpix"
    CONTOUR = "contour"
    APRILTAG = "apriltag"

    @property
    def cv_flag(self) -> int:
        return int(
            {
                CornerRefinement.NONE: cv2.aruco.CORNER_REFINE_NONE,
                CornerRefinement.SUBPIX: cv2.aruco.CORNER_REFINE_SUBPIX,
                CornerRefinement.CONTOUR: cv2.aruco.CORNER_REFINE_CONTOUR,
                CornerRefinement.APRILTAG: cv2.aruco.CORNER_REFINE_APRILTAG,
            }[self]
        )


class OpenCVDetector:
    """``cv2.aruco.ArucoDetector`` for one dictionary (ArUco or AprilTag families).

    ``subpix_rel_win`` is OpenCV's ``relativeCornerRefinmentWinSize`` (window
    half-size as a fraction of one marker cell), ``subpix_max_win_px`` its cap
    ``cornerRefinementWinSize``; ``aruco3`` switches on ``useAruco3Detection``.
    """

    def __init__(
        self,
        dictionary: str,
        refinement: CornerRefinement = CornerRefinement.NONE,
        *,
        name: str | None = None,
        subpix_rel_win: float | None = None,
        subpix_max_win_px: int | None = None,
        subpix_max_iterations: int | None = None,
        subpix_min_accuracy_px: float | None = None,
        aruco3: bool = False,
    ) -> None:
        self._dictionary = dictionary
        self._name = name or f"opencv_{refinement.value}"
        self.refinement = refinement
        params = cv2.aruco.DetectorParameters()
        params.cornerRefinementMethod = refinement.cv_flag
        if subpix_rel_win is not None:
            params.relativeCornerRefinmentWinSize = float(subpix_rel_win)
        if subpix_max_win_px is not None:
            params.cornerRefinementWinSize = int(subpix_max_win_px)
        if subpix_max_iterations is not None:
            params.cornerRefinementMaxIterations = int(subpix_max_iterations)
        if subpix_min_accuracy_px is not None:
            params.cornerRefinementMinAccuracy = float(subpix_min_accuracy_px)
        params.useAruco3Detection = bool(aruco3)
        self._detector = cv2.aruco.ArucoDetector(aruco_dictionary(dictionary), params)

    @property
    def name(self) -> str:
        return self._name

    @property
    def dictionary(self) -> str:
        return self._dictionary

    def detect(self, gray: GrayImage, roi: Roi | None = None) -> tuple[Detection, ...]:
        cropped = _crop(gray, roi)
        if cropped is None:
            return ()
        img, x0, y0 = cropped
        try:
            corners, ids, _ = self._detector.detectMarkers(img)
        except cv2.error as exc:
            raise DetectorError(f"{self._name}: OpenCV detectMarkers failed: {exc}") from exc
        if len(corners) == 0:
            return ()
        offset = np.array([x0, y0], dtype=np.float64)
        id_list = np.asarray(ids).reshape(-1)
        return tuple(
            Detection(int(i), np.asarray(c, dtype=np.float64).reshape(4, 2) + offset, self._dictionary)
            for c, i in zip(corners, id_list, strict=True)
        )


class AprilTag3Detector:
    """AprilTag 3 (pupil-apriltags) for ``DICT_APRILTAG_36h11`` / ``DICT_APRILTAG_25h9``.

    ``quad_decimate`` trades small-tag recall for speed on full frames;
    ``roi_decimate`` is used inside a region of interest (default: no
    decimation, the crop is small). Edge refinement (``refine_edges``) always
    runs on the full-resolution pixels.
    """

    def __init__(
        self,
        dictionary: str,
        *,
        name: str = "apriltag3",
        quad_decimate: float = 2.0,
        roi_decimate: float = 1.0,
        quad_sigma: float = 0.0,
        decode_sharpening: float = 0.25,
        threads: int = 1,
    ) -> None:
        family = APRILTAG3_FAMILIES.get(dictionary)
        if family is None:
            known = ", ".join(sorted({k for k in APRILTAG3_FAMILIES if k[-3:].islower()}))
            raise DetectorError(f"{name}: dictionary {dictionary!r} is not supported by AprilTag 3 ({known})")
        aruco_dictionary(dictionary)  # the OpenCV name must exist too (marker frames come from it)
        self._dictionary = dictionary
        self._name = name
        self._full = _apriltag_detector(family, threads, quad_decimate, quad_sigma, decode_sharpening)
        self._roi = (
            self._full
            if roi_decimate == quad_decimate
            else _apriltag_detector(family, threads, roi_decimate, quad_sigma, decode_sharpening)
        )

    @property
    def name(self) -> str:
        return self._name

    @property
    def dictionary(self) -> str:
        return self._dictionary

    def detect(self, gray: GrayImage, roi: Roi | None = None) -> tuple[Detection, ...]:
        cropped = _crop(gray, roi)
        if cropped is None:
            return ()
        img, x0, y0 = cropped
        det = self._full if roi is None else self._roi
        found = det.detect(img)
        offset = np.array([x0 - 0.5, y0 - 0.5])  # pixel-corner -> pixel-centre convention
        return tuple(
            Detection(
                int(d.tag_id),
                np.asarray(d.corners, dtype=np.float64)[_APRILTAG3_TO_OPENCV] + offset,
                self._dictionary,
            )
            for d in found
            if int(d.hamming) == 0
        )


class EdgeRefinedDetector:
    """Any detector's corners refined by edge-line fitting (:mod:`amrdock.perception.refine`)."""

    def __init__(self, inner: MarkerDetector, *, name: str, camera: PinholeCamera | None = None) -> None:
        """``camera``: the calibrated camera, so that edges are fitted in its ideal pixels
        through lens distortion (``None``: straight in the image, a pinhole camera)."""
        self._inner = inner
        self._name = name
        self._cells = marker_bits(inner.dictionary) + 2
        self.camera = camera

    def with_camera(self, camera: PinholeCamera) -> EdgeRefinedDetector:
        """The same detector refining through ``camera``'s distortion."""
        return EdgeRefinedDetector(self._inner, name=self._name, camera=camera)

    @property
    def name(self) -> str:
        return self._name

    @property
    def dictionary(self) -> str:
        return self._inner.dictionary

    def detect(self, gray: GrayImage, roi: Roi | None = None) -> tuple[Detection, ...]:
        found = self._inner.detect(gray, roi)
        if not found:
            return ()
        refined = refine_corners_edges(
            gray, np.stack([d.corners_px for d in found]), cells=self._cells, camera=self.camera
        )
        return tuple(Detection(d.marker_id, refined[i], d.dictionary) for i, d in enumerate(found))


DetectorFactory = Callable[[str], MarkerDetector]  # dictionary name -> detector

# Tuned by ``amrdock.eval.corner_study`` on rendered frames (see its report):
SUBPIX_REL_WIN = 0.8
SUBPIX_MAX_WIN_PX = 24


def _opencv(refinement: CornerRefinement, name: str, **kw: float | int | bool) -> DetectorFactory:
    def factory(dictionary: str) -> MarkerDetector:
        return OpenCVDetector(dictionary, refinement, name=name, **kw)  # type: ignore[arg-type]

    return factory


def _apriltag3(dictionary: str) -> MarkerDetector:
    return AprilTag3Detector(dictionary)


def _opencv_edge(dictionary: str) -> MarkerDetector:
    return EdgeRefinedDetector(OpenCVDetector(dictionary, CornerRefinement.NONE), name="opencv_edge")


BUILTIN_DETECTORS: Mapping[str, DetectorFactory] = MappingProxyType(
    {
        "opencv_none": _opencv(CornerRefinement.NONE, "opencv_none"),
        "ros2_aruco_baseline": _opencv(CornerRefinement.NONE, "ros2_aruco_baseline"),
        "opencv_subpix": _opencv(
            CornerRefinement.SUBPIX,
            "opencv_subpix",
            subpix_rel_win=SUBPIX_REL_WIN,
            subpix_max_win_px=SUBPIX_MAX_WIN_PX,
        ),
        "opencv_contour": _opencv(CornerRefinement.CONTOUR, "opencv_contour"),
        "opencv_apriltag": _opencv(CornerRefinement.APRILTAG, "opencv_apriltag"),
        "apriltag3": _apriltag3,
        "opencv_edge": _opencv_edge,
    }
)


class DetectorRegistry(Mapping[str, DetectorFactory]):
    """Named detector factories; starts with :data:`BUILTIN_DETECTORS`, refuses duplicate names."""

    def __init__(self, initial: Mapping[str, DetectorFactory] = BUILTIN_DETECTORS) -> None:
        self._items: dict[str, DetectorFactory] = dict(initial)

    def register(self, name: str, factory: DetectorFactory) -> None:
        if name in self._items:
            raise RegistryError(f"a marker detector named {name!r} is already registered")
        self._items[name] = factory

    def create(self, name: str, dictionary: str) -> MarkerDetector:
        if name not in self._items:
            known = ", ".join(sorted(self._items))
            raise RegistryError(f"unknown marker detector {name!r} (known: {known})")
        return self._items[name](dictionary)

    def __getitem__(self, name: str) -> DetectorFactory:
        return self._items[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._items)

    def __len__(self) -> int:
        return len(self._items)


def for_camera(detector: MarkerDetector, camera: PinholeCamera) -> MarkerDetector:
    """``detector`` made aware of ``camera``'s lens distortion where it models edges
    (:class:`EdgeRefinedDetector`); other detectors and distortion-free cameras: unchanged."""
    if camera.distorted and isinstance(detector, EdgeRefinedDetector):
        return detector.with_camera(camera)
    return detector


def make_detector(
    name: str, dictionary: str, *, registry: Mapping[str, DetectorFactory] | None = None
) -> MarkerDetector:
    """Build the detector ``name`` for ``dictionary`` (from ``registry``, default the built-ins)."""
    reg = BUILTIN_DETECTORS if registry is None else registry
    if name not in reg:
        known = ", ".join(sorted(reg))
        raise RegistryError(f"unknown marker detector {name!r} (known: {known})")
    return reg[name](dictionary)
