"""The localization benchmark's contract: row keys, fields, report files (one short run)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from amrdock.config.scenario import Scenario
from amrdock.errors import ConfigError
from amrdock.eval.bench_localization import METRICS, run_localization_bench
from amrdock.eval.report import make_document

DIST_KEYS = {"n", "mean", "std", "p50", "p95", "max"}


def test_static_rows_have_the_contract_fields_and_figures(warehouse: Scenario, tmp_path: Path) -> None:
    rows = run_localization_bench(
        warehouse,
        trials=1,
        routes=("static",),
        variants=("A_amcl_scan", "D_scan_matcher"),
        report_dir=tmp_path,
        timing_runs=False,
    )
    assert [(r["route"], r["variant"]) for r in rows] == [
        ("static", "A_amcl_scan"),
        ("static", "D_scan_matcher"),
    ]
    for r in rows:
        for m in ("pos_err_cm", "yaw_err_deg", "cov_xx", "cov_yy", "cov_yawyaw", "nees", "update_ms"):
            assert set(r[m]) == DIST_KEYS, m
        assert r["trials"] == 1 and r["nees_dof"] == 3
    a, d = rows
    assert a["pos_err_cm"]["n"] == d["pos_err_cm"]["n"] > 400  # 25 Hz for 20 s
    assert a["update_ms"]["n"] == 1  # nav2: no filter update while standing still
    assert d["update_ms"]["n"] > 150  # neo: every 100 ms
    assert d["pos_err_cm"]["p95"] < 2.0 and a["pos_err_cm"]["p95"] < 10.0
    assert d["modes"] and abs(sum(d["modes"].values()) - 1.0) < 1e-9
    doc = make_document("localization", rows, seed=0, scenario=warehouse.id)
    assert doc["rows"][0]["route"] == "static"
    with np.load(tmp_path / "localization_samples.npz") as samples:
        keys = set(samples.files)
    assert keys == {f"static/{v}/{m}" for v in ("A_amcl_scan", "D_scan_matcher") for m in METRICS}
    assert (tmp_path / "localization_static.png").stat().st_size > 10_000


@pytest.mark.parametrize(
    ("kw", "key"), [({"variants": ("E_magic",)}, "variants"), ({"routes": ("moon",)}, "routes")]
)
def test_unknown_rows_are_config_errors(warehouse: Scenario, kw, key: str) -> None:
    with pytest.raises(ConfigError) as info:
        run_localization_bench(warehouse, trials=1, **kw)
    assert info.value.key == key
