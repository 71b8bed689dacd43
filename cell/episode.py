"""One episode: capture, reconstruct, segment, localize, plan the scan, check it, evaluate.

Every stage writes into the run folder and is skipped when its output is already there, so
re-running an episode into the same folder resumes it. ``metrics.json`` gathers the keys of
DESIGN.md; ``config.json`` is the resolved configuration.

The scan stage places the simulated laser scanner at every planned pose with the robot parked
(``cell.scan_validation``): coverage, refined seam and effort are the scanner's; the robot's
execution of the path is not simulated yet, which ``metrics.json`` says (``scan.executed_by``).
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np

from cell.capture_config import CAPTURE_PRESETS, CaptureConfig

STAGES = ("capture", "reconstruct", "segment", "localize", "scan_plan", "scan")


@dataclass(frozen=True)
class EpisodeConfig:
    capture: CaptureConfig
    preset: str
    seed: int = 0

    @classmethod
    def from_preset(cls, preset: str, scene: Path | None = None, seed: int | None = None) -> EpisodeConfig:
        config = CAPTURE_PRESETS[preset]
        if scene is not None:
            config = replace(config, scene=scene)
        if seed is not None:
            config = replace(config, seed=seed)
        return cls(capture=config, preset=preset, seed=config.seed)


def _stage_capture(config: EpisodeConfig, run: Path) -> None:
    from cell.capture import capture

    if not (run / "capture" / "capture.json").is_file():
        capture(config.capture, run / "capture")


def _stage_scan(config: EpisodeConfig, run: Path) -> dict:
    from cell.scan_validation import scan_report
    from cell.scanner import ScannerSpec
    from cell.scene import load_cell

    path = run / "scan.json"
    if path.is_file():
        return json.loads(path.read_text())
    spec = ScannerSpec()
    result, scan = scan_report(load_cell(config.capture.scene, scanner=spec), config.capture.scene,
                               run / "scan_path.json", spec, rng=np.random.default_rng(config.seed))
    scan["executed_by"] = "the scanner placed at every planned pose, robot parked (robot execution not simulated)"
    path.write_text(json.dumps(scan, indent=1) + "\n")
    np.savetxt(run / "refined_seam.csv", result.refined_seam_m, delimiter=",", header="x_m,y_m,z_m", comments="")
    return scan


def run_episode(config: EpisodeConfig, run: Path, progress: Callable[[str], None] | None = None) -> dict:
    """Run (or resume) the episode into ``run``; returns metrics.json's content."""
    from weldmap.evaluate import evaluate_reconstruction, evaluate_segmentation
    from weldmap.localize import LocalizeOptions, localize
    from weldmap.reconstruct import reconstruct
    from weldmap.scanplan import plan_scan, write_scan_path
    from weldmap.seam_eval import evaluate_seam_files
    from weldmap.seam_map import read_seam_json
    from weldmap.segment import segment

    progress = progress or (lambda stage: None)
    run = Path(run)
    run.mkdir(parents=True, exist_ok=True)
    (run / "config.json").write_text(json.dumps(json.loads(json.dumps(asdict(config), default=str)), indent=1) + "\n")
    capture_dir = run / "capture"
    times_path = run / "stage_wall_s.json"
    wall = json.loads(times_path.read_text()) if times_path.is_file() else {}

    def timed(stage: str, fn: Callable[[], object]) -> object:
        progress(stage)
        started = time.perf_counter()
        out = fn()
        if stage not in wall:  # a resumed stage keeps the time it took when it ran
            wall[stage] = time.perf_counter() - started
            times_path.write_text(json.dumps(wall, indent=1) + "\n")
        return out

    timed("capture", lambda: _stage_capture(config, run))
    timed("reconstruct", lambda: reconstruct(capture_dir, run))
    timed("segment", lambda: segment(capture_dir, run))
    timed("localize", lambda: localize(run, LocalizeOptions(capture=capture_dir)))

    def scan_plan() -> None:
        if not (run / "scan_path.json").is_file():
            write_scan_path(plan_scan(read_seam_json(run / "seam.json")), run / "scan_path.json", run / "scan_path.csv")

    timed("scan_plan", scan_plan)
    scan = timed("scan", lambda: _stage_scan(config, run))
    summary = json.loads((capture_dir / "capture.json").read_text())
    seam = evaluate_seam_files(capture_dir, read_seam_json(run / "seam.json"))
    reconstruction = evaluate_reconstruction(capture_dir, run)
    metrics = {
        "n_views_planned": summary["n_views_planned"], "n_views_captured": summary["n_views_captured"],
        "acquisition_time_s": summary["acquisition_time_s"],
        "reconstruction": {k: reconstruction[k] for k in ("n_registered", "mean_reprojection_error_px",
                                                           "camera_center_error_mm", "dimension_error_mm")},
        "segmentation": evaluate_segmentation(capture_dir, run),
        "seam": {k: seam[k] for k in ("rmse_mm", "max_error_mm", "completeness", "precision")},
        "scan": {k: scan[k] for k in ("coverage", "refined_rmse_mm", "duration_s", "effort_ratio_vs_full_scan",
                                      "executed_by")},
        "stage_wall_s": {**{stage: wall.get(stage) for stage in STAGES}, "total": sum(wall.values())},
    }
    (run / "metrics.json").write_text(json.dumps(metrics, indent=1) + "\n")
    return metrics
