"""What the localizers see: beam sets (nav2 ``LaserData`` style) grouped in one observation.

A :class:`BeamSet` is one laser's beams: ranges (m) along bearings (rad) in
the sensor frame, and the sensor pose in ``base_footprint``. The thesis's
inputs map to beam sets as

* variant A, the merged virtual ``LaserScan`` -> :func:`beams_from_scan` with
  the virtual sensor pose (the base centre for the default merger);
* variant B, the merged ``PointCloud2`` (points in the base frame) ->
  :func:`beams_from_cloud`: range and bearing of each point from the cloud
  frame's origin, sorted by bearing so that beam subsampling is even;
* the individual lidars -> :func:`observation_from_lidars`: one beam set per
  lidar at its own mount.

An :class:`Observation` bundles beam sets taken at one instant ``stamp_s``
(the points must already be expressed in the base pose at that instant, e.g.
by the merger's deskew).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from amrdock.geometry.se2 import SE2
from amrdock.geometry.se3 import SE3, yaw_from_quat
from amrdock.messages import LaserScan, PointCloud2

__all__ = [
    "BeamSet",
    "Observation",
    "beams_from_cloud",
    "beams_from_points",
    "beams_from_scan",
    "observation_from_lidars",
    "se2_of_mount",
]

F64 = NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class BeamSet:
    """One laser's beams.

    Attributes:
        sensor_in_base: sensor pose in ``base_footprint``.
        ranges: ``(N,)`` ranges (m); REP 117: ``+inf`` no return, ``-inf`` too
            close, NaN invalid.
        bearings: ``(N,)`` beam angles (rad, CCW) in the sensor frame.
        range_min: the sensor's minimum range (m); readings ``<=`` it are invalid.
        range_max: the sensor's maximum range (m); readings ``>=`` it are "no return".
    """

    sensor_in_base: SE2
    ranges: F64
    bearings: F64
    range_min: float
    range_max: float

    def __post_init__(self) -> None:
        if self.ranges.shape != self.bearings.shape or self.ranges.ndim != 1:
            raise ValueError("ranges: ranges and bearings must be 1-D arrays of the same length")
        if not self.range_max > self.range_min:
            raise ValueError("range_max: must be greater than range_min")

    def __len__(self) -> int:
        return int(self.ranges.shape[0])

    def valid(self, range_min: float | None = None, range_max: float | None = None) -> NDArray[np.bool_]:
        """Beams with a real return, ``lo < r < hi`` (limits default to the sensor's)."""
        lo = self.range_min if range_min is None else range_min
        hi = self.range_max if range_max is None else range_max
        r = self.ranges
        with np.errstate(invalid="ignore"):
            return np.isfinite(r) & (r > lo) & (r < hi)

    def endpoints_in_base(self, mask: NDArray[np.bool_] | None = None) -> F64:
        """Beam endpoints ``(M, 2)`` (m) in ``base_footprint`` for the beams in ``mask``
        (default: :meth:`valid`)."""
        m = self.valid() if mask is None else mask
        r = self.ranges[m]
        a = self.bearings[m] + self.sensor_in_base.yaw
        s = self.sensor_in_base
        return np.stack([s.x + r * np.cos(a), s.y + r * np.sin(a)], axis=1)


@dataclass(frozen=True, slots=True)
class Observation:
    """Beam sets observed at ``stamp_s`` (s), all relative to the base pose at that time."""

    stamp_s: float
    beams: tuple[BeamSet, ...]

    def points_in_base(self) -> F64:
        """All valid endpoints ``(M, 2)`` (m) in ``base_footprint``."""
        parts = [b.endpoints_in_base() for b in self.beams]
        return np.concatenate(parts) if parts else np.zeros((0, 2))

    @property
    def beam_count(self) -> int:
        return sum(len(b) for b in self.beams)


def se2_of_mount(mount: SE2 | SE3) -> SE2:
    """Planar part (x, y, yaw) of a sensor mount in ``base_footprint``."""
    if isinstance(mount, SE2):
        return mount
    t = np.asarray(mount.translation, dtype=np.float64)
    return SE2(float(t[0]), float(t[1]), yaw_from_quat(mount.quat))


def beams_from_scan(scan: LaserScan, sensor_in_base: SE2 | SE3 | None = None) -> BeamSet:
    """A ``LaserScan`` as a beam set (``sensor_in_base`` defaults to the base origin)."""
    mount = SE2() if sensor_in_base is None else se2_of_mount(sensor_in_base)
    return BeamSet(
        mount,
        scan.ranges.astype(np.float64),
        scan.angles(),
        float(scan.range_min),
        float(scan.range_max),
    )


def beams_from_points(
    points_xy: NDArray[np.floating], *, range_min: float, range_max: float, origin: SE2 | None = None
) -> BeamSet:
    """Points ``(N, 2)`` (m, in the frame ``origin`` is given in, default ``base_footprint``)
    as beams from ``origin``, sorted by bearing."""
    o = SE2() if origin is None else origin
    p = o.inverse().apply(np.asarray(points_xy, dtype=np.float64).reshape(-1, 2))
    r = np.hypot(p[:, 0], p[:, 1])
    a = np.arctan2(p[:, 1], p[:, 0])
    order = np.argsort(a, kind="stable")
    return BeamSet(o, r[order], a[order], range_min, range_max)


def beams_from_cloud(
    cloud: PointCloud2,
    *,
    range_min: float,
    range_max: float,
    cloud_in_base: SE2 | None = None,
    min_height_m: float = -math.inf,
    max_height_m: float = math.inf,
) -> BeamSet:
    """A ``PointCloud2`` (x, y, z in a frame at ``cloud_in_base``, default the base) as beams
    from that frame's origin; points outside ``[min_height_m, max_height_m]`` or non-finite
    are dropped."""
    xyz = cloud.xyz().astype(np.float64)
    keep = np.isfinite(xyz).all(axis=1) & (xyz[:, 2] >= min_height_m) & (xyz[:, 2] <= max_height_m)
    o = SE2() if cloud_in_base is None else cloud_in_base
    pts_base = o.apply(xyz[keep, :2])
    return beams_from_points(pts_base, range_min=range_min, range_max=range_max, origin=o)


def observation_from_lidars(
    scans: Sequence[LaserScan], mounts: Mapping[str, SE2 | SE3], *, stamp_s: float
) -> Observation:
    """One beam set per lidar scan, placed at the lidar's mount (scans of unknown frames are skipped).

    The points are used as measured: for a moving robot, either the scans must
    be close to ``stamp_s`` or the caller must accept the motion during them.
    """
    sets = tuple(beams_from_scan(s, mounts[s.header.frame_id]) for s in scans if s.header.frame_id in mounts)
    return Observation(stamp_s, sets)
