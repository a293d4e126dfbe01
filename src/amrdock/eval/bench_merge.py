"""Benchmark of the lidar scan merger against its loop reference.

Inputs are synthetic scans of a rectangular room with a few boxes, seen by the
three ``amr-v1`` lidars (ray casting in numpy, 1 cm gaussian range noise, ~1 %
dropouts as ``+inf``, rays through the robot body return self-hits inside the
footprint). Frames: the world is the room frame; scans are in each lidar frame.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np
from numpy.typing import NDArray

from amrdock.description import load_robot
from amrdock.description.robot import LidarSpec, RobotDescription
from amrdock.eval.stats import distribution
from amrdock.geometry.se3 import SE3
from amrdock.messages import Header, LaserScan, Time
from amrdock.scan._reference import reference_merge
from amrdock.scan.merge import MergerParams, ScanMerger

__all__ = ["Room", "merge_rows", "random_scene", "run_merge_bench", "run_merge_trial", "simulate_scan"]

F64 = NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class Room:
    """Axis-aligned room interior ``[0, size_x] x [0, size_y]`` (m) with boxes.

    ``boxes`` is ``(K, 4)`` rows ``(x_min, y_min, x_max, y_max)`` in the room frame.
    """

    size_x: float
    size_y: float
    boxes: F64


def random_scene(rng: np.random.Generator) -> tuple[Room, tuple[float, float, float]]:
    """A random 6-14 m x 5-10 m room with 3-6 boxes and a robot pose ``(x, y, yaw)`` in it.

    The robot centre is at least 1 m from the walls and 1.2 m from every box.
    """
    sx, sy = float(rng.uniform(6.0, 14.0)), float(rng.uniform(5.0, 10.0))
    rx, ry = float(rng.uniform(1.0, sx - 1.0)), float(rng.uniform(1.0, sy - 1.0))
    n_boxes = int(rng.integers(3, 7))
    boxes: list[list[float]] = []
    while len(boxes) < n_boxes:
        w, h = (float(v) for v in rng.uniform(0.3, 1.5, size=2))
        x0, y0 = float(rng.uniform(0.0, sx - w)), float(rng.uniform(0.0, sy - h))
        cx, cy = min(max(rx, x0), x0 + w), min(max(ry, y0), y0 + h)
        if math.hypot(cx - rx, cy - ry) >= 1.2:
            boxes.append([x0, y0, x0 + w, y0 + h])
    room = Room(sx, sy, np.array(boxes, dtype=np.float64).reshape(-1, 4))
    return room, (rx, ry, float(rng.uniform(-math.pi, math.pi)))


def _cast(room: Room, origin: F64, dirs: F64) -> F64:
    """Distance (m) along unit rays ``dirs`` ``(n, 2)`` from ``origin`` ``(2,)`` to a first hit."""
    ox, oy = float(origin[0]), float(origin[1])
    dx, dy = dirs[:, 0], dirs[:, 1]
    with np.errstate(divide="ignore", invalid="ignore"):
        inv_x = np.where(dx != 0.0, 1.0 / np.where(dx != 0.0, dx, 1.0), np.inf)
        inv_y = np.where(dy != 0.0, 1.0 / np.where(dy != 0.0, dy, 1.0), np.inf)
        tx = np.where(dx > 0, (room.size_x - ox) * inv_x, np.where(dx < 0, -ox * inv_x, np.inf))
        ty = np.where(dy > 0, (room.size_y - oy) * inv_y, np.where(dy < 0, -oy * inv_y, np.inf))
        t = np.minimum(tx, ty)
        for x0, y0, x1, y1 in room.boxes:
            ax, bx = (x0 - ox) * inv_x, (x1 - ox) * inv_x
            ay, by = (y0 - oy) * inv_y, (y1 - oy) * inv_y
            ax = np.where(dx == 0.0, np.where((ox >= x0) & (ox <= x1), -np.inf, np.inf), ax)
            bx = np.where(dx == 0.0, np.where((ox >= x0) & (ox <= x1), np.inf, -np.inf), bx)
            ay = np.where(dy == 0.0, np.where((oy >= y0) & (oy <= y1), -np.inf, np.inf), ay)
            by = np.where(dy == 0.0, np.where((oy >= y0) & (oy <= y1), np.inf, -np.inf), by)
            t_near = np.maximum(np.minimum(ax, bx), np.minimum(ay, by))
            t_far = np.minimum(np.maximum(ax, bx), np.maximum(ay, by))
            hit = (t_far >= t_near) & (t_near > 0.0)
            t = np.where(hit, np.minimum(t, t_near), t)
    return np.asarray(t, dtype=np.float64)


def simulate_scan(
    room: Room,
    robot_pose: tuple[float, float, float],
    lidar: LidarSpec,
    *,
    stamp_s: float,
    rng: np.random.Generator | None = None,
    body_half: tuple[float, float] | None = None,
    noise_m: float = 0.01,
    dropout: float = 0.01,
) -> LaserScan:
    """One scan of ``lidar`` on a static robot at ``robot_pose`` (x, y, yaw in the room).

    With ``body_half = (hx, hy)`` a ray that travels more than 0.12 m inside
    the body box returns a self-hit halfway to its exit point.
    """
    x, y, yaw = robot_pose
    n = lidar.beams
    angles = math.radians(lidar.angle_min_deg) + lidar.angle_increment_rad * np.arange(n)
    ly = math.radians(lidar.yaw_deg)
    c, s = math.cos(yaw), math.sin(yaw)
    origin = np.array([x + c * lidar.xyz[0] - s * lidar.xyz[1], y + s * lidar.xyz[0] + c * lidar.xyz[1]])
    world_ang = yaw + ly + angles
    r = _cast(room, origin, np.stack([np.cos(world_ang), np.sin(world_ang)], axis=1))
    if body_half is not None:
        hx, hy = body_half
        body = Room(2.0 * hx, 2.0 * hy, np.zeros((0, 4)))
        base_ang = ly + angles
        exit_d = _cast(
            body,
            np.array([lidar.xyz[0] + hx, lidar.xyz[1] + hy]),
            np.stack([np.cos(base_ang), np.sin(base_ang)], axis=1),
        )
        inside = exit_d > 0.12
        r = np.where(inside, 0.5 * exit_d, r)
    if rng is not None:
        r = r + rng.normal(0.0, noise_m, size=n)
        r[rng.random(n) < dropout] = np.inf
    r = np.where((r >= lidar.range_min_m) & (r <= lidar.range_max_m), r, np.inf)
    return LaserScan(
        header=Header(stamp=Time.from_ns(round(stamp_s * 1e9)), frame_id=lidar.name),
        angle_min=math.radians(lidar.angle_min_deg),
        angle_max=math.radians(lidar.angle_max_deg),
        angle_increment=lidar.angle_increment_rad,
        time_increment=1.0 / (lidar.rate_hz * n),
        scan_time=1.0 / lidar.rate_hz,
        range_min=lidar.range_min_m,
        range_max=lidar.range_max_m,
        ranges=r.astype(np.float32),
    )


def _scenes(robot: RobotDescription, trials: int, rng: np.random.Generator) -> list[list[LaserScan | None]]:
    out: list[list[LaserScan | None]] = []
    half = (robot.length_m / 2.0, robot.width_m / 2.0)
    for _ in range(trials):
        room, pose = random_scene(rng)
        out.append(
            [
                simulate_scan(room, pose, lidar, stamp_s=10.0 - 0.01 * k, rng=rng, body_half=half)
                for k, lidar in enumerate(robot.lidars)
            ]
        )
    return out


@lru_cache(maxsize=1)
def _robot() -> RobotDescription:
    return load_robot("amr-v1")


def run_merge_trial(*, seed: int, index: int) -> dict[str, Any]:
    """One synthetic scene (its generator: ``SeedSequence(seed, spawn_key=(index,))``) merged by
    the vectorized merger and by the loop reference.

    Returns ``{"amrdock_ms", "oracle_ms", "max_err_vs_oracle_m"}`` (JSON-ready); raises
    ``AssertionError`` if the +inf patterns disagree. The merger is built per trial and
    called once untimed (beam tables), so a trial depends on nothing but its arguments.
    """
    robot = _robot()
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(index,)))
    mounts: dict[str, SE3] = {lidar.name: lidar.mount for lidar in robot.lidars}
    params = MergerParams()
    footprint = robot.footprint()
    merger = ScanMerger(params, mounts, footprint=footprint)
    (scans,) = _scenes(robot, 1, rng)
    now_s = 10.0
    merger.merge(scans, now_s=now_s)  # build the beam tables outside the timing
    t0 = time.perf_counter()
    merged = merger.merge(scans, now_s=now_s)
    fast_ms = (time.perf_counter() - t0) * 1e3
    t0 = time.perf_counter()
    ref = reference_merge(scans, mounts, params, now_s=now_s, footprint=footprint)
    ref_ms = (time.perf_counter() - t0) * 1e3
    a = merged.scan.ranges.astype(np.float64)
    b = np.asarray(ref.ranges, dtype=np.float32).astype(np.float64)
    fin = np.isfinite(b)
    if not np.array_equal(np.isfinite(a), fin) or np.isnan(a).any():
        raise AssertionError("merger and oracle disagree on the empty-bin (+inf) pattern")
    max_err = float(np.max(np.abs(a[fin] - b[fin]))) if fin.any() else 0.0
    return {"amrdock_ms": fast_ms, "oracle_ms": ref_ms, "max_err_vs_oracle_m": max_err}


def merge_rows(results: Sequence[Mapping[str, Any]]) -> list[dict[str, object]]:
    """The two rows (``amrdock``, ``oracle_loop``) from :func:`run_merge_trial` results."""
    robot = _robot()
    beams_in = sum(lidar.beams for lidar in robot.lidars)
    bins = MergerParams().bins
    max_err = max((float(r["max_err_vs_oracle_m"]) for r in results), default=0.0)
    return [
        {
            "method": "amrdock",
            "merge_ms": distribution(float(r["amrdock_ms"]) for r in results),
            "beams_in": beams_in,
            "bins_out": bins,
            "max_err_vs_oracle_m": max_err,
        },
        {
            "method": "oracle_loop",
            "merge_ms": distribution(float(r["oracle_ms"]) for r in results),
            "beams_in": beams_in,
            "bins_out": bins,
            "max_err_vs_oracle_m": 0.0,
        },
    ]


def run_merge_bench(*, trials: int = 2000, seed: int = 0) -> list[dict[str, object]]:
    """Time the vectorized merger and the loop reference on the same synthetic scans.

    Returns one row per method (``"amrdock"``, ``"oracle_loop"``) with
    ``merge_ms`` (distribution of per-call wall times, ms), ``beams_in``,
    ``bins_out`` and ``max_err_vs_oracle_m`` (max |range difference| over
    finite bins; raises ``AssertionError`` if the +inf patterns disagree).
    The oracle is run on ``trials`` inputs too, about 4 ms each. Trial ``k`` is
    :func:`run_merge_trial` ``(seed=seed, index=k)``.
    """
    if trials < 1:
        raise ValueError("trials: must be >= 1")
    return merge_rows([run_merge_trial(seed=seed, index=k) for k in range(trials)])
