"""One episode: capture, reconstruct, segment, localize, plan the scan, check it, evaluate.

Every stage writes into the run folder and is skipped when its output is already there, so
re-running an episode into the same folder resumes it (a folder holding another episode's
``config.json`` is refused). ``metrics.json`` gathers the keys of DESIGN.md; when a stage
fails it names the stage and the error, and everything produced before stays. After the
stages: the error budget (oracle variants, evaluation only), ``report.md`` and ``episode.rrd``.

The scan stage has the simulated robot execute the path (``cell.scan.run``), or, with
``scan_execution="placed"``, places the simulated scanner at every planned pose with the robot
parked (``cell.scan.validation``, a check of the path alone); ``metrics.json`` says which
(``scan.executed_by``).
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import replace
from pathlib import Path

import numpy as np

from cell.episode.config import STAGES, EpisodeConfig, stored_config
from cell.episode.config_tree import tree_differences
from cell.episode.metrics import stage_times
from cell.errors import CellError
from weldmap.io.stage_record import is_done, options_doc, stage_key, write_record

SCAN_PLAN_RECORD = "scan_plan.json"  # what scan_path.json was planned from
BUDGET_RECORD = "budget/record.json"  # what the error budget was made from
RECORDING_RECORD = "recording.json"  # what episode.rrd shows


def _stage_capture(config: EpisodeConfig, run: Path) -> None:
    from cell.capture.session import capture

    if not (run / "capture" / "capture.json").is_file():
        capture(config.capture, run / "capture")


def _stage_scan_plan(run: Path, config: EpisodeConfig) -> None:
    from cell.scan.urscript import program_for_scan_path
    from weldmap.io.seam_map import read_seam_json
    from weldmap.scanplan import plan_scan, write_scan_path

    scene, force = config.capture.scene, config.scan_untrusted
    key = stage_key({"scene": str(scene), "force": force, "options": options_doc(config.scan_plan)},
                    [run / "seam.json"])
    if (run / "scan_path.json").is_file() and is_done(run / SCAN_PLAN_RECORD, key):
        return
    write_scan_path(plan_scan(read_seam_json(run / "seam.json"), config.scan_plan, force=force),
                    run / "scan_path.json", run / "scan_path.csv")
    # the robot program a real cell would run, as `cell export-urscript` writes it
    (run / "scan_path.script").write_text(program_for_scan_path(run / "scan_path.json", scene)[0])
    write_record(run / SCAN_PLAN_RECORD, {"from": "seam.json"}, key)


def _stage_scan(config: EpisodeConfig, run: Path) -> dict:
    path = run / "scan.json"
    key = stage_key({"scene": str(config.capture.scene), "seed": config.seed, "execution": config.scan_execution,
                     "options": options_doc(config.scan)}, [run / "scan_path.json"])
    if is_done(path, key):
        return json.loads(path.read_text())
    if config.scan_execution == "robot":
        from cell.scan.run import run_scan

        executed = run_scan(run, config.capture.scene, options=replace(config.scan, seed=config.seed))
        scan = {**executed, "duration_s": executed["scan_time_s"]}
    else:
        scan = _placed_scan(config, run)
    write_record(path, scan, key)
    return scan


def _placed_scan(config: EpisodeConfig, run: Path) -> dict:
    from cell.scan.validation import scan_report, write_scan_outputs
    from cell.sensors.scanner import ScannerSpec
    from cell.sim.scene import load_cell

    spec = ScannerSpec()
    result, scan = scan_report(load_cell(config.capture.scene, scanner=spec), config.capture.scene,
                               run / "scan_path.json", spec, rng=np.random.default_rng(config.seed))
    scan["executed_by"] = "the scanner placed at every planned pose, robot parked (not executed by the robot)"
    write_scan_outputs(run / "scan_execution", result.points_workpiece_m, result.profile_of_point,
                       result.poses_marker_scanner, result.refined_seam_m)
    return scan


def _check_run_folder(config: EpisodeConfig, run: Path) -> None:
    from cell.sim.scene import check_scene_folder

    check_scene_folder(config.capture.scene)  # a broken scene is refused before anything is written
    wanted = config.to_json()
    stored = stored_config(run)
    # an option added since the folder was written counts as it was then: at its default
    if stored is not None and stored != config:
        differ = tree_differences(stored.to_json(), wanted)
        raise CellError(f"{run} holds another episode (its config.json differs in {', '.join(differ)}): "
                        "choose a new --out, or delete the folder to start over")
    run.mkdir(parents=True, exist_ok=True)
    (run / "config.json").write_text(json.dumps(wanted, indent=1) + "\n")


def run_episode(config: EpisodeConfig, run: Path, progress: Callable[[str], None] | None = None) -> dict:
    """Run (or resume) the episode into ``run``; returns metrics.json's content.

    A failing stage leaves what was produced, writes metrics.json with ``failed_stage`` and
    ``error`` (and a report saying so), and raises again.
    """
    progress = progress or (lambda stage: None)
    run = Path(run)
    _check_run_folder(config, run)
    times_path = run / "stage_wall_s.json"
    wall = json.loads(times_path.read_text()) if times_path.is_file() else {}
    current = ["setup"]

    def timed(stage: str, fn: Callable[[], object]) -> object:
        current[0] = stage
        progress(stage)
        started = time.perf_counter()
        out = fn()
        if stage not in wall:  # a resumed stage keeps the time it took when it ran
            wall[stage] = time.perf_counter() - started
            times_path.write_text(json.dumps(wall, indent=1) + "\n")
        return out

    try:
        metrics, seam = _run_stages(config, run, timed, wall)
    except Exception as err:
        from cell.episode.report import write_report

        failed = {"failed_stage": current[0], "error": f"{type(err).__name__}: {err}",
                  **_figures(run, failed_stage=current[0])[0], "stage_wall_s": stage_times(wall)}
        (run / "metrics.json").write_text(json.dumps(failed, indent=1) + "\n")
        write_report(run)
        raise
    _finish(config, run, metrics, seam, progress)
    return metrics


def _run_stages(config: EpisodeConfig, run: Path, timed: Callable, wall: dict) -> tuple[dict, dict]:
    from weldmap.localization import localize
    from weldmap.reconstruction import reconstruct
    from weldmap.segmentation import segment

    capture_dir = run / "capture"
    timed("capture", lambda: _stage_capture(config, run))
    timed("segment", lambda: segment(capture_dir, run, config.segment))
    timed("reconstruct", lambda: reconstruct(capture_dir, run, config.reconstruct))
    timed("localize", lambda: localize(run, replace(config.localize, capture=capture_dir)))
    timed("scan_plan", lambda: _stage_scan_plan(run, config))
    timed("scan", lambda: _stage_scan(config, run))
    figures, seam = _figures(run)
    metrics = {**figures, "stage_wall_s": stage_times(wall)}
    (run / "metrics.json").write_text(json.dumps(metrics, indent=1) + "\n")
    return metrics, seam


def _figures(run: Path, failed_stage: str | None = None) -> tuple[dict, dict | None]:
    """metrics.json's figures of every stage (after a whole run) and the seam's evaluation; after a
    failure, those of the stages before the failed one that can be evaluated (outputs of the stages
    after it are another run's)."""
    from weldmap.eval.seam_eval import evaluate_seam_files
    from weldmap.evaluate import evaluate_reconstruction, evaluate_segmentation
    from weldmap.io.seam_map import read_seam_json

    capture_dir = run / "capture"
    figures: dict = {}
    seam: dict | None = None

    def capture_figures() -> None:
        summary = json.loads((capture_dir / "capture.json").read_text())
        figures.update({"n_views_planned": summary["n_views_planned"], "n_views_captured": summary["n_views_captured"],
                        "acquisition_time_s": summary["acquisition_time_s"],
                        # the calibration error this capture drew (its poses.json carries it), for sweeps over it
                        "hand_eye_error_mm": summary["hand_eye_error"]["translation_mm"]})

    def reconstruction_figures() -> None:
        reconstruction = evaluate_reconstruction(capture_dir, run)
        figures["reconstruction"] = {k: reconstruction[k] for k in ("n_registered", "mean_reprojection_error_px",
                                                                    "camera_center_error_mm", "dimension_error_mm",
                                                                    "surface_error_median_mm", "surface_error_p95_mm")
                                     if k in reconstruction}

    def segmentation_figures() -> None:
        figures["segmentation"] = evaluate_segmentation(capture_dir, run)

    def seam_figures() -> None:
        nonlocal seam
        seam = evaluate_seam_files(capture_dir, read_seam_json(run / "seam.json"))
        figures["seam"] = {k: seam[k] for k in ("rmse_mm", "max_error_mm", "trusted_rmse_mm", "completeness",
                                                "precision", "n_seams", "untrusted_seams", "wrong_seams",
                                                "confident_wrong_seams")}

    def scan_figures() -> None:
        scan = json.loads((run / "scan.json").read_text())
        figures["scan"] = {k: scan[k] for k in ("coverage", "refined_rmse_mm", "refined_completeness", "duration_s",
                                                "effort_ratio_vs_full_scan", "full_scan_s", "executed_by",
                                                "collision", "within_joint_limits", "min_clearance_mm") if k in scan}

    evaluations = (("capture", capture_figures), ("reconstruct", reconstruction_figures),
                   ("segment", segmentation_figures), ("localize", seam_figures), ("scan", scan_figures))
    finished = STAGES[:STAGES.index(failed_stage)] if failed_stage in STAGES else ()
    for stage, evaluate in evaluations:
        if failed_stage is None:
            evaluate()
            continue
        if stage not in finished:
            break
        try:
            evaluate()
        except Exception:  # an output the failure left unreadable: its figures are left out
            continue
    return figures, seam


def _finish(config: EpisodeConfig, run: Path, metrics: dict, seam: dict, progress: Callable[[str], None]) -> None:
    """The evaluation's artefacts: the error budget, report.md and episode.rrd."""
    from cell.episode.report import write_report
    from cell.viz.recording import write_recording
    from weldmap.budget import error_budget

    # each is made again when what it shows changed: a resumed episode never keeps another run's
    budget_from = [run / "capture" / "capture.json", run / "reconstruction" / "reconstruction.json",
                   run / "masks" / "segment.json"]
    budget_key = stage_key(replace(config.localize, capture=None), budget_from)
    recording_from = [*budget_from, run / "seam.json", run / "scan_path.json", run / "scan.json"]
    recording_key = stage_key({"scene": str(config.capture.scene)}, recording_from)

    def budget() -> None:
        # the localize stage made RUN/localize/ with these options: the budget's estimated variant
        error_budget(run / "capture", run, replace(config.localize, capture=run / "capture"), localized=True)
        write_record(run / BUDGET_RECORD, {"from": [str(p.relative_to(run)) for p in budget_from]}, budget_key)

    # the budget's localizations run in worker processes while this one writes the recording,
    # which does not show the budget (the report does)
    with ThreadPoolExecutor(1) as beside:
        budgeting = None
        if config.error_budget and not ((run / "budget" / "budget.json").is_file()
                                        and is_done(run / BUDGET_RECORD, budget_key)):
            progress("error budget")
            budgeting = beside.submit(budget)
        try:
            if not ((run / "episode.rrd").is_file() and is_done(run / RECORDING_RECORD, recording_key)):
                progress("recording")
                write_recording(run, config.capture.scene)
                write_record(run / RECORDING_RECORD, {"from": [str(p.relative_to(run)) for p in recording_from]},
                             recording_key)
        finally:
            try:
                if budgeting is not None:
                    budgeting.result()
            finally:  # whatever failed, the report says what there is
                progress("report")
                write_report(run, seam)
