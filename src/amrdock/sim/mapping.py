"""Ground-truth occupancy map from the compiled world geometry (what the lidars see)."""

from __future__ import annotations

import math

import mujoco
import numpy as np

from amrdock.maps.grid import FREE, OCCUPIED, UNKNOWN, OccupancyGrid
from amrdock.sim.world import BuiltWorld

__all__ = ["world_map"]


def world_map(
    built: BuiltWorld,
    world_size: tuple[float, float],
    *,
    resolution_m: float = 0.05,
    z_min_m: float = 0.19,
    z_max_m: float = 0.21,
    margin_m: float = 1.0,
) -> OccupancyGrid:
    """Rasterize every static box and cylinder that crosses the height band
    ``[z_min_m, z_max_m]`` (default: amr-v1's lidar plane at 0.2 m +- 1 cm, so the map holds
    what the lidars see, not pallet bases below them) into an occupancy grid.

    Cells inside the world rectangle are free unless a geom covers their
    centre; cells outside it are unknown. Mannequins (mocap) and the robot are
    not part of the map.
    """
    m = built.model
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    sx, sy = world_size
    ox, oy = -margin_m, -margin_m
    cols = math.ceil((sx + 2 * margin_m) / resolution_m)
    rows = math.ceil((sy + 2 * margin_m) / resolution_m)
    xs = ox + (np.arange(cols) + 0.5) * resolution_m
    ys = oy + (np.arange(rows) + 0.5) * resolution_m
    data = np.full((rows, cols), UNKNOWN, dtype=np.int8)
    inside_x = (xs > 0) & (xs < sx)
    inside_y = (ys > 0) & (ys < sy)
    data[np.ix_(inside_y, inside_x)] = FREE
    static_bodies = {0} | {int(b) for b in built.dock_bodies}
    for g in range(m.ngeom):
        if int(m.geom_bodyid[g]) not in static_bodies:
            continue
        gtype = int(m.geom_type[g])
        if gtype not in (mujoco.mjtGeom.mjGEOM_BOX, mujoco.mjtGeom.mjGEOM_CYLINDER):
            continue
        pos = d.geom_xpos[g]
        rot = d.geom_xmat[g].reshape(3, 3)
        size = m.geom_size[g]
        half_z = size[2] if gtype == mujoco.mjtGeom.mjGEOM_BOX else size[1]
        if pos[2] + half_z < z_min_m or pos[2] - half_z > z_max_m:
            continue
        if gtype == mujoco.mjtGeom.mjGEOM_BOX:
            hx, hy = size[0], size[1]
            reach = math.hypot(hx, hy)
        else:
            hx = hy = reach = size[0]
        c0 = max(0, int((pos[0] - reach - ox) / resolution_m))
        c1 = min(cols, int((pos[0] + reach - ox) / resolution_m) + 2)
        r0 = max(0, int((pos[1] - reach - oy) / resolution_m))
        r1 = min(rows, int((pos[1] + reach - oy) / resolution_m) + 2)
        if c0 >= c1 or r0 >= r1:
            continue
        gx, gy = np.meshgrid(xs[c0:c1] - pos[0], ys[r0:r1] - pos[1])
        # local coordinates of cell centres (rotation about z only for static walls/boxes)
        lx = rot[0, 0] * gx + rot[1, 0] * gy
        ly = rot[0, 1] * gx + rot[1, 1] * gy
        if gtype == mujoco.mjtGeom.mjGEOM_BOX:
            inside = (np.abs(lx) <= hx) & (np.abs(ly) <= hy)
        else:
            inside = lx * lx + ly * ly <= hx * hx
        block = data[r0:r1, c0:c1]
        block[inside] = OCCUPIED
    return OccupancyGrid(data, resolution_m, (ox, oy))
