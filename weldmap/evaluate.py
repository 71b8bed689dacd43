"""Evaluation of pipeline outputs against a simulated capture's ``gt/``.

Only evaluation reads ``gt/``, and nothing here feeds back into an estimate. Estimates are
compared in their own marker frame: the markers' layout is given in the workpiece frame, so
the truth is carried into that frame with the scene's known placement, never fitted.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from weldmap.errors import InputFileError


def _gt(capture_dir: Path) -> tuple[dict, np.ndarray]:
    gt = Path(capture_dir) / "gt"
    if not (gt / "poses.json").is_file():
        raise InputFileError(f"{capture_dir} has no gt/poses.json: evaluation needs a simulated capture")
    scene = json.loads((gt / "scene.json").read_text())
    poses = json.loads((gt / "poses.json").read_text())["poses"]
    return {"scene": scene, "poses": poses}, np.asarray(scene["T_world_workpiece"])


def _largest_cluster_above_table(points_m: np.ndarray, table_clearance_m: float) -> np.ndarray:
    import open3d as o3d

    above = points_m[(points_m[:, 2] > table_clearance_m) & (points_m[:, 2] < 1.0)]
    if len(above) < 20:
        raise InputFileError("fewer than 20 reconstructed points stand on the table: cannot measure the part")
    if len(above) > 400_000:  # DBSCAN's cost grows quickly; a 1 in k subsample keeps the shape
        above = above[:: len(above) // 400_000 + 1]
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(above))
    labels = np.asarray(cloud.cluster_dbscan(eps=0.003, min_points=10))
    return above[labels == np.bincount(labels[labels >= 0]).argmax()] if (labels >= 0).any() else above


def part_dimensions_m(points_m: np.ndarray, plane_tolerance_m: float, table_clearance_m: float = 0.006
                      ) -> tuple[np.ndarray, list[str]]:
    """(length, width, height) of a box-like part standing on the table (z = 0 of the marker
    frame), and how each was measured.

    Faces are found as planes (RANSAC) in the largest cluster of points above the table: the
    height is the top face's height, the width the distance between the two side faces, the
    length that between the end faces. A dimension whose two faces are not both found falls
    back to the robust extent (0.5 / 99.5 percentiles) of the cluster along that axis.
    """
    import open3d as o3d

    part = _largest_cluster_above_table(points_m, table_clearance_m)
    lo, hi = np.percentile(part, 0.5, axis=0), np.percentile(part, 99.5, axis=0)
    faces: dict[int, list[float]] = {0: [], 1: [], 2: []}
    remaining = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(part))
    for _ in range(6):
        if len(remaining.points) < 50:
            break
        (a, b, c, d), inliers = remaining.segment_plane(plane_tolerance_m, 3, 500, probability=0.9999)
        if len(inliers) < 30:
            break
        normal = np.array([a, b, c])
        axis = int(np.argmax(np.abs(normal)))
        if abs(normal[axis]) > 0.98:  # a face square to the marker frame: its offset along that axis
            faces[axis].append(-d / normal[axis])
        remaining = remaining.select_by_index(inliers, invert=True)
    dims, how = [], []
    for axis in (0, 1):
        offsets = sorted(faces[axis])
        if len(offsets) >= 2 and offsets[-1] - offsets[0] > 0.5 * (hi[axis] - lo[axis]):
            dims.append(offsets[-1] - offsets[0])
            how.append("planes")
        else:
            dims.append(hi[axis] - lo[axis])
            how.append("extent")
    top = max(faces[2]) if faces[2] else hi[2]
    dims.append(top)
    how.append("plane" if faces[2] else "extent")
    return np.array(dims), how


def evaluate_reconstruction(capture_dir: Path, run_dir: Path) -> dict:
    """metrics.json's ``reconstruction`` block: registered views, reprojection error, camera
    centre error (mm) and the part's dimensional error (mm)."""
    import open3d as o3d

    truth, T_world_wp = _gt(capture_dir)
    rec_dir = Path(run_dir) / "reconstruction"
    report = json.loads((rec_dir / "reconstruction.json").read_text())
    estimated = json.loads((rec_dir / "poses.json").read_text())["poses"]
    T_wp_world = np.linalg.inv(T_world_wp)
    errors = []
    for name, entry in estimated.items():
        true_centre_world = np.asarray(truth["poses"][name]["T_world_cam"])[:3, 3]
        true_centre = T_wp_world[:3, :3] @ true_centre_world + T_wp_world[:3, 3]
        errors.append(np.linalg.norm(np.asarray(entry["T_world_cam"])[:3, 3] - true_centre))
    errors_mm = np.array(errors) * 1000
    dense = rec_dir / "dense.ply"
    points = np.asarray(o3d.io.read_point_cloud(str(dense if dense.is_file() else rec_dir / "points.ply")).points)
    bounds = truth["scene"]["part_bounds_workpiece_m"]
    true_extent = np.array(bounds["max"]) - np.array([bounds["min"][0], bounds["min"][1], 0.0])
    measured, how = part_dimensions_m(points, plane_tolerance_m=0.0015 if dense.is_file() else 0.0007)
    dimension_error_mm = (measured - true_extent) * 1000
    return {
        "n_registered": report["n_registered"],
        "mean_reprojection_error_px": report["mean_reprojection_error_px"],
        "camera_center_error_mm": float(errors_mm.mean()),
        "camera_center_error_max_mm": float(errors_mm.max()),
        "dimension_error_mm": float(np.abs(dimension_error_mm).max()),
        "dimension_error_per_axis_mm": dimension_error_mm.round(3).tolist(),
        "marker_fit_residual_mm": report["marker_frame"]["residual_mm"],
        "dimension_source": "dense" if dense.is_file() else "sparse",
        "dimension_method": how,
        "dimensions_mm": (measured * 1000).round(3).tolist(),
        **_depth_errors(capture_dir, rec_dir),
    }


def _depth_errors(capture_dir: Path, rec_dir: Path) -> dict:
    """Median and 90th-percentile depth error (mm) of the dense depth maps against gt/depth.

    Estimated maps are in the undistorted pinhole geometry and the truth in the camera's
    (distorted) pixels: each estimated pixel is looked up at its distorted position.
    """
    import cv2

    from weldmap.camera import read_cameras_json
    from weldmap.dense import read_depth_png

    depth_dir = rec_dir / "depth"
    maps = sorted(depth_dir.glob("*.png")) if depth_dir.is_dir() else []
    if not maps:
        return {}
    cameras = read_cameras_json(rec_dir / "cameras.json")
    errors = []
    for path in maps:
        camera = cameras.get(path.stem) or next(iter(cameras.values()))
        estimate = read_depth_png(path)
        truth_depth = read_depth_png(Path(capture_dir) / "gt" / "depth" / path.name)
        v, u = np.nonzero(np.isfinite(estimate))
        rays = np.stack([(u - camera.cx_px) / camera.fx_px, (v - camera.cy_px) / camera.fy_px, np.ones(len(u))], 1)
        pixels, _ = cv2.projectPoints(rays, np.zeros(3), np.zeros(3), camera.K, np.asarray(camera.distortion))
        p = np.round(pixels.reshape(-1, 2)).astype(int)
        inside = (p[:, 0] >= 0) & (p[:, 0] < camera.width_px) & (p[:, 1] >= 0) & (p[:, 1] < camera.height_px)
        truth = truth_depth[p[inside, 1], p[inside, 0]].astype(float)
        known = np.isfinite(truth)
        errors.append(estimate[v[inside], u[inside]][known] - truth[known])
    e = np.concatenate(errors) * 1000
    return {"depth_error_median_mm": float(np.median(np.abs(e))), "depth_error_p90_mm": float(np.percentile(np.abs(e), 90)),
            "depth_bias_mm": float(np.median(e)), "n_depth_maps": len(maps)}


def evaluate_segmentation(capture_dir: Path, run_dir: Path) -> dict:
    """metrics.json's ``segmentation`` block: weld-class IoU and F1 pooled over all images."""
    import cv2

    from weldmap.mask_scores import MaskScores

    truth_dir = Path(capture_dir) / "gt" / "masks"
    scores = MaskScores()
    for predicted_path in sorted((Path(run_dir) / "masks").glob("*.png")):
        if predicted_path.stem.endswith("_prob"):
            continue
        truth = cv2.imread(str(truth_dir / predicted_path.name), cv2.IMREAD_UNCHANGED) > 0
        scores.add(cv2.imread(str(predicted_path), cv2.IMREAD_UNCHANGED) > 0, truth)
    return {"iou": scores.iou, "f1": scores.f1}
