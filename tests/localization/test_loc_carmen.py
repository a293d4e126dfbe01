"""CARMEN logs: parsing, errors, and localization on the MIT CSAIL data (skipped without it)."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
import pytest

from amrdock.eval.localize_carmen import (
    build_reference_map,
    csail_params,
    estimate_odom_time_offset,
    localize_carmen,
    run_csail_experiment,
)
from amrdock.localization.carmen import CarmenError, match_scans, parse_carmen, read_carmen
from amrdock.maps.grid import OCCUPIED
from amrdock.maps.io import load_map
from conftest import testdata as shared_testdata

FLASER = "FLASER 5 1.0 2.0 81.91 3.0 4.0 1.5 2.5 0.5 10.0 20.0 0.3 1000.25 host 1000.26"
ROBOTLASER = (
    "ROBOTLASER1 0 -1.5708 3.14159 0.785398 50.0 0.01 0 5 1.0 1.0 1.0 1.0 60.0 0 "
    "1.1 2.1 0.6 1.0 2.0 0.5 0.3 0.1 0.5 0.2 0.0 2000.5 host 2000.6"
)


def test_parses_flaser_robotlaser_odom_and_params() -> None:
    log = parse_carmen(
        ["# comment", "PARAM robot_frontlaser_offset 0.0", "ODOM 1.0 2.0 0.1 0.5 0.05 0.0 999.0 host 999.1",
         FLASER, ROBOTLASER, "SYNC foo"],
        source="mem.log",
    )  # fmt: skip
    assert log.params == {"robot_frontlaser_offset": "0.0"}
    (odom,) = log.odometry
    assert odom.pose.as_array() == pytest.approx([1.0, 2.0, 0.1]) and odom.tv == 0.5 and odom.stamp_s == 999.0
    fl, rl = log.lasers
    assert fl.kind == "FLASER" and fl.stamp_s == pytest.approx(1000.25) and fl.line == 4
    assert fl.laser_pose.as_array() == pytest.approx([1.5, 2.5, 0.5])
    assert fl.odom_pose.as_array() == pytest.approx([10.0, 20.0, 0.3])
    b = fl.beams()
    assert b.bearings[0] == pytest.approx(-math.pi / 2) and b.bearings[-1] == pytest.approx(math.pi / 2)
    assert b.valid().tolist() == [True, True, False, True, True]  # 81.91 m = no return
    assert rl.kind == "ROBOTLASER1" and rl.max_range == 50.0 and rl.stamp_s == pytest.approx(2000.5)
    assert rl.beams().valid().tolist() == [True, True, True, True, False]  # 60 m >= max range
    inb = rl.laser_in_base
    assert inb.x == pytest.approx(math.cos(0.5) * 0.1 + math.sin(0.5) * 0.1, abs=1e-9)
    assert inb.yaw == pytest.approx(0.1)


@pytest.mark.parametrize(
    ("line", "rule"),
    [
        ("FLASER 5 1.0 2.0", "FLASER: expected 5 readings"),
        ("FLASER 3 1.0 x 3.0 1 2 3 4 5 6 7 h 8", "expected numbers"),
        ("ODOM 1.0 2.0", "ODOM: expected x y theta"),
        ("ROBOTLASER1 0 0 3.1 0.01", "ROBOTLASER1: truncated header"),
    ],
)
def test_errors_name_file_and_line(line: str, rule: str) -> None:
    with pytest.raises(CarmenError) as info:
        parse_carmen(["# header", line], source="bad.clf")
    assert info.value.file == "bad.clf" and info.value.line == 2
    assert rule in str(info.value) and str(info.value).startswith("bad.clf:2: ")


def test_missing_file_is_an_error(tmp_path: Path) -> None:
    with pytest.raises(CarmenError, match="file not found"):
        read_carmen(tmp_path / "nope.clf")


def test_match_scans_is_monotonic() -> None:
    a = parse_carmen([FLASER, FLASER.replace("1.0 2.0 81.91", "1.0 2.5 81.91"), FLASER]).lasers
    assert match_scans(a, (a[0], a[2], a[1])) == [0, 2, -1]


# ---------------------------------------------------------------- real data
def csail() -> Path:
    return shared_testdata("mit_csail_2d")


def test_reader_pairs_raw_and_reference_scans_as_the_readme_says() -> None:
    d = csail()
    raw, ref = read_carmen(d / "mit-csail.clf"), read_carmen(d / "csail-corrected.log.gz")
    assert len(raw.lasers) == 1988 and len(ref.lasers) == 406
    pairs = match_scans(raw.lasers, ref.lasers)
    with (d / "csail_odom_vs_reference.csv").open(encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 406
    for row in rows:
        k = pairs[int(row["corrected_idx"])]
        assert k == int(row["raw_flaser_idx"])
        assert raw.lasers[k].odom_pose.x == pytest.approx(float(row["odom_x"]), abs=1e-6)
        assert ref.lasers[int(row["corrected_idx"])].laser_pose.x == pytest.approx(
            float(row["ref_x"]), abs=1e-4
        )


def test_map_from_reference_scans_agrees_with_the_derived_map() -> None:
    d = csail()
    ref = read_carmen(d / "csail-corrected.log.gz")
    mine = build_reference_map(list(ref.lasers[::2]))
    derived = load_map(d / "csail_map_derived.yaml")
    # endpoints of the held-out (odd) scans land on occupied cells of both maps
    hits_mine, hits_derived = [], []
    for s in ref.lasers[1::40]:
        b = s.beams()
        e = s.laser_pose.apply(b.endpoints_in_base(b.valid(0.0, 30.0)))
        near = e[:, None, :] + np.array([[[0, 0], [0.05, 0], [-0.05, 0], [0, 0.05], [0, -0.05]]])
        hits_mine.append(mine.occupied_at(near.reshape(-1, 2)).reshape(-1, 5).any(axis=1).mean())
        hits_derived.append(derived.occupied_at(near.reshape(-1, 2)).reshape(-1, 5).any(axis=1).mean())
    assert np.mean(hits_mine) > 0.8 and np.mean(hits_derived) > 0.8
    assert (mine.data == OCCUPIED).sum() > 10000


def test_laser_odometry_latency_is_found_on_the_mapping_half() -> None:
    d = csail()
    raw, ref = read_carmen(d / "mit-csail.clf"), read_carmen(d / "csail-corrected.log.gz")
    off = estimate_odom_time_offset(raw, ref, range(0, 406, 2))
    assert -0.2 < off < -0.05


def test_amcl_agrees_with_the_reference_on_held_out_scans() -> None:
    doc = run_csail_experiment(csail(), localizer="amcl", seed=0)
    assert doc["evaluated"] == 203 and doc["map_scans"] == 203 and doc["scans_excluded"] == 203
    assert doc["pos_err_m"]["p50"] < 0.08 and doc["pos_err_m"]["p95"] < 0.25
    assert doc["yaw_err_deg"]["p50"] < 1.0
    assert len(doc["trajectory"]) == doc["scans_used"]


def test_localize_carmen_runs_from_files_without_a_reference() -> None:
    d = csail()
    raw, ref = read_carmen(d / "mit-csail.clf"), read_carmen(d / "csail-corrected.log.gz")
    pairs = match_scans(raw.lasers, ref.lasers)
    last = pairs[40]
    short = type(raw)(raw.source, raw.params, raw.odometry, raw.lasers[pairs[0] : last + 1])
    doc = localize_carmen(
        short,
        d / "csail_map_derived.yaml",
        localizer="amcl",
        params=csail_params("amcl"),
        initial_pose=ref.lasers[0].laser_pose,
        odom_time_offset_s=-0.12,
    )
    assert "pos_err_m" not in doc and doc["scans_used"] == last + 1 - pairs[0]
    end = doc["trajectory"][-1]
    truth = ref.lasers[40].laser_pose
    assert math.hypot(end[1] - truth.x, end[2] - truth.y) < 0.3
