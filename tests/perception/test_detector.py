"""Every registered detector on rendered frames; conventions, ROIs, registry errors."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from amrdock.config.scenario import Scenario
from amrdock.eval.corner_study import CornerFrame, render_frames
from amrdock.perception import (
    BUILTIN_DETECTORS,
    DetectorError,
    DetectorRegistry,
    MarkerDetector,
    RegistryError,
    Roi,
    make_detector,
    to_gray,
)
from amrdock.perception.detector import AprilTag3Detector, OpenCVDetector

from .conftest import approach_poses

# Corner tolerance (px, worst corner) per detector on the frames below; refined ones must be tight.
MAX_CORNER_ERR = {
    "opencv_none": 1.5,
    "ros2_aruco_baseline": 1.5,
    "opencv_contour": 1.8,
    "opencv_apriltag": 1.8,
    "opencv_subpix": 0.6,
    "apriltag3": 0.5,
    "opencv_edge": 0.2,
}


@pytest.fixture(scope="module")
def apriltag_room(room: Scenario) -> Scenario:
    """The default dock with its markers in DICT_APRILTAG_36h11 (for the AprilTag 3 backend)."""
    dt = room.dock_types[room.docks[0].type]
    markers = tuple(dataclasses.replace(m, dictionary="DICT_APRILTAG_36h11") for m in dt.markers)
    return dataclasses.replace(
        room, dock_types={room.docks[0].type: dataclasses.replace(dt, markers=markers)}
    )


@pytest.fixture(scope="module")
def apriltag_frames(apriltag_room: Scenario) -> list[CornerFrame]:
    return render_frames(apriltag_room, approach_poses(apriltag_room, [0.8, 1.6, 2.4], 8.0), seed=5)


def test_every_builtin_detector_has_a_tolerance() -> None:
    assert set(BUILTIN_DETECTORS) == set(MAX_CORNER_ERR)


@pytest.mark.parametrize("name", sorted(BUILTIN_DETECTORS))
def test_every_registered_detector_finds_ids_and_corners_in_opencv_order(
    name: str, room_frames: list[CornerFrame], apriltag_frames: list[CornerFrame]
) -> None:
    frames = apriltag_frames if name == "apriltag3" else room_frames
    dictionary = "DICT_APRILTAG_36h11" if name == "apriltag3" else "DICT_5X5_250"
    det = make_detector(name, dictionary)
    assert isinstance(det, MarkerDetector)
    assert det.name == name and det.dictionary == dictionary
    expected = found = 0
    for fr in frames:
        dets = {d.marker_id: d for d in det.detect(fr.gray)}
        assert set(dets) <= {7, 8, 9}  # no false ids
        for mid, true in fr.corners_true.items():
            expected += 1
            if mid in dets:
                found += 1
                err = np.linalg.norm(dets[mid].corners_px - true, axis=1)
                # TL, TR, BR, BL of the marker frame: a rotated order would be off by the marker size
                assert err.max() < MAX_CORNER_ERR[name], (name, mid, err)
    rate = found / expected
    assert rate >= (0.85 if name == "opencv_apriltag" else 1.0), rate


def test_edge_refinement_is_the_most_accurate_and_unbiased(room_frames: list[CornerFrame]) -> None:
    errs: dict[str, list[float]] = {}
    inward: dict[str, list[float]] = {}
    for name in ("opencv_none", "opencv_subpix", "opencv_edge"):
        det = make_detector(name, "DICT_5X5_250")
        for fr in room_frames:
            for d in det.detect(fr.gray):
                true = fr.corners_true.get(d.marker_id)
                if true is None:
                    continue
                e = d.corners_px - true
                errs.setdefault(name, []).extend(np.linalg.norm(e, axis=1))
                out = (true - true.mean(axis=0)) / np.linalg.norm(
                    true - true.mean(axis=0), axis=1, keepdims=True
                )
                inward.setdefault(name, []).append(-float(np.mean(np.sum(e * out, axis=1))))
    med = {k: float(np.median(v)) for k, v in errs.items()}
    bias = {k: float(np.mean(v)) for k, v in inward.items()}
    assert med["opencv_edge"] < 0.06
    assert med["opencv_edge"] < 0.4 * med["opencv_subpix"] < 0.4 * med["opencv_none"]
    assert bias["opencv_none"] > 0.3  # OpenCV's default pulls corners inward
    assert abs(bias["opencv_edge"]) < 0.03


def test_roi_search_returns_full_image_coordinates(room_frames: list[CornerFrame]) -> None:
    fr = room_frames[1]
    det = make_detector("opencv_edge", "DICT_5X5_250")
    full = {d.marker_id: d.corners_px for d in det.detect(fr.gray)}
    c = full[7]
    lo, hi = c.min(axis=0), c.max(axis=0)
    roi = Roi(int(lo[0]) - 20, int(lo[1]) - 20, int(hi[0]) + 21, int(hi[1]) + 21)
    part = {d.marker_id: d.corners_px for d in det.detect(fr.gray, roi)}
    assert set(part) == {7}
    np.testing.assert_allclose(part[7], c, atol=0.02)
    assert det.detect(fr.gray, Roi(700, 500, 800, 600)) == ()  # entirely outside the image


def test_to_gray_accepts_rgb_and_grey_and_rejects_other_shapes() -> None:
    rgb = np.zeros((4, 5, 3), dtype=np.uint8)
    rgb[..., 1] = 200
    g = to_gray(rgb)
    assert g.shape == (4, 5) and g.dtype == np.uint8 and int(g[0, 0]) == round(0.587 * 200)
    assert to_gray(g) is not None
    with pytest.raises(DetectorError, match="expected an"):
        to_gray(np.zeros((4, 5, 4), dtype=np.uint8))


def test_apriltag3_refuses_dictionaries_it_cannot_read() -> None:
    with pytest.raises(DetectorError, match="not supported by AprilTag 3"):
        AprilTag3Detector("DICT_5X5_250")
    with pytest.raises(DetectorError, match="not supported by AprilTag 3"):
        AprilTag3Detector("DICT_APRILTAG_16h5")  # pupil-apriltags 1.0.4 corrupts the heap freeing it


def test_registry_refuses_duplicates_and_names_the_known_detectors() -> None:
    reg = DetectorRegistry()
    assert set(reg) == set(BUILTIN_DETECTORS)
    reg.register("mine", lambda d: OpenCVDetector(d, name="mine"))
    assert reg.create("mine", "DICT_4X4_50").name == "mine"
    assert make_detector("mine", "DICT_4X4_50", registry=reg).dictionary == "DICT_4X4_50"
    with pytest.raises(RegistryError, match="already registered"):
        reg.register("opencv_edge", OpenCVDetector)
    with pytest.raises(RegistryError, match=r"unknown marker detector 'nope' \(known: .*opencv_edge"):
        make_detector("nope", "DICT_5X5_250")


def test_unknown_dictionary_is_a_config_error() -> None:
    from amrdock.errors import ConfigError

    with pytest.raises(ConfigError, match="unknown OpenCV dictionary"):
        make_detector("opencv_edge", "DICT_9X9_1")


def test_detector_rejects_non_grey_input(room_frames: list[CornerFrame]) -> None:
    det = make_detector("opencv_none", "DICT_5X5_250")
    with pytest.raises(DetectorError, match="uint8"):
        det.detect(room_frames[0].gray.astype(np.float32))  # type: ignore[arg-type]
