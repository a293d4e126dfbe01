"""Fixtures of the ROS 2 tests: real rclpy over Fast DDS on loopback, never mocks.

The tests need the ROS venv (``make ros``). Run elsewhere they skip with that reason; under
``make test`` (``AMRDOCK_ROS_REQUIRED=1``) a missing ROS environment is an error instead.
"""

from __future__ import annotations

import os
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path

# before rclpy and any generated message module are imported:
os.environ["ROS_DOMAIN_ID"] = str(10 + 2 * (os.getpid() % 100))  # this run: it and the next one
os.environ["RMW_IMPLEMENTATION"] = "rmw_fastrtps_cpp"
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.pop("ROS_LOCALHOST_ONLY", None)
os.environ["ROS_PYTHON_CHECK_FIELDS"] = "1"  # generated setters check every converted field
os.environ.setdefault("MUJOCO_GL", "egl")

import pytest

HELPERS = Path(__file__).resolve().parent / "helpers"
REQUIRED = os.environ.get("AMRDOCK_ROS_REQUIRED") == "1"

SKIP_REASON = "ROS 2 venv absent: run `make ros`, then `.venv-ros/bin/python -m pytest ros2/tests`"

try:
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
except ImportError:  # not the ROS venv: each test module skips (pytest.importorskip)
    if REQUIRED:
        raise


class Ros:
    """One rclpy context, node and SingleThreadedExecutor spun in the main thread."""

    def __init__(self, name: str, domain_id: int | None = None) -> None:
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = Node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def spin_until(self, pred: Callable[[], bool], timeout_s: float) -> bool:
        deadline = time.monotonic() + timeout_s
        while not pred() and time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.02)
        return pred()

    def spin_for(self, duration_s: float) -> None:
        end = time.monotonic() + duration_s
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.02)

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


def other_domain() -> int:
    """A second domain id of this test run (beside a module's long-running simulator)."""
    return int(os.environ["ROS_DOMAIN_ID"]) + 1


@pytest.fixture
def ros_other_domain() -> Iterator[Ros]:
    r = Ros("test_other_domain", domain_id=other_domain())
    yield r
    r.close()


@pytest.fixture
def ros(request: pytest.FixtureRequest) -> Iterator[Ros]:
    r = Ros(f"test_{request.node.name}".replace("[", "_").replace("]", "").replace("-", "_"))
    yield r
    r.close()


class Proc:
    """A child process whose output lines are collected by a reader thread."""

    def __init__(self, argv: list[str], env: dict[str, str] | None = None) -> None:
        self.argv = argv
        self.p = subprocess.Popen(
            argv,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            env={**os.environ, **(env or {})},
        )
        self.lines: list[str] = []
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        assert self.p.stdout is not None
        for line in self.p.stdout:
            self.lines.append(line.rstrip("\n"))

    def wait_for_line(self, text: str, timeout_s: float) -> bool:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if any(text in line for line in self.lines):
                return True
            if self.p.poll() is not None:
                time.sleep(0.1)  # let the reader drain
                return any(text in line for line in self.lines)
            time.sleep(0.05)
        return False

    def output(self) -> str:
        return "\n".join(self.lines)

    def stop(self, timeout_s: float = 15.0) -> int:
        """SIGINT, then the exit code (killed after ``timeout_s``: -9)."""
        if self.p.poll() is None:
            self.p.send_signal(2)
            try:
                self.p.wait(timeout_s)
            except subprocess.TimeoutExpired:
                self.p.kill()
                self.p.wait()
        self._reader.join(5)
        if self.p.stdout is not None:
            self.p.stdout.close()
        return self.p.returncode


class Spawner:
    """Starts child processes for a test; each is stopped (SIGINT) when the test ends."""

    def __init__(self) -> None:
        self.started: list[Proc] = []

    def helper(self, name: str, *args: str) -> Proc:
        """``ros2/tests/helpers/<name>`` with this (the ROS venv's) python."""
        return self._start([sys.executable, str(HELPERS / name), *args])

    def cli(self, *args: str, env: dict[str, str] | None = None) -> Proc:
        """``amrdock ...`` of this (the ROS) venv."""
        return self._start([str(Path(sys.executable).parent / "amrdock"), *args], env)

    def module(self, name: str, *args: str, env: dict[str, str] | None = None) -> Proc:
        """``python -m <name>`` with this (the ROS venv's) python (e.g. ``amrdock_ros.stack_node``)."""
        return self._start([sys.executable, "-m", name, *args], env)

    def _start(self, argv: list[str], env: dict[str, str] | None = None) -> Proc:
        p = Proc(argv, env)
        self.started.append(p)
        return p

    def stop_all(self) -> None:
        """Stop every process; each must exit 0 on SIGINT (no abort at teardown, pitfall 7)."""
        codes = [(p, p.stop()) for p in self.started]
        bad = [f"{p.argv} -> {rc}:\n{p.output()}" for p, rc in codes if rc != 0]
        assert not bad, "\n".join(bad)


@pytest.fixture
def spawn() -> Iterator[Spawner]:
    s = Spawner()
    yield s
    s.stop_all()


@pytest.fixture(scope="module")
def spawn_module() -> Iterator[Spawner]:
    s = Spawner()
    yield s
    s.stop_all()
