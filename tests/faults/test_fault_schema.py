"""The scenario ``faults:`` block: valid entries load, bad ones name file, key and rule."""

from __future__ import annotations

from pathlib import Path

import pytest

from amrdock.config.faults import FaultKind, FaultPhase
from amrdock.config.scenario import load_scenario
from amrdock.errors import ConfigError

ROOM = Path(__file__).resolve().parents[2] / "src/amrdock/data/scenarios/benchmark_room-v1.yaml"


def _with_faults(tmp_path: Path, block: str) -> Path:
    p = tmp_path / "faulty.yaml"
    p.write_text(ROOM.read_text() + "\nfaults:\n" + block)
    return p


def test_valid_faults_load(tmp_path: Path) -> None:
    p = _with_faults(
        tmp_path,
        "  - {name: camera_blackout, phase: controlling, at_s: 0.5, duration_s: 1.5}\n"
        "  - {name: dock_moved, params: {dx_m: 0.05, dyaw_deg: 3.0}}\n",
    )
    sc = load_scenario(p)
    assert [f.name for f in sc.faults] == [FaultKind.CAMERA_BLACKOUT, FaultKind.DOCK_MOVED]
    assert sc.faults[0].phase is FaultPhase.CONTROLLING and sc.faults[0].duration_s == 1.5
    assert sc.faults[1].param("dx_m") == 0.05 and sc.faults[1].param("dy_m") == 0.0  # default


@pytest.mark.parametrize(
    ("block", "key", "rule"),
    [
        ("  - {name: camera_melted}\n", "faults[0].name", "must be one of"),
        ("  - {name: lidar_dead, params: {count: 7}}\n", "faults[0].params", "count must be within [1, 3]"),
        (
            "  - {name: lidar_dead, params: {lidar: 1}}\n",
            "faults[0].params",
            "lidar is not a parameter of lidar_dead",
        ),
        ("  - {name: camera_blackout, duration_s: -1}\n", "faults[0].duration_s", "must be > 0"),
        ("  - {name: camera_blackout, phase: docked}\n", "faults[0].phase", "must be one of"),
        ("  - {name: kidnap, at_s: .nan}\n", "faults[0].at_s", "must be finite"),
        ("  - {name: dock_moved, phase: controlling}\n", "faults[0].name", "takes no trigger"),
        ("  - {name: mannequin, when: 3}\n", "faults[0].when", "unknown"),
    ],
)
def test_bad_faults_name_file_key_and_rule(tmp_path: Path, block: str, key: str, rule: str) -> None:
    p = _with_faults(tmp_path, block)
    with pytest.raises(ConfigError) as info:
        load_scenario(p)
    err = info.value
    assert "faulty.yaml" in str(err.file)
    assert err.key == key, str(err)
    assert rule in err.rule, str(err)
