"""Image to messages: amrdock's pipeline and the ros2_aruco baseline on rendered frames."""

from __future__ import annotations

import math

import numpy as np

from amrdock.config.scenario import Scenario
from amrdock.description import RobotDescription
from amrdock.eval.corner_study import CornerFrame
from amrdock.messages import CameraInfo, Header, Image, Time
from amrdock.perception import (
    DockPerceptionNode,
    MarkerDockPipeline,
    PinholeCamera,
    PipelineParams,
    Ros2ArucoBaseline,
    dock_database_from_scenario,
)
from amrdock.perception.pose import marker_yaw_in_camera

from .conftest import marker_in_camera


def _info(camera: PinholeCamera) -> CameraInfo:
    p = np.zeros((3, 4))
    p[:, :3] = camera.k
    return CameraInfo(
        Header(Time(), "camera_optical"),
        480,
        640,
        "plumb_bob",
        np.zeros(5),
        camera.k.reshape(-1),
        np.eye(3).reshape(-1),
        p.reshape(-1),
    )


def _image(gray: np.ndarray, t_s: float) -> Image:
    rgb = np.repeat(gray[:, :, None], 3, axis=2)
    return Image(Header(Time.from_ns(round(t_s * 1e9)), "camera_optical"), 480, 640, "rgb8", 0, 1920, rgb)


def test_node_publishes_ros2_aruco_messages_and_dock_poses(
    room: Scenario, room_frames: list[CornerFrame], camera: PinholeCamera, robot: RobotDescription
) -> None:
    _, dtype = dock_database_from_scenario(room).dock("dock_1")
    node = DockPerceptionNode(dtype, robot.camera.optical_in_base, fixed_frame="map")
    fr = room_frames[1]
    out = None
    for k in range(4):  # the same frame four times: tracked after the first
        out = node.on_image(_image(fr.gray, k / 15), _info(camera), fr.base_in_map)
    assert out is not None
    m = out.aruco_markers
    assert m.header.frame_id == "camera_optical" and m.marker_ids == (7, 8, 9)
    assert out.aruco_poses.header.frame_id == "camera_optical" and len(out.aruco_poses.poses) == 3
    for mid, pose in zip(m.marker_ids, m.poses, strict=True):
        true = marker_in_camera(room, fr, mid)
        p = np.array([pose.position.x, pose.position.y, pose.position.z])
        assert np.linalg.norm(p - true.translation) < 3e-3
    assert out.dock_poses.header.frame_id == "map" and len(out.dock_poses.poses) == 1
    dp = out.dock_pose
    assert dp is not None and dp.header.frame_id == "map"
    truth = room.contact_in_map()
    assert math.hypot(dp.pose.pose.position.x - truth.x, dp.pose.pose.position.y - truth.y) < 2e-3
    cov = dp.pose.covariance.reshape(6, 6)
    assert np.all(np.linalg.eigvalsh(cov) > 0) and cov[0, 0] < 1e-5 and cov[5, 5] < 1e-4
    assert not out.result.full_frame  # ROI tracking after the first frame


def test_pipeline_and_baseline_on_the_thesis_marker(
    room_single: Scenario, single_frames: list[CornerFrame], camera: PinholeCamera, robot: RobotDescription
) -> None:
    _, dtype = dock_database_from_scenario(room_single).dock("dock_1")
    mount = robot.camera.optical_in_base
    ours = MarkerDockPipeline(dtype, camera, mount)
    base = Ros2ArucoBaseline(dtype, camera, mount)
    truth = room_single.contact_in_map()
    ours_err, base_err = [], []
    for k, fr in enumerate(single_frames):
        a = ours.process(fr.gray, now_s=k / 15, base_in_fixed=fr.base_in_map)
        b = base.process(fr.gray, now_s=k / 15, base_in_fixed=fr.base_in_map)
        assert set(a.marker_poses) == set(b.marker_poses) == {7}
        assert a.estimate is not None and b.estimate is not None
        for res, errs in ((a, ours_err), (b, base_err)):
            e = truth.inverse() * res.estimate.contact_in_fixed  # type: ignore[union-attr]
            errs.append(math.hypot(e.x, e.y))
        true_m = marker_in_camera(room_single, fr, 7)
        assert abs(marker_yaw_in_camera(a.marker_poses[7]) - marker_yaw_in_camera(true_m)) < math.radians(1.0)
    assert max(ours_err) < 0.02
    assert np.mean(base_err) > 3 * np.mean(ours_err)  # the thesis's pipeline, measured


def test_pipeline_searches_the_roi_after_a_detection_and_the_full_frame_otherwise(
    room_single: Scenario, single_frames: list[CornerFrame], camera: PinholeCamera, robot: RobotDescription
) -> None:
    _, dtype = dock_database_from_scenario(room_single).dock("dock_1")
    mount = robot.camera.optical_in_base
    fr = single_frames[1]
    ours = MarkerDockPipeline(dtype, camera, mount)
    first = ours.process(fr.gray, now_s=0.0, base_in_fixed=fr.base_in_map)
    tracked = ours.process(fr.gray, now_s=1 / 15, base_in_fixed=fr.base_in_map)
    assert first.full_frame and set(first.marker_poses) == {7}
    assert not tracked.full_frame and set(tracked.marker_poses) == {7}
    blank = ours.process(np.zeros_like(fr.gray), now_s=2 / 15, base_in_fixed=fr.base_in_map)
    assert blank.full_frame and blank.detections == ()  # the ROI found nothing: full frame
    ours.reset()
    assert ours.process(fr.gray, now_s=3 / 15, base_in_fixed=fr.base_in_map).full_frame
    untracked = MarkerDockPipeline(dtype, camera, mount, PipelineParams(tracking=False))
    for k in range(2):
        res = untracked.process(fr.gray, now_s=k / 15, base_in_fixed=fr.base_in_map)
        assert res.full_frame and set(res.marker_poses) == {7}
