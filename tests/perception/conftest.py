"""Rendered frames shared by the perception tests (MuJoCo renders, no mocks)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from amrdock.config.scenario import Scenario, load_scenario
from amrdock.description import RobotDescription
from amrdock.eval.corner_study import CornerFrame, render_frames
from amrdock.geometry import SE2, SE3
from amrdock.perception import PinholeCamera
from conftest import testdata  # the root conftest's helper: skips without ../shared

__all__ = ["testdata"]


@pytest.fixture(scope="session")
def room_single() -> Scenario:
    return load_scenario("benchmark_room_single-v1")


@pytest.fixture(scope="session")
def camera(robot: RobotDescription) -> PinholeCamera:
    c = robot.camera
    return PinholeCamera(c.camera_matrix(), np.zeros(5), c.width, c.height)


def marker_in_camera(sc: Scenario, frame: CornerFrame, marker_id: int) -> SE3:
    """Ground truth pose of a dock marker in the frame's camera optical frame."""
    d = sc.docks[0].pose_se2
    dock3 = SE3.from_xyz_rpy((d.x, d.y, 0.0), (0.0, 0.0, d.yaw))
    mk = next(m for m in sc.dock_types[sc.docks[0].type].markers if m.id == marker_id)
    return frame.camera_in_map.inverse() * dock3 * mk.in_dock


def approach_poses(sc: Scenario, distances_m: list[float], angle_deg: float) -> list[SE2]:
    """Base poses ``distances_m`` behind the contact on a line at ``angle_deg`` to the dock axis,
    yawed at the dock origin."""
    contact = sc.contact_in_map()
    dock = sc.docks[0].pose_se2
    out = []
    for s in distances_m:
        a = math.radians(angle_deg)
        p = contact * SE2(-s * math.cos(a), s * math.sin(a), 0.0)
        out.append(SE2(p.x, p.y, math.atan2(dock.y - p.y, dock.x - p.x)))
    return out


@pytest.fixture(scope="session")
def room_frames(room: Scenario) -> list[CornerFrame]:
    """The default dock from 0.5 m to 2.5 m behind the contact, 0 and 12 deg off its axis."""
    poses = approach_poses(room, [0.5, 1.0, 1.7, 2.5], 0.0) + approach_poses(room, [0.8, 1.5, 2.3], 12.0)
    return render_frames(room, poses, seed=11)


@pytest.fixture(scope="session")
def single_frames(room_single: Scenario) -> list[CornerFrame]:
    """The thesis's single-marker dock at the staging pose and 1-2.5 m, 10 deg off its axis."""
    poses = [room_single.staging_in_map(), *approach_poses(room_single, [1.0, 1.75, 2.5], 10.0)]
    return render_frames(room_single, poses, seed=12)
