"""Nothing lost: a recording killed by SIGTERM or SIGINT (a real signal to a real process),
or cut short by an exception, is a complete bag readable up to that moment."""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from rosbags.highlevel import AnyReader

from amrdock.config.scenario import Scenario
from amrdock.messages import Twist, Vector3
from amrdock.runtime.recorder import Recorder, bag_typestore
from amrdock.sim.session import make_session
from amrdock.sim.simulator import SimOptions


def _cpu_s(pid: int) -> float:
    """CPU time (user + system, s) the process ``pid`` has used so far (Linux ``/proc``)."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:  # it has ended
        return math.inf
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _bag_bytes(bag: Path) -> int:
    """Bytes of MCAP written so far in the bag directory ``bag``."""
    return sum(f.stat().st_size for f in bag.glob("*.mcap")) if bag.is_dir() else 0


def _read(bag: Path) -> dict[str, int]:
    """Messages per topic, read back (every message deserialized) by the standard reader."""
    counts: dict[str, int] = {}
    with AnyReader([bag], default_typestore=bag_typestore()) as reader:
        for conn, _t, raw in reader.messages():
            reader.deserialize(raw, conn.msgtype)
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
        assert {c.topic: c.msgcount for c in reader.connections} == counts  # metadata agrees
    return counts


@pytest.mark.parametrize(
    ("sig", "code", "said"), [("SIGTERM", 143, "terminated"), ("SIGINT", 130, "interrupted")]
)
def test_a_signal_during_demo_record_leaves_a_readable_bag(
    tmp_path: Path, sig: str, code: int, said: str
) -> None:
    bag = tmp_path / "bag"
    demo = ["demo", "--scenario", "benchmark_room-v1", "--start", "room_east", "--no-camera"]
    cmd = [sys.executable, "-m", "amrdock.cli", *demo, "--record", str(bag), "--out", str(tmp_path / "out")]
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    deadline = time.monotonic() + 30.0
    while not bag.exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
    # mid-run: the stack is driving and the bag is filling. Wait for the first chunk on disk (the
    # writer closes one per MiB of messages) and then 0.5 s of the process's own CPU time: wall
    # time is no measure of progress on a loaded machine or with a cold numba cache
    deadline = time.monotonic() + 90.0
    while _bag_bytes(bag) < 16_384 and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    start_cpu = _cpu_s(proc.pid)
    while _cpu_s(proc.pid) - start_cpu < 0.5 and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
    assert proc.poll() is None, "the demo ended before the signal"
    proc.send_signal(getattr(signal, sig))
    _out, err = proc.communicate(timeout=30)
    assert proc.returncode == code, err
    assert err.strip().splitlines()[-1] == f"amrdock: {said}" + (" (SIGTERM)" if sig == "SIGTERM" else "")
    assert (bag / "metadata.yaml").is_file()
    counts = _read(bag)
    assert counts["/tf_static"] == 1 and counts["/lidar_fl/scan"] > 5 and sum(counts.values()) > 100


def test_an_exception_mid_run_leaves_a_readable_bag(tmp_path: Path, room: Scenario) -> None:
    bag = tmp_path / "bag"
    session = make_session(room, options=SimOptions(camera=False, start="center"))

    def run() -> None:
        with Recorder(bag, session.bus):
            for _ in range(5):
                session.bus.publish("/cmd_vel", Twist(Vector3(0.2, 0.0, 0.0), Vector3(0.0, 0.0, 0.0)))
                session.scheduler.run_for(0.1)
            raise RuntimeError("a bug mid-run")

    with pytest.raises(RuntimeError, match="a bug mid-run"):
        run()
    session.close()
    counts = _read(bag)
    assert counts["/cmd_vel"] == 5 and counts["/lidar_fl/scan"] >= 4
