"""The camera as real robots have it: lens distortion, calibration error, image formation.

Real MuJoCo renders, real OpenCV detection; the real-photo comparison reads the
ChArUco photos in ../shared/testdata (skipped when absent).
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from amrdock.config.scenario import CameraNoise, Scenario, load_scenario
from amrdock.errors import ConfigError
from amrdock.geometry import SE2
from amrdock.messages import CameraInfo, Image
from amrdock.perception.camera import PinholeCamera
from amrdock.perception.detector import for_camera, make_detector, to_gray
from amrdock.perception.image_ops import remap_linear
from amrdock.sim.camera_model import LensModel
from amrdock.sim.image_formation import REAL_FORMATION, ImageFormation
from amrdock.sim.sensors import CameraSensor
from amrdock.sim.session import make_session
from amrdock.sim.simulator import SimOptions
from conftest import testdata as shared_testdata

WIDE = (-0.3, 0.09, 0.0005, -0.0003, 0.0)  # camera_real's lens


def _with_camera(sc: Scenario, **kw: object) -> Scenario:
    cam = dataclasses.replace(sc.noise.camera, **kw)  # type: ignore[arg-type]
    return dataclasses.replace(sc, noise=dataclasses.replace(sc.noise, camera=cam))


def _grab(sc: Scenario, pose: SE2) -> tuple[np.ndarray, CameraInfo, CameraSensor]:
    """One frame at ``pose``: the image, the published CameraInfo and the sensor."""
    session = make_session(sc, options=SimOptions(camera=True, start_pose=pose))
    images: list[Image] = []
    infos: list[CameraInfo] = []
    session.bus.subscribe("/camera/image_raw", images.append)  # type: ignore[arg-type]
    session.bus.subscribe("/camera/camera_info", infos.append)  # type: ignore[arg-type]
    try:
        assert session.camera is not None
        session.camera.tick(session.sim.now_ns)
        return images[-1].data, infos[-1], session.camera
    finally:
        session.close()


def _corners(gray: np.ndarray, camera: PinholeCamera | None = None) -> dict[int, np.ndarray]:
    det = make_detector("opencv_edge", "DICT_5X5_250")
    if camera is not None:
        det = for_camera(det, camera)
    return {d.marker_id: d.corners_px for d in det.detect(gray)}


# the staging pose, and off to one side turned away so that markers sit near the image edge
POSES = [SE2(0.0, 0.0, 0.0), SE2(0.7, -0.2, -0.35)]


@pytest.mark.parametrize("offset", POSES, ids=["centre", "edge"])
def test_distortion_round_trips_to_the_pinhole_render(room: Scenario, offset: SE2) -> None:
    """Undistorting the rendered distorted image with the true coefficients reproduces the
    pinhole render: the same corners within 0.1 px (opencv_edge on both images)."""
    pose = room.staging_in_map() * offset
    quiet = _with_camera(room, pixel_std=0.0)
    pinhole, _, _ = _grab(quiet, pose)
    distorted, _, sensor = _grab(_with_camera(quiet, distortion=WIDE), pose)
    assert sensor.lens.render_width > 640 and sensor.lens.render_height > 480  # wider render, no border
    assert distorted[:3].min() < 250 and distorted[:, :3].max() > 0  # the image edges hold scene, not fill
    true = PinholeCamera(sensor.true_k, sensor.true_d)
    u, v = np.meshgrid(np.arange(640.0), np.arange(480.0))
    src = true.distort_px(np.stack([u, v], axis=-1)).astype(np.float32)
    undistorted = remap_linear(distorted, src[..., 0], src[..., 1])
    ref = _corners(to_gray(pinhole))
    back = _corners(to_gray(undistorted))
    raw = _corners(to_gray(distorted))
    assert ref and set(back) == set(ref)
    worst = max(float(np.linalg.norm(back[i] - ref[i], axis=1).max()) for i in ref)
    assert worst < 0.1, worst
    moved = max(float(np.linalg.norm(raw[i] - ref[i], axis=1).max()) for i in ref if i in raw)
    assert moved > 1.0  # the lens really distorts (so the round trip can fail)


def test_edge_refinement_through_the_lens_matches_the_pinhole_corners(room: Scenario) -> None:
    """opencv_edge given the calibrated lens fits straight edges in ideal pixels: its
    undistorted corners on the distorted image match the pinhole render's within 0.1 px,
    where fitting straight lines to the curved edges in the image is off by more."""
    pose = room.staging_in_map() * POSES[1]
    quiet = _with_camera(room, pixel_std=0.0)
    pinhole, _, _ = _grab(quiet, pose)
    distorted, _, sensor = _grab(_with_camera(quiet, distortion=WIDE), pose)
    lens = PinholeCamera(sensor.true_k, sensor.true_d)
    ref = _corners(to_gray(pinhole))
    aware = {i: lens.undistort_px(c) for i, c in _corners(to_gray(distorted), lens).items()}
    naive = {i: lens.undistort_px(c) for i, c in _corners(to_gray(distorted)).items()}
    assert set(aware) == set(ref)
    assert max(float(np.linalg.norm(aware[i] - ref[i], axis=1).max()) for i in ref) < 0.1
    assert max(float(np.linalg.norm(naive[i] - ref[i], axis=1).max()) for i in ref) > 0.3


def test_undistortion_is_exact_at_the_corners_of_a_wide_lens() -> None:
    k = np.array([[415.7, 0.0, 319.5], [0.0, 415.7, 239.5], [0.0, 0.0, 1.0]])
    cam = PinholeCamera(k, np.array(WIDE))
    px = np.array([[0.0, 0.0], [639.0, 479.0], [0.0, 479.0], [320.0, 240.0], [600.0, 20.0]])
    ideal = cam.undistort_px(px)
    np.testing.assert_allclose(cam.distort_px(ideal), px, atol=1e-9)
    assert np.abs(ideal[0] - px[0]).max() > 50.0  # far from the identity at the corner


def test_the_stack_sees_the_calibration_and_the_truth_stays_true(room: Scenario) -> None:
    sc = _with_camera(
        room,
        distortion=WIDE,
        calibration_focal_error=0.003,
        calibration_principal_error_px=(1.2, -0.9),
        calibration_distortion_residual=0.1,
    )
    pose = room.staging_in_map()
    img, info, sensor = _grab(_with_camera(sc, pixel_std=0.0), pose)
    spec = sensor.spec
    k_true = spec.camera_matrix()
    np.testing.assert_array_equal(sensor.true_k, k_true)
    np.testing.assert_array_equal(sensor.true_d, np.array(WIDE))
    k = info.k.reshape(3, 3)
    assert k[0, 0] / k_true[0, 0] == pytest.approx(1.003) and k[1, 1] / k_true[1, 1] == pytest.approx(1.003)
    assert (k[0, 2] - k_true[0, 2], k[1, 2] - k_true[1, 2]) == pytest.approx((1.2, -0.9))
    np.testing.assert_allclose(info.d, 1.1 * np.array(WIDE))
    # the image is formed with the truth: the detected corners are where the true lens puts
    # the true corners, not where the published calibration would
    from amrdock.eval.corner_study import true_corners

    session = make_session(sc, options=SimOptions(camera=False, start_pose=pose))
    cam_in_map = session.sim.camera_optical_in_map()
    session.close()
    truth = true_corners(sc, cam_in_map, PinholeCamera(sensor.true_k, sensor.true_d, spec.width, spec.height))
    published = true_corners(sc, cam_in_map, PinholeCamera.from_camera_info(info))
    found = _corners(to_gray(img), PinholeCamera.from_camera_info(info))
    common = [i for i in truth if i in found and i in published]
    assert len(common) >= 2
    err_true = max(float(np.linalg.norm(found[i] - truth[i], axis=1).max()) for i in common)
    err_pub = max(float(np.linalg.norm(found[i] - published[i], axis=1).max()) for i in common)
    assert err_true < 0.15 and err_pub > 1.0, (err_true, err_pub)


def test_image_formation_is_seeded_and_costs_milliseconds(room: Scenario) -> None:
    noise = dataclasses.replace(room.noise.camera, **REAL_FORMATION)  # type: ignore[arg-type]
    img = np.full((480, 640, 3), 200, dtype=np.uint8)
    img[:, 320:] = 20
    a = ImageFormation(noise, img.shape, np.random.default_rng(3)).apply(img)  # type: ignore[arg-type]
    form = ImageFormation(noise, img.shape, np.random.default_rng(3))  # type: ignore[arg-type]
    b = form.apply(img)
    np.testing.assert_array_equal(a, b)
    assert 0.0 < form.last_ms < 200.0
    assert np.abs(a.astype(int) - img).mean() > 0.5  # noise and JPEG changed it
    # blurred in linear light and encoded: the edge's half-level crossing moves to the dark side
    row = a[240].astype(float).mean(axis=1) if a.ndim == 3 else a[240]
    mid = (200 + 20) / 2
    assert row[320] > mid  # the first dark column is lifted above half way
    # no blur, no noise, display gamma: the identity
    clean = dataclasses.replace(noise, blur_sigma_px=0.0, pixel_std=0.0, shot_noise=0.0, jpeg_quality=0)
    out = ImageFormation(clean, img.shape, np.random.default_rng(0)).apply(img)  # type: ignore[arg-type]
    assert np.abs(out.astype(int) - img).max() <= 1


def test_rolling_shutter_shears_the_image_while_turning(robot) -> None:  # type: ignore[no-untyped-def]
    lens = LensModel.build(robot.camera, (0.0,) * 5)
    line_s = 3e-5
    w = 0.5  # rad/s about the optical y axis (the base turning)
    mx, _ = lens.rolling_maps(np.zeros(3), np.array([0.0, w, 0.0]), line_s, 1.5)
    shift = float(mx[-1, 320] - mx[0, 320])
    f = float(lens.k[0, 0])
    assert shift == pytest.approx(f * w * line_s * (lens.height - 1), rel=0.02)  # first-order rotation
    still_x, _ = lens.rolling_maps(np.zeros(3), np.zeros(3), line_s, 1.5)
    np.testing.assert_allclose(still_x, lens.ray_x * f + lens.k[0, 2], atol=1e-3)


def test_real_formation_matches_the_real_photos_within_30_percent(room: Scenario) -> None:
    """opencv_edge's board-fit residual p50 on the sim (REAL_FORMATION, 12 frames) is within
    30 % of the real ChArUco photos' (same definition: markers fitted as one rigid body)."""
    root = shared_testdata("opencv_aruco_charuco")
    from amrdock.eval.corner_study import run_corner_study, run_dataset_study

    real = next(r for r in run_dataset_study(root, methods=("opencv_edge",)) if r["method"] == "opencv_edge")
    sc = _with_camera(room, **REAL_FORMATION)
    sim = next(
        r
        for r in run_corner_study(sc, methods=("opencv_edge",), frames=12, seed=0)
        if r["condition"] == "all"
    )
    real_p50 = real["fit_residual_px"]["p50"]
    sim_p50 = sim["fit_residual_px"]["p50"]
    assert real_p50 > 0.2  # real corners are far worse than the clean render's 0.03 px
    assert abs(sim_p50 - real_p50) <= 0.3 * real_p50, (sim_p50, real_p50)
    chess = next(r for r in run_dataset_study(root, methods=()) if r["method"] == "chessboard")
    assert real_p50 > 2.0 * chess["fit_residual_px"]["p50"]  # the 2.5-3x


def test_camera_real_scenario_uses_the_real_formation() -> None:
    cam = load_scenario("benchmark_room_camera_real-v1").noise.camera
    for key, value in REAL_FORMATION.items():
        assert getattr(cam, key) == value, key
    assert cam.distortion[0] == pytest.approx(-0.3)
    assert cam.calibration_focal_error == pytest.approx(0.003)
    assert math.hypot(*cam.calibration_principal_error_px) == pytest.approx(1.5)
    assert cam.calibration_distortion_residual == pytest.approx(0.1)


@pytest.mark.parametrize(
    ("key", "value", "rule"),
    [
        ("distortion", [-0.3, 0.0, 0.0, 0.0, 0.0], "must increase out to r = 1.5"),
        ("distortion", [-0.3, 0.09], "must have 5 elements"),
        ("jpeg_quality", 101, "must be <= 100"),
        ("calibration_focal_error", 0.5, "must be <= 0.1"),
        ("rolling_shutter_line_s", -1e-5, "must be >= 0.0"),
        ("calibration_principal_error_px", [1.0], "must have 2 elements"),
        ("gamma", "srgb", "must be a number"),
        ("lens", "wide", "lens"),
    ],
)
def test_bad_camera_noise_keys_name_file_key_and_rule(
    tmp_path: Path, key: str, value: object, rule: str
) -> None:
    src = (
        Path(__file__).resolve().parents[2] / "src/amrdock/data/scenarios/benchmark_room_camera_real-v1.yaml"
    )
    data = yaml.safe_load(src.read_text(encoding="utf-8"))
    data["noise"]["camera"][key] = value
    bad = tmp_path / "bad_camera.yaml"
    bad.write_text(yaml.safe_dump(data), encoding="utf-8")
    with pytest.raises(ConfigError) as exc:
        load_scenario(bad)
    text = str(exc.value)
    assert "bad_camera.yaml" in text and f"noise.camera.{key}" in text and rule in text, text


def test_default_camera_noise_is_a_pinhole_with_exact_camera_info(room: Scenario) -> None:
    assert room.noise.camera == dataclasses.replace(CameraNoise(), pixel_std=room.noise.camera.pixel_std)
    _, info, sensor = _grab(room, room.staging_in_map())
    np.testing.assert_array_equal(info.k.reshape(3, 3), sensor.spec.camera_matrix())
    assert not np.any(info.d) and sensor.formation is None and not sensor.lens.distorted
