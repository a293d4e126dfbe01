"""Real photos: OpenCV's ChArUco tutorial images with their calibration and reference corners.

Data: ../shared/testdata/opencv_aruco_charuco (see its README.txt). The upstream
reference corners ("gold") are OpenCV's own unrefined detections (integer
pixels, so they carry its inward bias); an independent sub-pixel reference
is derived here from the board's chessboard corners (X-junctions, which
``cornerSubPix`` locates without bias) through the board geometry.
"""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from amrdock.perception import PinholeCamera, Rig, RigMarker, make_detector, solve_rig

from .conftest import testdata as shared_testdata

DICT = "DICT_6X6_250"
PHOTOS = ("choriginal.jpg", "chocclusion_original.jpg", "singlemarkersoriginal.jpg")
CALIB = ("img_00.jpg", "img_01.jpg", "img_02.jpg", "img_03.jpg")


@pytest.fixture(scope="module")
def root() -> Path:
    return shared_testdata("opencv_aruco_charuco")


@pytest.fixture(scope="module")
def gold(root: Path) -> dict[str, dict[int, np.ndarray]]:
    raw = json.loads((root / "gold_marker_corners.json").read_text(encoding="utf-8"))
    return {
        name: {int(k): np.array(v, dtype=np.float64) for k, v in raw[name]["markers"].items()}
        for name in PHOTOS
    }


@pytest.fixture(scope="module")
def calibration(root: Path) -> PinholeCamera:
    fs = cv2.FileStorage(str(root / "params" / "tutorial_camera_charuco.yml"), cv2.FILE_STORAGE_READ)
    k = fs.getNode("camera_matrix").mat()
    d = fs.getNode("distortion_coefficients").mat().reshape(-1)
    fs.release()
    return PinholeCamera(np.asarray(k, dtype=np.float64), np.asarray(d, dtype=np.float64), 640, 480)


@pytest.fixture(scope="module")
def board() -> cv2.aruco.CharucoBoard:
    geo = {"squares": (5, 7), "square_m": 0.04, "marker_m": 0.02}  # board_geometry.json
    return cv2.aruco.CharucoBoard(
        geo["squares"],
        geo["square_m"],
        geo["marker_m"],
        cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_6X6_250),
    )


def _gray(root: Path, name: str) -> np.ndarray:
    sub = "calib_images" if name in CALIB else "detection"
    img = cv2.imread(str(root / sub / name), cv2.IMREAD_GRAYSCALE)
    assert img is not None
    return np.asarray(img)


def _board_markers(board: cv2.aruco.CharucoBoard) -> dict[int, np.ndarray]:
    return {
        int(i): np.asarray(o, dtype=np.float64)
        for i, o in zip(board.getIds().reshape(-1), board.getObjPoints(), strict=True)
    }


@pytest.mark.parametrize("name", PHOTOS)
def test_detected_ids_and_corners_match_the_reference(
    root: Path, gold: dict[str, dict[int, np.ndarray]], name: str
) -> None:
    img = _gray(root, name)
    ref = gold[name]
    unrefined = {d.marker_id: d.corners_px for d in make_detector("opencv_none", DICT).detect(img)}
    refined = {d.marker_id: d.corners_px for d in make_detector("opencv_edge", DICT).detect(img)}
    assert set(unrefined) == set(refined) == set(ref)
    cheb_none = np.concatenate([np.abs(unrefined[i] - ref[i]).max(axis=1) for i in ref])
    cheb_edge = np.concatenate([np.abs(refined[i] - ref[i]).max(axis=1) for i in ref])
    assert cheb_none.max() <= 1.0  # the upstream tolerance
    assert float(np.mean(cheb_edge <= 1.0)) >= 0.85 and cheb_edge.max() < 1.5
    # refined corners lie outside the reference: the reference carries OpenCV's inward bias
    outward = []
    for i in ref:
        out = ref[i] - ref[i].mean(axis=0)
        out /= np.linalg.norm(out, axis=1, keepdims=True)
        outward.append(float(np.mean(np.sum((refined[i] - ref[i]) * out, axis=1))))
    assert float(np.mean(outward)) > 0.3


@pytest.mark.parametrize("name", CALIB)
def test_edge_refined_corners_agree_best_with_the_chessboard(
    root: Path, calibration: PinholeCamera, board: cv2.aruco.CharucoBoard, name: str
) -> None:
    img = _gray(root, name)
    cc, cids, _, _ = cv2.aruco.CharucoDetector(board).detectBoard(img)
    assert cids is not None and len(cids) == 24
    plane = board.getChessboardCorners()[cids.reshape(-1)][:, :2].astype(np.float64)
    h, _ = cv2.findHomography(plane, calibration.undistort_px(cc.reshape(-1, 2)), 0)
    markers = _board_markers(board)
    med = {}
    for det in ("opencv_none", "opencv_subpix", "opencv_edge"):
        errs = []
        for d in make_detector(det, DICT).detect(img):
            ref = cv2.perspectiveTransform(markers[d.marker_id][:, :2].reshape(-1, 1, 2), h).reshape(4, 2)
            errs.extend(np.linalg.norm(calibration.undistort_px(d.corners_px) - ref, axis=1))
        med[det] = float(np.median(errs))
    assert med["opencv_edge"] < 0.6
    assert med["opencv_edge"] < med["opencv_subpix"] < med["opencv_none"]
    assert med["opencv_edge"] < 0.7 * med["opencv_none"]


@pytest.mark.parametrize("name", CALIB)
def test_board_pose_from_markers_is_consistent_with_the_calibration(
    root: Path, calibration: PinholeCamera, board: cv2.aruco.CharucoBoard, name: str
) -> None:
    img = _gray(root, name)
    rig = Rig(tuple(RigMarker.from_corners(i, DICT, c) for i, c in _board_markers(board).items()))
    dets = make_detector("opencv_edge", DICT).detect(img)
    sol = solve_rig(dets, rig, calibration)[0]
    assert sol.n_markers == 17 and sol.reproj_rms_px < 0.8
    assert 0.39 < float(np.linalg.norm(sol.rig_in_camera.translation)) < 0.47  # README: 0.41-0.46 m
    # OpenCV's own ChArUco pose from the interpolated chessboard corners, same calibration
    cc, cids, _, _ = cv2.aruco.CharucoDetector(board).detectBoard(img)
    objp = board.getChessboardCorners()[cids.reshape(-1)]
    ok, rvec, tvec = cv2.solvePnP(objp, cc, calibration.k, calibration.d)
    assert ok
    rot, _ = cv2.Rodrigues(rvec)
    cos = (float(np.trace(rot.T @ sol.rig_in_camera.rotation)) - 1.0) / 2.0
    assert np.degrees(np.arccos(min(1.0, cos))) < 0.3
    assert np.linalg.norm(tvec.reshape(3) - sol.rig_in_camera.translation) < 1.5e-3
    # and the marker-based pose predicts the chessboard corners it never saw
    pred = calibration.project(sol.rig_in_camera.apply(objp.astype(np.float64)))
    assert float(np.sqrt(np.mean(np.sum((pred - cc.reshape(-1, 2)) ** 2, axis=1)))) < 0.5
