"""The per-axis time-optimal feedback law of the ``amrdock`` docking controller (private)."""

from __future__ import annotations

import math

from amrdock.control._law import stop_law

__all__ = ["axis_speed"]


def axis_speed(
    error: float,
    velocity: float,
    *,
    max_vel: float,
    decel: float,
    gain: float,
    delay_s: float,
    min_speed: float,
    precision: float,
) -> float:
    """Velocity command for one axis ``error`` away from its target, now moving at ``velocity``.

    The error is first predicted ``delay_s`` ahead (``e_p = e - v delay_s``:
    where the axis ends if it were told to stop now, through the command
    latency and the actuator lag). Then the largest speed toward ``e_p`` that
    can still brake with ``decel`` (the ``sqrt(2 a e)`` bang-bang switching
    curve, linear with ``gain`` near zero so it lands without chatter), capped
    at ``max_vel``, but never below ``min_speed`` (above the drive's deadband)
    until ``|e_p| <= precision``, where it is zero. Units of the axis (m or rad).
    """
    e_p = error - velocity * delay_s
    if abs(e_p) <= precision:
        return 0.0
    speed = min(max_vel, stop_law(abs(e_p), gain, decel))
    return math.copysign(max(speed, min_speed), e_p)
