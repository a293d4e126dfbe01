"""Small control-law helpers shared by the amrdock follower (private)."""

from __future__ import annotations

import math

import numpy as np

from amrdock.control._path import F64

__all__ = ["rate_limit", "saturate_xy", "smootherstep", "stop_law", "stop_law_time"]


def stop_law(error: float, gain: float, decel: float) -> float:
    """Speed toward a target ``error`` away (>= 0): ``gain * e`` near it, ``sqrt(2 a e)``-shaped far.

    The largest speed law that is linear (``gain``, 1/s) at the target and
    never asks for more deceleration than ``decel``: ``g(e) = gain * e`` for
    ``e <= decel / gain**2``, else ``sqrt(2 * decel * e - (decel / gain)**2)``
    (continuous with continuous slope).
    """
    e1 = decel / (gain * gain)
    if error <= e1:
        return gain * error
    return math.sqrt(2.0 * decel * error - (decel / gain) ** 2)


def stop_law_array(error: F64, gain: float, decel: float) -> F64:
    """:func:`stop_law` on an array of errors ``(N,)`` (>= 0)."""
    e = np.maximum(error, 0.0)
    e1 = decel / (gain * gain)
    far = np.sqrt(np.maximum(2.0 * decel * e - (decel / gain) ** 2, 0.0))
    out: F64 = np.where(e <= e1, gain * e, far)
    return out


def stop_law_time(error: float, gain: float, decel: float, tolerance: float) -> float:
    """Time (s) for :func:`stop_law` to bring ``error`` down to ``tolerance``."""
    if error <= tolerance:
        return 0.0
    e1 = decel / (gain * gain)
    if error <= e1:
        return math.log(error / tolerance) / gain
    return (stop_law(error, gain, decel) - gain * e1) / decel + math.log(e1 / tolerance) / gain


def smootherstep(x: F64) -> F64:
    """Quintic ``6x^5 - 15x^4 + 10x^3`` on ``clip(x, 0, 1)``: 0 -> 1, flat at both ends."""
    t = np.clip(x, 0.0, 1.0)
    out: F64 = t * t * t * (t * (6.0 * t - 15.0) + 10.0)
    return out


def saturate_xy(vx: float, vy: float, max_x: float, max_y: float, max_norm: float) -> tuple[float, float]:
    """Scale ``(vx, vy)`` down, keeping its direction, into the box and the disc ``max_norm``."""
    f = 1.0
    if abs(vx) > max_x:
        f = min(f, max_x / abs(vx))
    if abs(vy) > max_y:
        f = min(f, max_y / abs(vy))
    n = math.hypot(vx, vy)
    if n > max_norm:
        f = min(f, max_norm / n)
    return vx * f, vy * f


def rate_limit(last: F64, target: F64, acc: F64, dt_s: float) -> F64:
    """Step from ``last`` towards ``target`` (``(3,)`` body twists) within ``acc * dt_s`` per axis.

    The linear part ``(vx, vy)`` moves along the straight line to its target
    (one common fraction), so the direction of travel is kept; ``wz`` is
    limited on its own.
    """
    out = np.array(target, dtype=np.float64)
    step = acc * dt_s
    d = out - last
    f = 1.0
    for k in (0, 1):
        if abs(d[k]) > step[k]:
            f = min(f, step[k] / abs(d[k]))
    out[:2] = last[:2] + f * d[:2]
    out[2] = last[2] + float(np.clip(d[2], -step[2], step[2]))
    return out
