"""Benchmark trials: the run's configuration, the streamed trials file and the executor.

A benchmark run is a list of *trials* (one simulation, one dataset pass ...),
each a pure function of the run's :class:`RunConfig` and the trial's index,
returning a JSON-serializable :data:`TrialResult`. Every finished trial is
appended to a JSON Lines *trials file* (flushed line by line), so a killed
run keeps what it finished and a resumed run skips it. One line:

.. code-block:: json

    {"experiment": "merge", "fingerprint": {"experiment": "merge", "version": "0.3.0",
     "trials": 20, "seed": 0, "scenario": null, "params": null, "data": null},
     "trial": 3, "wall_s": 0.012, "result": {"...": "..."}}

``fingerprint`` is :meth:`RunConfig.fingerprint` (every input that decides the
results; not ``--workers``, ``--json`` or ``--report``); ``result`` is what
the trial function returned. A last line without its newline (the process
was killed while writing it) is ignored and cut off before appending.
"""

from __future__ import annotations

import hashlib
import json
import multiprocessing
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from contextlib import contextmanager
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from amrdock import __version__
from amrdock.errors import ConfigError

__all__ = [
    "RunConfig",
    "TrialFn",
    "TrialResult",
    "TrialsFile",
    "execute_trials",
    "read_trials",
]

TrialResult = dict[str, Any]  # JSON-serializable: str keys, numbers, strings, lists, dicts
TrialFn = Callable[["RunConfig", int], TrialResult]


@dataclass(frozen=True, slots=True, kw_only=True)
class RunConfig:
    """Every input that decides a benchmark run's results (hashable, so workers can cache setups).

    ``scenario``, ``params`` and ``data`` are as given on the command line (a
    built-in id or a path) or ``None`` where the experiment takes none.
    """

    experiment: str
    trials: int
    seed: int
    scenario: str | None = None
    params: str | None = None
    data: str | None = None
    baseline_trials: int | None = None
    only: str | None = None  # comma-separated names of conditions / methods / faults to run

    @property
    def only_names(self) -> frozenset[str]:
        """The names given with ``--only`` (empty: everything)."""
        return frozenset(n for n in (self.only or "").split(",") if n)

    def __post_init__(self) -> None:
        if self.trials < 1:
            raise ConfigError("<command line>", "--trials", f"must be >= 1 (got {self.trials})")
        if self.baseline_trials is not None and not 1 <= self.baseline_trials <= self.trials:
            raise ConfigError(
                "<command line>",
                "--baseline-trials",
                f"must be between 1 and --trials ({self.trials}) (got {self.baseline_trials})",
            )
        if self.seed < 0:
            raise ConfigError("<command line>", "--seed", f"must be >= 0 (got {self.seed})")

    def fingerprint(self) -> dict[str, Any]:
        """The identity of the run as stored on every trials-file line: the fields, the
        amrdock version and, for ``scenario`` / ``params`` given as files, their SHA-256."""
        fp: dict[str, Any] = {"version": __version__, **asdict(self)}
        for key in ("scenario", "params"):
            ref = fp[key]
            if ref is not None and Path(ref).is_file():
                fp[f"{key}_sha256"] = hashlib.sha256(Path(ref).read_bytes()).hexdigest()
        return fp


def _describe_mismatch(found: Mapping[str, Any], expected: Mapping[str, Any]) -> str:
    keys = sorted(set(found) | set(expected))
    diffs = [
        f"{k}: file {found.get(k)!r}, run {expected.get(k)!r}"
        for k in keys
        if found.get(k) != expected.get(k)
    ]
    return "; ".join(diffs)


def read_trials(path: Path, fingerprint: Mapping[str, Any]) -> tuple[dict[int, TrialResult], int]:
    """The finished trials in ``path`` (trial index -> result) and the byte length of its
    complete lines (a killed writer's partial last line is not part of it).

    Raises :class:`ConfigError` if a line belongs to another run (fingerprint
    mismatch, naming the differing keys) or a complete line is not valid.
    """
    data = path.read_bytes()
    results: dict[int, TrialResult] = {}
    end = data.rfind(b"\n") + 1  # a last line without its newline was cut off mid-write
    for lineno, raw in enumerate(data[:end].splitlines(), start=1):
        if not raw.strip():
            continue
        try:
            line = json.loads(raw)
            fp, index, result = line["fingerprint"], line["trial"], line["result"]
        except (json.JSONDecodeError, KeyError, TypeError) as exc:
            raise ConfigError(str(path), f"line {lineno}", f"not a trials-file line ({exc})") from exc
        if fp != dict(fingerprint):
            raise ConfigError(
                str(path),
                f"line {lineno}: fingerprint",
                "the trials file belongs to another run, cannot --resume it "
                f"({_describe_mismatch(fp, fingerprint)}); rerun without --resume to start over",
            )
        if not isinstance(index, int) or not isinstance(result, dict):
            raise ConfigError(str(path), f"line {lineno}", "trial must be an integer and result an object")
        results.setdefault(index, result)
    return results, end


class TrialsFile:
    """Appends one JSON line per finished trial to ``path``, flushed as written.

    ``resume=False`` starts the file over; ``resume=True`` keeps its complete
    lines (:func:`read_trials`, exposed as :attr:`done`) and cuts a partial
    last line before appending.
    """

    def __init__(self, path: Path, config: RunConfig, *, resume: bool) -> None:
        self.path = path
        self.config = config
        self.fingerprint = config.fingerprint()
        self.done: dict[int, TrialResult] = {}
        path.parent.mkdir(parents=True, exist_ok=True)
        keep = 0
        if resume and path.exists():
            self.done, keep = read_trials(path, self.fingerprint)
        with path.open("ab") as f:
            f.truncate(keep)

    @contextmanager
    def appender(self) -> Iterator[Callable[[int, TrialResult, float], None]]:
        """A function ``append(index, result, wall_s)`` writing one line, open for the block."""
        with self.path.open("a", encoding="utf-8") as f:

            def append(index: int, result: TrialResult, wall_s: float) -> None:
                line = {
                    "experiment": self.config.experiment,
                    "fingerprint": self.fingerprint,
                    "trial": index,
                    "wall_s": round(wall_s, 6),
                    "result": result,
                }
                f.write(json.dumps(line, separators=(",", ":")) + "\n")
                f.flush()

            yield append

    def results(self, count: int) -> list[TrialResult]:
        """The results of trials ``0 .. count - 1`` read back from the file (so the document is
        made from the lines, exactly as a resumed run's is); raises if one is missing."""
        found, _ = read_trials(self.path, self.fingerprint)
        missing = [i for i in range(count) if i not in found]
        if missing:
            raise ConfigError(str(self.path), "trial", f"missing trials {missing[:10]}")
        return [found[i] for i in range(count)]


def _timed(fn: TrialFn, config: RunConfig, index: int) -> tuple[TrialResult, float]:
    t0 = time.perf_counter()
    result = fn(config, index)
    return result, time.perf_counter() - t0


def execute_trials(
    fn: TrialFn,
    config: RunConfig,
    indices: Sequence[int],
    *,
    workers: int = 1,
    on_result: Callable[[int, TrialResult, float], None],
) -> None:
    """Run ``fn(config, i)`` for every ``i`` in ``indices`` and call ``on_result(i, result, wall_s)``
    as each finishes (in index order with one worker, completion order with more).

    With ``workers > 1`` the trials run in a :class:`ProcessPoolExecutor` (spawn
    context: no forked MuJoCo or OpenGL state); ``fn`` must be picklable (a
    module-level function). Results do not depend on ``workers``.
    """
    if workers < 1:
        raise ConfigError("<command line>", "--workers", f"must be >= 1 (got {workers})")
    if workers == 1 or len(indices) <= 1:
        for i in indices:
            result, wall_s = _timed(fn, config, i)
            on_result(i, result, wall_s)
        return
    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=min(workers, len(indices)), mp_context=ctx) as pool:
        pending: dict[Future[tuple[TrialResult, float]], int] = {
            pool.submit(_timed, fn, config, i): i for i in indices
        }
        try:
            while pending:
                finished, _ = wait(pending, return_when=FIRST_COMPLETED)
                for fut in sorted(finished, key=lambda f: pending[f]):
                    i = pending.pop(fut)
                    result, wall_s = fut.result()
                    on_result(i, result, wall_s)
        except BaseException:
            pool.shutdown(wait=False, cancel_futures=True)
            raise
