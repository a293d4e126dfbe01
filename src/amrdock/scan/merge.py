"""Merge N planar lidar scans into one cloud and one virtual 360-degree LaserScan.

This replaces the thesis's ``ros2_laser_scan_merger`` + ``pointcloud_to_laserscan``
pipeline and fixes its known defects:

* **Parallax**: each virtual bin holds the *closest* return of all lidars
  along that virtual angle, not the last one written.
* **Out-of-range bin**: the virtual scan has ``N`` bins with
  ``angle_max = angle_min + (N - 1) * angle_increment`` and beams are assigned
  to the *nearest* bin centre; for a full circle the index wraps modulo ``N``
  (an angle of exactly +pi lands in the -pi bin), otherwise points beyond
  half a bin past either end are dropped. No index ever reaches ``N``.
* **Height filter**: the default height band contains ``z = 0`` points.
* **REP 117**: empty bins are ``+inf``; NaN is never emitted; virtual ranges
  below ``range_min_m`` or above ``range_max_m`` are dropped, not emitted.
* **Dead lidars**: a missing or stale scan only empties its sector and is
  reported in :attr:`MergedScan.diagnostics` (WARN; ERROR if none is usable).

Frames: lidar mounts are poses in ``base_footprint``; the virtual sensor frame
is ``(virtual_x_m, virtual_y_m, virtual_yaw_rad)`` in ``base_footprint`` (z and
roll/pitch aligned with the base, so heights are ``base_footprint`` z).
Units: metres, radians, seconds (degrees only where the name says ``_deg``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from amrdock.config._validate import rule
from amrdock.geometry.se3 import SE3
from amrdock.messages import (
    DiagnosticStatus,
    Header,
    KeyValue,
    LaserScan,
    PointCloud2,
    Time,
    xyz_cloud,
)
from amrdock.scan._footprint import (
    normalize_polygon,
    points_in_grown_polygon,
    ray_grown_convex_interval,
)

__all__ = ["MergedScan", "MergerParams", "ScanMerger", "merge_scans"]

F64 = NDArray[np.float64]
TWO_PI = 2.0 * math.pi
_FULL_CIRCLE_TOL = 1e-9
_WINDOW_EPS_DEG = 1e-6  # window edges are inclusive up to this tolerance
_F64_MAX = float(np.finfo(np.float64).max)

OK, WARN, ERROR = 0, 1, 2
DIAGNOSTIC_NAME = "scan_merger"


@dataclass(frozen=True, slots=True, kw_only=True)
class MergerParams:
    """Parameters of the merger (names carry units; ranges are checked by the YAML loader).

    ``frame_id`` labels the outputs; it must name the virtual sensor frame
    (e.g. ``"virtual_laser"``) whenever the virtual origin is not the base
    centre. Heights ``min_height_m <= z <= max_height_m`` (inclusive) are
    measured in the virtual frame, i.e. above the floor.

    Virtual scan: bins at ``angle_min_rad + k * angle_increment_rad`` in the
    virtual sensor frame. If ``angle_max_rad - angle_min_rad`` is 2*pi (full
    circle) there are ``N = round(2*pi / angle_increment_rad)`` bins and the
    increment is adjusted to ``2*pi / N`` (exact for the default 2*pi/720, the lidars' 0.5 deg);
    otherwise ``N = floor((angle_max - angle_min) / increment) + 1`` so that the
    last bin never lies past ``angle_max_rad``.

    ``lidar_windows_deg`` maps a lidar frame id to an inclusive ``(min_deg,
    max_deg)`` window in that lidar's own frame (angles wrapped to
    [-180, 180)); ``min_deg > max_deg`` denotes a window across +-180 deg.
    Lidars without an entry keep all beams.

    The footprint self-filter (active when a footprint polygon is given) drops
    points inside the footprint grown by ``footprint_padding_m`` (rounded
    Minkowski growth), tested in ``base_footprint`` at measurement time.
    """

    frame_id: str = "base_footprint"
    angle_min_rad: float = field(default=-math.pi, metadata=rule(ge=-TWO_PI, le=TWO_PI))
    angle_max_rad: float = field(default=math.pi, metadata=rule(ge=-TWO_PI, le=TWO_PI))
    angle_increment_rad: float = field(default=TWO_PI / 720, metadata=rule(gt=0.0, le=math.pi))
    range_min_m: float = field(default=0.05, metadata=rule(ge=0.0))
    range_max_m: float = field(default=30.0, metadata=rule(gt=0.0))
    min_height_m: float = field(default=-1.0)
    max_height_m: float = field(default=2.0)
    max_scan_age_s: float = field(default=0.2, metadata=rule(gt=0.0))
    virtual_x_m: float = 0.0
    virtual_y_m: float = 0.0
    virtual_yaw_rad: float = field(default=0.0, metadata=rule(ge=-TWO_PI, le=TWO_PI))
    lidar_windows_deg: dict[str, tuple[float, float]] = field(default_factory=dict, hash=False)
    footprint_padding_m: float = field(default=0.02, metadata=rule(ge=0.0))
    deskew: bool = False

    def __post_init__(self) -> None:
        span = self.angle_max_rad - self.angle_min_rad
        if not span > 0.0:
            raise ValueError("angle_max_rad: must be greater than angle_min_rad")
        if span > TWO_PI + _FULL_CIRCLE_TOL:
            raise ValueError("angle_max_rad: angle_max_rad - angle_min_rad must be <= 2*pi")
        if not self.range_max_m > self.range_min_m:
            raise ValueError("range_max_m: must be greater than range_min_m")
        if not self.max_height_m >= self.min_height_m:
            raise ValueError("max_height_m: must be >= min_height_m")
        offset = (self.virtual_x_m, self.virtual_y_m, self.virtual_yaw_rad) != (0.0, 0.0, 0.0)
        if offset and self.frame_id == "base_footprint":
            raise ValueError(
                "frame_id: name the virtual sensor frame (not base_footprint) when the "
                "virtual origin is offset"
            )
        for name, window in self.lidar_windows_deg.items():
            if len(window) != 2 or not all(math.isfinite(v) and -180.0 <= v <= 180.0 for v in window):
                raise ValueError(f"lidar_windows_deg: {name} must be (min_deg, max_deg) within [-180, 180]")

    @property
    def full_circle(self) -> bool:
        """Whether the virtual scan covers the whole circle (indices wrap)."""
        return self.angle_max_rad - self.angle_min_rad >= TWO_PI - _FULL_CIRCLE_TOL

    @property
    def bins(self) -> int:
        """Number ``N`` of virtual scan bins."""
        if self.full_circle:
            return max(1, round(TWO_PI / self.angle_increment_rad))
        span = self.angle_max_rad - self.angle_min_rad
        return math.floor(span / self.angle_increment_rad + 1e-9) + 1

    @property
    def bin_increment_rad(self) -> float:
        """Effective bin spacing (``2*pi/N`` for a full circle)."""
        return TWO_PI / self.bins if self.full_circle else self.angle_increment_rad

    @property
    def scan_angle_max_rad(self) -> float:
        """``angle_max`` of the emitted scan: the last bin centre, ``<= angle_max_rad``."""
        return self.angle_min_rad + (self.bins - 1) * self.bin_increment_rad


@dataclass(frozen=True, slots=True)
class MergedScan:
    """Result of one merge.

    Attributes:
        cloud: all valid returns of the used lidars after the angle windows,
            the footprint self-filter and (optionally) deskew, as float32
            x, y, z in the virtual sensor frame (``params.frame_id``), lidars in
            ``mounts`` order, beams in scan order. The virtual-scan height and
            range limits are not applied to the cloud.
        scan: the virtual scan (closest return per bin, ``+inf`` when empty).
        used: frame ids of the lidars that contributed (``mounts`` order).
        stale_or_missing: frame ids in ``mounts`` without a fresh scan.
        diagnostics: OK, WARN (some lidars missing or stale, or unknown frames)
            or ERROR (no usable lidar).
    """

    cloud: PointCloud2
    scan: LaserScan
    used: tuple[str, ...]
    stale_or_missing: tuple[str, ...]
    diagnostics: DiagnosticStatus


_GeomKey = tuple[float, float, int, float, float]


def _geom_key(scan: LaserScan) -> _GeomKey:
    return (
        float(scan.angle_min),
        float(scan.angle_increment),
        int(scan.ranges.shape[0]),
        float(scan.range_min),
        float(scan.range_max),
    )


def _window_mask(angles: F64, window: tuple[float, float] | None) -> NDArray[np.bool_]:
    """Beams (lidar-frame angles, rad) inside the inclusive ``(min_deg, max_deg)`` window."""
    if window is None:
        return np.ones(angles.shape[0], dtype=bool)
    deg = np.degrees((angles + math.pi) % TWO_PI - math.pi)
    lo, hi = float(window[0]) - _WINDOW_EPS_DEG, float(window[1]) + _WINDOW_EPS_DEG
    if window[0] <= window[1]:
        return (deg >= lo) & (deg <= hi)
    return (deg >= lo) | (deg <= hi)


def _cat(parts: list[F64], shape: tuple[int, ...]) -> F64:
    """Concatenate per-lidar tables (empty table of ``shape`` if there are none)."""
    return np.concatenate(parts) if parts else np.zeros(shape)


def _stamp_s(scan: LaserScan) -> float:
    return scan.header.stamp.to_s()


@dataclass(slots=True)
class _Freshness:
    """Per-merge bookkeeping of :meth:`ScanMerger._check_freshness` (``mounts`` order)."""

    scans: dict[str, LaserScan] = field(default_factory=dict)  # fresh scans by frame id
    used: list[str] = field(default_factory=list)
    bad: list[str] = field(default_factory=list)  # stale or missing
    details: list[KeyValue] = field(default_factory=list)  # one diagnostic value per lidar


class ScanMerger:
    """Vectorized merger with per-lidar beam geometry cached between calls.

    Args:
        params: merger parameters.
        mounts: lidar frame id -> lidar pose in ``base_footprint``; the order
            fixes the cloud's point order and the diagnostics' lidar order.
        footprint: robot footprint polygon ``(M, 2)`` in ``base_footprint``
            (m), or ``None`` to disable the self-filter.

    Beam directions, angle windows and footprint intervals are computed once
    per lidar and recomputed only when a scan's ``angle_min``,
    ``angle_increment``, beam count, ``range_min`` or ``range_max`` changes.
    Not thread-safe (it reuses internal buffers).
    """

    def __init__(
        self,
        params: MergerParams,
        mounts: Mapping[str, SE3],
        *,
        footprint: NDArray[np.floating] | None = None,
    ) -> None:
        if not mounts:
            raise ValueError("mounts: at least one lidar mount is required")
        self.params = params
        self._names: tuple[str, ...] = tuple(mounts)
        self._mounts: dict[str, SE3] = dict(mounts)
        self._polygon: F64 | None = None
        self._convex = True
        if footprint is not None:
            self._polygon, self._convex = normalize_polygon(footprint)
        yaw = params.virtual_yaw_rad
        self._virtual_identity = params.virtual_x_m == 0.0 and params.virtual_y_m == 0.0 and yaw == 0.0
        c, s = math.cos(yaw), math.sin(yaw)
        # base -> virtual: p_v = R(-yaw) (p_b - t)
        self._base_to_virtual_rot = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])
        self._virtual_origin = np.array([params.virtual_x_m, params.virtual_y_m, 0.0])
        self._virtual_cs = (c, s)
        self._n_bins = params.bins
        self._bin_inc = params.bin_increment_rad
        self._scan_angle_max = params.scan_angle_max_rad
        self._full_circle = params.full_circle
        self._keys: dict[str, _GeomKey] = {}
        self._slices: dict[str, tuple[int, int]] = {}
        self._build()

    # ------------------------------------------------------------------ layout
    def _build(self) -> None:
        """(Re)build the concatenated per-beam tables of all lidars with known geometry."""
        pad = self.params.footprint_padding_m
        o_b: list[F64] = []
        d_b: list[F64] = []
        lo: list[F64] = []
        hi: list[F64] = []
        t_in: list[F64] = []
        t_out: list[F64] = []
        beam_i: list[F64] = []
        self._slices = {}
        start = 0
        for name in self._names:
            key = self._keys.get(name)
            if key is None:
                self._slices[name] = (start, start)
                continue
            a_min, a_inc, n, r_min, r_max = key
            angles = a_min + a_inc * np.arange(n, dtype=np.float64)
            mount = self._mounts[name]
            rot = np.asarray(mount.rotation, dtype=np.float64)
            dirs = np.stack([np.cos(angles), np.sin(angles), np.zeros(n)], axis=1) @ rot.T
            orig = np.broadcast_to(np.asarray(mount.translation, dtype=np.float64), (n, 3))
            low = np.full(n, r_min)
            high = np.full(n, min(r_max, _F64_MAX))
            low[~_window_mask(angles, self.params.lidar_windows_deg.get(name))] = np.inf
            if self._polygon is not None and self._convex:
                ti, to = ray_grown_convex_interval(
                    np.ascontiguousarray(orig[:, :2]), dirs[:, :2], self._polygon, pad
                )
            else:
                ti, to = np.full(n, np.inf), np.full(n, -np.inf)
            o_b.append(np.array(orig))
            d_b.append(dirs)
            lo.append(low)
            hi.append(high)
            t_in.append(ti)
            t_out.append(to)
            beam_i.append(np.arange(n, dtype=np.float64))
            self._slices[name] = (start, start + n)
            start += n
        total = start
        self._o_b: F64 = _cat(o_b, (0, 3))
        self._d_b: F64 = _cat(d_b, (0, 3))
        self._beam_i: F64 = _cat(beam_i, (0,))
        low_all: F64 = _cat(lo, (0,))
        self._hi: F64 = _cat(hi, (0,))
        self._t_in: F64 = _cat(t_in, (0,))
        self._t_out: F64 = _cat(t_out, (0,))
        hits = self._t_in <= self._t_out
        # Fast path: every footprint interval starts at or before range_min, so
        # "outside the footprint" is just "range > t_out", folded into ``lo``.
        self._general = bool(np.any(hits & (self._t_in > low_all)))
        if not self._general:
            fold = hits & (self._t_out >= low_all)
            low_all = np.where(fold, np.nextafter(self._t_out, np.inf), low_all)
        self._lo: F64 = low_all
        # Per-beam origins and directions as (3, B) rows, in base_footprint (for
        # deskew and the polygon point test) and in the virtual frame.
        self._o_b3: F64 = np.ascontiguousarray(self._o_b.T)
        self._d_b3: F64 = np.ascontiguousarray(self._d_b.T)
        self._o_v3: F64 = np.ascontiguousarray(
            ((self._o_b - self._virtual_origin) @ self._base_to_virtual_rot.T).T
        )
        self._d_v3: F64 = np.ascontiguousarray((self._d_b @ self._base_to_virtual_rot.T).T)
        self._buf: F64 = np.full(total, np.nan)
        self._dt: F64 = np.zeros(total)

    # ------------------------------------------------------------------- merge
    def merge(
        self,
        scans: Sequence[LaserScan | None],
        *,
        now_s: float,
        motion: tuple[float, float, float] | None = None,
    ) -> MergedScan:
        """Merge the latest scans into a cloud and a virtual scan stamped ``now_s``.

        Args:
            scans: scans in any order, matched to ``mounts`` by
                ``header.frame_id`` (``None`` entries are ignored; with
                duplicates the newest stamp wins; unknown frames are ignored and
                reported).
            now_s: current time (s, same clock as the scan stamps) and the
                output stamp. A scan is used when ``|now_s - stamp| <=
                max_scan_age_s``.
            motion: constant body velocity ``(vx_mps, vy_mps, wz_radps)`` in
                ``base_footprint``; with ``params.deskew`` each beam ``i``
                (measured at ``stamp + i * time_increment``) is moved into the
                base pose **at ``now_s``** by the exact SE(2) constant-twist
                motion. Without deskew, points are used as measured.

        Returns:
            The :class:`MergedScan`.
        """
        p = self.params
        chosen, unknown = self._newest_known(scans)
        fresh = self._check_freshness(chosen, now_s)
        deskew = p.deskew and motion is not None
        self._load_ranges(fresh.scans, now_s=now_s, deskew=deskew)
        x, y, z = self._points_in_virtual(motion if deskew else None)
        pts = np.empty((x.shape[0], 3), dtype=np.float32)
        pts[:, 0] = x
        pts[:, 1] = y
        pts[:, 2] = z

        header = Header(stamp=Time.from_ns(round(now_s * 1e9)), frame_id=p.frame_id)
        diag = _diagnostics(
            used=fresh.used,
            bad=fresh.bad,
            unknown=unknown,
            details=fresh.details,
            n_lidars=len(self._names),
            n_points=pts.shape[0],
        )
        return MergedScan(
            cloud=xyz_cloud(header, pts),
            scan=self._virtual_scan(header, x, y, z),
            used=tuple(fresh.used),
            stale_or_missing=tuple(fresh.bad),
            diagnostics=diag,
        )

    def _newest_known(self, scans: Sequence[LaserScan | None]) -> tuple[dict[str, LaserScan], list[str]]:
        """Step 1: the newest scan per mounted frame id, and the unknown frame ids seen.

        ``None`` entries are skipped; of duplicates the larger ``header.stamp``
        (ns) wins, the first one on a tie. Unknown frame ids are returned in
        input order (with repeats).
        """
        chosen: dict[str, LaserScan] = {}
        unknown: list[str] = []
        for scan in scans:
            if scan is None:
                continue
            fid = scan.header.frame_id
            if fid not in self._mounts:
                unknown.append(fid)
                continue
            prev = chosen.get(fid)
            if prev is None or scan.header.stamp.to_ns() > prev.header.stamp.to_ns():
                chosen[fid] = scan
        return chosen, unknown

    def _check_freshness(self, chosen: Mapping[str, LaserScan], now_s: float) -> _Freshness:
        """Step 2: sort the mounted lidars (``mounts`` order) into fresh and stale/missing.

        A scan is fresh when ``|now_s - stamp_s| <= max_scan_age_s`` (s). The
        beam tables are rebuilt when a fresh scan's geometry
        (:func:`_geom_key`) differs from the cached one.

        Raises:
            ValueError: a fresh scan's ``ranges`` is not 1-D.
        """
        out = _Freshness()
        rebuild = False
        for name in self._names:
            scan = chosen.get(name)
            if scan is None:
                out.bad.append(name)
                out.details.append(KeyValue(name, "missing"))
                continue
            age = now_s - _stamp_s(scan)
            if abs(age) > self.params.max_scan_age_s:
                out.bad.append(name)
                out.details.append(KeyValue(name, f"stale: age {age:.3f} s"))
                continue
            if scan.ranges.ndim != 1:
                raise ValueError(f"scan {name}: ranges must be 1-D")
            key = _geom_key(scan)
            if self._keys.get(name) != key:
                self._keys[name] = key
                rebuild = True
            out.scans[name] = scan
            out.used.append(name)
            out.details.append(KeyValue(name, f"ok: age {age:.3f} s"))
        if rebuild:
            self._build()
        return out

    def _load_ranges(self, fresh: Mapping[str, LaserScan], *, now_s: float, deskew: bool) -> None:
        """Step 3: copy the fresh ranges (m) into the beam buffer ``_buf`` ``(B,)``.

        Beams of lidars without a fresh scan become NaN (never valid). With
        ``deskew``, ``_dt`` ``(B,)`` receives each beam's measurement time
        relative to ``now_s`` (s): ``stamp + i * time_increment - now_s``.
        """
        buf = self._buf
        for name in self._names:
            a, b = self._slices[name]
            if a == b:
                continue
            s = fresh.get(name)
            if s is None:
                buf[a:b] = np.nan
                continue
            buf[a:b] = s.ranges
            if deskew:
                np.multiply(self._beam_i[a:b], float(s.time_increment), out=self._dt[a:b])
                self._dt[a:b] += _stamp_s(s) - now_s

    def _points_in_virtual(self, motion: tuple[float, float, float] | None) -> tuple[F64, F64, F64]:
        """Step 4: the valid returns of ``_buf`` as ``(x, y, z)``, each ``(n,)`` float64,
        in the virtual sensor frame (m).

        A beam is valid inside its ``[lo, hi]`` range limits (angle window and
        convex footprint already folded in) and, on the general path, outside
        its footprint interval. Points are formed in ``base_footprint`` when
        they must be deskewed (``motion`` ``(vx_mps, vy_mps, wz_radps)`` given)
        or tested against a non-convex footprint, then moved to the virtual
        frame; otherwise directly in the virtual frame.
        """
        buf = self._buf
        valid = (buf >= self._lo) & (buf <= self._hi)
        if self._general:
            valid &= (buf < self._t_in) | (buf > self._t_out)
        r0 = np.where(valid, buf, 0.0)
        self_filter_points = self._polygon is not None and not self._convex
        base_frame = motion is not None or self_filter_points
        o, d = (self._o_b3, self._d_b3) if base_frame else (self._o_v3, self._d_v3)
        x = (o[0] + r0 * d[0])[valid]
        y = (o[1] + r0 * d[1])[valid]
        z = (o[2] + r0 * d[2])[valid]
        if not base_frame:
            return x, y, z
        dt = self._dt[valid]
        if self._polygon is not None and self_filter_points:
            keep = ~points_in_grown_polygon(x, y, self._polygon, self.params.footprint_padding_m)
            x, y, z, dt = x[keep], y[keep], z[keep], dt[keep]
        if motion is not None:
            x, y = _deskew(x, y, dt, motion)
        if not self._virtual_identity:
            (cv, sv), (vx, vy) = self._virtual_cs, self._virtual_origin[:2]
            x, y = cv * (x - vx) + sv * (y - vy), cv * (y - vy) - sv * (x - vx)
        return x, y, z

    def _virtual_scan(self, header: Header, x: F64, y: F64, z: F64) -> LaserScan:
        """Step 5: the virtual ``LaserScan`` of points ``(n,)`` (m, virtual frame)."""
        p = self.params
        return LaserScan(
            header=header,
            angle_min=p.angle_min_rad,
            angle_max=self._scan_angle_max,
            angle_increment=self._bin_inc,
            time_increment=0.0,
            scan_time=0.0,
            range_min=p.range_min_m,
            range_max=p.range_max_m,
            ranges=self._bin(x, y, z),
        )

    def _bin(self, x: F64, y: F64, z: F64) -> NDArray[np.float32]:
        """Closest planar range per virtual bin of points ``(n,)`` in the virtual frame.

        Returns float32 ``(N,)``, ``+inf`` where a bin is empty.
        """
        p = self.params
        n = self._n_bins
        out = np.full(n, np.inf)
        rho = np.sqrt(x * x + y * y)
        keep = (rho >= p.range_min_m) & (rho <= p.range_max_m)
        keep &= (z >= p.min_height_m) & (z <= p.max_height_m)
        k = np.rint((np.arctan2(y, x) - p.angle_min_rad) / self._bin_inc)
        if self._full_circle:
            idx = k.astype(np.intp) % n
        else:
            keep &= (k >= 0.0) & (k <= n - 1)
            idx = k.astype(np.intp)
        np.minimum.at(out, idx[keep], rho[keep])
        return out.astype(np.float32)


def _deskew(x: F64, y: F64, dt: F64, motion: tuple[float, float, float]) -> tuple[F64, F64]:
    """Move base-frame points measured ``dt`` s after the reference time into the reference pose.

    With constant body twist ``(vx, vy, wz)``, the base at ``t_ref + dt`` is
    ``exp(dt * twist)`` in the base at ``t_ref``: rotation ``theta = wz * dt``
    and translation ``V(theta) (vx, vy) dt`` with
    ``V = [[sin t / t, -(1 - cos t) / t], [(1 - cos t) / t, sin t / t]]``.
    All arrays are ``(n,)``; returns the moved ``(x, y)`` (z is unchanged).
    """
    vx, vy, wz = (float(v) for v in motion)
    theta = wz * dt
    c = np.cos(theta)
    s = np.sin(theta)
    a = np.sinc(theta / math.pi)  # sin(t)/t, exact at t = 0
    half = np.sinc(theta / TWO_PI)
    b = 0.5 * theta * half * half  # (1 - cos t)/t = 2 sin^2(t/2)/t, no cancellation
    tx = (a * vx - b * vy) * dt
    ty = (b * vx + a * vy) * dt
    return c * x - s * y + tx, s * x + c * y + ty


def _diagnostics(
    *,
    used: list[str],
    bad: list[str],
    unknown: list[str],
    details: list[KeyValue],
    n_lidars: int,
    n_points: int,
) -> DiagnosticStatus:
    values = (
        KeyValue("used", ",".join(used)),
        KeyValue("stale_or_missing", ",".join(bad)),
        KeyValue("points", str(n_points)),
        *details,
    )
    if unknown:
        values = (*values, KeyValue("unknown_frames", ",".join(sorted(set(unknown)))))
    if not used:
        level, msg = ERROR, f"no usable lidar scan (missing or stale: {', '.join(bad)})"
    elif bad:
        level = WARN
        msg = f"merged {len(used)}/{n_lidars} lidars; missing or stale: {', '.join(bad)}"
    elif unknown:
        level = WARN
        msg = f"merged {len(used)}/{n_lidars} lidars; ignored unknown frames"
    else:
        level, msg = OK, f"merged {len(used)}/{n_lidars} lidars"
    return DiagnosticStatus(level=level, name=DIAGNOSTIC_NAME, message=msg, values=values)


def merge_scans(
    scans: Sequence[LaserScan | None],
    mounts: Mapping[str, SE3],
    params: MergerParams,
    *,
    now_s: float,
    footprint: NDArray[np.floating] | None = None,
    motion: tuple[float, float, float] | None = None,
) -> MergedScan:
    """Functional form of :meth:`ScanMerger.merge` (builds the beam tables every call).

    Args:
        scans: the lidars' latest scans, any order, matched by ``header.frame_id``.
        mounts: lidar frame id -> lidar pose in ``base_footprint``.
        params: merger parameters.
        now_s: current time (s) and output stamp; freshness and deskew reference.
        footprint: footprint polygon ``(M, 2)`` in ``base_footprint``, or ``None``.
        motion: body velocity ``(vx_mps, vy_mps, wz_radps)`` for deskew.
    """
    merger = ScanMerger(params, mounts, footprint=footprint)
    return merger.merge(scans, now_s=now_s, motion=motion)
