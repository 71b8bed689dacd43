"""Evaluation of pipeline outputs against a simulated capture's ``gt/``.

Only evaluation reads ``gt/``, and nothing here feeds back into an estimate. Estimates are
compared in their own marker frame: the markers' layout is given in the workpiece frame, so
the truth is carried into that frame with the scene's known placement, never fitted.
"""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np

from weldmap.errors import InputFileError
from weldmap.eval.edges import face_end_m
from weldmap.io.ground_truth import read_seam_csv
from weldmap.io.views import RegisteredImage, read_views


def _gt(capture_dir: Path) -> tuple[dict, np.ndarray]:
    gt = Path(capture_dir) / "gt"
    if not (gt / "poses.json").is_file():
        raise InputFileError(f"{capture_dir} has no gt/poses.json: evaluation needs a simulated capture")
    scene = json.loads((gt / "scene.json").read_text())
    poses = json.loads((gt / "poses.json").read_text())["poses"]
    return {"scene": scene, "poses": poses}, np.asarray(scene["T_world_workpiece"])


FACE_MARGIN_M = 0.01  # face points are taken this far inside the face's edges (corner radii, chamfers)
FACE_SLAB_M = 0.005  # and within this distance of the true face: the reconstruction's noise is well inside
MIN_FACE_POINTS = 50


def face_positions_m(points_m: np.ndarray, box_min_m: np.ndarray, box_max_m: np.ndarray,
                     exclude_m: np.ndarray | None = None, exclude_radius_m: float = 0.008) -> dict[str, float]:
    """Where the reconstruction puts each face of a box-like part, by the median of its points.

    The part's true box (from gt/) only says which reconstructed points belong to which face:
    points within FACE_SLAB_M of a face and FACE_MARGIN_M inside its edges, away from the
    weld (exclude_m). The faces' positions come from the reconstruction alone. A face with
    fewer than MIN_FACE_POINTS points is left out.
    """
    from scipy.spatial import cKDTree

    pts = points_m
    if exclude_m is not None and len(exclude_m):
        pts = pts[cKDTree(exclude_m).query(pts)[0] > exclude_radius_m]
    inner_lo, inner_hi = box_min_m + FACE_MARGIN_M, box_max_m - FACE_MARGIN_M
    out = {}
    for axis, label in enumerate("xyz"):
        others = [a for a in range(3) if a != axis]
        inside = np.all((pts[:, others] > inner_lo[others]) & (pts[:, others] < inner_hi[others]), axis=1)
        for side, value in (("min", box_min_m[axis]), ("max", box_max_m[axis])):
            near = inside & (np.abs(pts[:, axis] - value) < FACE_SLAB_M)
            if near.sum() >= MIN_FACE_POINTS:
                out[f"{label}{side}"] = float(np.median(pts[near, axis]))
    return out


MIN_FACE_AREA_M2 = 1e-4
"""A side of the part's bounding box counts as a face to measure at when the true surface has at
least this much flat area there (1 cm^2: a plate's edge or a pipe's end does, a pipe's round side,
touching the box along a line, does not)."""


def faces_to_measure(vertices_m: np.ndarray, faces: np.ndarray, box_min_m: np.ndarray, box_max_m: np.ndarray,
                     tolerance_m: float = 1e-4) -> set[str]:
    """The sides of the box ("xmin", ..., "zmax") where the true surface (vertices, faces) is flat
    over at least MIN_FACE_AREA_M2: the dimensions between them can be measured; and "top spans
    x" / "top spans y" where the flat top reaches across nine tenths of the box along that axis,
    so that its extent is the part's (a T-joint's top is its web's, far narrower than its flange)."""
    tri = vertices_m[faces]
    cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    area = 0.5 * np.linalg.norm(cross, axis=1)
    normal = cross / np.maximum(2 * area[:, None], 1e-15)
    out = set()
    for axis, label in enumerate("xyz"):
        for side, value in (("min", box_min_m[axis]), ("max", box_max_m[axis])):
            on = (np.abs(tri[:, :, axis] - value).max(axis=1) < tolerance_m) & (np.abs(normal[:, axis]) > 0.99)
            if area[on].sum() >= MIN_FACE_AREA_M2:
                out.add(f"{label}{side}")
            if label == "z" and side == "max" and on.any():
                for across, name in ((0, "x"), (1, "y")):
                    reach = np.ptp(tri[on][:, :, across])
                    if reach >= 0.9 * (box_max_m[across] - box_min_m[across]):
                        out.add(f"top spans {name}")
    return out


def part_dimensions_m(clouds_m: dict[str, np.ndarray], box_min_m: np.ndarray, box_max_m: np.ndarray,
                      exclude_m: np.ndarray | None = None,
                      posed_images: tuple[dict[str, RegisteredImage], dict[str, np.ndarray]] | None = None,
                      measurable: set[str] | None = None) -> tuple[np.ndarray, list[str]]:
    """(length, width, height) of a part standing on the table (z = 0 of the marker frame) from
    its reconstructed faces, and how each was measured: between two opposite faces; else (for
    the length, e.g. open tube ends) between the top face's ends found in the posed images
    (views, grey images) on the measured top plane (weldmap.edges); else (length and width)
    the robust extent of the top face's points.

    clouds_m holds the reconstruction's clouds in order of preference (the sparse SfM points,
    triangulated over every view that sees them, then the dense stereo cloud): each face is
    taken from the first cloud with enough points on it, the top face's extent from the last.

    measurable: the sides of the box where the part has a face (``faces_to_measure``); a length
    between sides without faces (a pipe's round sides) is not measured (NaN, "no faces")."""
    faces: dict[str, float] = {}
    source: dict[str, str] = {}
    for name, points in clouds_m.items():
        for face, value in face_positions_m(points, box_min_m, box_max_m, exclude_m).items():
            if face not in faces:
                faces[face], source[face] = value, name
    fill_name, fill = list(clouds_m.items())[-1]
    dims, how = [], []
    for axis, label in ((0, "x"), (1, "y")):
        lo_face, hi_face = f"{label}min", f"{label}max"
        if measurable is not None and not {lo_face, hi_face} <= measurable:
            dims.append(np.nan)
            how.append("no faces to measure at")
            continue
        if lo_face in faces and hi_face in faces:
            dims.append(faces[hi_face] - faces[lo_face])
            how.append(f"faces ({source[lo_face]}, {source[hi_face]})")
            continue
        # along the length only: a tube's open ends are sharp, while its sides round into the
        # top face, whose plane therefore ends short of them
        ends = _ends_in_images(posed_images, faces.get("zmax"), axis, box_min_m, box_max_m) if axis == 0 else None
        if ends is not None:
            dims.append(ends[1] - ends[0])
            how.append(f"top-face ends in the images ({source['zmax']} top plane)")
            continue
        if measurable is not None and f"top spans {label}" not in measurable:
            dims.append(np.nan)
            how.append("too few points on the faces, and the top is narrower than the part")
            continue
        top = fill[(np.abs(fill[:, 2] - box_max_m[2]) < FACE_SLAB_M) &
                   np.all(np.abs(fill[:, :2] - 0.5 * (box_min_m[:2] + box_max_m[:2])) <
                          0.5 * (box_max_m[:2] - box_min_m[:2]) + FACE_SLAB_M, axis=1)]
        lo, hi = np.percentile(top[:, axis], [0.2, 99.8]) if len(top) else (np.nan, np.nan)
        dims.append(hi - lo)
        how.append(f"top-face extent ({fill_name})")
    if measurable is not None and "zmax" not in measurable:
        dims.append(np.nan)
        how.append("no top face to measure at")
    else:
        dims.append(faces.get("zmax", np.nan))
        how.append(f"top face ({source.get('zmax', 'none')})")
    return np.array(dims), how


def _ends_in_images(posed_images, height_m: float | None, axis: int, box_min_m: np.ndarray,
                    box_max_m: np.ndarray) -> tuple[float, float] | None:
    """Both ends of the top face along axis, searched near the true box's faces, on lines
    FACE_MARGIN_M inside its sides (clear of the corner radii); None unless both are found."""
    if posed_images is None or height_m is None:
        return None
    views, images = posed_images
    across = (box_min_m[1 - axis] + FACE_MARGIN_M, box_max_m[1 - axis] - FACE_MARGIN_M)
    ends = [face_end_m(images, views, height_m, axis, float(value), across) for value in (box_min_m[axis],
                                                                                        box_max_m[axis])]
    return None if None in ends else (ends[0].position_m, ends[1].position_m)


def evaluate_reconstruction(capture_dir: Path, run_dir: Path) -> dict:
    """metrics.json's ``reconstruction`` block: registered views, reprojection error, camera
    centre error (mm), the part's dimensional error (mm) and the distance of the reconstructed
    points to the part's true surface (mm, where the capture holds it)."""
    import open3d as o3d

    truth, T_world_wp = _gt(capture_dir)
    rec_dir = Path(run_dir) / "reconstruction"
    report = json.loads((rec_dir / "reconstruction.json").read_text())
    views = read_views(rec_dir)
    T_wp_world = np.linalg.inv(T_world_wp)
    errors = []
    for name, view in views.items():
        true_centre_world = np.asarray(truth["poses"][name]["T_world_cam"])[:3, 3]
        true_centre = T_wp_world[:3, :3] @ true_centre_world + T_wp_world[:3, 3]
        errors.append(np.linalg.norm(view.center_m - true_centre))
    errors_mm = np.array(errors) * 1000
    dense = rec_dir / "dense.ply"
    clouds = {name: np.asarray(o3d.io.read_point_cloud(str(path)).points)
              for name, path in (("sparse", rec_dir / "points.ply"), ("dense", dense)) if path.is_file()}
    bounds = truth["scene"]["part_bounds_workpiece_m"]
    box_min, box_max = np.array(bounds["min"]), np.array(bounds["max"])
    true_extent = box_max - np.array([box_min[0], box_min[1], 0.0])
    seam_file = Path(capture_dir) / "gt" / "seam.csv"
    seam = read_seam_csv(seam_file).points_m if seam_file.is_file() else None
    grey = {name: cv2.imread(str(Path(capture_dir) / "images" / name), cv2.IMREAD_GRAYSCALE) for name in views}
    surface = _true_surface(capture_dir)
    measured, how = part_dimensions_m(clouds, box_min, box_max, exclude_m=seam,
                                      posed_images=(views, {k: v for k, v in grey.items() if v is not None}),
                                      measurable=None if surface is None else faces_to_measure(*surface, box_min,
                                                                                                box_max))
    dimension_error_mm = (measured - true_extent) * 1000
    measured_axes = np.isfinite(dimension_error_mm)
    return {
        "n_registered": report["n_registered"],
        "mean_reprojection_error_px": report["mean_reprojection_error_px"],
        "camera_center_error_mm": float(errors_mm.mean()),
        "camera_center_error_max_mm": float(errors_mm.max()),
        # over the dimensions the part has faces for; None where it has none (a pipe on its own)
        "dimension_error_mm": float(np.abs(dimension_error_mm[measured_axes]).max()) if measured_axes.any() else None,
        "dimension_error_per_axis_mm": [None if not np.isfinite(e) else round(float(e), 3)
                                        for e in dimension_error_mm],
        "marker_fit_residual_mm": report["marker_frame"]["residual_mm"],
        "dimension_method": how,
        "dimensions_mm": [None if not np.isfinite(d) else round(float(d) * 1000, 3) for d in measured],
        **_surface_errors(surface, clouds, box_min, box_max),
        **_depth_errors(capture_dir, rec_dir),
    }


SURFACE_MARGIN_M = 0.005  # cloud points this far around the part's bounds count as the part's
TABLE_CLEARANCE_M = 0.002  # and only those this high above the table (the table is no part)


def _true_surface(capture_dir: Path) -> tuple[np.ndarray, np.ndarray] | None:
    """(vertices, faces) of gt/part_surface.ply; None for a capture made before it was written."""
    import trimesh

    from weldmap.io.ground_truth import PART_SURFACE_FILE

    path = Path(capture_dir) / "gt" / PART_SURFACE_FILE
    if not path.is_file():
        return None
    mesh = trimesh.load(path, process=False)
    return np.asarray(mesh.vertices, float), np.asarray(mesh.faces, np.int64)


def _surface_errors(surface: tuple[np.ndarray, np.ndarray] | None, clouds_m: dict[str, np.ndarray],
                    box_min_m: np.ndarray, box_max_m: np.ndarray) -> dict:
    """Distance of the reconstruction's points (the dense cloud, else the sparse one) around the
    part to its true surface, median and 95th percentile in mm: how well the reconstruction
    holds the part's shape, whatever the shape (the dimensions need faces)."""
    import open3d as o3d

    if surface is None or not clouds_m:
        return {}
    name, points = list(clouds_m.items())[-1]
    lo, hi = box_min_m - SURFACE_MARGIN_M, box_max_m + SURFACE_MARGIN_M
    near = np.all((points >= lo) & (points <= hi), axis=1) & (points[:, 2] > TABLE_CLEARANCE_M)
    if not near.any():
        return {}
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(o3d.core.Tensor(surface[0].astype(np.float32)), o3d.core.Tensor(surface[1].astype(np.uint32)))
    distance = scene.compute_distance(o3d.core.Tensor(points[near].astype(np.float32))).numpy() * 1000
    return {"surface_error_median_mm": float(np.median(distance)), "surface_error_p95_mm":
            float(np.percentile(distance, 95)), "surface_points": int(near.sum()), "surface_cloud": name}


def _depth_errors(capture_dir: Path, rec_dir: Path) -> dict:
    """Median and 90th-percentile depth error (mm) of the dense depth maps against gt/depth.

    Estimated maps are in the undistorted pinhole geometry and the truth in the camera's
    (distorted) pixels: each estimated pixel is looked up at its distorted position.
    """
    from weldmap.io.camera import read_cameras_json
    from weldmap.sfm.dense import read_depth_png

    depth_dir = rec_dir / "depth"
    maps = sorted(depth_dir.glob("*.png")) if depth_dir.is_dir() else []
    if not maps:
        return {}
    cameras = read_cameras_json(rec_dir / "cameras.json")
    distorted: dict = {}  # per camera, the distorted pixel (column, row) of every undistorted one
    errors = []
    for path in maps:
        camera = cameras.get(path.stem) or next(iter(cameras.values()))
        if camera not in distorted:
            # the maps of one camera share the lookup: OpenCV's undistortion map is it (the
            # distorted position of every pixel of the undistorted image with the same K)
            size = (camera.width_px, camera.height_px)
            map_u, map_v = cv2.initUndistortRectifyMap(camera.K, np.asarray(camera.distortion), None, camera.K, size,
                                                       cv2.CV_32FC1)
            distorted[camera] = np.round(map_u).astype(int), np.round(map_v).astype(int)
        estimate = read_depth_png(path)
        truth_depth = read_depth_png(Path(capture_dir) / "gt" / "depth" / path.name)
        v, u = np.nonzero(np.isfinite(estimate))
        pu, pv = (m[v, u] for m in distorted[camera])
        inside = (pu >= 0) & (pu < camera.width_px) & (pv >= 0) & (pv < camera.height_px)
        truth = truth_depth[pv[inside], pu[inside]].astype(float)
        known = np.isfinite(truth)
        errors.append(estimate[v[inside], u[inside]][known] - truth[known])
    e = np.concatenate(errors) * 1000
    median, p90 = np.percentile(np.abs(e), [50, 90])
    return {"depth_error_median_mm": float(median), "depth_error_p90_mm": float(p90),
            "depth_bias_mm": float(np.median(e)), "n_depth_maps": len(maps)}


def evaluate_segmentation(capture_dir: Path, run_dir: Path) -> dict:
    """metrics.json's ``segmentation`` block: weld-class IoU and F1 pooled over all images."""
    import cv2

    from weldmap.eval.mask_scores import MaskScores

    truth_dir = Path(capture_dir) / "gt" / "masks"
    scores = MaskScores()
    for predicted_path in sorted((Path(run_dir) / "masks").glob("*.png")):
        if predicted_path.stem.endswith("_prob"):
            continue
        truth = cv2.imread(str(truth_dir / predicted_path.name), cv2.IMREAD_UNCHANGED) > 0
        scores.add(cv2.imread(str(predicted_path), cv2.IMREAD_UNCHANGED) > 0, truth)
    return {"iou": scores.iou, "f1": scores.f1}
