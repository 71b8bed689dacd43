"""Validating a scan path in the twin: the scanner is placed at every pose of the path (free of
the robot, which is parked) and ray-casts its profiles; the profiles are compared with the
scene's true seam.

Coverage is the fraction of the visible true seam (stretches touching the table excluded) that
passed through the laser line within the measuring range: a true seam point counts when a
profile point lies within ``tolerance_m`` of it. This checks a path from anywhere (this
project's planner or another tool) before a robot runs it; the robot's own reach and motion
are checked when the scan is executed.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from cell.scanner import ScannerSpec, scan_profile
from cell.scene import Cell
from weldmap.ground_truth import read_seam_csv


@dataclass(frozen=True)
class ScanValidation:
    """coverage: share of the visible true seam seen; covered: (N,) per visible true point;
    points_workpiece_m: every profile point (M, 3) in the workpiece (marker) frame."""

    coverage: float
    covered: np.ndarray
    n_profiles: int
    n_empty_profiles: int
    points_workpiece_m: np.ndarray


def validate_scan(cell: Cell, scene_dir: Path, segments: list[np.ndarray], spec: ScannerSpec,
                  tolerance_m: float = 0.0008, rng: np.random.Generator | None = None) -> ScanValidation:
    """Profiles at every pose T_marker_scanner of every segment (K, 4, 4), against the scene's seam."""
    data = cell.make_parked_data()
    T_world_wp = cell.T_world_workpiece(data)
    T_wp_world = np.linalg.inv(T_world_wp)
    clouds, empty, n = [], 0, 0
    for poses in segments:
        for T_marker_scanner in poses:
            profile = scan_profile(cell.model, data, T_world_wp @ T_marker_scanner, spec, rng)
            n += 1
            if not profile.valid.any():
                empty += 1
                continue
            p = profile.points_world_m[profile.valid]
            clouds.append(p @ T_wp_world[:3, :3].T + T_wp_world[:3, 3])
    points = np.concatenate(clouds) if clouds else np.zeros((0, 3))
    truth = read_seam_csv(Path(scene_dir) / "seam.csv")
    visible = truth.points_m[~truth.hidden]
    covered = cKDTree(points).query(visible)[0] <= tolerance_m if len(points) else np.zeros(len(visible), bool)
    return ScanValidation(float(covered.mean()) if len(covered) else 0.0, covered, n, empty, points)
