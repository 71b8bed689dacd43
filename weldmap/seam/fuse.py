"""Multi-view fusion of lifted seam points into ordered, smoothed polylines with confidence.

1. Multi-view support: every point is projected into every view; a view that sees it (in the
   image, in front, not hidden behind a known depth) agrees when its weld mask covers the
   projection (within a few pixels of slack for pose error). A false weld that one view
   believes finds no support in the others and is dropped.
2. Statistical outliers are removed (Open3D).
3. Points closer than ``link_m`` form one seam; each seam is ordered along the longest path of
   its minimum spanning tree (closed when the path's ends meet), averaged in windows along
   that path (which merges the duplicates of overlapping views) and smoothed by a spline whose
   residual is bounded by ``smoothing_tolerance_m``.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from scipy.interpolate import splev, splprep
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components, minimum_spanning_tree, shortest_path
from scipy.spatial import cKDTree

from weldmap.io.seam_map import SeamMap, SeamPolyline
from weldmap.io.views import RegisteredImage, undistort_px
from weldmap.seam.lift import DepthMap, LiftedPoints, sample_depth


@dataclass(frozen=True)
class FusionOptions:
    mask_slack_px: int = 3
    min_support_views: int = 2
    """Views (the point's own included) whose masks must agree with a point."""
    min_agreement: float = 0.3
    """Fraction of the views that see a point which must agree with it."""
    occlusion_tolerance_m: float = 0.004
    outlier_neighbors: int = 16
    outlier_std: float = 2.5
    link_m: float = 0.005
    min_seam_length_m: float = 0.02
    window_m: float = 0.003
    """Points within half this arc length of a curve sample are averaged into it."""
    spacing_m: float = 0.001
    smoothing_tolerance_m: float = 0.0003
    """RMS deviation the smoothing spline may take from the averaged samples."""
    closed_gap_m: float = 0.01


def visible_projections(points_m: np.ndarray, image: RegisteredImage, depth: DepthMap | None,
                        shape_hw: tuple[int, int], occlusion_tolerance_m: float) -> tuple[np.ndarray, np.ndarray]:
    """(px (N, 2), sees (N,)): where the points project in the view, and whether they land in the
    image in front of the camera and (with a depth map) are not hidden behind a nearer surface."""
    px, z = image.project_px(points_m)
    h, w = shape_hw
    u, v = np.round(px[:, 0]), np.round(px[:, 1])
    sees = (z > 0) & (u >= 0) & (u < w) & (v >= 0) & (v < h)
    if depth is not None:
        px_seen = np.where(sees[:, None], px, 0.0)
        d = sample_depth(depth, image, px_seen, undistort_px(image.camera, px_seen))
        sees &= ~(np.isfinite(d) & (z > d + occlusion_tolerance_m))
    return px, sees


def multiview_support(points_m: np.ndarray, views: dict[str, RegisteredImage], masks: dict[str, np.ndarray],
                      depths: dict[str, DepthMap], options: FusionOptions) -> tuple[np.ndarray, np.ndarray]:
    """(support, seeing) per point: views whose (dilated) mask covers it, and views that see it."""
    support = np.zeros(len(points_m), int)
    seeing = np.zeros(len(points_m), int)
    kernel = np.ones((2 * options.mask_slack_px + 1,) * 2, np.uint8)
    for name, image in views.items():
        if name not in masks:
            continue
        mask = cv2.dilate(masks[name].astype(np.uint8), kernel) > 0
        px, sees = visible_projections(points_m, image, depths.get(name), mask.shape, options.occlusion_tolerance_m)
        u, v = np.round(px[:, 0]), np.round(px[:, 1])
        idx = np.flatnonzero(sees)
        seeing[idx] += 1
        support[idx[mask[v[idx].astype(int), u[idx].astype(int)]]] += 1
    return support, seeing


def _remove_statistical_outliers(points_m: np.ndarray, options: FusionOptions) -> np.ndarray:
    """Indices of the points Open3D's statistical filter keeps."""
    import open3d as o3d

    if len(points_m) <= options.outlier_neighbors:
        return np.arange(len(points_m))
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points_m))
    _, kept = cloud.remove_statistical_outlier(nb_neighbors=options.outlier_neighbors, std_ratio=options.outlier_std)
    return np.asarray(kept, int)


def _longest_path(points_m: np.ndarray, pairs: np.ndarray) -> np.ndarray:
    """Node indices along the longest path of the minimum spanning tree of a connected graph."""
    n = len(points_m)
    weights = np.linalg.norm(points_m[pairs[:, 0]] - points_m[pairs[:, 1]], axis=1) + 1e-12
    tree = minimum_spanning_tree(coo_matrix((weights, (pairs[:, 0], pairs[:, 1])), shape=(n, n)).tocsr())
    first = shortest_path(tree, directed=False, indices=0)
    a = int(np.argmax(np.where(np.isfinite(first), first, -1)))
    dist, pred = shortest_path(tree, directed=False, indices=a, return_predecessors=True)
    b = int(np.argmax(np.where(np.isfinite(dist), dist, -1)))
    path = [b]
    while path[-1] != a:
        path.append(int(pred[path[-1]]))
    return np.array(path[::-1])


def _order_and_smooth(points_m: np.ndarray, weight: np.ndarray, pairs: np.ndarray, options: FusionOptions
                      ) -> tuple[np.ndarray, bool] | None:
    path = _longest_path(points_m, pairs)
    backbone = points_m[path]
    arc = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(backbone, axis=0), axis=1))]
    if arc[-1] < options.min_seam_length_m:
        return None
    closed = bool(np.linalg.norm(backbone[-1] - backbone[0]) < options.closed_gap_m and
                  arc[-1] > 4 * options.closed_gap_m)
    s = arc[cKDTree(backbone).query(points_m)[1]]
    centres = np.arange(0.5 * options.spacing_m, arc[-1], options.spacing_m)
    samples, sample_w = [], []
    order = np.argsort(s)
    s_sorted = s[order]
    half = 0.5 * options.window_m
    for c in centres:
        lo, hi = np.searchsorted(s_sorted, [c - half, c + half])
        if hi > lo:
            idx = order[lo:hi]
            samples.append(np.average(points_m[idx], axis=0, weights=weight[idx] + 1e-6))
            sample_w.append(hi - lo)
    samples = np.asarray(samples)
    if len(samples) < 4:
        return None
    # the spline's smoothing: sum of squared weighted residuals <= m * tolerance^2
    w = np.sqrt(np.asarray(sample_w, float))
    w /= w.mean()
    try:
        tck, _ = splprep(samples.T, w=w, s=len(samples) * options.smoothing_tolerance_m**2, per=int(closed), quiet=2)
    except (ValueError, TypeError):
        return samples, closed
    dense = np.column_stack(splev(np.linspace(0, 1, 20 * len(samples)), tck))
    length = float(np.linalg.norm(np.diff(dense, axis=0), axis=1).sum())
    n_out = max(int(np.ceil(length / options.spacing_m)), 2)
    cum = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(dense, axis=0), axis=1))]
    u = np.interp(np.linspace(0, cum[-1], n_out, endpoint=not closed), cum, np.linspace(0, 1, len(dense)))
    return np.column_stack(splev(u, tck)), closed


def fuse(lifted: LiftedPoints, views: dict[str, RegisteredImage], masks: dict[str, np.ndarray],
         depths: dict[str, DepthMap], options: FusionOptions = FusionOptions()) -> tuple[SeamMap, dict]:
    """Fused seam map and a diagnostics dict (counts at every step, warnings)."""
    warnings: list[str] = []
    info: dict = {"n_lifted": len(lifted)}
    if not len(lifted):
        warnings.append("no seam point could be lifted to 3D: no weld found, or no view has a partner/depth")
        return SeamMap((), lifted.method, tuple(warnings)), {**info, "warnings": warnings}
    support, seeing = multiview_support(lifted.points_m, views, masks, depths, options)
    agreement = support / np.maximum(seeing, 1)
    keep = (support >= options.min_support_views) & (agreement >= options.min_agreement)
    info["n_supported"] = int(keep.sum())
    if not keep.any():
        sources = sorted({lifted.views[i] for i in lifted.view})
        warnings.append(f"every lifted point is seen as weld by fewer than {options.min_support_views} views "
                        f"(weld found in {', '.join(sources)}): a seam needs at least two views")
        return SeamMap((), lifted.method, tuple(warnings)), {**info, "warnings": warnings}
    idx = np.flatnonzero(keep)
    idx = idx[_remove_statistical_outliers(lifted.points_m[idx], options)]
    info["n_after_outlier_filter"] = int(len(idx))
    pts, wts = lifted.points_m[idx], lifted.weight[idx]
    pairs = cKDTree(pts).query_pairs(options.link_m, output_type="ndarray")
    n_comp, labels = connected_components(coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])),
                                                     shape=(len(pts), len(pts))), directed=False)
    seams = []
    for label in np.argsort(-np.bincount(labels)):
        members = np.flatnonzero(labels == label)
        if len(members) < 4:
            break
        remap = -np.ones(len(pts), int)
        remap[members] = np.arange(len(members))
        sub_pairs = remap[pairs[(labels[pairs[:, 0]] == label)]]
        result = _order_and_smooth(pts[members], wts[members], sub_pairs, options)
        if result is None:
            continue
        curve, closed = result
        # per curve point: the raw points near it give its support, agreement and spread
        near = cKDTree(pts[members]).query_ball_point(curve, 0.5 * options.window_m + options.spacing_m)
        raw_tree = cKDTree(curve)
        residual = raw_tree.query(pts[members])[0]
        sup = np.array([np.median(support[idx[members[n]]]) if n else 0 for n in near])
        agr = np.array([np.median(agreement[idx[members[n]]]) if n else 0.0 for n in near])
        spread = np.array([np.sqrt(np.mean(residual[n] ** 2)) if n else np.nan for n in near])
        seams.append(SeamPolyline(curve, closed, sup.astype(int), agr, spread))
    info["n_seams"] = len(seams)
    if not seams:
        warnings.append(f"the supported seam points form no seam longer than {options.min_seam_length_m * 1000:.0f} mm")
    info["warnings"] = warnings
    return SeamMap(tuple(seams), lifted.method, tuple(warnings)), info
