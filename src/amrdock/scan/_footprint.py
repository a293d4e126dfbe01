"""Footprint self-filter geometry: grown polygons, ray intervals and point tests.

All coordinates are metres in ``base_footprint``. A footprint is a simple
polygon ``(M, 2)``; "grown by ``pad``" means the Minkowski sum with a disk of
radius ``pad`` (rounded corners): a point is inside iff it lies in the polygon
or within ``pad`` of its boundary (boundary inclusive).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["normalize_polygon", "points_in_grown_polygon", "ray_grown_convex_interval"]

F64 = NDArray[np.float64]
BoolArr = NDArray[np.bool_]


def normalize_polygon(polygon: NDArray[np.floating]) -> tuple[F64, bool]:
    """Counter-clockwise copy of ``polygon`` ``(M, 2)`` and whether it is convex.

    A repeated closing vertex is removed. Raises ``ValueError`` for fewer than
    three vertices, non-finite coordinates or zero area.
    """
    p = np.array(polygon, dtype=np.float64, copy=True).reshape(-1, 2)
    if p.shape[0] >= 2 and np.array_equal(p[0], p[-1]):
        p = p[:-1]
    if p.shape[0] < 3 or not np.isfinite(p).all():
        raise ValueError("footprint: must be a finite polygon with at least 3 vertices")
    q = np.roll(p, -1, axis=0)
    area2 = float(np.sum(p[:, 0] * q[:, 1] - q[:, 0] * p[:, 1]))
    if area2 == 0.0:
        raise ValueError("footprint: polygon has zero area")
    if area2 < 0.0:
        p = p[::-1].copy()
        q = np.roll(p, -1, axis=0)
    e = q - p
    e_next = np.roll(e, -1, axis=0)
    cross = e[:, 0] * e_next[:, 1] - e[:, 1] * e_next[:, 0]
    scale = float(np.max(np.abs(e))) ** 2
    convex = bool(np.all(cross >= -1e-12 * scale))
    return p, convex


def _halfplane_interval(o: F64, d: F64, normals: F64, offsets: F64) -> tuple[F64, F64]:
    """Interval ``[lo, hi]`` of ``t`` with ``normals @ (o + t d) <= offsets`` (all rows).

    ``o``, ``d`` are ``(B, 2)`` ray origins and directions (any length),
    ``normals`` ``(K, 2)``, ``offsets`` ``(K,)``. Empty intervals have ``lo > hi``.
    """
    den = d @ normals.T  # (B, K)
    num = offsets[None, :] - o @ normals.T
    ratio = np.divide(num, den, out=np.zeros_like(num), where=den != 0.0)
    lo = np.max(np.where(den < 0.0, ratio, -np.inf), axis=1)
    hi = np.min(np.where(den > 0.0, ratio, np.inf), axis=1)
    never = np.any((den == 0.0) & (num < 0.0), axis=1)
    lo[never] = np.inf
    hi[never] = -np.inf
    return lo, hi


def ray_grown_convex_interval(o: F64, d: F64, polygon_ccw: F64, pad: float) -> tuple[F64, F64]:
    """Per ray, the interval ``[t_in, t_out]`` of ``o + t d`` inside the grown convex polygon.

    Args:
        o: ray origins ``(B, 2)`` in ``base_footprint`` (m).
        d: ray directions ``(B, 2)`` (metres per unit ``t``; need not be unit).
        polygon_ccw: convex counter-clockwise polygon ``(M, 2)``.
        pad: growth radius (m, >= 0).

    Returns:
        ``(t_in, t_out)``, each ``(B,)``; rays missing the shape get
        ``t_in = +inf`` and ``t_out = -inf``. ``t`` is not restricted to ``t >= 0``.

    The grown polygon is the union of the polygon, one rectangle per edge and
    one disk per vertex; it is convex, so the union of the parts' intervals is
    one interval, the hull of the parts' intervals.
    """
    a = polygon_ccw
    b = np.roll(a, -1, axis=0)
    edge = b - a
    length = np.linalg.norm(edge, axis=1)
    u = edge / length[:, None]
    n = np.stack([u[:, 1], -u[:, 0]], axis=1)  # outward normals of a CCW polygon
    parts: list[tuple[F64, F64]] = [_halfplane_interval(o, d, n, np.sum(n * a, axis=1))]
    if pad > 0.0:
        for k in range(a.shape[0]):
            normals = np.stack([n[k], -n[k], u[k], -u[k]])
            offsets = np.array([n[k] @ a[k] + pad, -(n[k] @ a[k]), u[k] @ b[k], -(u[k] @ a[k])])
            parts.append(_halfplane_interval(o, d, normals, offsets))
            rel = o - a[k]
            qa = np.sum(d * d, axis=1)
            qb = np.sum(d * rel, axis=1)
            qc = np.sum(rel * rel, axis=1) - pad * pad
            disc = qb * qb - qa * qc
            hit = (qa > 0.0) & (disc >= 0.0)
            root = np.sqrt(np.where(hit, disc, 0.0))
            safe_qa = np.where(qa > 0.0, qa, 1.0)
            lo = np.where(hit, (-qb - root) / safe_qa, np.inf)
            hi = np.where(hit, (-qb + root) / safe_qa, -np.inf)
            still = (qa == 0.0) & (qc <= 0.0)  # ray does not move and starts inside
            lo[still] = -np.inf
            hi[still] = np.inf
            parts.append((lo, hi))
    t_in = np.full(o.shape[0], np.inf)
    t_out = np.full(o.shape[0], -np.inf)
    for lo, hi in parts:
        ok = lo <= hi
        t_in = np.where(ok, np.minimum(t_in, lo), t_in)
        t_out = np.where(ok, np.maximum(t_out, hi), t_out)
    return t_in, t_out


def points_in_grown_polygon(x: F64, y: F64, polygon: F64, pad: float) -> BoolArr:
    """Whether points ``(x[i], y[i])`` lie in ``polygon`` grown by ``pad`` (any simple polygon).

    Crossing-number test plus "within ``pad`` of an edge", run only on the
    points inside the grown bounding box; shapes ``(N,)``.
    """
    lo = polygon.min(axis=0) - pad
    hi = polygon.max(axis=0) + pad
    cand = np.flatnonzero((x >= lo[0]) & (x <= hi[0]) & (y >= lo[1]) & (y <= hi[1]))
    out = np.zeros(x.shape[0], dtype=bool)
    if cand.size:
        out[cand] = _points_in_grown_polygon(x[cand], y[cand], polygon, pad)
    return out


def _points_in_grown_polygon(x: F64, y: F64, polygon: F64, pad: float) -> BoolArr:
    inside = np.zeros(x.shape[0], dtype=bool)
    near = np.zeros(x.shape[0], dtype=bool)
    m = polygon.shape[0]
    for k in range(m):
        x1, y1 = float(polygon[k, 0]), float(polygon[k, 1])
        x2, y2 = float(polygon[(k + 1) % m, 0]), float(polygon[(k + 1) % m, 1])
        crosses = (y1 > y) != (y2 > y)
        if y2 != y1:
            x_at = x1 + (y - y1) * ((x2 - x1) / (y2 - y1))
            inside ^= crosses & (x < x_at)
        ex, ey = x2 - x1, y2 - y1
        ll = ex * ex + ey * ey
        s = np.clip(((x - x1) * ex + (y - y1) * ey) / ll, 0.0, 1.0)
        dx = x - (x1 + s * ex)
        dy = y - (y1 + s * ey)
        near |= dx * dx + dy * dy <= pad * pad
    return inside | near
