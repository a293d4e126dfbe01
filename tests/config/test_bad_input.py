"""Bad input gives one error naming the file, the key and the rule (never a traceback)."""

from __future__ import annotations

from pathlib import Path

import pytest

from amrdock.config import read_yaml
from amrdock.config.paths import prepare_new_path, prepare_output_dir, prepare_output_file
from amrdock.config.scenario import BUILTIN_SCENARIOS, load_scenario
from amrdock.errors import ConfigError
from amrdock.localization.params import load_localization_params
from amrdock.stack.config import load_stack_config

ROOM = Path(__file__).resolve().parents[2] / "src/amrdock/data/scenarios/benchmark_room-v1.yaml"


def _error(fn: object, *args: object) -> ConfigError:
    with pytest.raises(ConfigError) as info:
        fn(*args)  # type: ignore[operator]
    return info.value


@pytest.mark.parametrize(
    ("data", "rule"),
    [
        (b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR", "is a binary file (it has NUL bytes), not YAML text"),
        (b"id: \xff\xfe garbage\n", "is not UTF-8 text (byte 0xff at offset 4): not a YAML file"),
        (b"a: [1\n", "invalid YAML (line 2, column 1): expected ',' or ']'"),
        (
            b"a: !!python/object:os.system x\n",
            "invalid YAML (line 1, column 4): could not determine a constructor",
        ),
    ],
)
def test_unreadable_yaml_names_the_file(tmp_path: Path, data: bytes, rule: str) -> None:
    p = tmp_path / "bad.yaml"
    p.write_bytes(data)
    err = _error(read_yaml, p)
    assert err.file == str(p) and err.key == ""
    assert err.rule.startswith(rule)


@pytest.mark.parametrize(
    ("text", "key", "where"),
    [
        ("a: 1\nb: 2\na: 3\n", "a", "lines 1 and 3"),
        ("top:\n  x: 1\n  x: 2\n", "x", "lines 2 and 3"),
        ("a: {b: 1, b: 2}\n", "b", "line 1"),
    ],
)
def test_duplicate_keys_are_errors(tmp_path: Path, text: str, key: str, where: str) -> None:
    p = tmp_path / "dup.yaml"
    p.write_text(text)
    err = _error(read_yaml, p)
    assert (err.file, err.key) == (str(p), key)
    assert err.rule == f"duplicate key ({where}); a key may appear once in a mapping"


def test_merge_keys_may_be_overridden(tmp_path: Path) -> None:
    p = tmp_path / "merge.yaml"
    p.write_text("base: &b {x: 1, y: 2}\nuse:\n  <<: *b\n  x: 3\n")
    assert read_yaml(p)["use"] == {"x": 3, "y": 2}


def test_a_folder_is_not_a_yaml_file(tmp_path: Path) -> None:
    err = _error(read_yaml, tmp_path)
    assert (err.file, err.rule) == (str(tmp_path), "is a folder, not a file")


def test_every_builtin_yaml_has_unique_keys() -> None:
    for sid in BUILTIN_SCENARIOS:
        load_scenario(sid)
    for pid in ("thesis", "amr-v1"):
        load_stack_config(pid)


def _scenario_with(tmp_path: Path, old: str, new: str) -> Path:
    text = ROOM.read_text()
    assert old in text
    p = tmp_path / "room.yaml"
    p.write_text(text.replace(old, new, 1))
    return p


def test_binary_scenario_file(tmp_path: Path) -> None:
    p = tmp_path / "s.yaml"
    p.write_bytes(bytes(range(256)))
    err = _error(load_scenario, p)
    assert str(err) == f"{p}: is a binary file (it has NUL bytes), not YAML text"


def test_duplicate_key_in_a_scenario(tmp_path: Path) -> None:
    p = _scenario_with(tmp_path, "robot: amr-v1", "robot: amr-v1\nrobot: amr-v1")
    err = _error(load_scenario, p)
    assert (err.file, err.key) == (str(p), "robot") and err.rule.startswith("duplicate key (lines 8 and 9)")


def test_negative_world_size_is_blamed_on_world_size(tmp_path: Path) -> None:
    p = _scenario_with(tmp_path, "size: [10.0, 8.0]", "size: [-10.0, 8.0]")
    err = _error(load_scenario, p)
    assert (err.file, err.key) == (str(p), "world.size")
    assert err.rule == "both extents must be finite and > 0 m (got [-10.0, 8.0])"


def test_unknown_dictionary_is_rejected_at_load(tmp_path: Path) -> None:
    p = _scenario_with(tmp_path, "dictionary: DICT_5X5_250,", "dictionary: DICT_5X5_2500,")
    err = _error(load_scenario, p)
    assert err.file == str(p) and err.key.endswith(".markers[0].dictionary")
    assert err.rule == "unknown OpenCV dictionary 'DICT_5X5_2500'"


def test_marker_id_outside_its_dictionary_is_rejected_at_load(tmp_path: Path) -> None:
    p = _scenario_with(tmp_path, "{id: 7, dictionary: DICT_5X5_250,", "{id: 250, dictionary: DICT_5X5_250,")
    err = _error(load_scenario, p)
    assert err.file == str(p) and err.key.endswith(".markers[0].id")
    assert err.rule == "must be < 250, the size of DICT_5X5_250 (got 250)"


def test_unknown_robot_is_rejected_at_load(tmp_path: Path) -> None:
    p = _scenario_with(tmp_path, "robot: amr-v1", "robot: amr-v9")
    err = _error(load_scenario, p)
    assert (err.file, err.key) == (str(p), "robot")
    assert err.rule.startswith("unknown robot 'amr-v9' (no such robot file")


def test_ros_parameters_must_be_a_mapping(tmp_path: Path) -> None:
    p = tmp_path / "p.yaml"
    p.write_text("amcl:\n  ros__parameters: [1, 2]\n")
    err = _error(load_localization_params, p)
    assert (err.file, err.key, err.rule) == (str(p), "amcl.ros__parameters", "must be a mapping (got list)")


def test_binary_params_file(tmp_path: Path) -> None:
    p = tmp_path / "p.yaml"
    p.write_bytes(b"\xfe\xed\xfa\xce")
    err = _error(load_stack_config, p)
    assert err.file == str(p) and err.rule.startswith("is not UTF-8 text")


# ---- outputs, checked before a run


def test_output_file_in_a_folder_that_is_a_file(tmp_path: Path) -> None:
    (tmp_path / "f").write_text("x")
    err = _error(lambda: prepare_output_file(tmp_path / "f" / "out.json", key="--json"))
    assert (err.file, err.key) == (str(tmp_path / "f" / "out.json"), "--json")
    assert err.rule == f"cannot write: {tmp_path / 'f'} is a file, not a folder"


def test_output_file_that_is_a_folder(tmp_path: Path) -> None:
    err = _error(lambda: prepare_output_file(tmp_path, key="--json"))
    assert (err.file, err.key, err.rule) == (
        str(tmp_path),
        "--json",
        "is an existing folder; give a file name",
    )


def test_output_file_suffix(tmp_path: Path) -> None:
    err = _error(lambda: prepare_output_file(tmp_path / "w.pgm", key="OUT", suffixes=(".yaml", ".yml")))
    assert (err.key, err.rule) == ("OUT", "file name must end in .yaml or .yml")


def test_output_file_unwritable() -> None:
    err = _error(lambda: prepare_output_file("/proc/amrdock.json", key="--json"))
    assert (err.file, err.key) == ("/proc/amrdock.json", "--json") and err.rule.startswith("cannot write: ")


def test_output_checks_leave_nothing_behind(tmp_path: Path) -> None:
    existing = tmp_path / "keep.json"
    existing.write_text("kept")
    assert prepare_output_file(existing, key="--json").read_text() == "kept"
    assert not prepare_output_file(tmp_path / "new" / "x.json", key="--json").exists()
    assert list(prepare_output_dir(tmp_path / "out", key="--out").iterdir()) == []
    assert not prepare_new_path(tmp_path / "bag", key="--record").exists()


def test_new_path_refuses_to_overwrite(tmp_path: Path) -> None:
    err = _error(lambda: prepare_new_path(tmp_path, key="--record", what="recording"))
    assert (err.key, err.rule) == ("--record", "already exists; refusing to overwrite an existing recording")


def test_output_dir_unwritable() -> None:
    err = _error(lambda: prepare_output_dir("/proc/amrdock_out", key="--out"))
    assert err.key == "--out" and err.rule.startswith("cannot create the folder /proc/amrdock_out: ")
