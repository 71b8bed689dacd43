"""An episode's ``report.md`` with its plots: the figures against the paper's, the error along
the seam, the error budget, stage times, acquisition and scan durations, and the strategy.

Written from the run folder only (metrics.json, capture.json, budget/budget.json, the seam
evaluation), so it can be rebuilt for any finished or failed run.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from cell.episode.plots import saved_figure
from cell.episode.seam_view import write_seam_view
from weldmap.budget import budget_markdown

PAPER = {"n_views": 68, "seam_rmse_mm": 4.2}
"""The published prototype's result: seam RMSE from 68 photos, no robot and no scan path."""


def _fmt(value: object, unit: str = "", digits: int = 3) -> str:
    if value is None:
        return "-"
    if isinstance(value, float):
        return f"{value:.{digits}g}{unit}" if abs(value) < 1e-3 or abs(value) >= 1e4 else f"{value:.{digits}f}{unit}"
    return f"{value}{unit}"


def _plot_stage_times(stage_wall_s: dict, path: Path) -> None:
    stages = [(k, v) for k, v in stage_wall_s.items() if k != "total" and v is not None]
    with saved_figure(path, "wall time [s]", size_in=(7, 2.8), grid_axis="x") as ax:
        ax.barh([k for k, _ in stages][::-1], [v for _, v in stages][::-1], color="#3b7dd8")


def _metrics_table(metrics: dict) -> list[str]:
    rec, seg, seam, scan = (metrics.get(k, {}) for k in ("reconstruction", "segmentation", "seam", "scan"))
    rows = [
        ("photos (captured / planned)", f"{metrics.get('n_views_captured')} / {metrics.get('n_views_planned')}",
         str(PAPER["n_views"])),
        ("seam RMSE", _fmt(seam.get("rmse_mm"), " mm", 2), f"{PAPER['seam_rmse_mm']} mm"),
        ("seam max error", _fmt(seam.get("max_error_mm"), " mm", 2), "-"),
        ("RMSE of the seams localize trusted (the scan's)", _fmt(seam.get("trusted_rmse_mm"), " mm", 2), "-"),
        ("seam completeness / precision (2 mm)", f"{_fmt(seam.get('completeness'))} / {_fmt(seam.get('precision'))}",
         "-"),
        ("images registered", _fmt(rec.get("n_registered")), "-"),
        ("mean reprojection error", _fmt(rec.get("mean_reprojection_error_px"), " px", 2), "-"),
        ("camera centre error", _fmt(rec.get("camera_center_error_mm"), " mm", 2), "-"),
        ("largest part dimension error", _fmt(rec.get("dimension_error_mm"), " mm", 2), "-"),
        ("reconstruction to the part's surface, median / 95 %",
         f"{_fmt(rec.get('surface_error_median_mm'), ' mm', 2)} / {_fmt(rec.get('surface_error_p95_mm'), ' mm', 2)}", "-"),
        ("segmentation IoU / F1", f"{_fmt(seg.get('iou'))} / {_fmt(seg.get('f1'))}", "-"),
        ("scan coverage of the visible seam", _fmt(scan.get("coverage")), "no scan"),
        ("refined seam RMSE (laser profiles)", _fmt(scan.get("refined_rmse_mm"), " mm"), "no scan"),
        ("scan effort vs full-surface raster", _fmt(scan.get("effort_ratio_vs_full_scan")), "no scan"),
    ]
    return ["| figure | this run | paper |", "|---|---|---|"] + [f"| {a} | {b} | {c} |" for a, b, c in rows]


def write_report(run: Path, seam_evaluation: dict | None = None) -> Path:
    """Write ``run/report.md`` (and its PNGs next to it) from the run folder; returns its path."""
    from weldmap.eval.seam_eval import plot_error_along_seam

    run = Path(run)
    metrics = json.loads((run / "metrics.json").read_text()) if (run / "metrics.json").is_file() else {}
    config = json.loads((run / "config.json").read_text()) if (run / "config.json").is_file() else {}
    capture_json = run / "capture" / "capture.json"
    capture = json.loads(capture_json.read_text()) if capture_json.is_file() else {}
    lines = [f"# Episode `{run.name}`", ""]
    if metrics.get("failed_stage"):
        lines += [f"**The episode failed in stage `{metrics['failed_stage']}`:** {metrics.get('error', '')}", ""]
    capture_config = config.get("capture", {})
    strategy = capture_config.get("strategy", {})
    lines += ["## Strategy", "",
              f"- preset `{config.get('preset', '-')}`, scene `{capture.get('scene', capture_config.get('scene', '-'))}`, "
              f"seed {config.get('seed', '-')}",
              f"- views: {capture.get('strategy', strategy.get('kind', '-'))}, {capture.get('mode', '-')} mode, "
              f"{capture.get('camera', '-')} camera, {metrics.get('n_views_planned', '-')} planned, "
              f"{capture.get('n_views_reachable', '-')} reachable, {metrics.get('n_views_captured', '-')} captured",
              ""]
    if write_seam_view(run, run / "seam_view.png"):
        lines += ["## The seam found", "", "![the found seam (green) on the photo that sees most of it, the true seam "
                  "thin in magenta](seam_view.png)", ""]
    lines += ["## Figures against the paper", "",
              "The paper's prototype: 68 photos, seam RMSE 4.2 mm, no robot, no simulation, no scan path.", "",
              *_metrics_table(metrics), ""]
    if seam_evaluation and seam_evaluation.get("error_along_seam"):
        plot_error_along_seam({"fused seam": seam_evaluation}, run / "seam_error.png")
        error = np.asarray(seam_evaluation["error_along_seam"])[:, 1]
        lines += ["## Error along the seam", "", "![error along the seam](seam_error.png)", "",
                  f"Median {np.median(error):.2f} mm, 95th percentile {np.percentile(error, 95):.2f} mm, "
                  f"max {error.max():.2f} mm over {len(error)} seam points.", ""]
    budget = run / "budget" / "budget.json"
    lines += ["## Error budget", ""]
    if budget.is_file():
        lines += ["Seam figures with one stage's output replaced by the simulation's truth (oracles, for this "
                  "evaluation only); the drop from `estimated` is what that stage costs.", "",
                  budget_markdown(json.loads(budget.read_text()))]
    else:
        lines += ["Not computed for this run (`weldmap budget RUN/capture RUN` adds it).", ""]
    scan = metrics.get("scan", {})
    lines += ["## Durations", "",
              f"- acquisition (simulated robot time, all views): {_fmt(metrics.get('acquisition_time_s'), ' s', 1)}",
              f"- seam scan along the planned path: {_fmt(scan.get('duration_s'), ' s', 1)}; a full-surface raster "
              f"of the part with the same scanner: {_fmt(scan.get('full_scan_s'), ' s', 1)}",
              f"- scan simulated by: {scan.get('executed_by', '-')}", ""]
    wall = metrics.get("stage_wall_s", {})
    if wall:
        _plot_stage_times(wall, run / "stage_times.png")
        lines += ["## Stage wall times", "", "| stage | s |", "|---|---|"]
        lines += [f"| {k} | {_fmt(v, '', 1)} |" for k, v in wall.items()]
        lines += ["", "![stage wall times](stage_times.png)", ""]
    path = run / "report.md"
    path.write_text("\n".join(lines) + "\n")
    return path
