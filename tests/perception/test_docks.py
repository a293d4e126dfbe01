"""The Nav2-format dock database: round trip, geometry, and every error names file and key."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from amrdock.config.scenario import BUILTIN_SCENARIOS, Scenario, load_scenario
from amrdock.errors import ConfigError
from amrdock.geometry import SE3
from amrdock.perception import dock_database_from_scenario, dock_database_yaml, load_dock_database


@pytest.mark.parametrize("scenario_id", BUILTIN_SCENARIOS)
def test_database_of_every_scenario_round_trips_through_yaml(tmp_path: Path, scenario_id: str) -> None:
    sc = load_scenario(scenario_id)
    db = dock_database_from_scenario(sc)
    p = tmp_path / "docks.yaml"
    p.write_text(dock_database_yaml(db), encoding="utf-8")
    back = load_dock_database(p)
    assert list(back.types) == list(db.types) and list(back.docks) == list(db.docks)
    for dock in sc.docks:
        name = dock.id
        inst, dtype = back.dock(name)
        assert inst.frame == "map" and inst.type == dock.type
        c = back.contact_in_frame(name)
        true = sc.contact_in_map(name)
        assert math.hypot(c.x - true.x, c.y - true.y) < 1e-9 and abs(c.yaw - true.yaw) < 1e-9
        for mk, entry in zip(sc.dock_types[dock.type].markers, dtype.markers, strict=True):
            assert (entry.id, entry.dictionary, entry.size_m) == (mk.id, mk.dictionary, mk.size_m)


def test_marker_to_contact_transforms_match_the_scenario_geometry(room: Scenario) -> None:
    db = dock_database_from_scenario(room)
    _, dtype = db.dock("dock_1")
    c = dtype.contact
    contact3 = SE3.from_xyz_rpy((c.x, c.y, 0.0), (0.0, 0.0, c.yaw))
    for mk, entry in zip(room.dock_types["aruco_vee3_v1"].markers, dtype.markers, strict=True):
        # marker in dock, recomputed from the database's contact-in-marker transform
        m = contact3 * entry.contact_in_marker.inverse()
        np.testing.assert_allclose(m.translation, mk.in_dock.translation, atol=1e-9)
        np.testing.assert_allclose(m.rotation, mk.in_dock.rotation, atol=1e-9)
    rig = dtype.rig()
    assert [m.marker_id for m in rig.markers] == [7, 8, 9]


GOOD = """\
docking_server:
  ros__parameters:
    controller_frequency: 50.0
    dock_plugins: [t1]
    t1:
      plugin: amrdock::ArucoMarkerDock
      contact_in_dock: [0.9, 0.0, 3.14159]
      markers:
        - {id: 7, dictionary: DICT_5X5_250, size_m: 0.15,
           contact_in_marker_xyz: [0.0, -0.35, 0.9], contact_in_marker_rpy: [1.5708, 0.0, -1.5708]}
    docks: [d1]
    d1: {type: t1, frame: map, pose: [0.3, 4.0, 0.0]}
"""

P = "docking_server.ros__parameters"


@pytest.mark.parametrize(
    ("edit", "replacement", "key", "rule_text"),
    [
        ("docks: [d1]", "docks: [d1, d2]", f"{P}.d2", "has no section"),
        ("dock_plugins: [t1]", "dock_plugins: [t1, t2]", f"{P}.t2", "has no section"),
        ("{type: t1,", "{type: t9,", f"{P}.d1.type", "not in dock_plugins"),
        ("controller_frequency", "controler_frequency", f"{P}.controler_frequency", "unknown key"),
        ("size_m: 0.15", "size_m: -0.15", f"{P}.t1.markers[0].size_m", "must be > 0.005"),
        ("DICT_5X5_250", "DICT_5X5_999", f"{P}.t1.markers[0].dictionary", "unknown OpenCV dictionary"),
        ("{id: 7,", "{id: 700,", f"{P}.t1.markers[0].id", "is not in DICT_5X5_250"),
        ("{id: 7,", "{idd: 7,", f"{P}.t1.markers[0].idd", "unknown key"),
        ("frame: map", "frame: ''", f"{P}.d1.frame", "must not be empty"),
        ("pose: [0.3, 4.0, 0.0]", "pose: [0.3, 4.0]", f"{P}.d1.pose", "must have 3 elements"),
        (
            "plugin: amrdock::ArucoMarkerDock",
            "plugin: opennav_docking::SimpleChargingDock",
            f"{P}.t1.plugin",
            "only",
        ),
        ("docks: [d1]", "docks: [t1]", f"{P}.docks", "both as dock type and dock"),
        ("docks: [d1]", "docks: []", f"{P}.docks", "at least one dock"),
        ("    docks: [d1]\n", "", f"{P}.docks", "required key is missing"),
    ],
)
def test_database_errors_name_file_dotted_key_and_rule(
    tmp_path: Path, edit: str, replacement: str, key: str, rule_text: str
) -> None:
    assert edit in GOOD
    p = tmp_path / "docks.yaml"
    p.write_text(GOOD.replace(edit, replacement), encoding="utf-8")
    with pytest.raises(ConfigError) as info:
        load_dock_database(p)
    assert info.value.file == str(p)
    assert info.value.key == key
    assert rule_text in info.value.rule


def test_duplicate_marker_ids_and_missing_files(tmp_path: Path) -> None:
    p = tmp_path / "docks.yaml"
    text = GOOD.replace(
        "        - {id: 7,",
        "        - {id: 7, dictionary: DICT_5X5_250, size_m: 0.1,"
        " contact_in_marker_xyz: [0, 0, 1], contact_in_marker_rpy: [0, 0, 0]}\n        - {id: 7,",
    )
    p.write_text(text, encoding="utf-8")
    with pytest.raises(ConfigError, match="unique per dictionary") as info:
        load_dock_database(p)
    assert info.value.key == f"{P}.t1.markers"
    with pytest.raises(ConfigError, match="file not found"):
        load_dock_database(tmp_path / "nope.yaml")
    p.write_text("docking_server: {}\n", encoding="utf-8")
    with pytest.raises(ConfigError, match="exactly one key, ros__parameters"):
        load_dock_database(p)


def test_good_file_loads_and_unknown_dock_is_named(tmp_path: Path) -> None:
    p = tmp_path / "docks.yaml"
    p.write_text(GOOD, encoding="utf-8")
    db = load_dock_database(p)
    inst, dtype = db.dock("d1")
    assert inst.pose == (0.3, 4.0, 0.0) and dtype.markers[0].size_m == 0.15
    with pytest.raises(ConfigError, match="no dock named 'd9'"):
        db.dock("d9")
