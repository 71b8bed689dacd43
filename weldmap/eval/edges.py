"""Where a horizontal face ends, measured in the posed images: the open end of a tube, a plate's edge.

Such an end has few points of its own in a reconstruction: SIFT finds few features on a 3 mm
rim, and block matching fattens the face across the depth jump behind it (on the ci capture
the tube's top face reached 0.6 mm past each end in the dense cloud). Its position follows
from the images instead. Points of the face's plane are sampled on lines across the end and
projected into every view that sees the plane from above; along each line the image turns
from the face to whatever lies behind it exactly where the face ends, since samples beyond
the end lie on the plane but in the air. Each line's step is the largest difference between
the mean brightness just before and just after a sample; a view's end is the median over its
lines (of those near their median) and the face's end the median over the views.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from weldmap.io.views import RegisteredImage


@dataclass(frozen=True)
class FaceEnd:
    """A face's end along one axis of the marker frame: position_m, the median absolute
    deviation of the views' ends (spread_m), and how many views measured it."""

    position_m: float
    spread_m: float
    n_views: int


@dataclass(frozen=True)
class EdgeSearch:
    """How the end is searched: search_m either side of the nominal end in step_m steps, the
    brightness compared over window_m before and after each sample, on n_lines lines; a view
    counts when it resolves the search at min_px_per_mm or better."""

    search_m: float = 0.004
    step_m: float = 0.0001
    window_m: float = 0.001
    n_lines: int = 32
    min_px_per_mm: float = 1.0


def _step_along(brightness: np.ndarray, window: int) -> np.ndarray:
    """Index (fractional, between samples) of the strongest step in each row, NaN where none.
    The step's sign is the one most rows agree on (the face brighter or darker than what lies
    behind it in this view), so texture steps of the other sign are not taken for the end."""
    n = brightness.shape[1]
    csum = np.concatenate([np.zeros((len(brightness), 1)), np.cumsum(brightness, axis=1)], axis=1)
    j = np.arange(window, n - window + 1)
    signed = (csum[:, j] - csum[:, j - window]) / window - (csum[:, j + window] - csum[:, j]) / window
    strongest = signed[np.arange(len(signed)), np.argmax(np.abs(signed), axis=1)]
    response = signed * (1.0 if np.sum(strongest) >= 0 else -1.0)
    best = np.argmax(response, axis=1)
    # parabola through the peak and its neighbours for a sub-sample position
    k = np.clip(best, 1, response.shape[1] - 2)
    r0, r1, r2 = (response[np.arange(len(k)), k + d] for d in (-1, 0, 1))
    denom = r0 - 2 * r1 + r2
    with np.errstate(invalid="ignore", divide="ignore"):
        shift = np.where(np.abs(denom) > 1e-12, 0.5 * (r0 - r2) / denom, 0.0)
    position = j[k] + np.clip(shift, -0.5, 0.5) - 0.5  # the boundary lies between samples j - 1 and j
    return np.where(np.isfinite(brightness).all(axis=1), position, np.nan)


def _central_median(values: np.ndarray, half_width: float) -> float:
    """Median of the values within half_width of their median: lines whose strongest step was
    a texture's, millimetres away, do not pull the end."""
    first = np.nanmedian(values)
    return float(np.nanmedian(values[np.abs(values - first) <= half_width]))


def face_end_m(images_grey: dict[str, np.ndarray], views: dict[str, RegisteredImage], height_m: float,
               along_axis: int, nominal_end_m: float, across_range_m: tuple[float, float],
               search: EdgeSearch = EdgeSearch()) -> FaceEnd | None:
    """The end of the horizontal face z = height_m along along_axis (0: x, 1: y) near
    nominal_end_m, on lines spread over across_range_m of the other axis; None when no view
    resolves it. images_grey: float brightness per image name (undistorted or not: the samples
    are projected with each view's distortion)."""
    outward = 1.0 if nominal_end_m >= 0 else -1.0
    offsets = np.arange(-search.search_m, search.search_m + 0.5 * search.step_m, search.step_m)
    across = np.linspace(*across_range_m, search.n_lines)
    grid = np.zeros((len(across), len(offsets), 3))
    grid[..., along_axis] = nominal_end_m + outward * offsets[None, :]
    grid[..., 1 - along_axis] = across[:, None]
    grid[..., 2] = height_m
    window = max(2, int(round(search.window_m / search.step_m)))
    ends = []
    for name, view in views.items():
        if name not in images_grey or view.center_m[2] <= height_m:
            continue
        px, z = view.project_px(grid.reshape(-1, 3))
        px = px.reshape(len(across), len(offsets), 2)
        h, w = images_grey[name].shape[:2]
        inside = (z.reshape(len(across), -1) > 0).all(axis=1) & \
            (px[..., 0] >= 1).all(axis=1) & (px[..., 0] <= w - 2).all(axis=1) & \
            (px[..., 1] >= 1).all(axis=1) & (px[..., 1] <= h - 2).all(axis=1)
        span_px = np.linalg.norm(px[:, -1] - px[:, 0], axis=1)
        usable = inside & (span_px >= search.min_px_per_mm * 2000 * search.search_m)
        if usable.sum() < search.n_lines // 4:
            continue
        maps = px[usable].astype(np.float32)
        brightness = cv2.remap(images_grey[name].astype(np.float32), maps[..., 0], maps[..., 1], cv2.INTER_LINEAR)
        index = _step_along(brightness.astype(float), window)
        offset_m = -search.search_m + index * search.step_m
        if np.isfinite(offset_m).any():
            ends.append(nominal_end_m + outward * _central_median(offset_m, search.window_m))
    if not ends:
        return None
    ends_m = np.array(ends)
    position = float(np.median(ends_m))
    return FaceEnd(position, float(np.median(np.abs(ends_m - position))), len(ends_m))
