"""The guided filter against its definition, fitted window by window."""

from __future__ import annotations

import numpy as np
import pytest

from weldmap.seg.guided import guided_filter


def _by_definition(guide: np.ndarray, image: np.ndarray, radius: int, eps: float) -> np.ndarray:
    """Each window's least-squares fit of the image as a linear function of the guide's colours
    (ridge eps), averaged over the windows that hold the pixel; windows mirrored at the border
    without repeating the edge pixel."""
    h, w = image.shape
    g = np.pad(guide.astype(np.float64), ((radius, radius), (radius, radius), (0, 0)), mode="reflect")
    p = np.pad(image.astype(np.float64), radius, mode="reflect")
    size = 2 * radius + 1
    slope, offset = np.zeros((h + 2 * radius, w + 2 * radius, 3)), np.zeros((h + 2 * radius, w + 2 * radius))
    for y in range(radius, h + radius):
        for x in range(radius, w + radius):
            colours = g[y - radius:y + radius + 1, x - radius:x + radius + 1].reshape(-1, 3)
            values = p[y - radius:y + radius + 1, x - radius:x + radius + 1].ravel()
            mean_c, mean_v = colours.mean(axis=0), values.mean()
            cov = (colours - mean_c).T @ (colours - mean_c) / size**2
            a = np.linalg.solve(cov + eps * np.eye(3), (colours - mean_c).T @ (values - mean_v) / size**2)
            slope[y, x], offset[y, x] = a, mean_v - a @ mean_c
    # the fits of the windows round each pixel, those past the border mirrored as the image is
    slope = np.pad(slope[radius:-radius, radius:-radius], ((radius, radius), (radius, radius), (0, 0)), mode="reflect")
    offset = np.pad(offset[radius:-radius, radius:-radius], radius, mode="reflect")
    out = np.zeros((h, w))
    for y in range(h):
        for x in range(w):
            window = (slice(y, y + size), slice(x, x + size))
            out[y, x] = slope[window].reshape(-1, 3).mean(axis=0) @ guide[y, x] + offset[window].mean()
    return out


def test_the_filter_is_the_mean_of_the_windows_linear_fits():
    rng = np.random.default_rng(0)
    guide = rng.random((17, 23, 3)).astype(np.float32)
    guide[:, 12:] *= 0.3  # a colour edge
    image = (guide @ np.array([0.2, 0.5, -0.3], np.float32) + 0.1 * rng.random((17, 23))).astype(np.float32)
    out = guided_filter(guide, image, 2, 1e-3)
    assert out.shape == image.shape and out.dtype == np.float32
    assert np.abs(out - _by_definition(guide, image, 2, 1e-3)).max() < 1e-4


def test_an_edge_of_the_guide_sharpens_a_blurred_step():
    """A step blurred over 8 px comes back within 2 px where the guide has the edge."""
    x = np.arange(64, dtype=np.float32)
    guide = np.repeat(np.where(x < 32, 0.2, 0.8)[None, :, None], 16, axis=0).repeat(3, axis=2).astype(np.float32)
    blurred = np.repeat(np.clip((x - 28) / 8, 0, 1)[None], 16, axis=0).astype(np.float32)
    out = guided_filter(guide, blurred, 4, 1e-4)
    row = out[8]
    assert np.all(row[:30] < 0.2) and np.all(row[34:] > 0.8)


def test_a_guide_of_another_size_is_refused():
    with pytest.raises(ValueError, match="guide"):
        guided_filter(np.zeros((8, 8, 3), np.float32), np.zeros((8, 9), np.float32), 2, 1e-3)
