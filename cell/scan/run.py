"""``cell scan RUN``: the run's scan path executed by the simulated robot, with its exports.

Writes ``RUN/scan_execution/``: ``joint_trajectory.csv`` (time, joint positions and
velocities of the commanded trajectory, the robot description's joint order),
``executed_scan.json`` (what the execution had to change and why, the smallest clearance
during the simulated motion and its pair, limits, tracking, durations, and the scan's figures:
coverage of the scene's visible seam, refined seam RMSE, effort against a full raster),
``refined_seam.csv`` and ``scan_profiles.npz`` (every profile point in the workpiece frame,
the profile it belongs to, each profile's scanner pose, time and seam).
The Cartesian scanner poses are the run's ``scan_path.csv``.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from cell.capture.joint_log import JointStates, write_joint_states
from cell.errors import CellError
from cell.scan.execute import ScanExecutionOptions, execute_scan
from cell.scan.side_beads import SideBeadFinder
from cell.scan.validation import full_scan_effort, refined_completeness, seam_coverage, write_scan_outputs
from cell.sensors.scanner import ScannerSpec
from cell.sim.scene import load_cell
from weldmap.eval.seam_eval import rmse_to_truth_mm
from weldmap.io.ground_truth import read_seam_csv
from weldmap.scanplan import read_scan_path_doc, scan_segments
from weldmap.seam.profiles import refine_seams


def run_scan(run: Path, scene_dir: Path, options: ScanExecutionOptions = ScanExecutionOptions(),
             spec: ScannerSpec = ScannerSpec(), max_segments: int | None = None) -> dict:
    """Execute RUN/scan_path.json in the scene; returns executed_scan.json's content.
    max_segments: only the first segments (a quick check of a long path)."""
    run = Path(run)
    path = run / "scan_path.json"
    doc = read_scan_path_doc(path)
    segments = scan_segments(doc)[:max_segments]
    if not segments:
        raise CellError(f"{path} holds no scan segment: the seam map had no seam to scan")
    cell = load_cell(scene_dir, scanner=spec)
    with SideBeadFinder() as side:
        result = execute_scan(cell, segments, options, np.random.default_rng(options.seed), on_profile=side.add)
        beads = side.beads()
    clouds = [points[np.isfinite(points[:, 0])] @ T[:3, :3].T + T[:3, 3] for points, T in result.profiles]
    points = np.concatenate(clouds) if clouds else np.zeros((0, 3))
    owner = np.concatenate([np.full(len(c), k) for k, c in enumerate(clouds)]) if clouds else np.zeros(0, int)
    truth = read_seam_csv(Path(scene_dir) / "seam.csv")
    coverage, _ = seam_coverage(points, truth)
    # a seam's passes may be segments of their own (the profiler's camera changing side): each seam's
    # profiles are refined together
    seam_of_profile = [segments[k].seam_id for k in result.profile_segments]
    refined = refine_seams(result.profiles, seam_of_profile, beads=beads, standoff_m=spec.standoff_m)
    area, full_s = full_scan_effort(cell, spec, float(doc["options"]["speed_m_s"]))
    out = run / "scan_execution"
    write_scan_outputs(out, points, owner, np.array([T for _, T in result.profiles]).reshape(-1, 4, 4), refined,
                       np.asarray(result.profile_times_s), np.asarray(seam_of_profile))
    traj = result.trajectory
    write_joint_states(JointStates(tuple(cell.robot.joints), traj.t_s, traj.q, traj.qd), out / "joint_trajectory.csv")
    report = {"executed_by": "the simulated robot (MuJoCo servos along the planned joint trajectory)",
              "coverage": coverage, "refined_rmse_mm": rmse_to_truth_mm(refined, truth),
              "refined_completeness": refined_completeness(refined, truth),
              "scan_time_s": result.scan_time_s, "duration_s": float(traj.duration_s),
              "effort_ratio_vs_full_scan": result.scan_time_s / full_s, "full_scan_s": full_s,
              "full_scan_area_m2": area, "min_clearance_mm": result.min_clearance_m * 1000,
              "min_clearance_pair": result.clearance_pair, "collision": bool(result.min_clearance_m <= 0),
              "within_joint_limits": bool(result.within_limits),
              "max_tracking_error_rad": result.max_tracking_error_rad, "n_profiles": len(result.profiles),
              "segments_executed": len(segments), "issues": result.issues}
    (out / "executed_scan.json").write_text(json.dumps(report, indent=1) + "\n")
    return report
