"""``amrdock bag info | to-csv | plot`` on recorded runs, with and without ground truth."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest

from amrdock.cli import main
from amrdock.errors import BagError
from amrdock.eval.bag_tools import bag_plot, bag_to_csv, flatten, format_info
from amrdock.runtime.bag_read import bag_summary
from conftest import RecordedRun


def test_info_lists_topics_counts_and_duration(
    bag_jpeg: RecordedRun, capsys: pytest.CaptureFixture[str]
) -> None:
    text = format_info(bag_summary(bag_jpeg.bag))
    assert "storage:     mcap (chunks zstd)" in text
    assert "duration:    2.000 s" in text and "start:       2026-01-01T00:00:00.000Z" in text
    line = next(x for x in text.splitlines() if x.strip().startswith("/odom "))
    assert "nav_msgs/msg/Odometry" in line and f" {bag_jpeg.counts['/odom']} " in line
    assert main(["bag", "info", str(bag_jpeg.bag)]) == 0
    assert "/localization_pose" in capsys.readouterr().out


def test_flatten_names_columns_like_ros2bag_convert() -> None:
    row = flatten(
        {"header": {"stamp": {"sec": 1, "nanosec": 2}}, "cov": [0.5, 0.25], "data": list(range(5))},
        max_array=3,
    )
    assert row == {
        "header.stamp.sec": 1,
        "header.stamp.nanosec": 2,
        "cov.0": 0.5,
        "cov.1": 0.25,
        "data": "<5 values>",
    }


def test_to_csv_writes_the_expected_columns(bag_jpeg: RecordedRun, tmp_path: Path) -> None:
    out = bag_to_csv(bag_jpeg.bag, tmp_path, ["/localization_pose", "/tf"])
    path, rows = out["/localization_pose"]
    assert path.name == "localization_pose.csv" and rows == bag_jpeg.counts["/localization_pose"]
    with path.open(encoding="utf-8") as fh:
        recs = list(csv.DictReader(fh))
    cols = list(recs[0])
    assert cols[:4] == ["time_ns", "time_s", "header.stamp.sec", "header.stamp.nanosec"]
    assert {
        "header.frame_id",
        "pose.pose.position.x",
        "pose.pose.orientation.w",
        "pose.covariance.35",
    } <= set(cols)
    assert recs[0]["header.frame_id"] == "map" and len(recs) == rows
    assert "transforms.0.child_frame_id" in (tmp_path / "tf.csv").read_text(encoding="utf-8").splitlines()[0]
    with pytest.raises(BagError, match="no topic /nope"):
        bag_to_csv(bag_jpeg.bag, tmp_path, ["/nope"])


def test_plot_writes_the_figures(bag_jpeg: RecordedRun, tmp_path: Path) -> None:
    rep = bag_plot(bag_jpeg.bag, tmp_path)
    assert rep.pose_topic == "/localization_pose" and rep.skipped == []
    assert {p.name for p in rep.written} == {
        "covariance.png",
        "true_error.png",
        "dock_pose_spread.png",
        "trajectory.png",
    }
    assert all(p.read_bytes().startswith(b"\x89PNG") for p in rep.written)
    assert rep.numbers["pos_err_p95_cm"] < 5.0


def test_plot_skips_truth_on_a_real_robot_bag(
    bag_real: RecordedRun, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["bag", "plot", str(bag_real.bag), "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "localizer pose topic: /amcl_pose" in out
    assert "skipped true_error: no /ground_truth/odom in the bag (a real robot has no ground truth)" in out
    assert (tmp_path / "covariance.png").is_file() and (tmp_path / "trajectory.png").is_file()
    assert not (tmp_path / "true_error.png").exists()


def test_missing_bag_is_an_error(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bag", "info", str(tmp_path / "none")]) == 1
    assert "no such bag" in capsys.readouterr().err
