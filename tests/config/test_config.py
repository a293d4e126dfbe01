"""Every config error names the file, the dotted key and the rule."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import pytest

from amrdock.config import from_mapping, load_ros_params, rule
from amrdock.config.scenario import ObstacleKind, load_scenario
from amrdock.description import load_robot
from amrdock.errors import ConfigError


@dataclass(frozen=True, slots=True, kw_only=True)
class Inner:
    gain: float = field(default=1.0, metadata=rule(gt=0.0))


@dataclass(frozen=True, slots=True, kw_only=True)
class Params:
    alpha1: float = field(default=0.2, metadata=rule(ge=0.0))
    max_particles: int = field(default=2000, metadata=rule(ge=1))
    scan_topic: str = "scan"
    enabled: bool = True
    inner: Inner = field(default_factory=Inner)
    kind: ObstacleKind = ObstacleKind.WALL


def _write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "params.yaml"
    p.write_text(text, encoding="utf-8")
    return p


def _error(path: Path) -> ConfigError:
    with pytest.raises(ConfigError) as info:
        load_ros_params(path, {"amcl": Params})
    return info.value


def test_valid_file_loads_typed_frozen_values(tmp_path: Path) -> None:
    p = _write(
        tmp_path,
        "amcl:\n  ros__parameters:\n    use_sim_time: true\n    alpha1: 1\n    inner: {gain: 2.5}\n",
    )
    params = load_ros_params(p, {"amcl": Params})["amcl"]
    assert params.alpha1 == 1.0 and isinstance(params.alpha1, float)
    assert params.inner.gain == 2.5
    with pytest.raises(AttributeError):
        params.alpha1 = 3.0  # type: ignore[misc]


@pytest.mark.parametrize(
    ("text", "key", "rule_text"),
    [
        (
            "amcl:\n  ros__parameters:\n    alpha9: 1.0\n",
            "amcl.ros__parameters.alpha9",
            "unknown key",
        ),
        (
            "amcl:\n  ros__parameters:\n    alpha1: fast\n",
            "amcl.ros__parameters.alpha1",
            "must be a number",
        ),
        (
            "amcl:\n  ros__parameters:\n    alpha1: -0.5\n",
            "amcl.ros__parameters.alpha1",
            "must be >= 0.0",
        ),
        (
            "amcl:\n  ros__parameters:\n    max_particles: 1.5\n",
            "amcl.ros__parameters.max_particles",
            "must be an integer",
        ),
        (
            "amcl:\n  ros__parameters:\n    enabled: 1\n",
            "amcl.ros__parameters.enabled",
            "must be a bool",
        ),
        (
            "amcl:\n  ros__parameters:\n    inner: {gain: 0}\n",
            "amcl.ros__parameters.inner.gain",
            "must be > 0.0",
        ),
        (
            "amcl:\n  ros__parameters:\n    inner: {gane: 1}\n",
            "amcl.ros__parameters.inner.gane",
            "unknown key",
        ),
        (
            "amcl:\n  ros__parameters:\n    kind: lava\n",
            "amcl.ros__parameters.kind",
            "must be one of",
        ),
        (
            "amcl:\n  ros__parameters:\n    alpha1: .nan\n",
            "amcl.ros__parameters.alpha1",
            "must be finite",
        ),
        ("amlc:\n  ros__parameters: {}\n", "amlc", "unknown node"),
        ("amcl:\n  parameters: {}\n", "amcl", "ros__parameters"),
    ],
)
def test_errors_name_file_key_and_rule(tmp_path: Path, text: str, key: str, rule_text: str) -> None:
    p = _write(tmp_path, text)
    err = _error(p)
    assert err.file == str(p)
    assert err.key == key
    assert rule_text in err.rule
    assert str(p) in str(err) and key in str(err)


def test_missing_file_and_bad_yaml(tmp_path: Path) -> None:
    err = _error(tmp_path / "nope.yaml")
    assert "nope.yaml" in str(err) and "file not found" in str(err)
    err = _error(_write(tmp_path, "amcl: [unclosed\n"))
    assert "params.yaml" in str(err) and "invalid YAML (line" in str(err)


def test_required_key_is_reported() -> None:
    @dataclass(frozen=True, kw_only=True)
    class Needs:
        name: str

    with pytest.raises(ConfigError, match=r"f\.yaml: root\.name: required key is missing"):
        from_mapping(Needs, {}, file="f.yaml", prefix="root")


def _scenario_file(tmp_path: Path, edit: str, replacement: str) -> Path:
    src = Path(__file__).resolve().parents[2] / "src/amrdock/data/scenarios/benchmark_room-v1.yaml"
    text = src.read_text(encoding="utf-8")
    assert edit in text
    p = tmp_path / "scene.yaml"
    p.write_text(text.replace(edit, replacement), encoding="utf-8")
    return p


@pytest.mark.parametrize(
    ("edit", "replacement", "key", "rule_text"),
    [
        ("version: 1", "version: 2", "version", "must match"),
        ("id: benchmark_room-v1", "id: Room", "id", "versioned"),
        ("size: [10.0, 8.0]", "size: [10.0]", "world.size", "must have 2 elements"),
        (
            "pallet_s, center: [4.0, 0.6], size: [1.2, 0.8, 0.9]",
            "pallet_s, center: [4.0, 0.6], size: [1.2, 0.0, 0.9]",
            "world.boxes[4].size",
            "must be > 0",
        ),
        ("kind: rack}", "kind: shelf}", "world.boxes[3].kind", "must be one of"),
        ("type: aruco_vee3_v1, pose", "type: nope, pose", "docks", "not in dock_types"),
        (
            "center: [5.0, 4.0, 180.0]",
            "center: [50.0, 4.0, 180.0]",
            "starts.center",
            "outside the world",
        ),
        ("range_std_m: 0.01", "range_std_m: -0.01", "noise.lidar.range_std_m", "must be >= 0.0"),
        ("dropout_prob: 0.002", "dropuot_prob: 0.002", "noise.lidar.dropuot_prob", "unknown key"),
    ],
)
def test_scenario_errors_name_file_and_key(
    tmp_path: Path, edit: str, replacement: str, key: str, rule_text: str
) -> None:
    p = _scenario_file(tmp_path, edit, replacement)
    with pytest.raises(ConfigError) as info:
        load_scenario(p)
    assert info.value.file == str(p)
    assert info.value.key == key
    assert rule_text in info.value.rule


def test_unknown_scenario_and_robot_ids() -> None:
    with pytest.raises(ConfigError, match="not a built-in id"):
        load_scenario("moon_base-v1")
    with pytest.raises(ConfigError, match="not a built-in id"):
        load_robot("amr-v9")


def test_builtins_load(room, warehouse) -> None:
    assert room.id == "benchmark_room-v1" and warehouse.id == "warehouse-v1"
    assert set(warehouse.starts) == {
        "front_right",
        "front_near",
        "far_right",
        "building_center",
        "building_far_left",
    }
    assert {"aisle", "wall", "building"} <= set(warehouse.routes)
