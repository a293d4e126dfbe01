"""Shared fixtures. Tests use the real MuJoCo, OpenCV and rosbags, never mocks."""

from __future__ import annotations

import os
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import pytest

from amrdock.config.scenario import Scenario, load_scenario
from amrdock.description import RobotDescription, load_robot

SHARED = Path(__file__).resolve().parents[2] / "shared"
TESTDATA = SHARED / "testdata"


def testdata(*parts: str) -> Path:
    """Path into ../shared/testdata, skipping the test when it is absent."""
    p = TESTDATA.joinpath(*parts)
    if not p.exists():
        pytest.skip(f"shared test data not available: {p}")
    return p


@pytest.fixture(scope="session")
def robot() -> RobotDescription:
    return load_robot("amr-v1")


@pytest.fixture(scope="session")
def room() -> Scenario:
    return load_scenario("benchmark_room-v1")


@pytest.fixture(scope="session")
def warehouse() -> Scenario:
    return load_scenario("warehouse-v1")
