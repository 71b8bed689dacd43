"""Which 3D points a rendered view sees: in the image, in front of the camera, not occluded."""

from __future__ import annotations

import numpy as np

from cell.sim.render import Frame
from cell.transforms import apply, invert

# a point counts as seen when the rendered surface along its pixel's ray is no nearer than this
OCCLUSION_TOLERANCE_M = 1.5e-3


def visible_points(frame: Frame, points_world: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Boolean mask (N,) of the points (N, 3) the frame sees, and their pixels (N, 2) (rounded)."""
    points_cam = apply(invert(frame.T_world_cam), points_world)
    h, w = frame.depth_m.shape
    with np.errstate(divide="ignore", invalid="ignore"):
        uv = frame.intrinsics.project(points_cam)
    px = np.round(np.nan_to_num(uv, nan=-1.0, posinf=-1.0, neginf=-1.0)).astype(int)
    in_image = (points_cam[:, 2] > 0) & (px[:, 0] >= 0) & (px[:, 0] < w) & (px[:, 1] >= 0) & (px[:, 1] < h)
    seen = np.zeros(len(points_world), bool)
    rows, cols = px[in_image, 1], px[in_image, 0]
    seen[in_image] = frame.depth_m[rows, cols] > points_cam[in_image, 2] - OCCLUSION_TOLERANCE_M
    return seen, px
