"""The experiment registry: streamed trials, a killed run resumed, workers, flags.

The cheap real experiments: ``merge`` (about 10 ms a trial, every field but
``merge_ms`` deterministic) and ``corners`` (three trials: one per marker
dictionary, about a second each with 4 frames, then the real photos; only ``detect_full_ms`` is
wall-clock).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

from amrdock.cli import main
from amrdock.errors import ConfigError
from amrdock.eval.experiments import (
    Experiment,
    default_trials_path,
    deterministic_view,
    experiment_names,
    get_experiment,
    make_config,
    register,
    run_experiment,
)
from amrdock.eval.trials import RunConfig, TrialsFile

CORNERS = ["bench", "corners", "--trials", "4"]


def _lines(path: Path) -> list[dict[str, Any]]:
    return [json.loads(line) for line in path.read_text(encoding="utf-8").splitlines()]


def _run(name: str, path: Path, *, resume: bool = False, workers: int = 1, **kw: Any) -> dict[str, Any]:
    config = make_config(get_experiment(name), **kw)
    return run_experiment(config, trials_path=path, resume=resume, workers=workers)


@pytest.fixture(scope="module")
def corners_doc(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """The uninterrupted one-worker document of ``bench corners --trials 4``."""
    out = tmp_path_factory.mktemp("corners") / "full.json"
    assert main([*CORNERS, "--json", str(out)]) == 0
    lines = _lines(out.with_name("full.trials.jsonl"))
    assert [ln["trial"] for ln in lines] == [0, 1, 2]  # two dictionaries, then the real photos
    assert lines[0]["experiment"] == "corners" and lines[0]["fingerprint"]["trials"] == 4
    return json.loads(out.read_text())


def test_a_killed_run_resumes_to_the_uninterrupted_document(
    tmp_path: Path, corners_doc: dict[str, Any]
) -> None:
    out = tmp_path / "killed.json"
    trials = tmp_path / "killed.trials.jsonl"
    cmd = [sys.executable, "-m", "amrdock.cli", *CORNERS, "--json", str(out)]
    with (tmp_path / "stderr.txt").open("wb") as err:
        proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=err, env=dict(os.environ))
        deadline = time.monotonic() + 60.0
        while proc.poll() is None and time.monotonic() < deadline:
            if trials.exists() and b"\n" in trials.read_bytes():
                proc.send_signal(signal.SIGKILL)
                break
            time.sleep(0.01)
        assert proc.wait(timeout=30) == -signal.SIGKILL
    assert [ln["trial"] for ln in _lines(trials)] == [0]  # the first trial survived the kill
    assert not out.exists()

    assert main([*CORNERS, "--json", str(out), "--resume"]) == 0
    assert [ln["trial"] for ln in _lines(trials)] == [0, 1, 2]  # only the missing trials ran
    resumed = json.loads(out.read_text())
    assert deterministic_view(resumed) == deterministic_view(corners_doc)
    assert resumed["rows"][0]["detect_full_ms"]["n"] == 4  # timing fields are there, not compared


def test_two_workers_give_the_one_worker_document(tmp_path: Path, corners_doc: dict[str, Any]) -> None:
    doc = _run("corners", tmp_path / "w2.trials.jsonl", trials=4, workers=2)
    assert deterministic_view(json.loads(json.dumps(doc))) == deterministic_view(corners_doc)


def test_the_trials_file_streams_and_a_truncated_last_line_is_ignored(tmp_path: Path) -> None:
    path = tmp_path / "merge.trials.jsonl"
    full = _run("merge", path, trials=4, seed=3)
    lines = path.read_bytes().splitlines(keepends=True)
    assert len(lines) == 4
    first = json.loads(lines[0])
    assert set(first) == {"experiment", "fingerprint", "trial", "wall_s", "result"}
    assert first["fingerprint"] == RunConfig(experiment="merge", trials=4, seed=3).fingerprint()
    assert set(first["result"]) == {"amrdock_ms", "oracle_ms", "max_err_vs_oracle_m"}
    path.write_bytes(b"".join(lines[:2]) + lines[2][:40])  # killed while writing trial 2
    resumed = _run("merge", path, trials=4, seed=3, resume=True)
    assert [ln["trial"] for ln in _lines(path)] == [0, 1, 2, 3]
    assert deterministic_view(resumed) == deterministic_view(full)
    assert resumed["rows"][0]["merge_ms"]["n"] == 4
    again = _run("merge", path, trials=4, seed=3, resume=True)  # nothing left to run
    assert len(_lines(path)) == 4 and deterministic_view(again) == deterministic_view(full)


def test_resuming_another_configuration_is_an_error_naming_the_difference(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "m.json"
    assert main(["bench", "merge", "--trials", "2", "--json", str(out)]) == 0
    capsys.readouterr()
    assert main(["bench", "merge", "--trials", "2", "--seed", "1", "--json", str(out), "--resume"]) == 1
    err = capsys.readouterr().err
    assert "m.trials.jsonl" in err and "fingerprint" in err and "seed: file 0, run 1" in err
    assert len(_lines(tmp_path / "m.trials.jsonl")) == 2  # the file is left as it was


def test_a_corrupt_complete_line_is_an_error(tmp_path: Path) -> None:
    path = tmp_path / "merge.trials.jsonl"
    _run("merge", path, trials=2)
    path.write_text("not json\n" + path.read_text(), encoding="utf-8")
    with pytest.raises(ConfigError, match="line 1: not a trials-file line"):
        _run("merge", path, trials=2, resume=True)


def test_without_resume_the_trials_file_starts_over(tmp_path: Path) -> None:
    path = tmp_path / "merge.trials.jsonl"
    _run("merge", path, trials=3)
    _run("merge", path, trials=2, seed=1)
    assert [(ln["trial"], ln["fingerprint"]["seed"]) for ln in _lines(path)] == [(0, 1), (1, 1)]


@pytest.mark.parametrize(
    ("args", "flag"),
    [
        (["bench", "merge", "--scenario", "warehouse-v1"], "--scenario"),
        (["bench", "markers", "--scenario", "benchmark_room-v1"], "--scenario"),
        (["bench", "sim", "--report", "x"], "--report"),
        (["bench", "corners", "--params", "thesis"], "--params"),
        (["bench", "merge", "--data", "x"], "--data"),
        (["bench", "csail", "--scenario", "warehouse-v1"], "--scenario"),
    ],
)
def test_flags_that_do_not_apply_are_errors_naming_flag_and_experiment(
    args: list[str], flag: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(args) == 1
    err = capsys.readouterr().err
    assert f"{flag}: does not apply to bench {args[1]}" in err


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--trials", "0"], "--trials: must be >= 1 (got 0)"),
        (["--seed", "-1"], "--seed: must be >= 0 (got -1)"),
        (["--workers", "0"], "--workers: must be >= 1 (got 0)"),
    ],
)
def test_trials_seed_and_workers_are_checked(
    args: list[str], message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["bench", "merge", *args, "--json", str(tmp_path / "m.json")]) == 1
    assert message in capsys.readouterr().err
    assert not (tmp_path / "m.trials.jsonl").exists()


def test_duplicate_registration_is_refused() -> None:
    with pytest.raises(ValueError, match="'merge' is already registered"):
        register(get_experiment("merge"))
    with pytest.raises(ConfigError, match="unknown 'nope' \\(known: sim, merge"):
        get_experiment("nope")


def test_every_builtin_experiment_declares_a_usable_contract() -> None:
    assert set(experiment_names()) >= {"sim", "merge", "markers", "corners", "localization", "csail"}
    for name in experiment_names():
        exp = get_experiment(name)
        config = make_config(exp)
        assert config.trials == exp.default_trials and config.scenario == exp.default_scenario
        assert exp.trial.__module__ == "amrdock.eval.experiments"  # picklable for workers
    with pytest.raises(ValueError, match="flags must be among"):
        Experiment(
            name="x",
            help="",
            trial=get_experiment("merge").trial,
            aggregate=get_experiment("merge").aggregate,
            default_trials=1,
            flags=frozenset({"--scenario"}),
        )


def test_trials_file_locations(tmp_path: Path) -> None:
    assert default_trials_path("merge", tmp_path / "out" / "m.json") == tmp_path / "out" / "m.trials.jsonl"
    assert default_trials_path("merge", None) == Path("bench_out/merge.trials.jsonl")
    store = TrialsFile(
        tmp_path / "new" / "t.jsonl", RunConfig(experiment="merge", trials=1, seed=0), resume=True
    )
    assert store.done == {} and (tmp_path / "new" / "t.jsonl").exists()


def test_docking_baseline_trials_limit_only_the_baselines() -> None:
    from amrdock.eval.bench_docking import CONDITIONS, docking_units

    units = docking_units(5, baseline_trials=2)
    for condition in CONDITIONS:
        per = {
            m: sorted(k for c, m2, k in units if c == condition and m2 == m) for m in ("amrdock", "thesis_p")
        }
        assert per["amrdock"] == [0, 1, 2, 3, 4]
        assert per["thesis_p"] == [0, 1]  # the same first trials: same offsets and noise
    assert len(docking_units(3)) == 3 * 3 * len(CONDITIONS)


def test_baseline_trials_is_checked_and_only_for_docking() -> None:
    with pytest.raises(ConfigError, match="--baseline-trials"):
        make_config(get_experiment("docking"), trials=3, baseline_trials=4)
    with pytest.raises(ConfigError, match="does not apply to bench approach"):
        make_config(get_experiment("approach"), baseline_trials=1)
    assert make_config(get_experiment("docking"), trials=3, baseline_trials=1).baseline_trials == 1


def test_only_selects_conditions_methods_and_faults_by_name() -> None:
    docking = get_experiment("docking")
    cfg = make_config(docking, trials=2, only="camera_real,amrdock")
    units = _units(cfg)
    assert units and {(c, m) for c, m, _ in units} == {("camera_real", "amrdock")}
    assert {k for _, _, k in units} == {0, 1}  # the same trial seeds as in a full run
    with pytest.raises(ConfigError, match="--only: unknown nope"):
        _units(make_config(docking, trials=2, only="nope"))
    faults = get_experiment("faults")
    assert faults.trial_count(make_config(faults, trials=3, only="camera_blackout_short")) == 3
    with pytest.raises(ConfigError, match="does not apply to bench approach"):
        make_config(get_experiment("approach"), only="x")


def _units(config: Any) -> list[tuple[str, str, int]]:
    from amrdock.eval.experiments import _docking_units

    return _docking_units(config)
