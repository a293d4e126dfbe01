"""Summary statistics in the benchmark contract's shape."""

from __future__ import annotations

import os
import platform
from collections.abc import Iterable
from typing import Any

import numpy as np

__all__ = ["distribution", "machine_info"]


def distribution(values: Iterable[float], *, absolute: bool = True) -> dict[str, float | int]:
    """``{"n", "mean", "std", "p50", "p95", "max"}`` of ``values`` (of ``|values|`` by default).

    Non-finite values are dropped (and so not counted in ``n``).
    """
    a = np.asarray(list(values), dtype=np.float64)
    a = a[np.isfinite(a)]
    if absolute:
        a = np.abs(a)
    if a.size == 0:
        return {
            "n": 0,
            "mean": float("nan"),
            "std": float("nan"),
            "p50": float("nan"),
            "p95": float("nan"),
            "max": float("nan"),
        }
    return {
        "n": int(a.size),
        "mean": float(a.mean()),
        "std": float(a.std()),
        "p50": float(np.percentile(a, 50)),
        "p95": float(np.percentile(a, 95)),
        "max": float(a.max()),
    }


def machine_info() -> dict[str, Any]:
    return {
        "cpus": os.cpu_count(),
        "python": platform.python_version(),
        "machine": platform.machine(),
    }
