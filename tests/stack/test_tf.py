"""The TF buffer: interpolation, chains, static frames, and a clear refusal to extrapolate."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from amrdock.geometry.se2 import SE2
from amrdock.geometry.se3 import quat_from_yaw
from amrdock.messages import Header, Quaternion, TFMessage, Time, Transform, TransformStamped, Vector3
from amrdock.stack.tf import ConnectivityError, ExtrapolationError, TfBuffer, TfError

S = 1_000_000_000


def tf(
    parent: str, child: str, t_ns: int, x: float, y: float, yaw: float, z: float = 0.0
) -> TransformStamped:
    q = Quaternion.from_array(quat_from_yaw(yaw))
    return TransformStamped(Header(Time.from_ns(t_ns), parent), child, Transform(Vector3(x, y, z), q))


def test_interpolates_between_samples() -> None:
    buf = TfBuffer()
    buf.set_transform(tf("odom", "base_footprint", 0, 0.0, 0.0, 0.0))
    buf.set_transform(tf("odom", "base_footprint", S, 1.0, 2.0, math.radians(40.0)))
    p = buf.lookup_se2("odom", "base_footprint", S // 4)
    assert p.x == pytest.approx(0.25) and p.y == pytest.approx(0.5)
    assert p.yaw == pytest.approx(math.radians(10.0))  # slerp about z is linear in yaw
    exact = buf.lookup_se2("odom", "base_footprint", S)
    assert (exact.x, exact.y) == (1.0, 2.0)


def test_refuses_to_extrapolate_and_holds_within_the_tolerance() -> None:
    buf = TfBuffer()
    buf.set_transform(tf("odom", "base_footprint", S, 0.0, 0.0, 0.0))
    buf.set_transform(tf("odom", "base_footprint", 2 * S, 1.0, 0.0, 0.0))
    with pytest.raises(ExtrapolationError, match=r"after the newest transform"):
        buf.lookup("odom", "base_footprint", 2 * S + 1)
    with pytest.raises(ExtrapolationError, match="before the oldest"):
        buf.lookup("odom", "base_footprint", S - 1)
    held = buf.lookup_se2("odom", "base_footprint", 2 * S + S // 10, tolerance_ns=S // 5)
    assert held.x == 1.0  # held, never extrapolated
    assert not buf.can_transform("odom", "base_footprint", 3 * S, tolerance_ns=S // 5)


def test_chains_compose_through_static_and_dynamic_frames() -> None:
    buf = TfBuffer()
    buf.add_message(TFMessage((tf("base_footprint", "lidar", 0, 0.5, 0.0, math.pi / 2, z=0.2),)), static=True)
    buf.set_transform(tf("map", "odom", 0, 10.0, 0.0, math.pi / 2))
    buf.set_transform(tf("map", "odom", S, 10.0, 0.0, math.pi / 2))
    buf.set_transform(tf("odom", "base_footprint", 0, 1.0, 0.0, 0.0))
    buf.set_transform(tf("odom", "base_footprint", S, 1.0, 0.0, 0.0))
    lidar = buf.lookup("map", "lidar", S // 2)
    np.testing.assert_allclose(lidar.translation, [10.0, 1.5, 0.2], atol=1e-12)
    # the inverse direction and a lookup between two leaves
    back = buf.lookup("lidar", "map", S // 2)
    np.testing.assert_allclose((back * lidar).translation, 0.0, atol=1e-12)
    assert buf.lookup_se2("lidar", "base_footprint").x == pytest.approx(0.0, abs=1e-12)  # static: any time
    assert buf.latest_common_time("map", "lidar") == S


def test_unknown_frames_and_disconnected_trees_are_clear_errors() -> None:
    buf = TfBuffer()
    buf.set_transform(tf("odom", "base_footprint", 0, 0.0, 0.0, 0.0))
    buf.set_transform(tf("world", "dock", 0, 0.0, 0.0, 0.0))
    with pytest.raises(ConnectivityError, match="'camera' does not exist"):
        buf.lookup("odom", "camera", 0)
    with pytest.raises(ConnectivityError, match="not connected"):
        buf.lookup("odom", "dock", 0)
    with pytest.raises(TfError, match="non-finite"):
        buf.set_transform(tf("odom", "base_footprint", 1, math.nan, 0.0, 0.0))


def test_history_is_bounded_by_the_cache() -> None:
    buf = TfBuffer(cache_s=1.0)
    for k in range(30):
        buf.set_transform(tf("odom", "base_footprint", k * S // 10, 0.1 * k, 0.0, 0.0))
    with pytest.raises(ExtrapolationError, match="before the oldest"):
        buf.lookup("odom", "base_footprint", S)
    assert buf.lookup_se2("odom", "base_footprint", 2 * S).x == pytest.approx(2.0)


@given(
    st.floats(-5, 5), st.floats(-5, 5), st.floats(-3, 3), st.floats(-5, 5), st.floats(-5, 5), st.floats(-3, 3)
)
def test_lookup_composes_like_se2(x1: float, y1: float, a1: float, x2: float, y2: float, a2: float) -> None:
    buf = TfBuffer()
    buf.set_transform(tf("map", "odom", 0, x1, y1, a1))
    buf.set_transform(tf("odom", "base_footprint", 0, x2, y2, a2))
    got = buf.lookup_se2("map", "base_footprint", 0)
    want = SE2(x1, y1, a1) * SE2(x2, y2, a2)
    assert got.x == pytest.approx(want.x, abs=1e-9) and got.y == pytest.approx(want.y, abs=1e-9)
    assert math.cos(got.yaw - want.yaw) == pytest.approx(1.0, abs=1e-9)
