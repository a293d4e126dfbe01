"""The experiment registry behind ``amrdock bench`` (contract: ``BENCHMARKS.md``).

An experiment is a list of trials (:mod:`amrdock.eval.trials`): a *trial
function* ``trial(config, index) -> dict`` (pure, JSON-serializable result,
module-level so that worker processes can import it) and an *aggregator*
``aggregate(config, results, report_dir) -> rows`` that turns the results of
trials ``0 .. n - 1`` (in index order, read back from the trials file) into the
contract document's rows. Adding one takes a few lines here::

    def _mine_trial(config: RunConfig, index: int) -> TrialResult:
        from amrdock.eval.bench_mine import run_mine_trial  # noqa: PLC0415 (lazy: fast --help)

        return run_mine_trial(seed=config.seed + index)


    def _mine_rows(config: RunConfig, results: Sequence[TrialResult], report_dir: Path | None) -> Rows:
        from amrdock.eval.bench_mine import mine_rows  # noqa: PLC0415

        return mine_rows(results)


    register(
        Experiment(
            name="mine",
            help="what it measures",
            trial=_mine_trial,
            aggregate=_mine_rows,
            default_trials=5,
            default_scenario="warehouse-v1",  # accepts --scenario; None: fixed inputs
            timing_fields=frozenset({"mine_ms"}),  # wall-clock fields (not deterministic)
        )
    )

then add its rows to the table in ``BENCHMARKS.md``. Optional fields:
``trial_count`` (trials of a run, default ``--trials``), ``describe`` (the
progress line of a finished trial), ``summarize`` (rows -> ``summary``),
``flags`` (``--params``, ``--report``, ``--data`` if it reads them; any other
flag given is an error naming the flag and the experiment), ``default_data``
and ``check`` (fails fast in the parent before any trial runs).
:func:`register` refuses a name twice. :func:`run_experiment` runs one
(streaming, ``--resume``, ``--workers``); :func:`deterministic_view` drops the
wall-clock fields to compare runs.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

from amrdock.errors import ConfigError
from amrdock.eval.trials import RunConfig, TrialFn, TrialResult, TrialsFile, execute_trials

if TYPE_CHECKING:
    from amrdock.config.scenario import Scenario
    from amrdock.maps.grid import OccupancyGrid

__all__ = [
    "OPTIONAL_FLAGS",
    "Experiment",
    "Rows",
    "default_trials_path",
    "deterministic_view",
    "experiment_names",
    "get_experiment",
    "make_config",
    "register",
    "run_experiment",
]

Rows = list[dict[str, Any]]
Unit = TypeVar("Unit", bound=tuple[Any, ...])
Aggregator = Callable[[RunConfig, Sequence[TrialResult], "Path | None"], Rows]
OPTIONAL_FLAGS = ("--scenario", "--params", "--report", "--data", "--baseline-trials", "--only")


def _per_trial(config: RunConfig) -> int:
    return config.trials


@dataclass(frozen=True, slots=True, kw_only=True)
class Experiment:
    """One ``amrdock bench`` experiment (module docstring: how to add one)."""

    name: str
    help: str
    trial: TrialFn
    aggregate: Aggregator
    default_trials: int
    default_scenario: str | None = None
    trial_count: Callable[[RunConfig], int] = _per_trial
    describe: Callable[[RunConfig, int, TrialResult], str] | None = None
    summarize: Callable[[Rows], dict[str, Any]] | None = None
    flags: frozenset[str] = field(default_factory=frozenset)
    default_data: str | None = None
    check: Callable[[RunConfig], None] | None = None
    timing_fields: frozenset[str] = field(default_factory=frozenset)

    def __post_init__(self) -> None:
        if not self.flags <= set(OPTIONAL_FLAGS) - {"--scenario"}:  # --scenario: default_scenario
            raise ValueError(f"experiment {self.name}: flags must be among {', '.join(OPTIONAL_FLAGS[1:])}")
        if self.default_trials < 1:
            raise ValueError(f"experiment {self.name}: default_trials must be >= 1")

    @property
    def accepted_flags(self) -> tuple[str, ...]:
        """The optional flags this experiment reads, in :data:`OPTIONAL_FLAGS` order."""
        extra = {"--scenario"} if self.default_scenario is not None else set()
        return tuple(f for f in OPTIONAL_FLAGS if f in self.flags or f in extra)


def select_units(units: list[Unit], only: frozenset[str], names: Sequence[Sequence[str]]) -> list[Unit]:
    """The ``units`` (tuples whose first fields are names, e.g. ``(condition, method, k)``)
    that ``--only`` keeps: for each position ``i`` whose names ``names[i]`` meet ``only``,
    only those; positions none of whose names were given are not filtered. An unknown
    name is a :class:`ConfigError` listing the known ones."""
    if not only:
        return units
    known = [n for group in names for n in group]
    unknown = sorted(only - set(known))
    if unknown:
        raise ConfigError(
            "<command line>", "--only", f"unknown {', '.join(unknown)} (known: {', '.join(known)})"
        )
    for i, group in enumerate(names):
        chosen = only & set(group)
        if chosen:
            units = [u for u in units if u[i] in chosen]
    return units


_REGISTRY: dict[str, Experiment] = {}


def register(experiment: Experiment) -> Experiment:
    """Add ``experiment``; raises ``ValueError`` if its name is taken."""
    if experiment.name in _REGISTRY:
        raise ValueError(f"experiment {experiment.name!r} is already registered")
    _REGISTRY[experiment.name] = experiment
    return experiment


def experiment_names() -> tuple[str, ...]:
    """Registered experiment names, in registration order."""
    return tuple(_REGISTRY)


def get_experiment(name: str) -> Experiment:
    """The experiment called ``name``; :class:`ConfigError` naming the known ones otherwise."""
    try:
        return _REGISTRY[name]
    except KeyError:
        raise ConfigError(
            "<command line>", "experiment", f"unknown {name!r} (known: {', '.join(_REGISTRY)})"
        ) from None


def make_config(
    experiment: Experiment,
    *,
    trials: int | None = None,
    seed: int = 0,
    scenario: str | None = None,
    params: str | Path | None = None,
    data: str | Path | None = None,
    report: str | Path | None = None,
    baseline_trials: int | None = None,
    only: str | None = None,
) -> RunConfig:
    """The run's :class:`RunConfig` from the command line's values (``None`` = not given):
    defaults filled in; a flag the experiment does not read is a :class:`ConfigError`."""
    given = {
        "--scenario": scenario,
        "--params": params,
        "--report": report,
        "--data": data,
        "--baseline-trials": baseline_trials,
        "--only": only,
    }
    accepted = experiment.accepted_flags
    for flag, value in given.items():
        if value is not None and flag not in accepted:
            takes = f"it takes {', '.join(accepted)}" if accepted else "its inputs are fixed"
            raise ConfigError(
                "<command line>",
                flag,
                f"does not apply to bench {experiment.name} ({takes}; see BENCHMARKS.md)",
            )
    data_ref = data if data is not None else experiment.default_data
    return RunConfig(
        experiment=experiment.name,
        trials=experiment.default_trials if trials is None else trials,
        seed=seed,
        scenario=scenario if scenario is not None else experiment.default_scenario,
        params=None if params is None else str(params),
        data=None if data_ref is None else str(data_ref),
        baseline_trials=baseline_trials,
        only=None if only is None else ",".join(sorted({n.strip() for n in only.split(",") if n.strip()})),
    )


def default_trials_path(experiment: str, json_path: Path | None) -> Path:
    """``<json stem>.trials.jsonl`` beside ``--json``, else ``bench_out/<experiment>.trials.jsonl``."""
    if json_path is not None:
        return json_path.with_name(f"{json_path.stem}.trials.jsonl")
    return Path("bench_out") / f"{experiment}.trials.jsonl"


def run_experiment(
    config: RunConfig,
    *,
    trials_path: Path,
    resume: bool = False,
    workers: int = 1,
    report_dir: Path | None = None,
    progress: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """Run ``config``'s experiment, streaming every finished trial to ``trials_path``, and
    return the contract document made from that file's lines.

    ``resume`` keeps the finished trials of a file written by the same
    configuration (another configuration's file is a :class:`ConfigError`) and
    runs only the others; the document equals an uninterrupted run's except for
    wall-clock fields. ``workers > 1`` runs trials in worker processes.
    """
    from amrdock.eval.report import make_document  # noqa: PLC0415 (numpy: not for --help)

    exp = get_experiment(config.experiment)
    if workers < 1:
        raise ConfigError("<command line>", "--workers", f"must be >= 1 (got {workers})")
    if exp.check is not None:
        exp.check(config)
    scenario_id = _scenario(config.scenario).id if config.scenario is not None else None
    count = exp.trial_count(config)
    store = TrialsFile(trials_path, config, resume=resume)
    todo = [i for i in range(count) if i not in store.done]
    say = progress or (lambda _msg: None)
    if resume:
        say(f"resuming {trials_path}: {count - len(todo)}/{count} trials done")
    finished = count - len(todo)

    with store.appender() as append:

        def on_result(index: int, result: TrialResult, wall_s: float) -> None:
            nonlocal finished
            append(index, result, wall_s)
            finished += 1
            text = exp.describe(config, index, result) if exp.describe is not None else f"trial {index}"
            say(f"[{finished}/{count}] {text} ({wall_s:.1f} s)")

        execute_trials(exp.trial, config, todo, workers=workers, on_result=on_result)
    rows = exp.aggregate(config, store.results(count), report_dir)
    summary = exp.summarize(rows) if exp.summarize is not None else None
    return make_document(config.experiment, rows, seed=config.seed, scenario=scenario_id, summary=summary)


def _drop(value: object, keys: frozenset[str]) -> object:
    if isinstance(value, dict):
        return {k: _drop(v, keys) for k, v in value.items() if k not in keys}
    if isinstance(value, list):
        return [_drop(v, keys) for v in value]
    return value


def deterministic_view(doc: Mapping[str, Any]) -> dict[str, Any]:
    """``doc`` without ``machine`` and its experiment's wall-clock fields (at any depth of
    ``rows`` and ``summary``): what two runs of one configuration must agree on."""
    exp = get_experiment(doc["experiment"])
    out = {k: v for k, v in doc.items() if k != "machine"}
    out["rows"] = _drop(doc["rows"], exp.timing_fields)
    out["summary"] = _drop(doc["summary"], exp.timing_fields)
    return out


# --------------------------------------------------------------------------------------------
# built-in experiments. The bench modules are imported lazily (inside the functions) so that
# `amrdock --help` and the registry itself load without MuJoCo, OpenCV or matplotlib.


@lru_cache(maxsize=8)
def _scenario(ref: str) -> Scenario:
    from amrdock.config.scenario import load_scenario  # noqa: PLC0415

    return load_scenario(ref)


def _need_scenario(config: RunConfig) -> Scenario:
    assert config.scenario is not None  # every experiment below with a scenario has a default
    return _scenario(config.scenario)


# ---- sim
def _sim_units(config: RunConfig) -> list[tuple[str, int]]:
    from amrdock.eval.bench_sim import sim_units  # noqa: PLC0415

    return sim_units(config.trials)


def _sim_trial(config: RunConfig, index: int) -> TrialResult:
    from amrdock.eval.bench_sim import run_sim_trial  # noqa: PLC0415

    condition, k = _sim_units(config)[index]
    return run_sim_trial(_need_scenario(config), condition, seed=config.seed + k)


def _sim_rows(config: RunConfig, results: Sequence[TrialResult], report_dir: Path | None) -> Rows:
    from amrdock.eval.bench_sim import sim_rows  # noqa: PLC0415

    return sim_rows(_sim_units(config), results, trials=config.trials)


def _sim_describe(config: RunConfig, index: int, result: TrialResult) -> str:
    condition, k = _sim_units(config)[index]
    return f"{condition} trial {k + 1}/{config.trials}: rtf {result['rtf']:.1f}"


register(
    Experiment(
        name="sim",
        help="real-time factor, physics, lidar and render cost",
        trial=_sim_trial,
        aggregate=_sim_rows,
        default_trials=3,
        default_scenario="warehouse-v1",
        trial_count=lambda c: len(_sim_units(c)),
        describe=_sim_describe,
        timing_fields=frozenset({"rtf", "render_ms", "lidar_ms", "physics_step_us"}),
    )
)


# ---- merge
def _merge_trial(config: RunConfig, index: int) -> TrialResult:
    from amrdock.eval.bench_merge import run_merge_trial  # noqa: PLC0415

    return run_merge_trial(seed=config.seed, index=index)


def _merge_rows(config: RunConfig, results: Sequence[TrialResult], report_dir: Path | None) -> Rows:
    from amrdock.eval.bench_merge import merge_rows  # noqa: PLC0415

    return [dict(r) for r in merge_rows(results)]


def _merge_describe(config: RunConfig, index: int, result: TrialResult) -> str:
    return (
        f"scene {index + 1}/{config.trials}: amrdock {result['amrdock_ms']:.2f} ms, "
        f"oracle {result['oracle_ms']:.1f} ms"
    )


register(
    Experiment(
        name="merge",
        help="the lidar scan merger against its loop reference",
        trial=_merge_trial,
        aggregate=_merge_rows,
        default_trials=2000,
        describe=_merge_describe,
        timing_fields=frozenset({"merge_ms"}),
    )
)


# ---- markers
def _markers_units(config: RunConfig) -> list[tuple[str, str, int]]:
    from amrdock.eval.bench_markers import markers_units  # noqa: PLC0415

    return markers_units(config.trials)


def _markers_trial(config: RunConfig, index: int) -> TrialResult:
    from amrdock.eval.bench_markers import DOCKS, run_markers_trial  # noqa: PLC0415

    dock, condition, k = _markers_units(config)[index]
    return run_markers_trial(_scenario(DOCKS[dock]), condition, seed=config.seed + k)


def _markers_rows(config: RunConfig, results: Sequence[TrialResult], report_dir: Path | None) -> Rows:
    from amrdock.eval.bench_markers import DOCKS, markers_rows  # noqa: PLC0415

    ids = {name: _scenario(ref).id for name, ref in DOCKS.items()}
    return markers_rows(_markers_units(config), results, trials=config.trials, scenario_ids=ids)


def _markers_describe(config: RunConfig, index: int, result: TrialResult) -> str:
    import numpy as np  # noqa: PLC0415

    dock, condition, k = _markers_units(config)[index]
    pos = result["amrdock"]["dock_pos_mm"]
    p95 = float(np.percentile(np.abs(pos), 95)) if pos else float("nan")
    return f"{dock} {condition} trial {k + 1}/{config.trials}: amrdock dock p95 {p95:.2f} mm"


def _markers_summary(rows: Rows) -> dict[str, Any]:
    from amrdock.eval.bench_markers import markers_summary  # noqa: PLC0415

    return markers_summary(rows)


register(
    Experiment(
        name="markers",
        help="dock and marker pose accuracy against ground truth (thesis 5.2)",
        trial=_markers_trial,
        aggregate=_markers_rows,
        default_trials=5,
        trial_count=lambda c: len(_markers_units(c)),
        describe=_markers_describe,
        summarize=_markers_summary,
        timing_fields=frozenset(
            {"detect_ms", "detect_full_ms", "detect_track_ms", "detect_full_ms_p50", "detect_track_ms_p50"}
        ),
    )
)


# ---- corners and dock_designs (--trials: rendered frames per trial)
def _dictionaries(config: RunConfig) -> tuple[str, ...]:
    from amrdock.eval.corner_study import comparison_dictionaries  # noqa: PLC0415

    return comparison_dictionaries(_need_scenario(config))


def _corners_trial(config: RunConfig, index: int) -> TrialResult:
    from amrdock.eval.corner_study import (  # noqa: PLC0415
        dataset_missing,
        run_corner_comparison_trial,
        run_dataset_study,
    )

    if index == len(_dictionaries(config)):  # the last trial: the real photos (condition dataset)
        why = dataset_missing(config.data or ".")
        if why is not None:
            return {"rows": [], "skipped": why}
        return {"rows": run_dataset_study(config.data or ".")}
    dictionary = _dictionaries(config)[index]
    rows = run_corner_comparison_trial(
        _need_scenario(config), dictionary, frames=config.trials, seed=config.seed
    )
    return {"rows": rows}


def _concat_rows(config: RunConfig, results: Sequence[TrialResult], report_dir: Path | None) -> Rows:
    return [row for r in results for row in r["rows"]]


def _corners_describe(config: RunConfig, index: int, result: TrialResult) -> str:
    if index == len(_dictionaries(config)):
        if "skipped" in result:
            return f"dataset: skipped, {result['skipped']} (--data DIR)"
        return "dataset (real ChArUco photos): fit residual p50 " + ", ".join(
            f"{r['method']} {r['fit_residual_px']['p50']:.3f} px" for r in result["rows"] if "error" not in r
        )
    found = ", ".join(
        f"{r['method']} {r['detect_rate']:.2f}" for r in result["rows"] if r["condition"] == "all"
    )
    return f"{_dictionaries(config)[index]} ({config.trials} frames): detect rate {found}"


register(
    Experiment(
        name="corners",
        help="corner accuracy of marker detectors on rendered frames (--trials: frames)"
        " and on real ChArUco photos (--data: opencv_aruco_charuco)",
        trial=_corners_trial,
        aggregate=_concat_rows,
        default_trials=60,
        default_scenario="benchmark_room-v1",
        trial_count=lambda c: len(_dictionaries(c)) + 1,
        describe=_corners_describe,
        flags=frozenset({"--data"}),
        default_data="../shared/testdata/opencv_aruco_charuco",  # beside a checkout of the repo
        timing_fields=frozenset({"detect_full_ms"}),
    )
)


def _designs() -> list[str]:
    from amrdock.eval.corner_study import CANDIDATE_DOCKS  # noqa: PLC0415

    return list(CANDIDATE_DOCKS)


def _dock_design_trial(config: RunConfig, index: int) -> TrialResult:
    from amrdock.eval.corner_study import CANDIDATE_DOCKS, run_dock_design_trial  # noqa: PLC0415

    name = _designs()[index]
    rows = run_dock_design_trial(
        _need_scenario(config), name, CANDIDATE_DOCKS[name], frames=config.trials, seed=config.seed
    )
    return {"rows": rows}


def _dock_design_describe(config: RunConfig, index: int, result: TrialResult) -> str:
    p95 = ", ".join(f"{r['condition']} {r['dock_pos_err_mm']['p95']:.2f}" for r in result["rows"])
    return f"{_designs()[index]}: contact p95 mm {p95}"


register(
    Experiment(
        name="dock_designs",
        help="contact accuracy of candidate dock marker layouts (--trials: frames)",
        trial=_dock_design_trial,
        aggregate=_concat_rows,
        default_trials=60,
        default_scenario="benchmark_room-v1",
        trial_count=lambda c: len(_designs()),
        describe=_dock_design_describe,
        timing_fields=frozenset({"frame_ms"}),
    )
)


# ---- localization
def _loc_units(config: RunConfig) -> list[tuple[str, int]]:
    from amrdock.eval.bench_localization import localization_units  # noqa: PLC0415

    return localization_units(config.trials)


@lru_cache(maxsize=2)
def _loc_setup(config: RunConfig) -> tuple[Mapping[str, Any], OccupancyGrid]:
    """The parameters and the map of a run, once per process."""
    from amrdock.eval.bench_localization import load_localization_grid  # noqa: PLC0415
    from amrdock.localization import load_localization_params  # noqa: PLC0415

    params = load_localization_params(config.params)
    return params, load_localization_grid(_need_scenario(config), seed=config.seed)


def _loc_check(config: RunConfig) -> None:
    from amrdock.stack.config import load_stack_config  # noqa: PLC0415

    # a bad --params fails before any trial; the whole file is checked (a misspelled node too)
    load_stack_config(config.params)


def _loc_trial(config: RunConfig, index: int) -> TrialResult:
    from amrdock.eval.bench_localization import run_localization_unit  # noqa: PLC0415

    params, grid = _loc_setup(config)
    unit = _loc_units(config)[index]
    return run_localization_unit(_need_scenario(config), unit, grid=grid, params=params, seed=config.seed)


def _loc_rows(config: RunConfig, results: Sequence[TrialResult], report_dir: Path | None) -> Rows:
    from amrdock.eval.bench_localization import (  # noqa: PLC0415
        localization_rows,
        write_localization_report,
    )

    rows, samples = localization_rows(_loc_units(config), results, trials=config.trials)
    if report_dir is not None:
        write_localization_report(report_dir, samples, _need_scenario(config).id)
    return rows


def _loc_describe(config: RunConfig, index: int, result: TrialResult) -> str:
    from amrdock.eval.bench_localization import describe_localization_unit  # noqa: PLC0415

    return describe_localization_unit(_loc_units(config)[index], config.trials, result)


register(
    Experiment(
        name="localization",
        help="AMCL variants and the scan matcher against ground truth (thesis 5.1)",
        trial=_loc_trial,
        aggregate=_loc_rows,
        default_trials=3,
        default_scenario="warehouse-v1",
        trial_count=lambda c: len(_loc_units(c)),
        describe=_loc_describe,
        flags=frozenset({"--params", "--report"}),
        check=_loc_check,
        timing_fields=frozenset({"update_ms"}),
    )
)


# ---- csail
CSAIL_LOCALIZERS = ("amcl", "scan_matcher")


def _csail_units(config: RunConfig) -> list[tuple[str, int]]:
    return [(name, k) for name in CSAIL_LOCALIZERS for k in range(config.trials)]


def _csail_check(config: RunConfig) -> None:
    data = Path(config.data or ".")
    if not (data / "mit-csail.clf").is_file():
        raise ConfigError(str(data), "--data", "needs mit-csail.clf and csail-corrected.log.gz")


def _csail_trial(config: RunConfig, index: int) -> TrialResult:
    from amrdock.eval.localize_carmen import run_csail_trial  # noqa: PLC0415

    name, k = _csail_units(config)[index]
    return run_csail_trial(config.data or ".", name, seed=config.seed + k)


def _csail_rows(config: RunConfig, results: Sequence[TrialResult], report_dir: Path | None) -> Rows:
    from amrdock.eval.localize_carmen import csail_rows  # noqa: PLC0415

    return csail_rows(_csail_units(config), results, trials=config.trials, seed=config.seed)


def _csail_describe(config: RunConfig, index: int, result: TrialResult) -> str:
    import numpy as np  # noqa: PLC0415

    name, k = _csail_units(config)[index]
    return f"{name} seed {config.seed + k}: median {100 * float(np.median(result['errors_m'])):.1f} cm"


register(
    Experiment(
        name="csail",
        help="the localizers on the MIT CSAIL dataset (--data: mit_csail_2d)",
        trial=_csail_trial,
        aggregate=_csail_rows,
        default_trials=3,
        trial_count=lambda c: len(_csail_units(c)),
        describe=_csail_describe,
        flags=frozenset({"--data"}),
        default_data="../shared/testdata/mit_csail_2d",  # beside a checkout of the repo
        check=_csail_check,
        timing_fields=frozenset({"update_ms"}),
    )
)


# ---- realdata
def _realdata_units(config: RunConfig) -> list[tuple[str, int]]:
    from amrdock.eval.bench_realdata import REALDATA_LOGS  # noqa: PLC0415

    return [(name, k) for name in REALDATA_LOGS for k in range(config.trials)]


def _realdata_check(config: RunConfig) -> None:
    data = Path(config.data or ".")
    need = [
        data / "mit_csail_2d" / "mit-csail.clf",
        data / "radish_corrected_logs" / "intel-corrected.log.gz",
    ]
    if not all(p.is_file() for p in need):
        raise ConfigError(
            str(data), "--data", "needs the testdata folder with mit_csail_2d/ and radish_corrected_logs/"
        )


def _realdata_trial(config: RunConfig, index: int) -> TrialResult:
    from amrdock.eval.bench_realdata import run_realdata_trial  # noqa: PLC0415

    name, k = _realdata_units(config)[index]
    return run_realdata_trial(config.data or ".", name, seed=config.seed + k)


def _realdata_rows(config: RunConfig, results: Sequence[TrialResult], report_dir: Path | None) -> Rows:
    from amrdock.eval.bench_realdata import realdata_rows  # noqa: PLC0415

    return realdata_rows(_realdata_units(config), results, seed=config.seed)


def _realdata_describe(config: RunConfig, index: int, result: TrialResult) -> str:
    import numpy as np  # noqa: PLC0415

    name, k = _realdata_units(config)[index]
    parts = []
    for variant, run in result["variants"].items():
        e = np.asarray(run["errors_m"], dtype=np.float64)
        parts.append(f"{variant} p95 {100 * float(np.percentile(e, 95)) if e.size else float('nan'):.1f} cm")
    return f"{name} seed {config.seed + k}: " + ", ".join(parts)


def _realdata_summary(rows: Rows) -> dict[str, Any]:
    fitted = [r for r in rows if r.get("variant") == "fitted"]
    return {
        "logs": len(fitted),
        "target_met": sum(bool(r.get("target_met")) for r in fitted),
        "worst_pos_p95_cm": max((r["pos_err_cm"]["p95"] for r in fitted), default=None),
    }


register(
    Experiment(
        name="realdata",
        help="the default localizer with self-calibrated parameters on real logs (--data: testdata)",
        trial=_realdata_trial,
        aggregate=_realdata_rows,
        default_trials=1,
        trial_count=lambda c: len(_realdata_units(c)),
        describe=_realdata_describe,
        summarize=_realdata_summary,
        flags=frozenset({"--data"}),
        default_data="../shared/testdata",  # beside a checkout of the repo
        check=_realdata_check,
        timing_fields=frozenset({"update_ms"}),
    )
)


# ---- approach
def _approach_units(config: RunConfig) -> list[tuple[str, str, str, int]]:
    from amrdock.eval.bench_approach import approach_units  # noqa: PLC0415

    return approach_units(config.trials)


@lru_cache(maxsize=2)
def _approach_grid(config: RunConfig) -> OccupancyGrid:
    """The robot's map of the scenario (what ``amrdock map export`` writes), once per process."""
    from amrdock.description import load_robot  # noqa: PLC0415
    from amrdock.sim.mapping import world_map  # noqa: PLC0415
    from amrdock.sim.world import build_world  # noqa: PLC0415

    sc = _need_scenario(config)
    return world_map(build_world(sc, load_robot(sc.robot)), sc.world.size)


def _approach_check(config: RunConfig) -> None:
    from amrdock.eval.bench_approach import STARTS  # noqa: PLC0415
    from amrdock.stack.config import load_stack_config  # noqa: PLC0415

    load_stack_config(config.params or "amr-v1")  # a bad --params fails before any trial
    sc = _need_scenario(config)
    missing = [s for s in STARTS if s not in sc.starts]
    if missing:
        raise ConfigError(sc.id, "starts", f"bench approach needs the starts {', '.join(missing)}")


def _approach_trial(config: RunConfig, index: int) -> TrialResult:
    from amrdock.eval.bench_approach import run_approach_trial  # noqa: PLC0415

    start, method, condition, k = _approach_units(config)[index]
    return run_approach_trial(
        _need_scenario(config),
        _approach_grid(config),
        start=start,
        method=method,
        condition=condition,
        seed=config.seed + k,
        params=config.params,
    )


def _approach_rows(config: RunConfig, results: Sequence[TrialResult], report_dir: Path | None) -> Rows:
    from amrdock.eval.bench_approach import approach_rows  # noqa: PLC0415

    return approach_rows(results)


def _approach_describe(config: RunConfig, index: int, result: TrialResult) -> str:
    start, method, condition, k = _approach_units(config)[index]
    if "skipped" in result:
        return f"{start} {method} {condition} #{k + 1}: not applicable ({result['skipped']})"
    ok = "ok" if result["success"] else f"FAILED ({result['error_code']}: {result['error_msg']})"
    return (
        f"{start} {method} {condition} #{k + 1}: {ok} {result['time_s']:.1f} s"
        f" (bound {result['bound_s']:.1f} s), final {result['final_pos_err_cm']:.2f} cm"
        f" {result['final_yaw_err_deg']:.2f} deg, collisions {result['collisions']}"
    )


def _approach_summary(rows: Rows) -> dict[str, Any]:
    ours = [r for r in rows if r["method"] == "amrdock" and r["trials"]]
    static = [r for r in ours if r["condition"] == "static"]
    return {
        "amrdock_success_rate": min((r["success_rate"] for r in ours), default=0.0),
        "amrdock_max_final_pos_err_cm": max((r["final_pos_err_cm"]["max"] for r in ours), default=0.0),
        "amrdock_max_final_yaw_err_deg": max((r["final_yaw_err_deg"]["max"] for r in ours), default=0.0),
        "amrdock_max_static_ratio": max((r["ratio"]["max"] for r in static), default=0.0),
        "collisions": sum(r.get("collisions", 0) for r in rows),
    }


register(
    Experiment(
        name="approach",
        help="navigate from the thesis's table-1 starts to the staging pose, stack in the loop",
        trial=_approach_trial,
        aggregate=_approach_rows,
        default_trials=3,
        default_scenario="warehouse-v1",
        trial_count=lambda c: len(_approach_units(c)),
        describe=_approach_describe,
        summarize=_approach_summary,
        flags=frozenset({"--params"}),
        check=_approach_check,
        timing_fields=frozenset({"planner_ms"}),
    )
)


# ---- docking
def _docking_units(config: RunConfig) -> list[tuple[str, str, int]]:
    from amrdock.eval.bench_docking import CONDITIONS, METHODS, docking_units  # noqa: PLC0415

    units = docking_units(config.trials, config.baseline_trials)
    return select_units(units, config.only_names, [tuple(CONDITIONS), METHODS])


def _docking_check(config: RunConfig) -> None:
    from amrdock.stack.config import load_stack_config  # noqa: PLC0415

    load_stack_config(config.params or "amr-v1")


def _docking_trial(config: RunConfig, index: int) -> TrialResult:
    from amrdock.config.scenario import load_scenario  # noqa: PLC0415
    from amrdock.eval.bench_docking import CONDITIONS, run_docking_trial  # noqa: PLC0415

    condition, method, k = _docking_units(config)[index]
    return run_docking_trial(
        load_scenario(CONDITIONS[condition]),
        method=method,
        condition=condition,
        seed=config.seed + k,
        params=config.params,
    )


def _docking_rows(config: RunConfig, results: Sequence[TrialResult], report_dir: Path | None) -> Rows:
    from amrdock.eval.bench_docking import docking_rows  # noqa: PLC0415

    return docking_rows(results)


def _docking_describe(config: RunConfig, index: int, result: TrialResult) -> str:
    condition, method, k = _docking_units(config)[index]
    ok = "ok" if result["success"] else f"FAILED ({result['error_code']}: {result['error_msg']})"
    return (
        f"{condition} {method} #{k + 1}: {ok} {result['time_s']:.2f} s (bound {result['bound_s']:.2f} s),"
        f" x {result['err_x_mm']:+.2f} y {result['err_y_mm']:+.2f} mm yaw {result['err_yaw_deg']:+.3f} deg,"
        f" retries {result['retries']}"
    )


register(
    Experiment(
        name="docking",
        help="DockRobot from randomized staging poses, every controller on the same trials",
        trial=_docking_trial,
        aggregate=_docking_rows,
        default_trials=10,
        trial_count=lambda c: len(_docking_units(c)),
        describe=_docking_describe,
        flags=frozenset({"--params", "--baseline-trials", "--only"}),
        check=_docking_check,
    )
)


# ---- relocalization
def _reloc_units(config: RunConfig) -> list[tuple[str, str, int]]:
    from amrdock.eval.bench_relocalization import (  # noqa: PLC0415
        CONDITIONS,
        VARIANTS,
        relocalization_units,
    )

    units = relocalization_units(config.trials)
    return select_units(units, config.only_names, [tuple(CONDITIONS), VARIANTS])


def _reloc_check(config: RunConfig) -> None:
    from amrdock.stack.config import load_stack_config  # noqa: PLC0415

    load_stack_config(config.params or "amr-v1")


def _reloc_trial(config: RunConfig, index: int) -> TrialResult:
    from amrdock.eval.bench_relocalization import run_relocalization_trial  # noqa: PLC0415

    condition, variant, k = _reloc_units(config)[index]
    return run_relocalization_trial(
        _scenario(config.scenario or "warehouse-v1"),
        condition=condition,
        variant=variant,
        seed=config.seed + k,
        params=config.params,
    )


def _reloc_rows(config: RunConfig, results: Sequence[TrialResult], report_dir: Path | None) -> Rows:
    from amrdock.eval.bench_relocalization import relocalization_rows  # noqa: PLC0415

    return relocalization_rows(results)


def _reloc_summary(rows: Rows) -> dict[str, Any]:
    from amrdock.eval.bench_relocalization import relocalization_summary  # noqa: PLC0415

    return relocalization_summary(rows)


def _reloc_describe(config: RunConfig, index: int, result: TrialResult) -> str:
    d, r = result["detect_s"], result["recover_s"]
    return (
        f"{result['condition']} {result['variant']} seed {result['seed']} ({result['route']}):"
        f" {'recovered' if result['recovered'] else 'NOT recovered'},"
        f" detect {'-' if d is None else f'{d:.1f} s'}, recover {'-' if r is None else f'{r:.1f} s'},"
        f" unnoticed {result['unnoticed_lost_s']:.1f} s, final {100 * result['final_err_m']:.1f} cm"
    )


register(
    Experiment(
        name="relocalization",
        help="injected pose errors and kidnappings: detection, relocalization, unnoticed lost time",
        trial=_reloc_trial,
        aggregate=_reloc_rows,
        default_trials=10,
        default_scenario="warehouse-v1",
        trial_count=lambda c: len(_reloc_units(c)),
        describe=_reloc_describe,
        summarize=_reloc_summary,
        flags=frozenset({"--params", "--only"}),
        check=_reloc_check,
    )
)


# ---- faults (issue #12: the fault matrix)
def _fault_units(config: RunConfig) -> list[tuple[str, int]]:
    from amrdock.eval.bench_faults import FAULTS, fault_units  # noqa: PLC0415

    return select_units(fault_units(config.trials), config.only_names, [tuple(FAULTS)])


def _faults_trial(config: RunConfig, index: int) -> TrialResult:
    from amrdock.config.scenario import load_scenario  # noqa: PLC0415
    from amrdock.eval.bench_faults import run_fault_trial  # noqa: PLC0415

    fault, k = _fault_units(config)[index]
    return run_fault_trial(
        load_scenario(config.scenario or "benchmark_room-v1"),
        fault,
        seed=config.seed + k,
        params=config.params,
    )


def _faults_rows(config: RunConfig, results: Sequence[TrialResult], report_dir: Path | None) -> Rows:
    from amrdock.eval.bench_faults import fault_rows  # noqa: PLC0415

    return fault_rows(results)


def _faults_summary(rows: Rows) -> dict[str, Any]:
    from amrdock.eval.bench_faults import fault_summary  # noqa: PLC0415

    return fault_summary(rows)


def _faults_describe(config: RunConfig, index: int, result: TrialResult) -> str:
    fault, k = _fault_units(config)[index]
    verdict = "safe" if result["safe"] else "UNSAFE"
    code = "correct" if result["correct_code"] else "WRONG CODE"
    crash = f", CRASH {result['crash']}" if result["crash"] else ""
    return f"{fault} #{k + 1}: {result['outcome']} ({verdict}, {code}){crash} {result['error_msg']}"


def _faults_count(config: RunConfig) -> int:
    return len(_fault_units(config))


register(
    Experiment(
        name="faults",
        help="the fault matrix: every injected fault during DockRobot, safety, result codes, recovery",
        trial=_faults_trial,
        aggregate=_faults_rows,
        default_trials=10,
        default_scenario="benchmark_room-v1",
        trial_count=_faults_count,
        describe=_faults_describe,
        summarize=_faults_summary,
        flags=frozenset({"--params", "--only"}),
        check=_docking_check,
    )
)
