"""The command line: thin, with errors that name the file and key and exit non-zero."""

from __future__ import annotations

from pathlib import Path

import pytest

from amrdock.cli import main


def test_scenario_listing(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["scenario"]) == 0
    out = capsys.readouterr().out
    assert "benchmark_room-v1" in out and "warehouse-v1" in out


def test_bad_scenario_file_exits_1_with_file_and_key(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    p = tmp_path / "bad.yaml"
    p.write_text("id: x-v1\nversion: one\n")
    assert main(["scenario", str(p)]) == 1
    err = capsys.readouterr().err
    assert str(p) in err and "version" in err and "must be an integer" in err


def test_urdf_to_stdout(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["urdf"]) == 0
    assert capsys.readouterr().out.startswith('<?xml version="1.0"?>\n<robot name="amr-v1">')


def test_bench_corners_writes_the_contract_document(tmp_path: Path) -> None:
    import json

    out = tmp_path / "corners.json"
    assert main(["bench", "corners", "--trials", "3", "--json", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert doc["experiment"] == "corners" and doc["scenario"] == "benchmark_room-v1"
    assert {"cpus", "python"} <= set(doc["machine"])
    rows = {(r["method"], r["dictionary"]): r for r in doc["rows"] if r["condition"] == "all"}
    none = rows[("opencv_none", "DICT_5X5_250")]["corner_err_px"]
    edge = rows[("opencv_edge", "DICT_5X5_250")]["corner_err_px"]
    assert set(edge) == {"n", "mean", "std", "p50", "p95", "max"}
    assert edge["p50"] < none["p50"]
    assert ("apriltag3", "DICT_APRILTAG_36h11") in rows


@pytest.mark.parametrize(
    ("args", "key"),
    [
        (["bench", "sim", "--workers", "0"], "--workers"),
        (["bench", "merge", "--scenario", "warehouse-v1"], "--scenario"),
        (["bench", "sim", "--report", "x"], "--report"),
    ],
)
def test_bench_flags_that_do_not_apply_are_errors(args: list[str], key: str, capsys) -> None:
    assert main(args) == 1
    assert key in capsys.readouterr().err


def test_unknown_parameter_set_is_an_error_naming_the_built_ins(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bench", "localization", "--trials", "1", "--params", "amr-v2"]) == 1
    err = capsys.readouterr().err
    assert "amr-v2" in err and "built-ins: amr-v1, thesis" in err
