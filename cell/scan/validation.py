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

import zipfile
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np
from scipy.spatial import cKDTree

from cell.sensors.ray_scene import RayScene
from cell.sensors.scanner import RAY_GROUPS, ScannerSpec, scan_profile
from cell.sim.scene import Cell
from weldmap.eval.seam_eval import rmse_to_truth_mm
from weldmap.io.ground_truth import SeamTruth, read_seam_csv
from weldmap.scanplan import read_scan_path_doc, scan_segments
from weldmap.seam.profiles import refine_seams


@dataclass(frozen=True)
class ScanValidation:
    """coverage: share of the visible true seam seen; covered: (N,) per visible true point;
    points_workpiece_m: every profile point (M, 3) in the workpiece (marker) frame, from the pose
    ``profile_of_point`` (M,) of ``poses_marker_scanner`` (n_profiles, 4, 4)."""

    coverage: float
    covered: np.ndarray
    n_profiles: int
    n_empty_profiles: int
    points_workpiece_m: np.ndarray
    refined_seam_m: np.ndarray
    """(K, 3) the bead's seam point found in every profile, workpiece frame."""
    refined_rmse_mm: float | None
    refined_completeness: float
    """Share of the visible true seam the refined seam describes (see refined_completeness)."""
    profile_of_point: np.ndarray
    poses_marker_scanner: np.ndarray


def seam_coverage(points_workpiece_m: np.ndarray, truth: SeamTruth, tolerance_m: float = 0.0008
                  ) -> tuple[float, np.ndarray]:
    """Share of the visible true seam with a profile point within tolerance_m, and the per-point flags."""
    visible = truth.points_m[~truth.hidden]
    if not len(points_workpiece_m) or not len(visible):
        return 0.0, np.zeros(len(visible), bool)
    # only the points inside the seam's box grown by the tolerance can lie that close to it: on the
    # tube's scan a twentieth of its 3.8 M points, whose tree (unbalanced: built in half the time,
    # the same answers) is what the query costs
    lo, hi = visible.min(axis=0) - tolerance_m, visible.max(axis=0) + tolerance_m
    near = points_workpiece_m[np.all((points_workpiece_m >= lo) & (points_workpiece_m <= hi), axis=1)]
    if not len(near):
        return 0.0, np.zeros(len(visible), bool)
    covered = cKDTree(near, balanced_tree=False).query(visible)[0] <= tolerance_m
    return float(covered.mean()), covered


REFINED_TOLERANCE_M = 0.001


def refined_completeness(refined_m: np.ndarray, truth: SeamTruth) -> float:
    """Share of the visible true seam with a refined seam point within REFINED_TOLERANCE_M: how
    much of the seam the refined polyline describes (profiles whose bead is left out leave gaps)."""
    return seam_coverage(refined_m, truth, REFINED_TOLERANCE_M)[0]


def write_scan_outputs(out: Path, points_workpiece_m: np.ndarray, profile_of_point: np.ndarray,
                       poses_marker_scanner: np.ndarray, refined_seam_m: np.ndarray,
                       profile_times_s: np.ndarray | None = None, seam_of_profile: np.ndarray | None = None) -> None:
    """``out/scan_profiles.npz`` (every profile point in the workpiece frame, the profile it
    belongs to, each profile's scanner pose and, for a timed scan, its time and the seam it was
    taken on) and ``out/refined_seam.csv``: what a recording replays, whoever held the scanner."""
    out.mkdir(parents=True, exist_ok=True)
    arrays = {"points_workpiece_m": points_workpiece_m.astype(np.float32),
              "profile_of_point": profile_of_point.astype(np.int32), "poses_marker_scanner": poses_marker_scanner}
    if profile_times_s is not None:
        arrays["profile_times_s"] = np.asarray(profile_times_s)
    if seam_of_profile is not None:
        arrays["seam_of_profile"] = np.asarray(seam_of_profile, np.int32)
    _write_npz(out / "scan_profiles.npz", arrays, stored=("points_workpiece_m",))
    np.savetxt(out / "refined_seam.csv", refined_seam_m, delimiter=",", header="x_m,y_m,z_m", comments="")


def _write_npz(path: Path, arrays: dict[str, np.ndarray], stored: tuple[str, ...]) -> None:
    """An ``.npz`` that ``np.load`` reads, each array deflated except those named in stored: a
    scan's profile points (float32, noisy in their last bits) shrink by a sixth when deflated, at
    fifteen times the cost of storing them, while its profile indices (long runs) shrink to
    almost nothing."""
    with zipfile.ZipFile(path, "w", allowZip64=True) as archive:
        for name, array in arrays.items():
            info = zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_STORED if name in stored else zipfile.ZIP_DEFLATED
            with archive.open(info, "w", force_zip64=True) as member:
                np.lib.format.write_array(member, np.asanyarray(array), allow_pickle=False)


def validate_scan(cell: Cell, scene_dir: Path, segments: list[np.ndarray], spec: ScannerSpec,
                  tolerance_m: float = 0.0008, rng: np.random.Generator | None = None,
                  seam_ids: list[int] | None = None) -> ScanValidation:
    """Profiles at every pose T_marker_scanner of every segment (K, 4, 4), against the scene's seam.
    seam_ids: the seam each segment scans (the refined seam is refined seam by seam); default: a
    seam of its own each."""
    data = cell.make_parked_data()
    T_world_wp = cell.T_world_workpiece(data)
    T_wp_world = np.linalg.inv(T_world_wp)
    scene = RayScene(cell.model, data, RAY_GROUPS)
    clouds, owners, profiles, seam_of_profile, empty = [], [], [], [], 0
    poses_all = np.concatenate(segments) if segments else np.zeros((0, 4, 4))
    seam_ids = list(range(len(segments))) if seam_ids is None else seam_ids
    seam_of_pose = np.concatenate([np.full(len(poses), seam_ids[k]) for k, poses in enumerate(segments)]) \
        if segments else np.zeros(0, int)
    for n, T_marker_scanner in enumerate(poses_all):
        profile = scan_profile(cell.model, data, T_world_wp @ T_marker_scanner, spec, rng, scene=scene)
        if not profile.valid.any():
            empty += 1
            continue
        p = profile.points_world_m[profile.valid]
        clouds.append(p @ T_wp_world[:3, :3].T + T_wp_world[:3, 3])
        owners.append(np.full(len(p), n))
        profiles.append((profile.points_scanner_m, T_marker_scanner))
        seam_of_profile.append(seam_of_pose[n])
    points = np.concatenate(clouds) if clouds else np.zeros((0, 3))
    truth = read_seam_csv(Path(scene_dir) / "seam.csv")
    coverage, covered = seam_coverage(points, truth, tolerance_m)
    refined = refine_seams(profiles, seam_of_profile, standoff_m=spec.standoff_m)
    return ScanValidation(coverage, covered, len(poses_all), empty, points, refined, rmse_to_truth_mm(refined, truth),
                          refined_completeness(refined, truth), np.concatenate(owners) if owners else np.zeros(0, int),
                          poses_all)


def scan_report(cell: Cell, scene_dir: Path, scan_path: Path, spec: ScannerSpec,
                rng: np.random.Generator | None = None) -> tuple[ScanValidation, dict]:
    """A scan_path.json validated in the scene, with metrics.json's ``scan`` figures: coverage,
    refined RMSE, the plan's duration and its effort against a full raster of the part."""
    doc = read_scan_path_doc(scan_path)
    segments = scan_segments(doc)
    result = validate_scan(cell, scene_dir, [s.poses for s in segments], spec, rng=rng,
                           seam_ids=[s.seam_id for s in segments])
    duration = float(doc["duration_s"])
    area, full_s = full_scan_effort(cell, spec, float(doc["options"]["speed_m_s"]))
    return result, {"coverage": result.coverage, "refined_rmse_mm": result.refined_rmse_mm,
                    "refined_completeness": result.refined_completeness, "duration_s": duration,
                    "effort_ratio_vs_full_scan": duration / full_s, "full_scan_s": full_s, "full_scan_area_m2": area,
                    "n_profiles": result.n_profiles, "n_empty_profiles": result.n_empty_profiles}


def full_scan_effort(cell: Cell, spec: ScannerSpec, speed_m_s: float, overlap: float = 0.1) -> tuple[float, float]:
    """(area m^2, time s) of a raster scan of the whole part with the same scanner: every face a
    scanner can reach (not facing the table, not inside a tube), in swaths of the line length
    overlapping by ``overlap``, at the same speed; turnarounds not counted, so a lower bound."""
    model, data = cell.model, cell.make_parked_data()
    up = cell.T_world_workpiece(data)[:3, 2]
    area = 0.0
    for g in range(model.ngeom):
        name = model.geom(g).name
        if model.geom_type[g] != mujoco.mjtGeom.mjGEOM_MESH or not name.startswith("workpiece/") or \
                any(k in name for k in ("marker_sheet", "weld", "inner", "collision")):
            continue
        m = model.geom_dataid[g]
        verts = model.mesh_vert[model.mesh_vertadr[m]:model.mesh_vertadr[m] + model.mesh_vertnum[m]]
        faces = model.mesh_face[model.mesh_faceadr[m]:model.mesh_faceadr[m] + model.mesh_facenum[m]]
        a, b, c = (verts[faces[:, i]] for i in range(3))
        # mesh vertices are in the geom's frame (MuJoCo may have turned a mesh to its principal axes)
        cross = np.cross(b - a, c - a) @ data.geom_xmat[g].reshape(3, 3).T
        facing_table = cross @ up / np.maximum(np.linalg.norm(cross, axis=1), 1e-15) < -0.7
        area += 0.5 * float(np.linalg.norm(cross[~facing_table], axis=1).sum())
    swath = spec.line_length_m * (1.0 - overlap)
    return area, area / swath / speed_m_s
