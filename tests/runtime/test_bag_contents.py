"""A recorded run is readable without help: /map, /robot_description, /clock, dock frames,
an epoch, honest topic names, markers, compressed camera and chunks."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader

from amrdock.errors import RecordingError
from amrdock.perception.image_codec import ImageCodec, compress_image, decompress_image
from amrdock.runtime.bag_read import bag_summary, read_messages
from amrdock.runtime.bus import Bus
from amrdock.runtime.recorder import DEFAULT_EPOCH_NS, Recorder
from conftest import RecordedRun


def _first(bag: Path, topic: str) -> dict[str, object]:
    return next(m.data for m in read_messages(bag, [topic]))


def test_latched_map_description_and_clock(bag_jpeg: RecordedRun) -> None:
    s = bag_summary(bag_jpeg.bag)
    assert s.topic("/map") is not None and s.topic("/map").msgtype == "nav_msgs/msg/OccupancyGrid"  # type: ignore[union-attr]
    grid = _first(bag_jpeg.bag, "/map")
    info = grid["info"]
    assert isinstance(info, dict)
    assert len(grid["data"]) == info["width"] * info["height"] > 0  # type: ignore[arg-type]
    assert set(np.unique(grid["data"])) <= {-1, 0, 100}  # type: ignore[arg-type]
    urdf = _first(bag_jpeg.bag, "/robot_description")["data"]
    assert isinstance(urdf, str) and '<link name="base_link">' in urdf
    clock = s.topic("/clock")
    assert clock is not None and clock.rate_hz is not None and 99.0 < clock.rate_hz < 101.0


def test_tf_has_base_link_and_the_dock_frames_in_map(bag_jpeg: RecordedRun) -> None:
    static = _first(bag_jpeg.bag, "/tf_static")["transforms"]
    assert isinstance(static, list)
    parents = {tf["child_frame_id"]: tf["header"]["frame_id"] for tf in static}
    assert parents["base_link"] == "base_footprint"
    assert parents["dock_contact"] == "map" and parents["dock_marker"] == "map"
    contact = next(tf for tf in static if tf["child_frame_id"] == "dock_contact")["transform"]["translation"]
    truth = _first(bag_jpeg.bag, "/ground_truth/dock/dock_1/contact")["pose"]["position"]  # type: ignore[index]
    assert (contact["x"], contact["y"]) == pytest.approx((truth["x"], truth["y"]), abs=1e-9)


def test_stamps_and_log_times_start_at_the_epoch(bag_jpeg: RecordedRun) -> None:
    s = bag_summary(bag_jpeg.bag)
    assert s.start_ns >= DEFAULT_EPOCH_NS and s.end_ns - s.start_ns <= 2_100_000_000
    for m in read_messages(bag_jpeg.bag, ["/odom", "/clock"]):
        st = m.data["header"]["stamp"] if m.topic == "/odom" else m.data["clock"]  # type: ignore[index]
        stamp_ns = st["sec"] * 1_000_000_000 + st["nanosec"]
        assert stamp_ns >= DEFAULT_EPOCH_NS
        assert abs(stamp_ns - m.log_time_ns) < 50_000_000  # stamps and log times agree


def test_the_localizer_pose_topic_is_honest(bag_jpeg: RecordedRun, bag_real: RecordedRun) -> None:
    assert "/localization_pose" in bag_jpeg.counts and "/amcl_pose" not in bag_jpeg.counts  # scan matcher
    assert "/amcl_pose" in bag_real.counts and "/localization_pose" not in bag_real.counts  # AMCL


def test_markers_and_no_ground_truth_when_excluded(bag_jpeg: RecordedRun, bag_real: RecordedRun) -> None:
    assert {"/markers/footprint", "/markers/dock", "/markers/protective_fields"} <= set(bag_jpeg.counts)
    dock = _first(bag_jpeg.bag, "/markers/dock")["markers"]
    assert isinstance(dock, list)
    assert {"dock_contact", "dock_marker", "dock_marker_1"} <= {m["header"]["frame_id"] for m in dock}
    assert not any(t.startswith("/ground_truth/") for t in bag_real.counts)
    assert "/tf_static" in bag_real.counts and "/clock" in bag_real.counts


def test_compressed_camera_decodes_and_is_much_smaller(bag_jpeg: RecordedRun) -> None:
    assert "/camera/image_raw" not in bag_jpeg.counts
    msg = _first(bag_jpeg.bag, "/camera/image_raw/compressed")
    assert msg["format"] == "jpeg"
    rgb = decompress_image(np.asarray(msg["data"], dtype=np.uint8))
    raw = bag_jpeg.last_image
    assert raw is not None and rgb.shape == raw.data.shape
    raw_bytes = raw.data.size
    for codec, ratio in ((ImageCodec.JPEG, 10.0), (ImageCodec.PNG, 1.5)):
        enc = compress_image(raw, codec)
        assert enc.data.size * ratio < raw_bytes, (codec, enc.data.size)
        back = decompress_image(enc.data)
        err = np.abs(back.astype(int) - raw.data.astype(int))
        assert err.max() == 0 if codec is ImageCodec.PNG else err.mean() < 3.0


def test_chunks_are_zstd_compressed(bag_jpeg: RecordedRun) -> None:
    assert bag_summary(bag_jpeg.bag).compression == "zstd"
    mcap_file = next(bag_jpeg.bag.glob("*.mcap"))
    with mcap_file.open("rb") as fh:
        summary = make_reader(fh).get_summary()
    assert summary is not None and summary.chunk_indexes
    assert {c.compression for c in summary.chunk_indexes} == {"zstd"}


def test_recorder_options_are_checked(tmp_path: Path) -> None:
    with pytest.raises(RecordingError, match="epoch_ns: must be >= 0"):
        Recorder(tmp_path / "a", Bus(), epoch_ns=-1)
    with pytest.raises(RecordingError, match="clock_period_ns: must be > 0 or None"):
        Recorder(tmp_path / "b", Bus(), clock_period_ns=0)
