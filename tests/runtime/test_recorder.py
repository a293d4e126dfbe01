"""A recorded bag reads back complete, with standard readers."""

from __future__ import annotations

from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader
from rosbags.interfaces import QosDurability

from amrdock.config.scenario import Scenario
from amrdock.errors import RecordingError
from amrdock.messages import Twist, Vector3
from amrdock.runtime.recorder import Recorder, bag_typestore
from amrdock.sim.session import make_session
from amrdock.sim.simulator import SimOptions

EXPECTED_TOPICS = {
    "/tf_static",
    "/ground_truth/dock/dock_1/contact",
    "/ground_truth/odom",
    "/wheel/odom",
    "/imu/data",
    "/lidar_fl/scan",
    "/lidar_fr/scan",
    "/lidar_rear/scan",
    "/camera/image_raw",
    "/camera/camera_info",
    "/ground_truth/camera_pose",
    "/cmd_vel",
    "/clock",  # written by the recorder
    "/robot_description",
    "/battery_state",  # the sim battery
}


def _record(room: Scenario, path: Path, seconds: float) -> dict[str, int]:
    session = make_session(room, options=SimOptions(camera=True, start="center"))
    counts = {t: len(m) for t, m in session.bus.latched().items()}  # replayed into the bag
    session.bus.tap(lambda t, m, n: counts.__setitem__(t, counts.get(t, 0) + 1))
    with Recorder(path, session.bus) as rec:
        for _ in range(int(seconds * 10)):
            session.bus.publish("/cmd_vel", Twist(Vector3(0.3, 0.0, 0.0), Vector3(0.0, 0.0, 0.2)))
            session.scheduler.run_for(0.1)
        assert {k: v for k, v in rec.counts.items() if k != "/clock"} == {
            k: v for k, v in counts.items() if k in rec.counts
        }
    session.close()
    return rec.counts


def test_recorded_bag_reads_back_complete(tmp_path: Path, room: Scenario) -> None:
    bag = tmp_path / "run"
    counts = _record(room, bag, 1.0)
    assert set(counts) == EXPECTED_TOPICS
    with AnyReader([bag], default_typestore=bag_typestore()) as reader:
        got = {c.topic: c.msgcount for c in reader.connections}
        assert got == counts
        tf = next(c for c in reader.connections if c.topic == "/tf_static")
        assert tf.ext.offered_qos_profiles[0].durability == QosDurability.TRANSIENT_LOCAL
        scans = [
            reader.deserialize(raw, c.msgtype)
            for c, _, raw in reader.messages()
            if c.topic == "/lidar_fl/scan"
        ]
        assert len(scans) == counts["/lidar_fl/scan"] >= 20
        assert scans[0].header.frame_id == "lidar_fl" and len(scans[0].ranges) == 541
    # an independent reader: mcap + mcap-ros2-support
    mcap_file = next(bag.glob("*.mcap"))
    with mcap_file.open("rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        seen: dict[str, int] = {}
        for _schema, channel, _message, decoded in reader.iter_decoded_messages():
            seen[channel.topic] = seen.get(channel.topic, 0) + 1
            if channel.topic == "/camera/camera_info":
                assert decoded.width == 640 and len(decoded.k) == 9
    assert seen == counts


def test_interrupted_recording_is_finalized(tmp_path: Path, room: Scenario) -> None:
    bag = tmp_path / "interrupted"
    session = make_session(room, options=SimOptions(camera=False))

    def interrupted_run() -> None:
        with Recorder(bag, session.bus):
            session.scheduler.run_for(0.5)
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        interrupted_run()
    session.close()
    assert (bag / "metadata.yaml").is_file()
    with AnyReader([bag], default_typestore=bag_typestore()) as reader:
        assert sum(c.msgcount for c in reader.connections) > 50


def test_refuses_to_overwrite(tmp_path: Path, room: Scenario) -> None:
    (tmp_path / "exists").mkdir()
    session = make_session(room, options=SimOptions(camera=False))
    with pytest.raises(RecordingError, match="already exists"):
        Recorder(tmp_path / "exists", session.bus)
    session.close()


def test_custom_and_pose_types_record(tmp_path: Path) -> None:
    from amrdock.messages import ArucoMarkers, Header, Point, Pose, PoseArray, Time
    from amrdock.runtime.bus import Bus

    bus = Bus()
    bus.advertise("/aruco_markers", ArucoMarkers)
    bus.advertise("/aruco_poses", PoseArray)
    pose = Pose(Point(0.1, -0.2, 1.0))
    with Recorder(tmp_path / "bag", bus):
        bus.publish(
            "/aruco_markers", ArucoMarkers(Header(Time(1, 5), "camera_optical"), (7, 8), (pose, pose))
        )
        bus.publish("/aruco_poses", PoseArray(Header(Time(1, 5), "camera_optical"), (pose,)))
    with AnyReader([tmp_path / "bag"]) as reader:  # types come from the bag itself
        msgs = {c.topic: reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages()}
    assert list(msgs["/aruco_markers"].marker_ids) == [7, 8]
    assert msgs["/aruco_markers"].poses[1].position.z == 1.0
    assert msgs["/aruco_poses"].header.frame_id == "camera_optical"
