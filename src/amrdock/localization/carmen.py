"""CARMEN log files (``.clf``, ``.log``, optionally gzipped): ODOM, FLASER and ROBOTLASER1 records.

Formats (one record per line, ``#`` comments, ``PARAM name value ...``):

* ``ODOM x y theta tv rv accel ipc_timestamp ipc_hostname logger_timestamp``
* ``FLASER n r_1 .. r_n x y theta odom_x odom_y odom_theta ipc_timestamp ipc_hostname logger_timestamp``
  (front laser, 180 deg field of view starting at -90 deg; ``x y theta`` is the
  laser pose -- raw odometry in a raw log, the corrected pose in a corrected one)
* ``ROBOTLASER1 type start_angle fov resolution max_range accuracy remission_mode n r_1 .. r_n
  m rem_1 .. rem_m laser_x laser_y laser_theta robot_x robot_y robot_theta tv rv
  forward_safety side_safety turn_axis ipc_timestamp ipc_hostname logger_timestamp``

Poses are planar ``(x_m, y_m, theta_rad)`` in the log's world frame. Reading is
the only I/O of the localization layer; parsing errors raise
:class:`~amrdock.localization.errors.CarmenError` naming file and line.
"""

from __future__ import annotations

import gzip
import math
import zlib
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from amrdock.geometry.se2 import SE2, wrap_angle
from amrdock.localization.errors import CarmenError
from amrdock.localization.observation import BeamSet

__all__ = [
    "CarmenLog",
    "LaserRecord",
    "OdomRecord",
    "match_scans",
    "parse_carmen",
    "read_carmen",
]

F64 = NDArray[np.float64]
FLASER_MAX_RANGE_M = 81.0  # SICK "no return" readings in CARMEN logs are 81.91 m and above


@dataclass(frozen=True, slots=True)
class OdomRecord:
    """An ``ODOM`` record: odometry pose and velocities (m/s, rad/s, m/s^2) at ``stamp_s``."""

    stamp_s: float
    pose: SE2
    tv: float
    rv: float
    accel: float


@dataclass(frozen=True, slots=True)
class LaserRecord:
    """A laser record (``FLASER`` or ``ROBOTLASER1``).

    Attributes:
        kind: the record type.
        stamp_s: ``ipc_timestamp`` (s).
        ranges: ``(N,)`` ranges (m) as logged.
        angle_min: bearing of the first beam in the laser frame (rad).
        angle_increment: bearing step (rad).
        max_range: readings at or above it are "no return" (m).
        laser_pose: the laser's pose in the log's world frame.
        odom_pose: the robot's odometry pose (FLASER: ``odom_x y theta``; ROBOTLASER1:
            ``robot_x y theta``).
        line: line number in the file (1-based).
    """

    kind: str
    stamp_s: float
    ranges: F64
    angle_min: float
    angle_increment: float
    max_range: float
    laser_pose: SE2
    odom_pose: SE2
    line: int

    @property
    def laser_in_base(self) -> SE2:
        """The laser's mount in the robot frame (``odom_pose^-1 * laser_pose``)."""
        return self.odom_pose.inverse() * self.laser_pose

    def beams(self, *, range_min: float = 0.0) -> BeamSet:
        """The record as a :class:`BeamSet` at :attr:`laser_in_base`; no-return readings are ``+inf``."""
        r = np.where(self.ranges >= self.max_range, np.inf, self.ranges)
        n = r.shape[0]
        bearings = self.angle_min + self.angle_increment * np.arange(n, dtype=np.float64)
        return BeamSet(self.laser_in_base, r, bearings, range_min, self.max_range)


@dataclass(frozen=True, slots=True)
class CarmenLog:
    """A parsed log: ``PARAM`` values, ``ODOM`` and laser records in file order."""

    source: str
    params: dict[str, str] = field(default_factory=dict)
    odometry: tuple[OdomRecord, ...] = ()
    lasers: tuple[LaserRecord, ...] = ()


def _pose(values: list[float]) -> SE2:
    return SE2(values[0], values[1], wrap_angle(values[2]))


def _floats(tokens: list[str], file: str, line: int) -> list[float]:
    try:
        return [float(t) for t in tokens]
    except ValueError as exc:
        raise CarmenError(file, line, f"expected numbers: {exc}") from None


def _count(token: str, file: str, line: int, what: str) -> int:
    """A non-negative count (``181``; CARMEN writes some as ``181.0``)."""
    value = _floats([token], file, line)[0]
    if not (math.isfinite(value) and value >= 0 and value == int(value)):
        raise CarmenError(file, line, f"{what} must be a non-negative integer (got {token!r})")
    return int(value)


def _parse_flaser(tok: list[str], file: str, line: int) -> LaserRecord:
    if len(tok) < 2:
        raise CarmenError(file, line, "FLASER: missing the number of readings")
    n = _count(tok[1], file, line, "FLASER: the number of readings")
    if n < 2 or len(tok) < 2 + n + 7:
        raise CarmenError(file, line, f"FLASER: expected {n} readings, 6 pose values and a timestamp")
    vals = _floats(tok[2 : 2 + n + 7], file, line)
    ranges = np.asarray(vals[:n], dtype=np.float64)
    fov = math.pi
    return LaserRecord(
        kind="FLASER",
        stamp_s=vals[n + 6],
        ranges=ranges,
        angle_min=-fov / 2.0,
        angle_increment=fov / (n - 1),
        max_range=FLASER_MAX_RANGE_M,
        laser_pose=_pose(vals[n : n + 3]),
        odom_pose=_pose(vals[n + 3 : n + 6]),
        line=line,
    )


def _parse_robotlaser(tok: list[str], file: str, line: int) -> LaserRecord:
    head = _floats(tok[1:9], file, line) if len(tok) >= 9 else []
    if len(head) < 8:
        raise CarmenError(file, line, "ROBOTLASER1: truncated header")
    start, _fov, res, max_range = head[1], head[2], head[3], head[4]
    n = _count(tok[8], file, line, "ROBOTLASER1: the number of readings")
    i = 9 + n
    if len(tok) < i + 1:
        raise CarmenError(file, line, f"ROBOTLASER1: expected {n} readings")
    ranges = np.asarray(_floats(tok[9:i], file, line), dtype=np.float64)
    m = _count(tok[i], file, line, "ROBOTLASER1: the number of remissions")
    j = i + 1 + m
    if len(tok) < j + 12:
        raise CarmenError(file, line, "ROBOTLASER1: expected poses, velocities and a timestamp")
    tail = _floats(tok[j : j + 12], file, line)
    return LaserRecord(
        kind="ROBOTLASER1",
        stamp_s=tail[11],
        ranges=ranges,
        angle_min=start,
        angle_increment=res,
        max_range=max_range,
        laser_pose=_pose(tail[0:3]),
        odom_pose=_pose(tail[3:6]),
        line=line,
    )


def _parse_odom(tok: list[str], file: str, line: int) -> OdomRecord:
    if len(tok) < 8:
        raise CarmenError(file, line, "ODOM: expected x y theta tv rv accel and a timestamp")
    v = _floats(tok[1:8], file, line)
    return OdomRecord(stamp_s=v[6], pose=_pose(v[0:3]), tv=v[3], rv=v[4], accel=v[5])


def parse_carmen(lines: Iterable[str], *, source: str = "<lines>") -> CarmenLog:
    """Parse CARMEN log lines (other record types are skipped)."""
    params: dict[str, str] = {}
    odom: list[OdomRecord] = []
    lasers: list[LaserRecord] = []
    for no, raw in enumerate(lines, start=1):
        tok = raw.split()
        if not tok or tok[0].startswith("#"):
            continue
        kind = tok[0]
        if kind == "PARAM" and len(tok) >= 3:
            params[tok[1]] = tok[2]
        elif kind == "ODOM":
            odom.append(_parse_odom(tok, source, no))
        elif kind == "FLASER":
            lasers.append(_parse_flaser(tok, source, no))
        elif kind == "ROBOTLASER1":
            lasers.append(_parse_robotlaser(tok, source, no))
    return CarmenLog(source, params, tuple(odom), tuple(lasers))


def _lines(path: Path, read: list[int]) -> Iterator[str]:
    """The text lines of ``path`` (gunzipped for ``.gz``); ``read[0]`` counts the lines given."""
    if path.suffix == ".gz":
        with gzip.open(path, "rt", encoding="ascii", errors="replace") as fh:
            for text in fh:
                read[0] += 1
                yield text
    else:
        with path.open(encoding="ascii", errors="replace") as fh:
            for text in fh:
                read[0] += 1
                yield text


def read_carmen(path: str | Path) -> CarmenLog:
    """Read a CARMEN log file (``.gz`` is decompressed).

    Raises:
        CarmenError: the file is missing, unreadable, a truncated or corrupt gzip stream, has
            no laser record at all (an empty or binary file), or a record is malformed
            (file and line named).
    """
    p = Path(path)
    if not p.is_file():
        raise CarmenError(str(p), 0, "is a folder, not a log file" if p.is_dir() else "file not found")
    read = [0]
    try:
        log = parse_carmen(_lines(p, read), source=str(p))
    except EOFError:
        raise CarmenError(str(p), read[0] + 1, "the gzip stream ends early: the file is truncated") from None
    except (OSError, zlib.error) as exc:
        text = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
        raise CarmenError(str(p), read[0] + 1, f"cannot read: {text}") from None
    if not log.lasers:
        raise CarmenError(
            str(p),
            read[0],
            f"no laser record (FLASER or ROBOTLASER1) in {read[0]} line(s): empty, or not a CARMEN log",
        )
    return log


def match_scans(raw: tuple[LaserRecord, ...], reference: tuple[LaserRecord, ...]) -> list[int]:
    """For every reference scan, the index of the raw scan with identical ranges (searched
    forward, so the matching is monotonic); -1 where none matches.

    A corrected (SLAM) log keeps the laser readings of the raw log it was made
    from, so identical range arrays pair reference poses with raw odometry.
    """
    out: list[int] = []
    j = 0
    for ref in reference:
        k = j
        while k < len(raw) and not (
            raw[k].ranges.shape == ref.ranges.shape and np.array_equal(raw[k].ranges, ref.ranges)
        ):
            k += 1
        if k < len(raw):
            out.append(k)
            j = k + 1
        else:
            out.append(-1)
    return out
