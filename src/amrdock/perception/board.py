"""Calibration targets on real photos: a ChArUco board's geometry and chessboard corners,
and the reprojection residuals of a pose fitted to known points.

A board's frame is OpenCV's (``cv2.aruco.CharucoBoard``: origin at a board
corner, z out of the printed face); corners follow the detector convention
(pixels, OpenCV pixel centres; marker corners TL, TR, BR, BL). Used by
``amrdock.eval.corner_study`` to measure how well detected corners fit a
rigid object through a calibrated camera.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
from numpy.typing import NDArray

from amrdock.perception.camera import PinholeCamera
from amrdock.perception.errors import PerceptionError
from amrdock.perception.markers import aruco_dictionary

__all__ = ["CharucoTarget", "fit_residuals", "read_opencv_calibration"]

F64 = NDArray[np.float64]


def fit_residuals(object_pts: F64, image_px: F64, camera: PinholeCamera) -> tuple[F64, F64, F64]:
    """Fit one rigid pose (6 DOF) to points ``object_pts`` ``(N, 3)`` (m, object frame) seen at
    ``image_px`` ``(N, 2)`` through ``camera`` (its distortion included), minimizing the
    reprojection error (SQPnP, then Levenberg-Marquardt).

    Returns ``(residual_px (N,), rvec (3,), tvec (3,))``: the distance of each point's
    reprojection from its measurement, and the pose of the object in the camera
    optical frame (Rodrigues vector, m).

    Raises:
        PerceptionError: fewer than 4 points, or no pose.
    """
    obj = np.ascontiguousarray(object_pts, dtype=np.float64).reshape(-1, 3)
    img = np.ascontiguousarray(image_px, dtype=np.float64).reshape(-1, 2)
    if obj.shape[0] < 4 or obj.shape[0] != img.shape[0]:
        raise PerceptionError(f"fit_residuals: need >= 4 matched points (got {obj.shape[0]}, {img.shape[0]})")
    ok, rvec, tvec = cv2.solvePnP(obj, img, camera.k, camera.d, flags=cv2.SOLVEPNP_SQPNP)
    if not ok:
        raise PerceptionError("fit_residuals: no pose")
    crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-12)
    rvec, tvec = cv2.solvePnPRefineLM(obj, img, camera.k, camera.d, rvec, tvec, criteria=crit)
    rvec = np.asarray(rvec, dtype=np.float64).reshape(3)
    tvec = np.asarray(tvec, dtype=np.float64).reshape(3)
    r = cv2.Rodrigues(rvec)[0]
    proj = camera.project(obj @ r.T + tvec)
    return np.linalg.norm(proj - img, axis=1), rvec, tvec


@dataclass(frozen=True, slots=True)
class ChessboardCorners:
    """Inner chessboard corners found on a photo: ``ids`` ``(N,)`` and ``corners_px`` ``(N, 2)``."""

    ids: NDArray[np.int64]
    corners_px: F64


class CharucoTarget:
    """A ChArUco board: ``squares`` (x, y), square and marker side (m), dictionary name."""

    def __init__(self, squares: tuple[int, int], square_m: float, marker_m: float, dictionary: str) -> None:
        self.dictionary = dictionary
        self.board = cv2.aruco.CharucoBoard(squares, square_m, marker_m, aruco_dictionary(dictionary))
        ids = np.asarray(self.board.getIds(), dtype=np.int64).reshape(-1)
        pts = self.board.getObjPoints()
        self._marker_pts: dict[int, F64] = {
            int(i): np.asarray(p, dtype=np.float64).reshape(4, 3) for i, p in zip(ids, pts, strict=True)
        }
        self.chessboard_pts: F64 = np.asarray(self.board.getChessboardCorners(), dtype=np.float64).reshape(
            -1, 3
        )
        self._detector = cv2.aruco.CharucoDetector(self.board)

    def marker_points(self, marker_id: int) -> F64 | None:
        """Object points ``(4, 3)`` of a marker's corners (TL, TR, BR, BL), or ``None``."""
        return self._marker_pts.get(int(marker_id))

    @property
    def marker_ids(self) -> tuple[int, ...]:
        return tuple(self._marker_pts)

    def chessboard_corners(self, gray: NDArray[np.uint8], camera: PinholeCamera) -> ChessboardCorners:
        """The board's inner chessboard corners on ``gray`` (OpenCV's ChArUco detector: markers,
        then corners interpolated with the camera and refined by ``cornerSubPix``)."""
        self._detector.setCharucoParameters(_charuco_params(camera))
        corners, ids, _mc, _mi = self._detector.detectBoard(gray)  # None (not empty) when none found
        found = np.asarray([] if ids is None else ids, dtype=np.int64).reshape(-1)
        pts = np.asarray([] if corners is None else corners, dtype=np.float64).reshape(-1, 2)
        return ChessboardCorners(found, pts)

    def fit_markers(self, corners_by_id: Mapping[int, F64], camera: PinholeCamera) -> tuple[F64, int] | None:
        """Residuals ``(4 M,)`` (px) of the board fitted to detected marker corners
        (id -> ``(4, 2)``) and the number M of board markers used; ``None`` below 2 markers."""
        mine = [(i, c) for i, c in corners_by_id.items() if int(i) in self._marker_pts]
        if len(mine) < 2:
            return None
        obj = np.concatenate([self._marker_pts[int(i)] for i, _ in mine])
        img = np.concatenate([np.asarray(c, dtype=np.float64).reshape(4, 2) for _, c in mine])
        return fit_residuals(obj, img, camera)[0], len(mine)

    def fit_chessboard(self, found: ChessboardCorners, camera: PinholeCamera) -> F64 | None:
        """Residuals ``(N,)`` (px) of the board fitted to its chessboard corners; ``None`` below 6."""
        if found.ids.size < 6:
            return None
        return fit_residuals(self.chessboard_pts[found.ids], found.corners_px, camera)[0]


def _charuco_params(camera: PinholeCamera) -> cv2.aruco.CharucoParameters:
    p = cv2.aruco.CharucoParameters()
    p.cameraMatrix = camera.k
    p.distCoeffs = camera.d.reshape(1, 5)
    return p


def read_opencv_calibration(path: str | Path) -> PinholeCamera:
    """A camera calibration in OpenCV's FileStorage YAML (``camera_matrix``,
    ``distortion_coefficients``, ``image_width``, ``image_height``).

    Raises:
        PerceptionError: the file is missing or lacks these entries.
    """
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
    try:
        if not fs.isOpened():
            raise PerceptionError(f"{path}: not an OpenCV calibration file")
        k = fs.getNode("camera_matrix").mat()
        d = fs.getNode("distortion_coefficients").mat()
        if k is None or d is None:
            raise PerceptionError(f"{path}: needs camera_matrix and distortion_coefficients")
        w = int(fs.getNode("image_width").real() or 0)
        h = int(fs.getNode("image_height").real() or 0)
    finally:
        fs.release()
    return PinholeCamera(np.asarray(k, dtype=np.float64), np.asarray(d, dtype=np.float64).reshape(-1), w, h)
