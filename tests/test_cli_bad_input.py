"""The command line on bad input: one ``amrdock: error: FILE: KEY: RULE`` line, exit 1, and
outputs checked before any run (so nothing long runs only to fail at its end)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from amrdock.cli import main
from amrdock.maps import OccupancyGrid, save_map

FLASER = "FLASER 5 1.0 2.0 1.5 3.0 4.0 {x} 2.5 0.5 {x} 2.5 0.5 {t} host {t}\n"


def _err(capsys: pytest.CaptureFixture[str]) -> str:
    captured = capsys.readouterr()
    lines = [x for x in captured.err.strip().splitlines() if not x.startswith(".. ")]  # bench progress
    assert len(lines) == 1 and lines[0].startswith("amrdock: error: "), captured.err
    return lines[0].removeprefix("amrdock: error: ")


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (
            ["map", "export", "--scenario", "benchmark_room-v1", "{tmp}/w.pgm"],
            "{tmp}/w.pgm: OUT: file name must end in .yaml or .yml",
        ),
        (
            ["map", "export", "--scenario", "benchmark_room-v1", "{tmp}/d.yaml"],
            "{tmp}/d.yaml: OUT: is an existing folder; give a file name",
        ),
        (
            ["map", "export", "--scenario", "benchmark_room-v1", "{tmp}/f/w.yaml"],
            "{tmp}/f/w.yaml: OUT: cannot write: {tmp}/f is a file, not a folder",
        ),
        (
            ["map", "export", "--scenario", "benchmark_room-v1", "--resolution", "0.0001", "{tmp}/w.yaml"],
            "<command line>: --resolution: 0.0001 m gives 120000 x 100000 = 12,000,000,000 cells"
            " for 12 x 10 m; at most 50,000,000 (use a resolution of at least 0.0016 m)",
        ),
        (
            ["urdf", "{tmp}/f/robot.urdf"],
            "{tmp}/f/robot.urdf: OUT: cannot write: {tmp}/f is a file, not a folder",
        ),
        (["urdf", "{tmp}/d.yaml"], "{tmp}/d.yaml: OUT: is an existing folder; give a file name"),
        (
            ["demo", "--out", "{tmp}/f/out"],
            "{tmp}/f/out: --out: cannot write: {tmp}/f is a file, not a folder",
        ),
        (
            ["demo", "--record", "{tmp}/d.yaml"],
            "{tmp}/d.yaml: --record: already exists; refusing to overwrite an existing recording",
        ),
        (
            ["demo", "--record", "{tmp}/f/bag", "--out", "{tmp}/o"],
            "{tmp}/f/bag: --record: cannot write: {tmp}/f is a file, not a folder",
        ),
        (["demo", "--seed", "-1"], "<command line>: --seed: must be >= 0 (got -1)"),
        (
            ["bench", "merge", "--trials", "2", "--json", "{tmp}/f/m.json"],
            "{tmp}/f/m.json: --json: cannot write: {tmp}/f is a file, not a folder",
        ),
        (
            ["bench", "merge", "--trials", "2", "--json", "{tmp}/d.yaml"],
            "{tmp}/d.yaml: --json: is an existing folder; give a file name",
        ),
        (["bench", "merge", "--trials", "0"], "<command line>: --trials: must be >= 1 (got 0)"),
        (["bench", "merge", "--trials", "-1"], "<command line>: --trials: must be >= 1 (got -1)"),
        (["bench", "merge", "--seed", "-1"], "<command line>: --seed: must be >= 0 (got -1)"),
        (["scenario", "{tmp}/f"], "{tmp}/f: is a binary file (it has NUL bytes), not YAML text"),
        (["demo", "--scenario", "{tmp}/f"], "{tmp}/f: is a binary file (it has NUL bytes), not YAML text"),
        (
            ["bench", "localization", "--params", "{tmp}/f"],
            "{tmp}/f: is a binary file (it has NUL bytes), not YAML text",
        ),
        (
            ["bench", "localization", "--params", "{tmp}/typo.yaml"],
            "{tmp}/typo.yaml: amcll: unknown node (known: amcl, cmd_vel_mux, ...)",
        ),
    ],
)
def test_bad_input_is_one_error_line(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
    args: list[str],
    message: str,
) -> None:
    (tmp_path / "f").write_bytes(b"\x00binary\xff")
    (tmp_path / "d.yaml").mkdir()
    (tmp_path / "typo.yaml").write_text("amcll:\n  ros__parameters: {alpha1: 0.5}\n")
    monkeypatch.chdir(tmp_path)  # bench_out/ goes here
    argv = [a.format(tmp=tmp_path) for a in args]
    assert main(argv) == 1
    expected = message.format(tmp=tmp_path)
    got = _err(capsys)
    if expected.endswith(", ...)"):  # a list of known names that other sections extend
        assert got.startswith(expected.removesuffix(", ...)"))
    else:
        assert got == expected
    assert not (tmp_path / "o").exists() or not any((tmp_path / "o").iterdir())


def test_unwritable_json_fails_before_the_run(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bench", "merge", "--trials", "2", "--json", "/proc/amrdock/m.json"]) == 1
    err = _err(capsys)
    assert err.startswith("/proc/amrdock/m.json: --json: cannot create the folder /proc/amrdock: ")


def test_usage_errors_exit_2(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as info:
        main(["bench", "merge", "--trials", "many"])
    assert info.value.code == 2
    assert "argument --trials: invalid int value: 'many'" in capsys.readouterr().err


# ---- localize: real-data inputs


@pytest.fixture
def inputs(tmp_path: Path) -> dict[str, Path]:
    log = tmp_path / "raw.clf"
    log.write_text("".join(FLASER.format(x=2.0 + 0.1 * i, t=100.0 + i) for i in range(5)))
    other = tmp_path / "other.clf"
    other.write_text(FLASER.replace("1.0 2.0 1.5", "4.0 4.0 4.0").format(x=2.0, t=100.0))
    grid = np.zeros((60, 60), dtype=np.int8)
    grid[0, :] = grid[-1, :] = grid[:, 0] = grid[:, -1] = 100
    m = save_map(OccupancyGrid(grid, 0.1, (0.0, 0.0)), tmp_path / "map.yaml")
    return {"log": log, "other": other, "map": m, "json": tmp_path / "out.json", "tmp": tmp_path}


def _localize(inputs: dict[str, Path], *extra: str) -> int:
    return main(
        [
            "localize",
            "--carmen",
            str(inputs["log"]),
            "--map",
            str(inputs["map"]),
            "--json",
            str(inputs["json"]),
            *extra,
        ]
    )


def test_localize_runs_on_good_input(inputs: dict[str, Path], capsys: pytest.CaptureFixture[str]) -> None:
    assert _localize(inputs) == 0
    assert "5 scans" in capsys.readouterr().out


def test_localize_reference_of_another_run(
    inputs: dict[str, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    assert _localize(inputs, "--reference", str(inputs["other"])) == 1
    assert _err(capsys) == (
        f"{inputs['other']}: reference: none of its 1 scans has the ranges of a scan of {inputs['log']}:"
        " not a corrected log of the same run"
    )
    assert not inputs["json"].exists()


def test_localize_garbage_reference(inputs: dict[str, Path], capsys: pytest.CaptureFixture[str]) -> None:
    garbage = inputs["tmp"] / "garbage.log"
    garbage.write_bytes(bytes(range(256)))
    assert _localize(inputs, "--reference", str(garbage)) == 1
    err = _err(capsys)
    assert err.startswith(f"{garbage}:") and "no laser record (FLASER or ROBOTLASER1) in " in err


def test_localize_misspelled_node(inputs: dict[str, Path], capsys: pytest.CaptureFixture[str]) -> None:
    params = inputs["tmp"] / "p.yaml"
    params.write_text("amcll:\n  ros__parameters:\n    alpha1: 0.5\n")
    assert _localize(inputs, "--params", str(params)) == 1
    err = _err(capsys)
    assert err.startswith(f"{params}: amcll: unknown node (known: amcl, cmd_vel_mux,")


def test_localize_accepts_stack_sections(inputs: dict[str, Path]) -> None:
    params = inputs["tmp"] / "p.yaml"
    params.write_text("amcl:\n  ros__parameters: {alpha1: 0.1}\nsafety:\n  ros__parameters: {}\n")
    assert _localize(inputs, "--params", str(params)) == 0


def test_localize_pgm_as_map(inputs: dict[str, Path], capsys: pytest.CaptureFixture[str]) -> None:
    pgm = inputs["map"].with_suffix(".pgm")
    assert (
        main(["localize", "--carmen", str(inputs["log"]), "--map", str(pgm), "--json", str(inputs["json"])])
        == 1
    )
    assert _err(capsys) == f"{pgm}: is a PGM image, not a map YAML: pass the .yaml file that names it"


def test_localize_unwritable_json(inputs: dict[str, Path], capsys: pytest.CaptureFixture[str]) -> None:
    assert (
        main(
            [
                "localize",
                "--carmen",
                str(inputs["log"]),
                "--map",
                str(inputs["map"]),
                "--json",
                str(inputs["tmp"]),
            ]
        )
        == 1
    )
    assert _err(capsys) == f"{inputs['tmp']}: --json: is an existing folder; give a file name"


def test_localize_negative_seed(inputs: dict[str, Path], capsys: pytest.CaptureFixture[str]) -> None:
    assert _localize(inputs, "--seed", "-1") == 1
    assert _err(capsys) == "<command line>: --seed: must be >= 0 (got -1)"
