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


def part_extent_m(points_m: np.ndarray, table_clearance_m: float = 0.006, percentile: float = 0.5) -> np.ndarray:
    """(length, width, height) of what stands on the table: robust extents of the points above it.

    The table is the plane z = 0 of the marker frame; the marker sheets are thinner than the
    clearance, so only the part's points remain. Height is measured from the table up.
    """
    above = points_m[points_m[:, 2] > table_clearance_m]
    if len(above) < 20:
        raise InputFileError("fewer than 20 reconstructed points stand on the table: cannot measure the part")
    lo = np.percentile(above, percentile, axis=0)
    hi = np.percentile(above, 100 - percentile, axis=0)
    return np.array([hi[0] - lo[0], hi[1] - lo[1], hi[2]])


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
    points = np.asarray(o3d.io.read_point_cloud(str(rec_dir / "points.ply")).points)
    bounds = truth["scene"]["part_bounds_workpiece_m"]
    true_extent = np.array(bounds["max"]) - np.array([bounds["min"][0], bounds["min"][1], 0.0])
    measured = part_extent_m(points)
    dimension_error_mm = (measured - true_extent) * 1000
    return {
        "n_registered": report["n_registered"],
        "mean_reprojection_error_px": report["mean_reprojection_error_px"],
        "camera_center_error_mm": float(errors_mm.mean()),
        "camera_center_error_max_mm": float(errors_mm.max()),
        "dimension_error_mm": float(np.abs(dimension_error_mm).max()),
        "dimension_error_per_axis_mm": dimension_error_mm.round(3).tolist(),
        "marker_fit_residual_mm": report["marker_frame"]["residual_mm"],
    }
