"""Dock pose estimation: flip resolution, outlier gating, re-acquisition, timeout, filters."""

from __future__ import annotations

import math

import numpy as np
import pytest

from amrdock.config.scenario import Scenario
from amrdock.description import RobotDescription
from amrdock.eval.corner_study import CornerFrame, render_frames
from amrdock.geometry import SE2, SE3
from amrdock.perception import (
    Detection,
    DockPoseEstimator,
    DockPoseParams,
    FilterKind,
    PinholeCamera,
    Rig,
    dock_database_from_scenario,
    ippe_square,
    make_detector,
    marker_object_points,
)
from amrdock.perception.pose import se3_of

from .conftest import approach_poses


def _rig(sc: Scenario) -> Rig:
    return dock_database_from_scenario(sc).dock(sc.docks[0].id)[1].rig()


def _yaw_err_deg(est: SE2, true: SE2) -> float:
    return abs(math.degrees((true.inverse() * est).yaw))


def _synthetic(
    rig: Rig,
    camera: PinholeCamera,
    mount: SE3,
    contact_in_base: SE2,
    rng: np.random.Generator,
    noise_px: float,
) -> list[Detection]:
    rig_in_cam = mount.inverse() * se3_of(contact_in_base)
    out = []
    for m in rig.markers:
        uv = camera.project((rig_in_cam * m.in_rig).apply(marker_object_points(m.size_m)))
        out.append(Detection(m.marker_id, uv + rng.normal(0.0, noise_px, uv.shape), m.dictionary))
    return out


@pytest.fixture(scope="module")
def line_frames(room_single: Scenario) -> list[CornerFrame]:
    """The thesis's marker seen from the benchmark's moving line: 1 to 2.5 m, 10 deg off the axis."""
    return render_frames(
        room_single, approach_poses(room_single, list(np.linspace(1.0, 2.5, 20)), 10.0), seed=21
    )


def test_flip_frames_are_ambiguous_and_resolved_by_time(
    room_single: Scenario, line_frames: list[CornerFrame], camera: PinholeCamera, robot: RobotDescription
) -> None:
    """With 0.15 px of corner noise (a camera a little worse than the simulator's) a single
    0.15 m marker is ambiguous in about a third of the frames and the lowest reprojection
    error picks the flip in some; the estimator's hypotheses never report one."""
    rig = _rig(room_single)
    mount = robot.camera.optical_in_base
    det = make_detector("opencv_edge", "DICT_5X5_250")
    clean = [det.detect(fr.gray)[0] for fr in line_frames]
    contact = room_single.contact_in_map()
    naive_flips = reported_flips = ambiguous = 0
    for seed in range(4):
        rng = np.random.default_rng(seed)
        est = DockPoseEstimator(rig, camera, mount)
        for k, (fr, d) in enumerate(zip(line_frames, clean, strict=True)):
            noisy = Detection(d.marker_id, d.corners_px + rng.normal(0.0, 0.15, (4, 2)), d.dictionary)
            cands = est.measure([noisy], fr.base_in_map)
            ambiguous += len(cands) == 2
            naive_flips += _yaw_err_deg(SE2(*cands[0].z), contact) > 5.0
            out = est.update([noisy], now_s=k / 15.0, base_in_fixed=fr.base_in_map)
            assert out is not None
            reported_flips += _yaw_err_deg(out.contact_in_fixed, contact) > 5.0
    assert ambiguous >= 16  # the frames really are ambiguous ...
    assert naive_flips >= 4  # ... and picking the lowest reprojection error flips
    assert reported_flips == 0


def test_a_wrong_first_choice_is_corrected(
    room_single: Scenario, line_frames: list[CornerFrame], camera: PinholeCamera, robot: RobotDescription
) -> None:
    """Frame 0 is built so that the flipped pose is the exact, unambiguous solution."""
    rig = _rig(room_single)
    mount = robot.camera.optical_in_base
    det = make_detector("opencv_edge", "DICT_5X5_250")
    est = DockPoseEstimator(rig, camera, mount)
    contact = room_single.contact_in_map()
    first = line_frames[0]
    (d,) = det.detect(first.gray)
    flipped = ippe_square(d.corners_px, 0.15, camera)[1].marker_in_camera
    fake = Detection(7, camera.project(flipped.apply(marker_object_points(0.15))), "DICT_5X5_250")
    out = est.update([fake], now_s=0.0, base_in_fixed=first.base_in_map)
    assert out is not None and _yaw_err_deg(out.contact_in_fixed, contact) > 10.0
    errs = []
    for k, fr in enumerate(line_frames[1:], start=1):
        out = est.update(det.detect(fr.gray), now_s=k / 15.0, base_in_fixed=fr.base_in_map)
        assert out is not None
        errs.append(_yaw_err_deg(out.contact_in_fixed, contact))
    assert max(errs[1:]) < 1.0, errs  # re-decided by the second true frame


def test_the_angled_multi_marker_dock_is_never_ambiguous(
    room: Scenario, room_frames: list[CornerFrame], camera: PinholeCamera, robot: RobotDescription
) -> None:
    est = DockPoseEstimator(_rig(room), camera, robot.camera.optical_in_base)
    det = make_detector("opencv_edge", "DICT_5X5_250")
    for fr in room_frames:
        cands = est.measure(det.detect(fr.gray), fr.base_in_map)
        assert len(cands) == 1 and cands[0].n_markers >= 2


def _drive(
    est: DockPoseEstimator,
    rig: Rig,
    camera: PinholeCamera,
    mount: SE3,
    dock_in_map: SE2,
    steps: range,
    rng: np.random.Generator,
) -> list[SE2 | None]:
    out: list[SE2 | None] = []
    for k in steps:
        base = SE2(-1.0 - 0.02 * k, 0.03 * math.sin(k / 5.0), 0.01 * math.sin(k / 3.0))
        dets = _synthetic(rig, camera, mount, base.inverse() * dock_in_map, rng, 0.05)
        e = est.update(dets, now_s=k / 15.0, base_in_fixed=base)
        out.append(e.contact_in_fixed if e is not None else None)
    return out


def test_outliers_are_gated_and_a_moved_dock_is_reacquired(
    room: Scenario, camera: PinholeCamera, robot: RobotDescription
) -> None:
    rig = _rig(room)
    mount = robot.camera.optical_in_base
    prm = DockPoseParams()
    est = DockPoseEstimator(rig, camera, mount, prm)
    rng = np.random.default_rng(0)
    dock = SE2(0.0, 0.0, 0.0)
    _drive(est, rig, camera, mount, dock, range(20), rng)
    # one outlier frame: the dock seen 5 cm off
    (after,) = _drive(est, rig, camera, mount, SE2(0.05, 0.0, 0.0), range(20, 21), rng)
    assert after is not None and math.hypot(after.x, after.y) < 1e-3
    # the dock really moved: re-acquired after reject_reset frames, not before
    moved = SE2(0.05, 0.02, math.radians(2.0))
    track = _drive(est, rig, camera, mount, moved, range(21, 21 + prm.reject_reset + 3), rng)
    assert all(t is not None for t in track)
    first = track[0]
    last = track[-1]
    assert first is not None and last is not None
    assert math.hypot(first.x, first.y) < 2e-3
    assert math.hypot(last.x - moved.x, last.y - moved.y) < 1e-3


def test_detection_timeout_forgets_the_dock(
    room: Scenario, camera: PinholeCamera, robot: RobotDescription
) -> None:
    rig = _rig(room)
    mount = robot.camera.optical_in_base
    est = DockPoseEstimator(rig, camera, mount, DockPoseParams(timeout_s=0.5))
    rng = np.random.default_rng(1)
    _drive(est, rig, camera, mount, SE2(), range(5), rng)
    base = SE2(-1.0, 0.0, 0.0)
    held = est.update([], now_s=0.6, base_in_fixed=base)  # 0.33 s after the last detection: predicted
    assert held is not None and held.measurement is None and held.age_s == pytest.approx(0.6 - 4 / 15.0)
    assert est.update([], now_s=0.8, base_in_fixed=base) is None
    assert est.predicted_corners(base) is None  # forgotten, the tracker searches the full frame


def test_kalman_filter_beats_nav2s_exponential_filter_and_its_covariance_is_consistent(
    room_single: Scenario, camera: PinholeCamera, robot: RobotDescription
) -> None:
    """The single marker driving away from 1 m to 2.5 m with 0.05 px of corner noise: per-frame
    noise grows with distance; the Kalman filter weighs each frame by its covariance, the EMA
    (Nav2, coefficient 0.1) weighs the latest, noisiest frames most."""
    rig = _rig(room_single)
    mount = robot.camera.optical_in_base
    late: dict[FilterKind, float] = {}
    nees: list[float] = []
    for kind in (FilterKind.KALMAN, FilterKind.EMA, FilterKind.NONE):
        errs = []
        for seed in range(8):
            rng = np.random.default_rng(seed)
            est = DockPoseEstimator(rig, camera, mount, DockPoseParams(filter=kind, corner_sigma_px=0.05))
            for k in range(40):
                s = 1.0 + 1.5 * k / 39  # contact at the origin facing +x, markers 0.9 m ahead of it
                x, y = -s * math.cos(0.17), s * math.sin(0.17)
                base = SE2(x, y, math.atan2(-y, 0.9 - x))
                dets = _synthetic(rig, camera, mount, base.inverse(), rng, 0.05)
                e = est.update(dets, now_s=k / 15, base_in_fixed=base)
                assert e is not None
                c = e.contact_in_fixed
                if k >= 10:
                    errs.append(math.hypot(c.x, c.y))
                if kind is FilterKind.KALMAN:
                    v = np.array([c.x, c.y, c.yaw])
                    nees.append(float(v @ np.linalg.solve(e.covariance, v)))
        late[kind] = float(np.mean(errs))
    assert late[FilterKind.KALMAN] < 0.6 * late[FilterKind.EMA] < 0.6 * late[FilterKind.NONE]
    assert 1.0 < float(np.mean(nees)) < 5.0  # 3 DOF: the reported covariance is consistent
