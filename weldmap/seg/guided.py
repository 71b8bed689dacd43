"""The guided filter (He, Sun and Tang) with a colour guide, on OpenCV's box filters.

The filter fits the input, in every window, as a linear function of the guide's three colours
and averages the fits: the input's edges move onto the guide's. kornia's ``guided_blur`` computes
the same with 2-D convolutions and a batched solve in torch, 0.25 s for a 960x540 image on 2
AVX2 cores; separable box sums and the 3x3 systems solved in closed form take a fifth of that.
The windows at the border are mirrored without repeating the edge pixel (kornia's "reflect").
"""

from __future__ import annotations

import cv2
import numpy as np


def _box(image: np.ndarray, size: int) -> np.ndarray:
    return cv2.boxFilter(image, -1, (size, size), normalize=True, borderType=cv2.BORDER_REFLECT_101)


def guided_filter(guide_rgb: np.ndarray, image: np.ndarray, radius_px: int, eps: float) -> np.ndarray:
    """image (H, W) float32 filtered with guide_rgb (H, W, 3) float32 (colours in [0, 1]) as the
    guide, over windows of 2 radius_px + 1 pixels a side; eps regularizes the fit (squared colour
    units): the smaller, the more closely faint colour edges are followed."""
    if guide_rgb.shape[:2] != image.shape or guide_rgb.ndim != 3 or guide_rgb.shape[2] != 3:
        raise ValueError(f"the guide {guide_rgb.shape} must be (H, W, 3) over the image {image.shape}")
    size = 2 * radius_px + 1
    guide = np.ascontiguousarray(guide_rgb, np.float32)
    p = np.ascontiguousarray(image, np.float32)
    mean_i = _box(guide, size)
    mean_p = _box(p, size)
    channels = [guide[..., k] for k in range(3)]
    cov_ip = _box(guide * p[..., None], size) - mean_i * mean_p[..., None]
    # the guide's covariance in each window, regularized: the six entries of a symmetric 3x3
    pairs = {(i, j): _box(channels[i] * channels[j], size) - mean_i[..., i] * mean_i[..., j]
             for i in range(3) for j in range(i, 3)}
    a, b, c = pairs[0, 0] + eps, pairs[0, 1], pairs[0, 2]
    d, e, f = pairs[1, 1] + eps, pairs[1, 2], pairs[2, 2] + eps
    # its inverse from the cofactors (symmetric, positive definite with eps > 0)
    m00, m01, m02 = d * f - e * e, c * e - b * f, b * e - c * d
    m11, m12, m22 = a * f - c * c, b * c - a * e, a * d - b * b
    det = a * m00 + b * m01 + c * m02
    x, y, z = cov_ip[..., 0], cov_ip[..., 1], cov_ip[..., 2]
    slope = np.stack([m00 * x + m01 * y + m02 * z, m01 * x + m11 * y + m12 * z, m02 * x + m12 * y + m22 * z],
                     axis=-1) / det[..., None]
    offset = mean_p - np.einsum("hwk,hwk->hw", slope, mean_i)
    return np.einsum("hwk,hwk->hw", _box(slope, size), guide) + _box(offset, size)
