"""IPPE (both solutions), joint and planar rig fits: exact on exact corners, right on rendered frames."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from amrdock.config.scenario import Scenario
from amrdock.description import RobotDescription
from amrdock.eval.corner_study import CornerFrame
from amrdock.geometry import SE2, SE3
from amrdock.geometry.se3 import rpy_to_matrix
from amrdock.perception import (
    Detection,
    PerceptionError,
    PinholeCamera,
    Rig,
    RigMarker,
    dock_database_from_scenario,
    ippe_square,
    make_detector,
    marker_object_points,
    pnp_iterative,
    solve_rig,
    solve_rig_planar,
)
from amrdock.perception.pose import _planar_residual, marker_yaw_in_camera, se2_of, se3_of

from .conftest import marker_in_camera

K = np.array([[415.69, 0.0, 319.5], [0.0, 415.69, 239.5], [0.0, 0.0, 1.0]])
CAM = PinholeCamera(K)


def _rot_err_deg(a: SE3, b: SE3) -> float:
    c = (float(np.trace(a.rotation.T @ b.rotation)) - 1.0) / 2.0
    return math.degrees(math.acos(max(-1.0, min(1.0, c))))


def _corners(pose: SE3, size: float, cam: PinholeCamera = CAM) -> np.ndarray:
    return cam.project(pose.apply(marker_object_points(size)))


def test_ippe_is_exact_for_an_upright_marker_facing_the_camera() -> None:
    """The dock case: marker rotation of exactly 180 deg about x. OpenCV 5.0's IPPE_SQUARE
    returns rotations tens of px off here; the flipped-frame call in ippe_square does not."""
    true = SE3(rpy_to_matrix(math.pi, 0.0, 0.016), np.array([-0.04, 0.0, 1.39]))
    img = _corners(true, 0.15)
    raw = cv2.solvePnPGeneric(
        marker_object_points(0.15), img.reshape(4, 1, 2), K, None, flags=cv2.SOLVEPNP_IPPE_SQUARE
    )
    raw_err = []
    for rv, tv in zip(raw[1], raw[2], strict=True):
        p, _ = cv2.projectPoints(marker_object_points(0.15), rv, tv, K, None)
        raw_err.append(float(np.abs(p.reshape(4, 2) - img).max()))
    sols = ippe_square(img, 0.15, CAM)
    assert len(sols) == 2
    assert sols[0].reproj_rms_px < 1e-6
    assert _rot_err_deg(sols[0].marker_in_camera, true) < 1e-6
    np.testing.assert_allclose(sols[0].marker_in_camera.translation, true.translation, atol=1e-9)
    assert min(raw_err) > 1e-3 or max(raw_err) > 1.0  # documents the OpenCV behaviour worked around


@settings(max_examples=60, deadline=None)
@given(
    roll=st.floats(-40, 40),
    pitch=st.floats(-50, 50),
    yaw=st.floats(-30, 30),
    x=st.floats(-0.3, 0.3),
    y=st.floats(-0.2, 0.2),
    z=st.floats(0.6, 3.0),
)
def test_one_ippe_solution_is_the_truth_for_exact_corners(
    roll: float, pitch: float, yaw: float, x: float, y: float, z: float
) -> None:
    r = rpy_to_matrix(math.radians(roll), math.radians(pitch), math.radians(yaw)) @ np.diag([1.0, -1.0, -1.0])
    true = SE3(r, np.array([x, y, z]))
    sols = ippe_square(_corners(true, 0.15), 0.15, CAM)
    assert 1 <= len(sols) <= 2
    assert sols[0].reproj_rms_px < 1e-6
    assert min(_rot_err_deg(s.marker_in_camera, true) for s in sols) < 1e-5
    assert sols == tuple(sorted(sols, key=lambda s: s.reproj_rms_px))


def _default_rig(room: Scenario) -> Rig:
    db = dock_database_from_scenario(room)
    return db.dock(room.docks[0].id)[1].rig()


def _dets(rig: Rig, rig_in_cam: SE3) -> list[Detection]:
    return [
        Detection(m.marker_id, _corners(rig_in_cam * m.in_rig, m.size_m), m.dictionary) for m in rig.markers
    ]


def test_planar_and_6dof_rig_fits_recover_the_truth_from_exact_corners(
    room: Scenario, robot: RobotDescription
) -> None:
    rig = _default_rig(room)
    mount = robot.camera.optical_in_base
    true_in_base = SE2(1.3, 0.12, math.radians(4.0))
    rig_in_cam = mount.inverse() * se3_of(true_in_base)
    dets = _dets(rig, rig_in_cam)
    planar = solve_rig_planar(dets, rig, CAM, mount)
    six = solve_rig(dets, rig, CAM)
    assert planar[0].n_markers == six[0].n_markers == 3
    got = planar[0].rig_in_base
    assert abs(got.x - true_in_base.x) < 1e-7 and abs(got.y - true_in_base.y) < 1e-7
    assert abs(got.yaw - true_in_base.yaw) < 1e-8
    assert planar[0].reproj_rms_px < 1e-5 and six[0].reproj_rms_px < 1e-5
    assert _rot_err_deg(six[0].rig_in_camera, rig_in_cam) < 1e-5
    # the angled rig has no planar flip: any other minimum reprojects far worse
    for sols in (planar, six):
        assert all(s.reproj_rms_px > 1.0 for s in sols[1:])


def test_planar_jacobian_matches_finite_differences(room: Scenario, robot: RobotDescription) -> None:
    rig = _default_rig(room)
    obj = np.concatenate([rig.corners_in_rig(i) for i in range(3)])
    b_in_c = robot.camera.optical_in_base.inverse()
    p = np.array([1.2, -0.1, 0.05])
    img = np.zeros((obj.shape[0], 2))
    res, jac = _planar_residual(p, obj, img, b_in_c, CAM)
    num = np.zeros_like(jac)
    for k in range(3):
        d = np.zeros(3)
        d[k] = 1e-6
        num[:, k] = (
            _planar_residual(p + d, obj, img, b_in_c, CAM)[0]
            - _planar_residual(p - d, obj, img, b_in_c, CAM)[0]
        ) / 2e-6
    np.testing.assert_allclose(jac, num, rtol=1e-5, atol=1e-4)
    assert res.shape == (2 * obj.shape[0],)


def test_rendered_markers_have_their_ids_and_true_poses(
    room: Scenario, room_frames: list[CornerFrame], camera: PinholeCamera, robot: RobotDescription
) -> None:
    rig = _default_rig(room)
    det = make_detector("opencv_edge", "DICT_5X5_250")
    mount = robot.camera.optical_in_base
    for fr in room_frames:
        dets = det.detect(fr.gray)
        assert {d.marker_id for d in dets} == set(fr.corners_true)
        sol = solve_rig_planar(dets, rig, camera, mount)[0]
        for d in dets:
            m = rig.markers[rig.find(d)]  # type: ignore[index]
            est = sol.rig_in_camera * m.in_rig
            true = marker_in_camera(room, fr, d.marker_id)
            assert np.linalg.norm(est.translation - true.translation) < 2e-3 * fr.distance_m
            assert abs(marker_yaw_in_camera(est) - marker_yaw_in_camera(true)) < math.radians(0.3)
        true_contact = fr.base_in_map.inverse() * room.contact_in_map()
        err = true_contact.inverse() * sol.rig_in_base
        assert math.hypot(err.x, err.y) < 3e-3 and abs(math.degrees(err.yaw)) < 0.2


def test_single_marker_ippe_on_rendered_frames(
    room_single: Scenario, single_frames: list[CornerFrame], camera: PinholeCamera
) -> None:
    det = make_detector("opencv_edge", "DICT_5X5_250")
    for fr in single_frames:
        (d,) = det.detect(fr.gray)
        assert d.marker_id == 7
        true = marker_in_camera(room_single, fr, 7)
        sols = ippe_square(d.corners_px, 0.15, camera)
        assert len(sols) == 2
        best = sols[0].marker_in_camera
        assert np.linalg.norm(best.translation - true.translation) < 4e-3 * fr.distance_m
        it = pnp_iterative(d.corners_px, 0.15, camera)
        assert (
            it is not None
            and np.linalg.norm(it.marker_in_camera.translation - true.translation) < 0.01 * fr.distance_m
        )


def test_rig_marker_from_board_corners_and_errors() -> None:
    c = np.array([[0.0, 0.0, 0.0], [0.02, 0.0, 0.0], [0.02, 0.02, 0.0], [0.0, 0.02, 0.0]])  # y down board
    m = RigMarker.from_corners(3, "DICT_6X6_250", c)
    np.testing.assert_allclose(m.in_rig.apply(marker_object_points(m.size_m)), c, atol=1e-12)
    assert m.size_m == pytest.approx(0.02)
    with pytest.raises(PerceptionError, match="not a square"):
        RigMarker.from_corners(3, "DICT_6X6_250", c * np.array([2.0, 1.0, 1.0]))
    with pytest.raises(PerceptionError, match="unique"):
        Rig((m, m))
    assert solve_rig_planar([], Rig((m,)), CAM, SE3()) == ()
    assert solve_rig([], Rig((m,)), CAM) == ()


def test_se2_se3_round_trip() -> None:
    p = SE2(0.3, -1.2, 2.5)
    q = se2_of(se3_of(p))
    assert (q.x, q.y) == pytest.approx((p.x, p.y)) and q.yaw == pytest.approx(p.yaw)
