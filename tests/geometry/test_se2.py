from __future__ import annotations

import math

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from amrdock.geometry import (
    SE2,
    SE3,
    quat_from_matrix,
    quat_from_yaw,
    quat_to_matrix,
    wrap_angle,
    yaw_from_quat,
)
from amrdock.geometry.se3 import matrix_to_rpy, rpy_to_matrix

coord = st.floats(-50, 50)
angle = st.floats(-10, 10)
poses = st.builds(SE2, coord, coord, angle.map(wrap_angle))


def _close(a: SE2, b: SE2, tol: float = 1e-9) -> bool:
    return abs(a.x - b.x) < tol and abs(a.y - b.y) < tol and abs(wrap_angle(a.yaw - b.yaw)) < tol


@given(poses, poses, poses)
def test_composition_is_associative(a: SE2, b: SE2, c: SE2) -> None:
    assert _close((a * b) * c, a * (b * c), 1e-7)


@given(poses)
def test_inverse(a: SE2) -> None:
    assert _close(a * a.inverse(), SE2(), 1e-9)
    assert _close(a.inverse() * a, SE2(), 1e-9)


@given(poses, st.lists(st.tuples(coord, coord), min_size=1, max_size=5))
def test_apply_matches_matrix(a: SE2, pts: list[tuple[float, float]]) -> None:
    p = np.array(pts)
    h = np.c_[p, np.ones(len(p))] @ a.as_matrix().T
    assert np.allclose(a.apply(p), h[:, :2])


@given(angle)
def test_wrap_angle_range(a: float) -> None:
    w = wrap_angle(a)
    assert -math.pi <= w < math.pi
    assert math.isclose(math.cos(w), math.cos(a), abs_tol=1e-9)


@given(angle, angle, angle)
def test_quaternion_round_trips(r: float, p: float, y: float) -> None:
    m = rpy_to_matrix(r, p / 8, y)  # keep away from gimbal lock for the rpy round trip
    q = quat_from_matrix(m)
    assert math.isclose(float(np.linalg.norm(q)), 1.0)
    assert np.allclose(quat_to_matrix(q), m, atol=1e-9)
    assert np.allclose(rpy_to_matrix(*matrix_to_rpy(m)), m, atol=1e-9)


@given(angle)
def test_yaw_quaternion(y: float) -> None:
    assert math.isclose(math.cos(yaw_from_quat(quat_from_yaw(y))), math.cos(y), abs_tol=1e-9)
    assert math.isclose(math.sin(yaw_from_quat(quat_from_yaw(y))), math.sin(y), abs_tol=1e-9)


def test_se3_inverse_and_apply() -> None:
    t = SE3.from_xyz_rpy((1.0, 2.0, 3.0), (0.1, -0.2, 0.3))
    p = np.array([[0.5, -0.5, 2.0]])
    assert np.allclose((t * t.inverse()).apply(p), p)
    assert np.allclose(t.inverse().apply(t.apply(p)), p)
