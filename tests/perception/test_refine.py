"""Edge-line corner refinement on synthetic quads with exactly known corners."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.special import ndtr

from amrdock.perception import refine_corners_edges


def _render_quad(corners: np.ndarray, shape: tuple[int, int], blur_px: float) -> np.ndarray:
    """A black convex quad on white blurred by a Gaussian of ``blur_px``, sampled at pixel centres
    (OpenCV convention): intensity = Phi(signed distance to the nearest edge / blur). Exact for
    the straight parts of the edges, which is all the refiner samples."""
    h, w = shape
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float64)
    centre = corners.mean(axis=0)
    dist = np.full((h, w), np.inf)
    for k in range(4):
        a, b = corners[k], corners[(k + 1) % 4]
        t = (b - a) / np.linalg.norm(b - a)
        n = np.array([t[1], -t[0]])
        if (centre - a) @ n < 0:
            n = -n  # inward normal
        dist = np.minimum(dist, (xx - a[0]) * n[0] + (yy - a[1]) * n[1])
    inside = ndtr(dist / blur_px)
    return np.round(230.0 - 210.0 * inside).astype(np.uint8)


def _quad(rng: np.random.Generator, side: float) -> np.ndarray:
    c = np.array([80.0, 70.0]) + rng.uniform(-1.0, 1.0, 2)
    ang = rng.uniform(-0.6, 0.6)
    r = np.array([[np.cos(ang), -np.sin(ang)], [np.sin(ang), np.cos(ang)]])
    sq = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]]) * side / 2  # TL, TR, BR, BL (y down)
    persp = rng.uniform(-0.08, 0.08, (4, 2)) * side  # a mild perspective distortion
    return c + (sq + persp) @ r.T


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize(("side", "blur"), [(60.0, 0.7), (25.0, 0.6), (90.0, 1.2)])
def test_refined_corners_are_within_three_hundredths_of_a_pixel(seed: int, side: float, blur: float) -> None:
    rng = np.random.default_rng(seed)
    true = _quad(rng, side)
    img = _render_quad(true, (150, 170), blur)
    start = true + rng.uniform(-0.8, 0.8, (4, 2))  # like OpenCV's unrefined corners
    out = refine_corners_edges(img, start, cells=7)
    err = np.linalg.norm(out - true, axis=1)
    assert err.max() < 0.03, err
    assert np.linalg.norm(start - true, axis=1).max() > 0.1  # it really had to move


def test_batch_and_single_marker_give_the_same_corners() -> None:
    rng = np.random.default_rng(3)
    a, b = _quad(rng, 50.0), _quad(rng, 40.0) + np.array([0.0, 0.0])
    img_a = _render_quad(a, (150, 170), 0.8)
    both = refine_corners_edges(img_a, np.stack([a + 0.3, a - 0.3]), cells=7)
    one = refine_corners_edges(img_a, a + 0.3, cells=7)
    assert both.shape == (2, 4, 2) and one.shape == (4, 2)
    np.testing.assert_allclose(both[0], one, atol=1e-9)
    assert b.shape == (4, 2)


def test_refinement_without_edges_keeps_the_input() -> None:
    flat = np.full((120, 120), 128, dtype=np.uint8)
    c = np.array([[40.0, 40.0], [80.0, 40.0], [80.0, 80.0], [40.0, 80.0]])
    np.testing.assert_array_equal(refine_corners_edges(flat, c, cells=7), c)
    tiny = c[:, :] * 0.05 + 50.0  # a 2 px "marker" is not refined
    np.testing.assert_array_equal(refine_corners_edges(flat, tiny, cells=7), tiny)
    assert refine_corners_edges(flat, np.zeros((0, 4, 2)), cells=7).shape == (0, 4, 2)
