"""A TF buffer: a short history per frame pair, interpolation, and a clear error on extrapolation.

The stack's nodes never hold each other's objects to learn where a frame is:
they ask a :class:`TransformLookup` for "frame ``source`` in frame ``target``
at stamp ``t``", as ROS nodes ask ``tf2_ros.Buffer``. :class:`TfBuffer` is the
implementation for the sim-time bus; the ROS 2 adapters implement the same
Protocol over ``tf2_ros.Buffer``.

Semantics follow tf2: each child frame has one parent; ``/tf_static``
transforms hold at every time; dynamic transforms are interpolated between
the two samples around the stamp (linear in translation, slerp in rotation).
A stamp before the oldest sample, or after the newest by more than the
caller's ``tolerance_ns``, raises :class:`ExtrapolationError` (within the
tolerance the newest sample is held, never extrapolated). Stamps are integer
nanoseconds of the stack's clock.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from amrdock.errors import AmrdockError
from amrdock.geometry.se2 import SE2
from amrdock.geometry.se3 import SE3, quat_from_matrix, quat_to_matrix, yaw_from_quat
from amrdock.messages import TFMessage, TransformStamped

__all__ = [
    "ConnectivityError",
    "ExtrapolationError",
    "TfBuffer",
    "TfError",
    "TransformLookup",
    "se2_of",
]

F64 = NDArray[np.float64]


class TfError(AmrdockError):
    """A transform cannot be given (unknown frame, no path, or out of the history)."""


class ConnectivityError(TfError):
    """The two frames are not in one tree (or one of them is unknown)."""


class ExtrapolationError(TfError):
    """The stamp lies outside a frame pair's history (past, or future beyond the tolerance)."""


class TransformLookup(Protocol):
    """What a node needs of TF: where ``source_frame`` is in ``target_frame`` at a stamp."""

    def lookup(
        self, target_frame: str, source_frame: str, stamp_ns: int | None = None, *, tolerance_ns: int = 0
    ) -> SE3:
        """``source_frame``'s pose in ``target_frame`` at ``stamp_ns`` (``None``: the latest
        time common to every transform of the chain, tf2's ``Time(0)``).

        Raises:
            ConnectivityError: no chain between the frames.
            ExtrapolationError: the stamp is outside the history (beyond ``tolerance_ns`` ahead).
        """
        ...

    def lookup_se2(
        self, target_frame: str, source_frame: str, stamp_ns: int | None = None, *, tolerance_ns: int = 0
    ) -> SE2:
        """:meth:`lookup` projected on the floor plane: ``(x, y, yaw)``."""
        ...


def se2_of(pose: SE3) -> SE2:
    """The planar part ``(x, y, yaw)`` of a spatial pose."""
    q = quat_from_matrix(pose.rotation)
    return SE2(float(pose.translation[0]), float(pose.translation[1]), yaw_from_quat(q))


def _slerp(q0: F64, q1: F64, u: float) -> F64:
    d = float(q0 @ q1)
    if d < 0.0:
        q1, d = -q1, -d
    if d > 0.9995:
        q: F64 = q0 + u * (q1 - q0)
        return q / float(np.linalg.norm(q))
    th = math.acos(min(1.0, d))
    out: F64 = (math.sin((1.0 - u) * th) * q0 + math.sin(u * th) * q1) / math.sin(th)
    return out


@dataclass(slots=True)
class _History:
    """Samples of one child frame in its parent: stamps (ns, ascending), translations, quaternions."""

    parent: str
    stamps: list[int] = field(default_factory=list)
    xyz: list[F64] = field(default_factory=list)
    quat: list[F64] = field(default_factory=list)

    def insert(self, t_ns: int, xyz: F64, q: F64, cache_ns: int) -> None:
        i = bisect.bisect_right(self.stamps, t_ns)
        if i > 0 and self.stamps[i - 1] == t_ns:  # same stamp: the newer message wins
            self.xyz[i - 1], self.quat[i - 1] = xyz, q
        else:
            self.stamps.insert(i, t_ns)
            self.xyz.insert(i, xyz)
            self.quat.insert(i, q)
        cut = bisect.bisect_left(self.stamps, self.stamps[-1] - cache_ns)
        if cut > 0:
            del self.stamps[:cut], self.xyz[:cut], self.quat[:cut]

    def at(self, t_ns: int, tolerance_ns: int, child: str) -> SE3:
        st = self.stamps
        if t_ns > st[-1]:
            if t_ns - st[-1] > tolerance_ns:
                raise ExtrapolationError(
                    f"{self.parent} -> {child}: stamp {t_ns * 1e-9:.4f} s is "
                    f"{(t_ns - st[-1]) * 1e-9:.4f} s after the newest transform "
                    f"(tolerance {tolerance_ns * 1e-9:.4f} s)"
                )
            return SE3(quat_to_matrix(self.quat[-1]), self.xyz[-1].copy())
        if t_ns < st[0]:
            raise ExtrapolationError(
                f"{self.parent} -> {child}: stamp {t_ns * 1e-9:.4f} s is before the oldest "
                f"transform ({st[0] * 1e-9:.4f} s)"
            )
        i = bisect.bisect_left(st, t_ns)
        if st[i] == t_ns:
            return SE3(quat_to_matrix(self.quat[i]), self.xyz[i].copy())
        t0, t1 = st[i - 1], st[i]
        u = (t_ns - t0) / (t1 - t0)
        xyz = (1.0 - u) * self.xyz[i - 1] + u * self.xyz[i]
        return SE3(quat_to_matrix(_slerp(self.quat[i - 1], self.quat[i], u)), xyz)


class TfBuffer:
    """The transform tree with ``cache_s`` of history per dynamic frame (tf2's ``Buffer``).

    Feed it every ``/tf`` and ``/tf_static`` message (:meth:`add_message`);
    ask it with :meth:`lookup` / :meth:`lookup_se2`.
    """

    def __init__(self, *, cache_s: float = 10.0) -> None:
        self.cache_ns = round(cache_s * 1e9)
        self._dynamic: dict[str, _History] = {}
        self._static: dict[str, tuple[str, SE3]] = {}

    # ------------------------------------------------------------------ input
    def set_transform(self, tf: TransformStamped, *, static: bool = False) -> None:
        """Add one transform (``tf.child_frame_id`` in ``tf.header.frame_id``)."""
        parent, child = tf.header.frame_id, tf.child_frame_id
        if not parent or not child or parent == child:
            raise TfError(f"transform {parent!r} -> {child!r}: frames must be named and distinct")
        t, r = tf.transform.translation, tf.transform.rotation
        xyz = np.array([t.x, t.y, t.z], dtype=np.float64)
        q = np.array([r.x, r.y, r.z, r.w], dtype=np.float64)
        n = float(np.linalg.norm(q))
        if not (np.isfinite(xyz).all() and np.isfinite(q).all() and n > 0.0):
            raise TfError(f"transform {parent} -> {child}: non-finite or zero rotation")
        q /= n
        if static:
            self._dynamic.pop(child, None)
            self._static[child] = (parent, SE3(quat_to_matrix(q), xyz))
            return
        hist = self._dynamic.get(child)
        if hist is None or hist.parent != parent:  # a new parent starts a new history
            hist = _History(parent)
            self._dynamic[child] = hist
            self._static.pop(child, None)
        hist.insert(tf.header.stamp.to_ns(), xyz, q, self.cache_ns)

    def add_message(self, msg: TFMessage, *, static: bool = False) -> None:
        """Add every transform of a ``tf2_msgs/TFMessage``."""
        for tf in msg.transforms:
            self.set_transform(tf, static=static)

    # ----------------------------------------------------------------- output
    def frames(self) -> dict[str, str]:
        """child -> parent of every known frame."""
        out = {c: p for c, (p, _) in self._static.items()}
        out.update({c: h.parent for c, h in self._dynamic.items()})
        return out

    def _parent(self, frame: str) -> str | None:
        if frame in self._dynamic:
            return self._dynamic[frame].parent
        if frame in self._static:
            return self._static[frame][0]
        return None

    def _chain(self, frame: str) -> list[str]:
        """``frame`` and its ancestors up to the root."""
        out = [frame]
        while (p := self._parent(out[-1])) is not None:
            if p in out:
                raise TfError(f"TF loop through {p!r}")
            out.append(p)
        return out

    def _path(self, target: str, source: str) -> tuple[list[str], list[str]]:
        """Frames from ``source`` up to the common ancestor, and from ``target`` up to it
        (each excluding the ancestor)."""
        known = self.frames()
        for f in (target, source):
            if f not in known and f not in known.values():
                raise ConnectivityError(f"frame {f!r} does not exist (known: {', '.join(sorted(known))})")
        up_s, up_t = self._chain(source), self._chain(target)
        common = next((f for f in up_s if f in set(up_t)), None)
        if common is None:
            raise ConnectivityError(f"frames {target!r} and {source!r} are not connected")
        return up_s[: up_s.index(common)], up_t[: up_t.index(common)]

    def latest_common_time(self, target_frame: str, source_frame: str) -> int | None:
        """The newest stamp (ns) every dynamic transform between the frames has (``None``:
        the chain is all static)."""
        a, b = self._path(target_frame, source_frame)
        newest = [self._dynamic[f].stamps[-1] for f in a + b if f in self._dynamic]
        return min(newest) if newest else None

    def _edge(self, child: str, stamp_ns: int | None, tolerance_ns: int) -> SE3:
        if child in self._static:
            return self._static[child][1]
        hist = self._dynamic[child]
        return hist.at(hist.stamps[-1] if stamp_ns is None else stamp_ns, tolerance_ns, child)

    def lookup(
        self, target_frame: str, source_frame: str, stamp_ns: int | None = None, *, tolerance_ns: int = 0
    ) -> SE3:
        """``source_frame``'s pose in ``target_frame`` at ``stamp_ns`` (see :class:`TransformLookup`)."""
        if target_frame == source_frame:
            return SE3()
        up_s, up_t = self._path(target_frame, source_frame)
        if stamp_ns is None:
            stamp_ns = self.latest_common_time(target_frame, source_frame)
        src_in_common = SE3()
        for f in up_s:  # source up to the common ancestor
            src_in_common = self._edge(f, stamp_ns, tolerance_ns) * src_in_common
        tgt_in_common = SE3()
        for f in up_t:
            tgt_in_common = self._edge(f, stamp_ns, tolerance_ns) * tgt_in_common
        return tgt_in_common.inverse() * src_in_common

    def lookup_se2(
        self, target_frame: str, source_frame: str, stamp_ns: int | None = None, *, tolerance_ns: int = 0
    ) -> SE2:
        """:meth:`lookup` on the floor plane."""
        return se2_of(self.lookup(target_frame, source_frame, stamp_ns, tolerance_ns=tolerance_ns))

    def can_transform(
        self, target_frame: str, source_frame: str, stamp_ns: int | None = None, *, tolerance_ns: int = 0
    ) -> bool:
        """Whether :meth:`lookup` would succeed."""
        try:
            self.lookup(target_frame, source_frame, stamp_ns, tolerance_ns=tolerance_ns)
        except TfError:
            return False
        return True
