"""Overview pictures: the map with docks, start poses, a trajectory and a scan."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from numpy.typing import NDArray

from amrdock.config.scenario import Scenario
from amrdock.maps.grid import FREE, OCCUPIED, OccupancyGrid

__all__ = ["save_image", "save_overview", "save_trajectory_plot"]


def save_overview(
    path: str | Path,
    scenario: Scenario,
    grid: OccupancyGrid,
    *,
    trajectory: Sequence[tuple[float, float, float]] = (),
    scan_points: NDArray[np.float64] | None = None,
    believed: Sequence[tuple[float, float, float]] = (),
    plan: NDArray[np.float64] | None = None,
    title: str = "",
    show_routes: bool = True,
) -> Path:
    """Write a PNG of the map (m, map frame) with docks, staging poses, starts,
    a trajectory ``[(x, y, yaw), ...]``, the stack's ``believed`` poses and scan
    points ``(N, 2)``, all in map."""
    img = np.full(grid.data.shape, 0.75)
    img[grid.data == FREE] = 1.0
    img[grid.data == OCCUPIED] = 0.1
    rows, cols = grid.shape
    ox, oy = grid.origin_xy
    ext = (ox, ox + cols * grid.resolution_m, oy, oy + rows * grid.resolution_m)
    sx, sy = scenario.world.size
    fig, ax = plt.subplots(figsize=(max(6.0, sx / 3.5), max(4.5, sy / 3.5)), dpi=110)
    ax.imshow(img, cmap="gray", vmin=0, vmax=1, origin="lower", extent=ext, interpolation="nearest")
    for name, (x, y, yaw) in scenario.starts.items():
        a = math.radians(yaw)
        ax.arrow(x, y, 0.6 * math.cos(a), 0.6 * math.sin(a), width=0.06, color="tab:blue")
        ax.annotate(name, (x, y), textcoords="offset points", xytext=(4, 4), fontsize=7, color="tab:blue")
    for dock in scenario.docks:
        c = scenario.contact_in_map(dock.id)
        s = scenario.staging_in_map(dock.id)
        ax.plot([c.x], [c.y], marker="s", color="tab:red", ms=6)
        ax.plot([s.x], [s.y], marker="x", color="tab:red", ms=7)
        ax.annotate(
            dock.id,
            (c.x, c.y),
            textcoords="offset points",
            xytext=(5, -10),
            fontsize=7,
            color="tab:red",
        )
    if len(trajectory):
        t = np.asarray(trajectory)
        ax.plot(t[:, 0], t[:, 1], color="tab:orange", lw=1.5, label="true trajectory")
    if len(believed):
        b = np.asarray(believed)
        ax.plot(b[:, 0], b[:, 1], color="tab:blue", lw=0.8, ls="--", label="the stack's belief")
    if plan is not None and len(plan):
        ax.plot(plan[:, 0], plan[:, 1], color="tab:green", lw=0.8, ls=":", label="global plan")
    if scan_points is not None and len(scan_points):
        ax.scatter(scan_points[:, 0], scan_points[:, 1], s=1.0, color="tab:green", label="lidar returns")
    for name, pts in scenario.routes.items() if show_routes else ():
        p = np.asarray(pts)
        ax.plot(p[:, 0], p[:, 1], ls=":", lw=0.8, color="tab:purple")
        ax.annotate(f"route {name}", tuple(p[0]), fontsize=6, color="tab:purple")
    ax.set_xlabel("x [m] (map)")
    ax.set_ylabel("y [m] (map)")
    ax.set_aspect("equal")
    ax.set_title(title or scenario.id)
    if len(trajectory) or scan_points is not None:
        ax.legend(loc="upper right", fontsize=7)
    fig.tight_layout()
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out)
    plt.close(fig)
    return out


def save_image(path: str | Path, rgb: NDArray[np.uint8]) -> Path:
    """Write an RGB image ``(H, W, 3)`` uint8 as PNG."""
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    plt.imsave(out, rgb)
    return out


def save_trajectory_plot(
    path: str | Path,
    log: NDArray[np.float64],
    *,
    events: Sequence[tuple[float, str]] = (),
    title: str = "",
) -> Path:
    """Write a PNG of a run: the path (x, y in map) and the body speeds over time.

    ``log`` ``(N, 7)``: t_s, x_m, y_m, yaw_rad, vx_mps, vy_mps, wz_rps (``base_footprint``);
    ``events``: ``(t_s, label)`` marked on the time axis (phase changes).
    """
    fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(12, 4.5), dpi=110)
    if len(log):
        ax0.plot(log[:, 1], log[:, 2], color="tab:orange")
        ax0.plot(log[-1, 1], log[-1, 2], marker="o", color="tab:red")
        ax1.plot(log[:, 0], log[:, 4], label="vx (m/s)")
        ax1.plot(log[:, 0], log[:, 5], label="vy (m/s)")
        ax1.plot(log[:, 0], log[:, 6], label="wz (rad/s)")
    for t, label in events:
        ax1.axvline(t, color="0.6", lw=0.8, ls=":")
        ax1.annotate(label, (t, ax1.get_ylim()[1]), fontsize=6, rotation=90, va="top")
    ax0.set_aspect("equal", adjustable="datalim")
    ax0.set_xlabel("x [m] (map)")
    ax0.set_ylabel("y [m] (map)")
    ax0.set_title("true path")
    ax1.set_xlabel("sim time [s]")
    ax1.set_title("true body velocity")
    ax1.legend(loc="lower right", fontsize=7)
    fig.suptitle(title)
    fig.tight_layout()
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out)
    plt.close(fig)
    return out
