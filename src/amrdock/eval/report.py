"""Benchmark documents (the ``BENCHMARKS.md`` contract) and their human tables."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from amrdock import __version__
from amrdock.eval.stats import machine_info

__all__ = ["format_table", "make_document", "write_document"]

ROW_KEYS = ("condition", "method", "dock", "route", "variant", "start", "fault", "component")


def make_document(
    experiment: str,
    rows: list[dict[str, Any]],
    *,
    seed: int,
    scenario: str | None,
    summary: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """The JSON document of one benchmark run."""
    doc: dict[str, Any] = {
        "experiment": experiment,
        "version": __version__,
        "seed": seed,
        "machine": machine_info(),
        "rows": rows,
        "summary": summary or {},
    }
    if scenario is not None:
        doc["scenario"] = scenario
    return doc


def _clean(value: object) -> object:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _clean(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_clean(v) for v in value]
    return value


def write_document(doc: dict[str, Any], path: str | Path) -> Path:
    """Write ``doc`` as JSON (non-finite numbers become ``null``)."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(json.dumps(_clean(doc), indent=2) + "\n", encoding="utf-8")
    return p


def _cell(value: object) -> str:
    if isinstance(value, dict) and "p50" in value:
        return f"{value['p50']:.4g} / {value['p95']:.4g}"
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


def format_table(doc: dict[str, Any]) -> str:
    """A plain-text table: row keys first, distributions as ``p50 / p95``."""
    rows = doc["rows"]
    if not rows:
        return "(no rows)"
    cols: list[str] = []
    for row in rows:
        for k in row:
            if k not in cols:
                cols.append(k)
    first_seen = {k: i for i, k in enumerate(cols)}
    cols.sort(key=lambda k: (0, ROW_KEYS.index(k)) if k in ROW_KEYS else (1, first_seen[k]))
    cells = [[_cell(row.get(c, "")) for c in cols] for row in rows]
    widths = [max(len(c), *(len(r[i]) for r in cells)) for i, c in enumerate(cols)]
    lines = [
        f"{doc['experiment']} (distributions: p50 / p95)",
        "  ".join(c.ljust(w) for c, w in zip(cols, widths, strict=True)),
        "  ".join("-" * w for w in widths),
    ]
    lines += ["  ".join(v.ljust(w) for v, w in zip(r, widths, strict=True)) for r in cells]
    return "\n".join(lines)
