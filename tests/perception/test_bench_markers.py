"""``amrdock bench markers`` rows keep the BENCHMARKS.md contract and measure what they say."""

from __future__ import annotations

import pytest

from amrdock.eval.bench_markers import DOCKS, markers_summary, run_markers_bench

DIST = {"n", "mean", "std", "p50", "p95", "max"}
CONTRACT = (
    "marker_pos_err_mm",
    "marker_yaw_err_deg",
    "dock_pos_err_mm",
    "dock_yaw_err_deg",
    "dock_spread_x_mm",
    "detect_ms",
)


@pytest.fixture(scope="module")
def rows() -> list[dict]:
    return run_markers_bench(
        trials=1, seed=3, methods=("amrdock", "ros2_aruco_baseline"), conditions=("static",), static_s=0.7
    )


def test_rows_are_keyed_and_shaped_by_the_contract(rows: list[dict]) -> None:
    assert {(r["method"], r["condition"], r["dock"]) for r in rows} == {
        (m, "static", d) for m in ("amrdock", "ros2_aruco_baseline") for d in DOCKS
    }
    for r in rows:
        for key in CONTRACT:
            assert set(r[key]) == DIST, key
        assert 0.0 <= r["detect_rate"] <= 1.0 and isinstance(r["flips"], int)
        assert r["frames"] >= 10 and r["dock_pos_err_mm"]["n"] >= 10
        assert r["detect_ms"]["n"] == r["frames"]


def test_amrdock_beats_the_ros2_aruco_baseline_against_ground_truth(rows: list[dict]) -> None:
    by = {(r["method"], r["dock"]): r for r in rows}
    for dock in DOCKS:
        ours, base = by[("amrdock", dock)], by[("ros2_aruco_baseline", dock)]
        assert ours["detect_rate"] == base["detect_rate"] == 1.0
        assert ours["dock_pos_err_mm"]["p95"] < 0.5 * base["dock_pos_err_mm"]["p95"]
        assert ours["marker_pos_err_mm"]["p95"] < 0.5 * base["marker_pos_err_mm"]["p95"]
    default = by[("amrdock", "default")]
    assert default["dock_pos_err_mm"]["p95"] < 2.0 and default["dock_yaw_err_deg"]["p95"] < 0.2
    assert default["flips"] == 0
    summary = markers_summary(rows)
    assert summary["static"]["pos_ok"] and summary["static"]["baseline_over_amrdock_pos_p95"] > 2.0


def test_same_seed_same_errors() -> None:
    a = run_markers_bench(
        trials=1,
        seed=5,
        scenarios={"default": DOCKS["default"]},
        methods=("amrdock",),
        conditions=("static",),
        static_s=0.4,
    )
    b = run_markers_bench(
        trials=1,
        seed=5,
        scenarios={"default": DOCKS["default"]},
        methods=("amrdock",),
        conditions=("static",),
        static_s=0.4,
    )
    assert a[0]["dock_pos_err_mm"] == b[0]["dock_pos_err_mm"]
    assert a[0]["marker_yaw_err_deg"] == b[0]["marker_yaw_err_deg"]


def test_the_moving_run_drives_away_on_the_line_and_never_flips() -> None:
    (row,) = run_markers_bench(
        trials=1,
        seed=0,
        scenarios={"default": DOCKS["default"]},
        methods=("amrdock",),
        conditions=("moving",),
    )
    assert 70 <= row["frames"] <= 90  # 1.5 m at 0.3 m/s at 15 Hz, plus the start
    assert row["detect_rate"] == 1.0 and row["flips"] == 0
    assert row["dock_pos_err_mm"]["p95"] < 5.0 and row["dock_yaw_err_deg"]["p95"] < 0.5
    assert row["detect_track_ms"]["n"] > 0.8 * row["frames"]  # tracked, not full-frame searches
