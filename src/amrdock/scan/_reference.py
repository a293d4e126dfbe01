"""Loop-based reference of :func:`amrdock.scan.merge.merge_scans` (plain Python + ``math``).

Deliberately simple and slow: one beam at a time, no numpy arithmetic. Used as
the oracle in tests and as the ``oracle_loop`` row of the merge benchmark.
It stays in ``src`` (not ``tests/``, where oracles usually live) because
:mod:`amrdock.eval.bench_merge` runs it to report its timing
and ``max_err_vs_oracle_m``, and the installed benchmark cannot import ``tests``.
Semantics are those documented in :mod:`amrdock.scan.merge`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from amrdock.geometry.se3 import SE3
from amrdock.messages import LaserScan
from amrdock.scan.merge import MergerParams

__all__ = ["ReferenceResult", "reference_merge"]


@dataclass(frozen=True, slots=True)
class ReferenceResult:
    """Reference output: virtual ranges (float64 list, ``inf`` when empty) and cloud points."""

    ranges: list[float]
    points: list[tuple[float, float, float]]
    used: tuple[str, ...]
    stale_or_missing: tuple[str, ...]


def _in_grown_polygon(x: float, y: float, poly: list[tuple[float, float]], pad: float) -> bool:
    inside = False
    m = len(poly)
    for k in range(m):
        x1, y1 = poly[k]
        x2, y2 = poly[(k + 1) % m]
        if (y1 > y) != (y2 > y):
            x_at = x1 + (y - y1) * (x2 - x1) / (y2 - y1)
            if x < x_at:
                inside = not inside
        ex, ey = x2 - x1, y2 - y1
        s = ((x - x1) * ex + (y - y1) * ey) / (ex * ex + ey * ey)
        s = min(1.0, max(0.0, s))
        if math.hypot(x - (x1 + s * ex), y - (y1 + s * ey)) <= pad:
            return True
    return inside


def _in_window(angle_rad: float, window: tuple[float, float] | None) -> bool:
    if window is None:
        return True
    deg = math.degrees((angle_rad + math.pi) % (2.0 * math.pi) - math.pi)
    lo, hi = window[0] - 1e-6, window[1] + 1e-6
    if window[0] <= window[1]:
        return lo <= deg <= hi
    return deg >= lo or deg <= hi


def _deskew(x: float, y: float, dt: float, motion: tuple[float, float, float]) -> tuple[float, float]:
    vx, vy, wz = motion
    th = wz * dt
    if abs(th) < 1e-6:
        a = 1.0 - th * th / 6.0
        b = th / 2.0 - th**3 / 24.0
    else:
        a = math.sin(th) / th
        b = (1.0 - math.cos(th)) / th
    tx = (a * vx - b * vy) * dt
    ty = (b * vx + a * vy) * dt
    c, s = math.cos(th), math.sin(th)
    return c * x - s * y + tx, s * x + c * y + ty


def reference_merge(
    scans: Sequence[LaserScan | None],
    mounts: Mapping[str, SE3],
    params: MergerParams,
    *,
    now_s: float,
    footprint: NDArray[np.floating] | None = None,
    motion: tuple[float, float, float] | None = None,
) -> ReferenceResult:
    """Same contract as :func:`amrdock.scan.merge.merge_scans`, one beam at a time."""
    span = params.angle_max_rad - params.angle_min_rad
    full = span >= 2.0 * math.pi - 1e-9
    if full:
        n_bins = max(1, round(2.0 * math.pi / params.angle_increment_rad))
        inc = 2.0 * math.pi / n_bins
    else:
        n_bins = math.floor(span / params.angle_increment_rad + 1e-9) + 1
        inc = params.angle_increment_rad
    best = [math.inf] * n_bins
    points: list[tuple[float, float, float]] = []
    poly = None if footprint is None else [(float(v[0]), float(v[1])) for v in footprint]
    cy, sy = math.cos(params.virtual_yaw_rad), math.sin(params.virtual_yaw_rad)
    latest: dict[str, LaserScan] = {}
    for scan in scans:
        if scan is None or scan.header.frame_id not in mounts:
            continue
        old = latest.get(scan.header.frame_id)
        if old is None or scan.header.stamp.to_ns() > old.header.stamp.to_ns():
            latest[scan.header.frame_id] = scan
    used: list[str] = []
    bad: list[str] = []
    for name, mount in mounts.items():
        scan_or_none = latest.get(name)
        if scan_or_none is None or abs(now_s - scan_or_none.header.stamp.to_s()) > (params.max_scan_age_s):
            bad.append(name)
            continue
        scan = scan_or_none
        used.append(name)
        rot = [[float(mount.rotation[i][j]) for j in range(3)] for i in range(3)]
        trans = [float(mount.translation[i]) for i in range(3)]
        window = params.lidar_windows_deg.get(name)
        stamp = scan.header.stamp.to_s()
        for i, r_raw in enumerate(scan.ranges.tolist()):
            r = float(r_raw)
            if not math.isfinite(r) or r < scan.range_min or r > scan.range_max:
                continue
            ang = scan.angle_min + scan.angle_increment * i
            if not _in_window(ang, window):
                continue
            lx, ly = r * math.cos(ang), r * math.sin(ang)
            bx = rot[0][0] * lx + rot[0][1] * ly + trans[0]
            by = rot[1][0] * lx + rot[1][1] * ly + trans[1]
            bz = rot[2][0] * lx + rot[2][1] * ly + trans[2]
            if poly is not None and _in_grown_polygon(bx, by, poly, params.footprint_padding_m):
                continue
            if params.deskew and motion is not None:
                dt = (stamp - now_s) + i * scan.time_increment
                bx, by = _deskew(bx, by, dt, motion)
            dx, dy = bx - params.virtual_x_m, by - params.virtual_y_m
            vx, vy, vz = cy * dx + sy * dy, -sy * dx + cy * dy, bz
            points.append((vx, vy, vz))
            rho = math.hypot(vx, vy)
            if not (params.range_min_m <= rho <= params.range_max_m):
                continue
            if not (params.min_height_m <= vz <= params.max_height_m):
                continue
            k = round((math.atan2(vy, vx) - params.angle_min_rad) / inc)
            if full:
                k %= n_bins
            elif not 0 <= k < n_bins:
                continue
            best[k] = min(best[k], rho)
    return ReferenceResult(best, points, tuple(used), tuple(bad))
