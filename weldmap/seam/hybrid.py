"""The hybrid seam: where the triangulated seam lies across the bead, at the height the depth maps see.

Triangulating the middles of a bead's silhouettes finds the middle between its toes very well
(on the ci capture: 0.0 mm mean, 0.3 mm spread across the seam) but at the height of the toes:
seen from either side, the silhouette's middle ray passes close to the toe-to-toe midpoint on
the parent surface, a crown height below the crown. Depth-lifted points are on the bead's
surface but scatter across it with the views' incidence. So each point of the triangulated seam
is moved along the local surface normal (the depth maps' normals around it) by the median
height of the depth-lifted points in its window; stretches no depth map sees take the seam's
median height.
"""

from __future__ import annotations

import numpy as np
from scipy.ndimage import median_filter
from scipy.spatial import cKDTree

from weldmap.io.seam_map import SeamMap, SeamPolyline
from weldmap.seam.lift import LiftedPoints

SEARCH_RADIUS_M = 0.006  # depth-lifted points of the same stretch lie within a few mm of the triangulated seam


def _fill(values: np.ndarray, known: np.ndarray) -> np.ndarray:
    """Unknown entries (along the curve) take the nearest known one."""
    idx = np.flatnonzero(known)
    nearest = idx[np.clip(np.searchsorted(idx, np.arange(len(values))), 0, len(idx) - 1)]
    before = idx[np.clip(np.searchsorted(idx, np.arange(len(values))) - 1, 0, len(idx) - 1)]
    pick = np.where(np.abs(before - np.arange(len(values))) < np.abs(nearest - np.arange(len(values))), before, nearest)
    return values[pick]


def raise_to_surface(seam_map: SeamMap, lifted: LiftedPoints, window_m: float, smooth_samples: int = 7) -> SeamMap:
    """The hybrid seam map; unchanged seams (with a warning) where no depth-lifted point is near."""
    if lifted.normals is None or not len(lifted):
        return SeamMap(seam_map.seams, "hybrid", seam_map.warnings + ("no depth-lifted points: the hybrid seam is "
                                                                       "the triangulated one",))
    good = np.all(np.isfinite(lifted.normals), axis=1)
    points, normals, weight = lifted.points_m[good], lifted.normals[good], lifted.weight[good]
    tree = cKDTree(points)
    seams, warnings = [], list(seam_map.warnings)
    for seam in seam_map.seams:
        P = seam.points_m
        tangent = np.gradient(P, axis=0)
        tangent /= np.maximum(np.linalg.norm(tangent, axis=1, keepdims=True), 1e-12)
        height = np.full(len(P), np.nan)
        normal = np.full((len(P), 3), np.nan)
        for k, near in enumerate(tree.query_ball_point(P, SEARCH_RADIUS_M)):
            if not near:
                continue
            near = np.asarray(near)
            offset = points[near] - P[k]
            in_window = np.abs(offset @ tangent[k]) <= 0.5 * window_m
            near, offset = near[in_window], offset[in_window]
            if len(near) < 3:
                continue
            n = normals[near].mean(axis=0)
            n -= (n @ tangent[k]) * tangent[k]  # a surface normal is across the seam's direction
            n /= np.linalg.norm(n)
            h = offset @ n
            order = np.argsort(h)
            cum = np.cumsum(weight[near][order])
            height[k] = h[order][np.searchsorted(cum, 0.5 * cum[-1])]  # weighted median
            normal[k] = n
        known = np.isfinite(height)
        if not known.any():
            warnings.append(f"no depth-lifted point near the {seam.length_m * 1000:.0f} mm seam: left at the "
                            "triangulated height")
            seams.append(seam)
            continue
        height, normal = _fill(height, known), _fill(normal, known)
        height = median_filter(height, size=smooth_samples, mode="wrap" if seam.closed else "nearest")
        seams.append(SeamPolyline(P + height[:, None] * normal, seam.closed, seam.support_views, seam.agreement,
                                  seam.spread_m, normal))
    return SeamMap(tuple(seams), "hybrid", tuple(warnings))
