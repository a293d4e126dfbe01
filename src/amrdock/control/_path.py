"""Path geometry shared by the followers and the velocity profile (private).

A path is an ``(N, 3)`` float64 array of poses ``(x_m, y_m, yaw_rad)`` in
``map``, spaced a few centimetres apart; the last row is the goal pose.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from amrdock.control.errors import ControlError

F64 = NDArray[np.float64]

__all__ = ["F64", "PathGeometry", "as_path", "map_speed_cap", "path_geometry", "project", "smooth_angle"]


def as_path(path: F64) -> F64:
    """Validate and copy a path ``(N, 3)``; duplicate consecutive positions are dropped.

    Raises:
        ControlError: on a wrong shape, an empty path or non-finite values.
    """
    arr = np.array(path, dtype=np.float64, copy=True)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise ControlError(f"path must have shape (N, 3) (got {arr.shape})")
    if arr.shape[0] == 0:
        raise ControlError("path is empty")
    if not np.all(np.isfinite(arr)):
        raise ControlError("path has non-finite values")
    if arr.shape[0] > 1:
        # Keep the last row of every run of equal positions: the goal row always stays.
        step = np.hypot(*np.diff(arr[:, :2], axis=0).T)
        arr = arr[np.append(step > 1e-9, True)]
    return arr


@dataclass(frozen=True, slots=True)
class PathGeometry:
    """Arc-length description of a path with ``N`` poses.

    Attributes:
        xy: positions ``(N, 2)`` in ``map`` (m).
        s: arc length at each pose ``(N,)`` (m), ``s[0] = 0``.
        heading: unwrapped tangent heading ``(N,)`` (rad, ``map``).
        curvature: ``d heading / ds`` ``(N,)`` (1/m).
        goal_yaw: yaw of the last pose (rad, ``map``).
    """

    xy: F64
    s: F64
    heading: F64
    curvature: F64
    goal_yaw: float

    @property
    def length(self) -> float:
        return float(self.s[-1])


def path_geometry(path: F64) -> PathGeometry:
    """Arc length, tangent heading and curvature of a validated path ``(N, 3)``.

    The heading at a pose is the mean of its two adjacent segment headings
    (the segment's own at the ends); a one-pose path has length 0 and the
    pose's yaw as heading.
    """
    xy = np.ascontiguousarray(path[:, :2])
    n = xy.shape[0]
    if n == 1:
        z = np.zeros(1)
        return PathGeometry(xy, z, np.array([path[0, 2]]), z.copy(), float(path[0, 2]))
    d = np.diff(xy, axis=0)
    seg_len = np.hypot(d[:, 0], d[:, 1])
    s = np.concatenate([[0.0], np.cumsum(seg_len)])
    seg_head = np.unwrap(np.arctan2(d[:, 1], d[:, 0]))
    heading = np.empty(n)
    heading[0] = seg_head[0]
    heading[-1] = seg_head[-1]
    heading[1:-1] = 0.5 * (seg_head[:-1] + seg_head[1:])
    curvature = np.zeros(n)
    if n > 2:
        # Turn between adjacent segments over the mean of their lengths.
        turn = np.diff(seg_head)
        curvature[1:-1] = turn / (0.5 * (seg_len[:-1] + seg_len[1:]))
    return PathGeometry(xy, s, heading, curvature, float(path[-1, 2]))


def smooth_angle(values: F64, s: F64, sigma_m: float) -> F64:
    """Gaussian smoothing of an unwrapped angle ``(N,)`` over arc length ``s`` (m), edges held."""
    if sigma_m <= 0.0 or values.size < 3:
        return values.copy()
    ds = max(float(np.median(np.diff(s))), 1e-6)
    half = math.ceil(3.0 * sigma_m / ds)
    k = np.arange(-half, half + 1) * ds
    w = np.exp(-0.5 * (k / sigma_m) ** 2)
    w /= w.sum()
    padded = np.concatenate([np.full(half, values[0]), values, np.full(half, values[-1])])
    out: F64 = np.convolve(padded, w, mode="valid")
    return out


def project(geom: PathGeometry, point: F64, lo: int, hi: int) -> tuple[float, float, int]:
    """Project ``point`` ``(2,)`` (``map``) onto path segments ``lo..hi-1``.

    Returns:
        ``(s_m, cross_track_m, segment)``: arc length of the foot point, signed
        lateral offset of the point (positive = left of the path), and the
        index of the segment. A one-pose path returns ``(0, 0, 0)``.
    """
    n = geom.xy.shape[0]
    if n < 2:
        return 0.0, 0.0, 0
    lo = max(0, min(lo, n - 2))
    hi = max(lo + 1, min(hi, n - 1))
    a = geom.xy[lo:hi]
    b = geom.xy[lo + 1 : hi + 1]
    ab = b - a
    ap = point - a
    len2 = np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-18)
    t = np.clip(np.einsum("ij,ij->i", ap, ab) / len2, 0.0, 1.0)
    foot = a + t[:, None] * ab
    dist2 = np.einsum("ij,ij->i", point - foot, point - foot)
    k = int(np.argmin(dist2))
    seg = lo + k
    seg_len = math.sqrt(float(len2[k]))
    s = float(geom.s[seg]) + float(t[k]) * seg_len
    cross = float(ab[k, 0] * ap[k, 1] - ab[k, 1] * ap[k, 0]) / seg_len
    return s, cross, seg


def map_speed_cap(raw: F64, kept: F64, speed_cap: F64) -> F64:
    """Map a per-pose cap of the raw path onto the de-duplicated path (nearest raw pose)."""
    cap = np.asarray(speed_cap, dtype=np.float64)
    raw_arr = np.asarray(raw, dtype=np.float64)
    if cap.shape != (raw_arr.shape[0],):
        raise ControlError(f"speed_cap must have shape ({raw_arr.shape[0]},) (got {cap.shape})")
    if np.any(~np.isfinite(cap)) or np.any(cap < 0.0):
        raise ControlError("speed_cap must be finite and >= 0")
    if kept.shape[0] == raw_arr.shape[0]:
        return cap
    # Rows were dropped (duplicates): take the minimum cap of each run.
    step = np.hypot(*np.diff(raw_arr[:, :2], axis=0).T)
    run = np.concatenate([[0], np.cumsum(step > 1e-9)])
    out = np.full(kept.shape[0], np.inf)
    np.minimum.at(out, run, cap)
    return out
