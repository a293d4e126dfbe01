"""Robot footprint geometry on a costmap: radii, covered cells, footprint cost.

A footprint is a polygon ``(M, 2)`` (m) in ``base_footprint``, vertices in
order (e.g. :meth:`amrdock.description.RobotDescription.footprint`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from amrdock.geometry.se2 import SE2
from amrdock.navigation._raytrace import bresenham_cells
from amrdock.navigation.costmap import NO_INFORMATION, Costmap2D

__all__ = ["footprint_cells", "footprint_cost", "footprint_radii", "padded_footprint"]

Polygon = NDArray[np.float64]  # (M, 2)


def _check(footprint: Polygon) -> NDArray[np.float64]:
    fp = np.asarray(footprint, dtype=np.float64)
    if fp.ndim != 2 or fp.shape[1] != 2 or fp.shape[0] < 3:
        raise ValueError(f"footprint must be a polygon (M >= 3, 2) (got shape {fp.shape})")
    return fp


def footprint_radii(footprint: Polygon) -> tuple[float, float]:
    """``(inscribed, circumscribed)`` radii (m) of a footprint about ``base_footprint``'s origin.

    As nav2's ``calculateMinAndMaxDistances``: the inscribed radius is the
    distance from the origin to the nearest polygon edge, the circumscribed
    radius the distance to the farthest vertex.
    """
    fp = _check(footprint)
    a = fp
    b = np.roll(fp, -1, axis=0)
    ab = b - a
    t = np.clip(np.einsum("ij,ij->i", -a, ab) / np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-300), 0, 1)
    closest = a + t[:, None] * ab
    inscribed = float(np.min(np.hypot(closest[:, 0], closest[:, 1])))
    circumscribed = float(np.max(np.hypot(fp[:, 0], fp[:, 1])))
    return inscribed, circumscribed


def padded_footprint(footprint: Polygon, padding_m: float) -> Polygon:
    """Each vertex moved ``padding_m`` away from the origin along x and y (nav2 ``padFootprint``)."""
    fp = _check(footprint)
    out: Polygon = fp + np.sign(fp) * padding_m
    return out


def footprint_cells(costmap: Costmap2D, pose: SE2, footprint: Polygon) -> NDArray[np.int64]:
    """In-grid cells ``(K, 2)`` as ``(row, col)`` covered by the footprint at ``pose``.

    ``pose`` is ``base_footprint`` in the costmap's frame. Cells are those
    whose centre lies inside the polygon plus those on its outline (so a
    footprint thinner than a cell still covers cells); unique, unordered.
    """
    poly = pose.apply(_check(footprint))
    vr = costmap.world_to_cell(poly)
    outline_r, outline_c, _ = bresenham_cells(
        vr, np.roll(vr, -1, axis=0), include_end=np.ones(len(vr), dtype=bool)
    )
    r0, c0 = vr.min(axis=0)
    r1, c1 = vr.max(axis=0)
    rr, cc = np.mgrid[r0 : r1 + 1, c0 : c1 + 1]
    rr = rr.ravel()
    cc = cc.ravel()
    centres = costmap.cell_to_world(np.stack([rr, cc], axis=1))
    a = poly
    e = np.roll(poly, -1, axis=0) - a
    cross = e[None, :, 0] * (centres[:, None, 1] - a[None, :, 1]) - e[None, :, 1] * (
        centres[:, None, 0] - a[None, :, 0]
    )
    inside = np.all(cross >= 0, axis=1) | np.all(cross <= 0, axis=1)
    cells = np.concatenate(
        [np.stack([rr[inside], cc[inside]], axis=1), np.stack([outline_r, outline_c], axis=1)]
    )
    cells = cells[costmap.in_bounds(cells)]
    out: NDArray[np.int64] = np.unique(cells, axis=0)
    return out


def footprint_cost(costmap: Costmap2D, pose: SE2, footprint: Polygon) -> int:
    """Highest cost under the footprint at ``pose`` (``base_footprint`` in the costmap frame).

    A footprint partly outside the grid costs ``NO_INFORMATION`` (255), as in
    nav2's ``FootprintCollisionChecker``.
    """
    poly = pose.apply(_check(footprint))
    if not bool(np.all(costmap.in_bounds(costmap.world_to_cell(poly)))):
        return NO_INFORMATION
    cells = footprint_cells(costmap, pose, footprint)
    if cells.size == 0:
        return int(costmap.cost_at(np.array([[pose.x, pose.y]]))[0])
    return int(costmap.costs[cells[:, 0], cells[:, 1]].max())
