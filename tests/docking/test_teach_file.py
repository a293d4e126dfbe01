"""The taught-docks file (round trip, file/key/rule errors), the taught target and the filter-reset
hook of the behaviour; the docking server's use of both, message in / message out."""

from __future__ import annotations

import math
from pathlib import Path
from typing import NoReturn

import numpy as np
import pytest

from amrdock.docking import DockingParams, DockingState, DockRobotGoal
from amrdock.docking.teach import (
    TaughtDock,
    TaughtDocks,
    load_taught_docks,
    taught_dock_from_observations,
    taught_docks_yaml,
    taught_target,
)
from amrdock.errors import ConfigError
from amrdock.geometry.se2 import SE2
from amrdock.geometry.se3 import quat_from_yaw
from amrdock.messages import Header, Quaternion, String, Time, Transform, TransformStamped, Vector3
from amrdock.stack.nodes.docking import PERCEPTION_RESET_TOPIC, DockingNode, DockingServerParams
from amrdock.stack.nodes.navigation import NavigateToPoseGoal
from amrdock.stack.nodes.perception import RESET_TOPIC
from amrdock.stack.tf import TfBuffer

from .dockworld import STAGING_IN_MAP, database
from .test_docking_behavior import world

GOOD = """\
amrdock_taught_docks: 1
docks:
  dock_1: {contact_in_base: [0.0004, -0.0012, -0.0052], spread: [0.0001, 0.0002, 0.0003], frames: 90, note: t}
"""


def _write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "docks.taught.yaml"
    p.write_text(text)
    return p


def test_taught_file_round_trips(tmp_path: Path) -> None:
    t = TaughtDocks(
        {
            "dock_1": TaughtDock(
                contact_in_base=(4e-4, -1.2e-3, -5.2e-3), spread=(1e-4, 2e-4, 3e-4), frames=90
            ),
            "dock_2": TaughtDock(contact_in_base=(0.0, 0.0, 0.01), note="re-taught after the dock moved"),
        }
    )
    back = load_taught_docks(_write(tmp_path, taught_docks_yaml(t)))
    assert dict(back.docks) == dict(t.docks)
    assert load_taught_docks(_write(tmp_path, GOOD)).docks["dock_1"].frames == 90


@pytest.mark.parametrize(
    ("text", "key", "rule"),
    [
        ("docks: {}\n", "amrdock_taught_docks", "required key is missing"),
        ("amrdock_taught_docks: 2\ndocks: {}\n", "amrdock_taught_docks", "must be <= 1"),
        ("amrdock_taught_docks: 1\ndocks: {}\n", "docks", "at least one taught dock"),
        ("amrdock_taught_docks: 1\n", "docks", "required key is missing"),
        (GOOD.replace("-0.0052]", "-0.52]"), "docks.dock_1.contact_in_base[2]", "must be >= -0.1"),
        (
            GOOD.replace("[0.0004, -0.0012, -0.0052]", "[0.0, 0.0]"),
            "docks.dock_1.contact_in_base",
            "3 elements",
        ),
        (GOOD.replace("spread: [0.0001", "spread: [-0.0001"), "docks.dock_1.spread[0]", "must be >= 0"),
        (GOOD.replace("frames: 90", "frames: 0"), "docks.dock_1.frames", "must be >= 1"),
        (GOOD.replace("note: t", "colour: red"), "docks.dock_1.colour", "unknown key"),
        (GOOD + "extra: 1\n", "extra", "unknown key"),
        ("[1, 2]\n", "", "must be a mapping"),
    ],
)
def test_bad_taught_files_name_file_key_and_rule(tmp_path: Path, text: str, key: str, rule: str) -> None:
    p = _write(tmp_path, text)
    with pytest.raises(ConfigError) as exc:
        load_taught_docks(p)
    assert exc.value.file == str(p)
    assert exc.value.key == key
    assert rule in exc.value.rule


def test_missing_taught_file_is_named(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="file not found"):
        load_taught_docks(tmp_path / "nope.taught.yaml")


def test_taught_target_puts_the_contact_at_the_taught_observation() -> None:
    contact = SE2(3.0, 1.0, 0.4)
    taught = TaughtDock(contact_in_base=(0.002, -0.003, math.radians(0.3)))
    base = taught_target(contact, taught)
    seen = base.inverse() * contact  # the contact in base_footprint once the robot is at the target
    assert seen.as_array() == pytest.approx(np.array(taught.contact_in_base), abs=1e-12)
    assert taught_target(contact, None) is contact


def test_observations_average_on_the_circle_with_their_spread() -> None:
    yaw = math.pi - 1e-3
    obs = np.array([[0.001, 0.0, yaw], [0.003, 0.002, -yaw], [np.nan, 0.0, 0.0]])
    t = taught_dock_from_observations(obs, note="n")
    assert t.frames == 2
    assert t.contact_in_base[:2] == pytest.approx((0.002, 0.001))
    assert abs(abs(t.contact_in_base[2]) - math.pi) < 1e-9  # not 0, the arithmetic mean
    assert t.spread == pytest.approx((0.001, 0.001, 1e-3), abs=1e-9)
    with pytest.raises(ValueError, match="no observation"):
        taught_dock_from_observations(np.full((2, 3), np.nan))


# --- the behaviour's reset hook and the docking server ---


def test_each_entry_into_initial_perception_is_counted() -> None:
    w = world(DockingParams(initial_perception_timeout_s=1.0, max_retries=1), visible=lambda _w: False)
    assert w.behavior.perception_entries == 0
    w.run(lambda c: c.feedback is not None and c.feedback.state is DockingState.INITIAL_PERCEPTION)
    assert w.behavior.perception_entries == 1
    w.run_to_end()  # not seen: search, retry (navigation, perception again), fail
    assert w.phases().count("INITIAL_PERCEPTION") == 2
    assert w.behavior.perception_entries == 2


def _node(params: DockingServerParams) -> DockingNode:
    """A docking server on a TF buffer holding the robot still at the staging pose (0..2 s)."""
    tf = TfBuffer()
    for k in range(200):
        for parent, child, p in (("odom", "base_footprint", STAGING_IN_MAP), ("map", "odom", SE2())):
            q = Quaternion.from_array(quat_from_yaw(p.yaw))
            head = Header(Time.from_ns(k * 10_000_000), parent)
            tf.set_transform(TransformStamped(head, child, Transform(Vector3(p.x, p.y, 0.0), q)))

    def navigate(goal: NavigateToPoseGoal, now_ns: int) -> NoReturn:
        raise AssertionError("no navigation in this test")

    return DockingNode(database(), tf, navigate, params)


def test_docking_server_resets_the_dock_filter_on_entering_initial_perception() -> None:
    node = _node(DockingServerParams())
    node.send_goal(DockRobotGoal(dock_id="dock_1", navigate_to_staging_pose=False), 0)
    resets = []
    for k in range(1, 20):
        for topic, msg in node.on_tick(k * 20_000_000):
            if topic == PERCEPTION_RESET_TOPIC:
                resets.append((k, msg))
    assert node.behavior.phase is DockingState.INITIAL_PERCEPTION
    assert len(resets) == 1 and resets[0][0] == 1  # once, on the tick the phase was entered
    assert isinstance(resets[0][1], String) and "INITIAL_PERCEPTION" in resets[0][1].data
    assert PERCEPTION_RESET_TOPIC == RESET_TOPIC


def test_docking_server_checks_the_taught_docks_against_the_database(tmp_path: Path) -> None:
    p = _write(tmp_path, GOOD.replace("dock_1:", "dock_9:"))
    with pytest.raises(ConfigError) as exc:
        _node(DockingServerParams(taught_file=str(p)))
    assert exc.value.file == str(p) and exc.value.key == "docks.dock_9" and "dock_1" in exc.value.rule
    node = _node(DockingServerParams(taught_file=str(_write(tmp_path, GOOD))))
    assert (
        node.taught_for(DockRobotGoal(dock_id="dock_1"))
        == load_taught_docks(tmp_path / "docks.taught.yaml").docks["dock_1"]
    )
    assert node.taught_for(DockRobotGoal(use_dock_id=False, dock_pose=SE2())) is None


def test_teach_cli_refuses_a_bad_existing_taught_file_before_running(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from amrdock.cli import main

    bad = _write(tmp_path, GOOD.replace("frames: 90", "frames: -1"))
    assert main(["teach", "--scenario", "benchmark_room_mount-v1", "--out", str(bad)]) == 1
    err = capsys.readouterr().err
    assert f"{bad}: docks.dock_1.frames: must be >= 1" in err
    assert main(["teach", "--scenario", "benchmark_room_mount-v1", "--dock", "nope", "--out", str(bad)]) == 1
    assert "no dock with id 'nope'" in capsys.readouterr().err
