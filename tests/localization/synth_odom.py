"""A synthetic laser + odometry log for the calibration tests: a 20 x 12 m room with
pillars, scans ray-cast from a known trajectory, odometry with injected errors."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

F64 = NDArray[np.float64]
BEAMS = 361


def room() -> F64:
    """Wall segments ``(S, 4)`` ``(x0, y0, x1, y1)`` in metres."""
    segs: list[tuple[float, float, float, float]] = []

    def box(x0: float, y0: float, x1: float, y1: float) -> None:
        c = [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]
        segs.extend((*c[i], *c[(i + 1) % 4]) for i in range(4))

    box(-10, -6, 10, 6)
    for cx, cy in [(-5, 2), (0, -4.5), (4, 4.5), (7, -2), (-3, -4.5), (-8, -1)]:
        box(cx - 0.3, cy - 0.3, cx + 0.3, cy + 0.3)
    segs += [(-8, 4, -6, 5), (7, -5, 9, -4), (1, 5.5, 2, 4.8)]
    return np.array(segs, dtype=np.float64)


def cast(pose: F64, segs: F64, rng: np.random.Generator, range_std: float = 0.01) -> F64:
    """``(BEAMS,)`` ranges (m) of a 180 deg scan from ``pose`` ``(x, y, yaw)``, 81.91 = no return."""
    x, y, th = pose
    b = th + np.linspace(-math.pi / 2, math.pi / 2, BEAMS)
    d = np.column_stack([np.cos(b), np.sin(b)])
    p, e = segs[:, :2], segs[:, 2:] - segs[:, :2]
    den = d[:, None, 0] * e[None, :, 1] - d[:, None, 1] * e[None, :, 0]
    wx, wy = p[None, :, 0] - x, p[None, :, 1] - y
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (wx * e[None, :, 1] - wy * e[None, :, 0]) / den
        u = (wx * d[:, None, 1] - wy * d[:, None, 0]) / den
    ok = (np.abs(den) > 1e-12) & (t > 0) & (u >= 0) & (u <= 1)
    r = np.where(ok, t, np.inf).min(axis=1) + rng.normal(0.0, range_std, BEAMS)
    out: F64 = np.where(np.isfinite(r), r, 81.91)
    return out


@dataclass(frozen=True)
class SynthLog:
    """Scan stamps ``(K,)``, ranges ``(K, BEAMS)``, true poses ``(K, 3)``, odometry stamps
    ``(M,)`` and poses ``(M, 3)`` (the odometry of true time ``t`` is stamped ``t + latency``)."""

    t_scan: F64
    ranges: F64
    truth: F64
    odom_t: F64
    odom: F64


def make_log(
    *, scale: float = 1.03, latency_s: float = 0.05, drift_rad_per_m: float = 0.0, duration_s: float = 60.0
) -> SynthLog:
    """A figure-eight drive (12 x 6 m, one lap in 30 s) scanned at 5 Hz; odometry at 50 Hz
    with translation ``scale`` times the true one, ``drift_rad_per_m`` of yaw per metre and
    stamps late by ``latency_s``."""
    dt = 0.02
    t = np.arange(0.0, duration_s, dt)
    a = 2 * math.pi * t / 30.0
    x, y = 6 * np.sin(a), 3 * np.sin(2 * a)
    th = np.unwrap(np.arctan2(np.gradient(y), np.gradient(x)))
    truth = np.column_stack([x, y, th])
    c, s = np.cos(th[:-1]), np.sin(th[:-1])
    dx, dy = np.diff(x), np.diff(y)
    lx, ly = c * dx + s * dy, -s * dx + c * dy  # increments in the robot frame
    dist = np.hypot(lx, ly)
    oyaw = th[0] + np.concatenate([[0.0], np.cumsum(np.diff(th) + drift_rad_per_m * dist)])
    co, so = np.cos(oyaw[:-1]), np.sin(oyaw[:-1])
    ox = np.concatenate([[x[0]], x[0] + np.cumsum(scale * (co * lx - so * ly))])
    oy = np.concatenate([[y[0]], y[0] + np.cumsum(scale * (so * lx + co * ly))])
    odom = np.column_stack([ox, oy, oyaw])
    ts = np.arange(0.5, duration_s - 1.0, 0.2)
    idx = np.round(ts / dt).astype(np.int64)
    rng = np.random.default_rng(7)
    segs = room()
    ranges = np.stack([cast(truth[i], segs, rng) for i in idx])
    return SynthLog(ts, ranges, truth[idx], t + latency_s, odom)


def write_carmen(log: SynthLog, path: Path) -> Path:
    """The log as a CARMEN file: ODOM records at their stamps, FLASER records with the
    odometry interpolated at the scan stamp (as a logger does, ignoring the latency)."""
    lines = ["# synthetic amrdock calibration log"]
    events: list[tuple[float, str]] = []
    for tt, p in zip(log.odom_t, log.odom, strict=True):
        events.append((tt, f"ODOM {p[0]:.6f} {p[1]:.6f} {p[2]:.6f} 0 0 0 {tt:.6f} synth {tt:.6f}"))
    for tt, r in zip(log.t_scan, log.ranges, strict=True):
        o = [float(np.interp(tt, log.odom_t, log.odom[:, i])) for i in range(3)]
        pose = " ".join(f"{v:.6f}" for v in o)
        rr = " ".join(f"{v:.3f}" for v in r)
        events.append((tt, f"FLASER {BEAMS} {rr} {pose} {pose} {tt:.6f} synth {tt:.6f}"))
    events.sort(key=lambda e: e[0])
    lines += [e[1] for e in events]
    path.write_text("\n".join(lines) + "\n", encoding="ascii")
    return path
