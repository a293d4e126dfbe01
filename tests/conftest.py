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


# ------------------------------------------------------------------ short recorded runs (bag tests)
from dataclasses import dataclass  # noqa: E402

from amrdock.eval.stackrun import publish_initial_pose, start_stack_run  # noqa: E402
from amrdock.eval.viz import CameraFormat, add_recording_viz  # noqa: E402
from amrdock.messages import Image  # noqa: E402
from amrdock.runtime.recorder import Recorder  # noqa: E402
from amrdock.sim.simulator import SimOptions  # noqa: E402
from amrdock.stack.config import load_stack_config  # noqa: E402


@dataclass
class RecordedRun:
    bag: Path
    counts: dict[str, int]
    last_image: Image | None


def record_run(
    room: Scenario,
    bag: Path,
    *,
    seconds: float,
    camera: bool,
    camera_format: CameraFormat = CameraFormat.RAW,
    exclude: tuple[str, ...] = (),
    localizer: str = "scan_matcher",
) -> RecordedRun:
    """Record ``seconds`` of the amr-v1 stack standing at the room's centre."""
    config = load_stack_config("amr-v1").with_localizer(localizer)
    run = start_stack_run(room, config, seed=3, options=SimOptions(camera=camera, start="center"))
    bus = run.session.bus
    images: list[Image] = []
    bus.tap(lambda _t, m, _n: images.append(m) if isinstance(m, Image) else None)
    sizes = [m.size_m for m in room.dock_types[room.dock().type].markers]
    skip = add_recording_viz(
        bus, run.stack, run.session.sim.robot.footprint(), marker_sizes_m=sizes, camera_format=camera_format
    )
    with Recorder(bag, bus, exclude=(*skip, *exclude)) as rec:
        publish_initial_pose(bus, run.stack, room.start_pose("center"), std_xy_m=0.05, std_yaw_rad=0.02)
        run.session.scheduler.run_for(seconds)
    run.close()
    return RecordedRun(bag, dict(rec.counts), images[-1] if images else None)


@pytest.fixture(scope="session")
def bag_jpeg(room: Scenario, tmp_path_factory: pytest.TempPathFactory) -> RecordedRun:
    """2 s with the camera as JPEG, the scan matcher, ground truth, markers."""
    return record_run(
        room,
        tmp_path_factory.mktemp("bags") / "jpeg",
        seconds=2.0,
        camera=True,
        camera_format=CameraFormat.JPEG,
    )


@pytest.fixture(scope="session")
def bag_real(room: Scenario, tmp_path_factory: pytest.TempPathFactory) -> RecordedRun:
    """1.5 s as a real robot records it: no ``/ground_truth/*``, no camera, AMCL."""
    return record_run(
        room,
        tmp_path_factory.mktemp("bags") / "real",
        seconds=1.5,
        camera=False,
        exclude=("/ground_truth/",),
        localizer="amcl",
    )
