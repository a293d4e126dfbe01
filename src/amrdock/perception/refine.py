"""Edge-line corner refinement for square markers (numpy + one ``cv2.remap`` per pass).

OpenCV's default corners (no refinement) sit about 0.5-0.7 px inside the
marker, and ``cornerSubPix`` on an L-shaped (not X-shaped) corner is pulled
inward as well, because blur rounds a convex corner. The straight *edges* of
the black square are not biased by blur, so this refiner locates each edge
to sub-pixel precision and intersects the four fitted lines:

1. along each side, between 15 % and 85 % of its length (away from the
   rounded corners), sample the image on short profiles across the edge
   (bilinear, 0.25 px steps; the profile half-length is about 0.6 of a
   marker cell, so it stays inside the black border cell and the white
   quiet zone);
2. normalise each profile by its side's black and white levels (medians of
   the profile ends) and locate the edge by the *area method*: for a step at
   ``e`` the integral of the normalised profile over ``[s0, s1]`` is
   ``s1 - e``. Unlike a 50 %-crossing with linear interpolation (biased by
   up to 0.1 px depending on the sub-pixel phase), it is unbiased for any
   symmetric blur and sampling phase;
3. fit a line per side (total least squares, then one refit without points
   beyond 3 robust sigmas) and intersect neighbouring lines;
4. repeat once from the refined corners.

On rendered frames (``amrdock.eval.corner_study``) this gives a median
corner error of about 0.03 px against about 0.2 px for tuned
``CORNER_REFINE_SUBPIX`` and 0.15 px for AprilTag 3. Under perspective a
straight edge stays straight, so the fit is exact for a pinhole camera.
Through a distorting lens the edges are curves: given the calibrated
``camera``, the whole fit runs in *ideal* (undistorted) pixels — the profiles
are laid out across the straight ideal edges and sampled in the image at their
distorted positions, and the corners are distorted back at the end — so a
wide-angle lens costs no accuracy and no image undistortion. Corners keep the
detector convention (OpenCV pixel centres, TL, TR, BR, BL).
"""

from __future__ import annotations

import cv2
import numpy as np
from numpy.typing import NDArray

from amrdock.perception.camera import PinholeCamera

__all__ = ["refine_corners_edges"]

F64 = NDArray[np.float64]

_STEP_PX = 0.25
_T_RANGE = (0.15, 0.85)
_MIN_SIDE_PX = 6.0
_MIN_CONTRAST = 10.0


def _fit_lines(pts: F64, valid: NDArray[np.bool_]) -> tuple[F64, NDArray[np.bool_]]:
    """Homogeneous lines ``(M, 4, 3)`` ``(a, b, -c)`` (``a x + b y = c``, unit normal) fitted to
    edge points ``(M, 4, T, 2)`` where ``valid``; and which sides had >= 3 points ``(M, 4)``."""
    w = valid.astype(np.float64)
    normal = np.zeros((*pts.shape[:2], 2))
    centre = np.zeros((*pts.shape[:2], 2))
    ok = np.ones(pts.shape[:2], dtype=bool)
    for _ in range(2):
        n = w.sum(axis=2)
        ok &= n >= 3.0
        n = np.maximum(n, 1.0)
        centre = np.einsum("mkt,mktd->mkd", w, pts) / n[..., None]
        q = pts - centre[:, :, None, :]
        cov = np.einsum("mkt,mkti,mktj->mkij", w, q, q) / n[..., None, None]
        _, vecs = np.linalg.eigh(cov + 1e-12 * np.eye(2))
        normal = vecs[..., :, 0]  # eigenvector of the smallest eigenvalue
        dist = np.abs(np.einsum("mktd,mkd->mkt", q, normal))
        srt = np.sort(np.where(valid, dist, np.inf), axis=2)
        mid = np.maximum(valid.sum(axis=2) - 1, 0) // 2
        mad = np.take_along_axis(srt, mid[..., None], axis=2)[..., 0]
        mad = np.where(np.isfinite(mad), mad, 0.0) + 1e-6
        w = (valid & (dist <= 3.0 * 1.4826 * mad[..., None])).astype(np.float64)
    c = np.einsum("mkd,mkd->mk", normal, centre)
    return np.concatenate([normal, -c[..., None]], axis=2), ok


def _one_pass(
    gray: NDArray[np.uint8], corners: F64, cells: int, lens: PinholeCamera | None
) -> tuple[F64, NDArray[np.bool_]]:
    """One refinement of corners ``(M, 4, 2)`` (ideal pixels of ``lens``, or image pixels without
    one); returns new corners and a per-marker success flag."""
    m = corners.shape[0]
    side = np.roll(corners, -1, axis=1) - corners  # side k: corner k -> corner k+1
    length = np.linalg.norm(side, axis=2)  # (M, 4)
    good = length.min(axis=1) >= _MIN_SIDE_PX
    safe_len = np.maximum(length, 1e-9)
    tangent = side / safe_len[..., None]
    normal = np.stack([tangent[..., 1], -tangent[..., 0]], axis=2)
    mid = corners + 0.5 * side
    centre = corners.mean(axis=1, keepdims=True)
    inward = np.sum((mid - centre) * normal, axis=2) < 0.0
    normal[inward] *= -1.0  # outward: from the black border into the white quiet zone
    cell_px = length.mean(axis=1) / cells  # (M,)
    half = np.clip(0.6 * cell_px, 1.25, 4.0)
    n_s = int(np.ceil(float(half.max()) / _STEP_PX)) * 2 + 1
    unit = np.linspace(-1.0, 1.0, n_s)  # profile positions as a fraction of each marker's half
    offsets = unit[None, :] * half[:, None]  # (M, S)
    step = (2.0 * half / (n_s - 1))[:, None, None]  # (M, 1, 1)
    n_t = int(np.clip(np.ceil(float(length.max()) * (_T_RANGE[1] - _T_RANGE[0])), 4, 200))
    t = np.linspace(_T_RANGE[0], _T_RANGE[1], n_t)
    base = corners[:, :, None, :] + t[None, None, :, None] * side[:, :, None, :]  # (M, 4, T, 2)
    samples = base[:, :, :, None, :] + offsets[:, None, None, :, None] * normal[:, :, None, None, :]
    where = samples if lens is None else lens.distort_px(samples)  # image pixels of the samples
    flat = where.reshape(-1, n_s, 2).astype(np.float32)  # 2-D maps: remap caps each side at 32767
    prof = cv2.remap(gray, flat[..., 0], flat[..., 1], cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    prof = np.asarray(prof, dtype=np.float64).reshape(m, 4, n_t, n_s)
    n_end = max(1, n_s // 4)
    black = np.median(prof[..., :n_end].reshape(m, 4, -1), axis=2)  # (M, 4)
    white = np.median(prof[..., -n_end:].reshape(m, 4, -1), axis=2)
    contrast = white - black
    norm = (prof - black[..., None, None]) / np.where(contrast > 0, contrast, 1.0)[..., None, None]
    integral = step * (norm.sum(axis=3) - 0.5 * (norm[..., 0] + norm[..., -1]))  # (M, 4, T)
    s_edge = half[:, None, None] - integral
    lo = norm[..., :n_end].mean(axis=3)
    hi = norm[..., -n_end:].mean(axis=3)
    valid = (
        (contrast[..., None] > _MIN_CONTRAST)
        & (np.abs(s_edge) < (half - _STEP_PX)[:, None, None])
        & (np.abs(lo) < 0.25)
        & (np.abs(hi - 1.0) < 0.25)
    )
    pts = base + s_edge[..., None] * normal[:, :, None, :]
    lines, sides_ok = _fit_lines(pts, valid)
    h = np.cross(np.roll(lines, 1, axis=1), lines)  # corner k = side k-1 x side k
    denom = h[..., 2]
    ok = good & sides_ok.all(axis=1) & (np.abs(denom) > 1e-9).all(axis=1)
    out = h[..., :2] / np.where(np.abs(denom) > 1e-9, denom, 1.0)[..., None]
    ok &= np.isfinite(out).all(axis=(1, 2))
    return np.where(ok[:, None, None], out, corners), ok


def refine_corners_edges(
    gray: NDArray[np.uint8],
    corners_px: F64,
    *,
    cells: int,
    iterations: int = 2,
    max_shift_px: float = 2.0,
    camera: PinholeCamera | None = None,
) -> F64:
    """Refined corners of one ``(4, 2)`` or several ``(M, 4, 2)`` markers (same shape out).

    ``gray`` ``(H, W)`` uint8; ``corners_px`` initial corners (any detector,
    OpenCV convention); ``cells`` marker side in cells including the black
    border (``bits + 2``). A marker whose refinement fails, or whose corners
    would move more than ``max_shift_px``, keeps its input corners.
    ``camera``: the calibrated camera; with distortion the edges are fitted as
    straight lines in its ideal pixels (see the module docstring).
    """
    c_in = np.asarray(corners_px, dtype=np.float64)
    c0 = c_in.reshape(-1, 4, 2)
    if c0.shape[0] == 0:
        return c_in.copy()
    lens = camera if camera is not None and camera.distorted else None
    c = c0 if lens is None else lens.undistort_px(c0.reshape(-1, 2)).reshape(c0.shape)
    ok = np.ones(c0.shape[0], dtype=bool)
    for _ in range(iterations):
        c, step_ok = _one_pass(gray, c, cells, lens)
        ok &= step_ok
    if lens is not None:
        c = lens.distort_px(c)
    ok &= np.linalg.norm(c - c0, axis=2).max(axis=1) <= max_shift_px
    out = np.where(ok[:, None, None], c, c0)
    return out.reshape(c_in.shape)
