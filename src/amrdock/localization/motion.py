"""nav2_amcl's sampling motion models, vectorized over particles.

Both take the odometry delta nav2 uses: the component-wise difference
``(dx_m, dy_m, dyaw_rad)`` of two ``base_footprint`` poses in ``odom``, and
the older pose's yaw. Particles are ``(N, 3)`` arrays of ``(x_m, y_m,
yaw_rad)`` in ``map``. Noise follows nav2 exactly, including its use of the
alphas as *variances* per squared motion (``std = sqrt(a * delta^2)``) and its
omni assignment (alpha1 rot<-rot, alpha2 rot<-trans, alpha3 trans<-trans,
alpha4 trans and strafe<-rot, alpha5 strafe<-trans).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

__all__ = ["Alphas", "sample_differential", "sample_omni"]

F64 = NDArray[np.float64]
Alphas = tuple[float, float, float, float, float]


def _angle_diff(a: F64 | float, b: F64 | float) -> F64:
    """nav2 ``angle_diff(a, b)``: the wrapped difference ``a - b`` in ``[-pi, pi)``."""
    return np.asarray((np.asarray(a) - np.asarray(b) + math.pi) % (2.0 * math.pi) - math.pi)


def sample_omni(
    particles: F64,
    delta: tuple[float, float, float],
    old_yaw: float,
    alphas: Alphas,
    rng: np.random.Generator,
) -> F64:
    """``OmniMotionModel::odometryUpdate``: new particle poses ``(N, 3)``."""
    a1, a2, a3, a4, a5 = alphas
    dx, dy, dyaw = delta
    trans = math.hypot(dx, dy)
    trans_std = math.sqrt(a3 * trans * trans + a4 * dyaw * dyaw)
    rot_std = math.sqrt(a1 * dyaw * dyaw + a2 * trans * trans)
    strafe_std = math.sqrt(a4 * dyaw * dyaw + a5 * trans * trans)
    n = particles.shape[0]
    e = rng.standard_normal((n, 3))
    bearing = float(_angle_diff(math.atan2(dy, dx), old_yaw)) + particles[:, 2]
    cb, sb = np.cos(bearing), np.sin(bearing)
    t_hat = trans + trans_std * e[:, 0]
    r_hat = dyaw + rot_std * e[:, 1]
    s_hat = strafe_std * e[:, 2]
    out = particles.copy()
    out[:, 0] += t_hat * cb + s_hat * sb
    out[:, 1] += t_hat * sb - s_hat * cb
    out[:, 2] = _angle_diff(out[:, 2] + r_hat, 0.0)
    return out


def sample_differential(
    particles: F64,
    delta: tuple[float, float, float],
    old_yaw: float,
    alphas: Alphas,
    rng: np.random.Generator,
) -> F64:
    """``DifferentialMotionModel::odometryUpdate`` (rot1, trans, rot2): new poses ``(N, 3)``."""
    a1, a2, a3, a4, _ = alphas
    dx, dy, dyaw = delta
    trans = math.hypot(dx, dy)
    rot1 = 0.0 if trans < 0.01 else float(_angle_diff(math.atan2(dy, dx), old_yaw))
    rot2 = float(_angle_diff(dyaw, rot1))
    rot1_n = min(abs(float(_angle_diff(rot1, 0.0))), abs(float(_angle_diff(rot1, math.pi))))
    rot2_n = min(abs(float(_angle_diff(rot2, 0.0))), abs(float(_angle_diff(rot2, math.pi))))
    n = particles.shape[0]
    e = rng.standard_normal((n, 3))
    rot1_hat = _angle_diff(rot1, math.sqrt(a1 * rot1_n**2 + a2 * trans**2) * e[:, 0])
    trans_hat = trans - math.sqrt(a3 * trans**2 + a4 * rot1_n**2 + a4 * rot2_n**2) * e[:, 1]
    rot2_hat = _angle_diff(rot2, math.sqrt(a1 * rot2_n**2 + a2 * trans**2) * e[:, 2])
    out = particles.copy()
    heading = particles[:, 2] + rot1_hat
    out[:, 0] += trans_hat * np.cos(heading)
    out[:, 1] += trans_hat * np.sin(heading)
    out[:, 2] = _angle_diff(particles[:, 2] + rot1_hat + rot2_hat, 0.0)
    return out
